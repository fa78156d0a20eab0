//! Generating joint futures with a trained model: mask schedules (one
//! step, along time, along agents, user-given), sampling along them with
//! known rows and an initial plan (reuse), guidance imposition (goal
//! reaching, route keeping, user objectives), keeping the guided boxes
//! apart from their neighbours', and whole requests by track id.

pub mod guidance;
pub mod request;
pub mod sampler;
pub mod schedule;
pub mod separation;

pub use guidance::{GoalReaching, Guidance, Objective, Rollouts, RouteKeeping};
pub use request::{SampleRequest, SceneSample};
pub use sampler::{
    InitialPlan, KnownRows, SampleOptions, Trajectories, named_schedule, rows_in_order,
    target_rows, trajectories,
};
pub use schedule::{Schedule, ScheduleKind};
