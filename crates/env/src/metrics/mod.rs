//! Per-agent, per-step metrics, each with a validity mask.
//!
//! - [`overlap`]: box-box collisions, with a grid broad phase.
//! - [`offroad`]: box corners at positive signed distance to the road edges.

pub mod offroad;
pub mod overlap;

pub use offroad::{EdgeCache, offroad_flags};
pub use overlap::collision_flags;
