//! Evaluations of a trained model against the baselines: open loop (CR,
//! OR, SADE, minSADE), controllable generation (goal guidance) and closed
//! loop (every vehicle driven in the simulator), over the scoring they
//! share.

pub mod closed_loop;
pub mod guidance;
pub mod open_loop;
pub mod scoring;

pub use closed_loop::{ClosedLoopRow, Driver, closed_loop_table, drivers_for};
pub use guidance::{GuidanceMethod, GuidanceOptions, GuidanceRow, guidance_table, methods_for};
pub use open_loop::{ClassScores, EvalOptions, Method, Scores, open_loop, table_methods};
pub use scoring::AgentClass;
