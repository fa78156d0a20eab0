//! Per-agent, per-step metrics, each with a validity mask, and per-episode
//! summaries.
//!
//! - [`overlap`]: box-box collisions, with a grid broad phase; [`fault`]:
//!   nuPlan's at-fault classification.
//! - [`offroad`]: box corners at positive signed distance to the road edges.
//! - [`kinematics`]: accelerations, jerk, yaw rate and acceleration; comfort
//!   and kinematic feasibility.
//! - [`ttc`]: time to collision under constant velocities.
//! - [`step`]: [`StepMetrics`], everything measured at one step.
//! - [`episode`]: [`AgentSummary`], an agent's episode in one struct.
//! - [`nuplan`]: nuPlan's closed-loop score of an ego, by nuPlan's rules.

pub mod episode;
pub mod fault;
pub mod kinematics;
pub mod nuplan;
pub mod offroad;
pub mod overlap;
pub mod step;
pub mod ttc;

pub use episode::AgentSummary;
pub use fault::{CollisionKind, classify};
pub use kinematics::{ComfortBounds, Motion, motion};
pub use nuplan::{EgoEpisode, NuplanScore, score_episode};
pub use offroad::{OffroadState, offroad_flags};
pub use overlap::collision_flags;
pub use step::StepMetrics;
pub use ttc::{TtcBounds, time_to_collision};
