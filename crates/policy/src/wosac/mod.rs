//! Sim Agents rollouts from the simulator and their WOSAC scores
//! ([`mdgsim_env::wosac`]): 32 closed-loop rollouts of 8 s for every sim
//! agent of a scenario, from log replay, constant velocity, IDM or MDG.
//!
//! - [`policy`]: [`SimAgentPolicy`], and whether it reads the logged future;
//! - [`rollouts`]: [`WosacOptions`], the rollouts of a scenario as the
//!   submission proto, and the scores of a set of scenarios.

pub mod policy;
pub mod rollouts;

pub use policy::{SIM_AGENT_POLICY_NAMES, SimAgentPolicy};
pub use rollouts::{WosacJob, WosacOptions, joint_scene_of, scenario_rollouts, score_jobs};
