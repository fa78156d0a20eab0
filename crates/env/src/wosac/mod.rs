//! Waymo Open Sim Agents Challenge (WOSAC): submissions and, in later
//! modules, the realism metrics (`shared/docs/wosac.md`).
//!
//! - [`proto`]: the submission protos as `prost` messages;
//! - [`submission`]: reading, writing and the official validity checks;
//! - [`config`]: the 2024 and 2025 metrics configs;
//! - [`kinematics`]: speeds and accelerations, and their validity;
//! - [`estimators`]: the histogram and Bernoulli estimators;
//! - [`interaction`]: distances between rounded boxes, collisions;
//! - [`metrics`]: a scenario's metrics (so far kinematic likelihoods and ADE).

pub mod config;
pub mod estimators;
pub mod interaction;
pub mod kinematics;
pub mod metrics;
pub mod proto;
pub mod submission;

pub use config::MetricsConfig;
pub use metrics::{SimAgentMetrics, scenario_metrics};
pub use submission::{
    ROLLOUTS, SIM_STEPS, Submission, decode_submission, encode_submission, read_submission,
    sim_agent_ids, validate_rollouts, write_submission,
};
