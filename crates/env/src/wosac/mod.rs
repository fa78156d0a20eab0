//! Waymo Open Sim Agents Challenge (WOSAC): submissions and, in later
//! modules, the realism metrics (`shared/docs/wosac.md`).
//!
//! - [`proto`]: the submission protos as `prost` messages;
//! - [`submission`]: reading, writing and the official validity checks.

pub mod proto;
pub mod submission;

pub use submission::{
    ROLLOUTS, SIM_STEPS, Submission, decode_submission, encode_submission, read_submission,
    sim_agent_ids, validate_rollouts, write_submission,
};
