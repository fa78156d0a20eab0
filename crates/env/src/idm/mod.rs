//! Lane-aware Intelligent Driver Model agents.
//!
//! - [`route`]: map-matches an agent's logged trajectory onto the lane graph
//!   and extends it past the log's end (or routes to a goal), giving a
//!   [`Route`]: an arc-length path with the lanes it runs through.
//! - [`model`]: the IDM acceleration law and its per-agent [`IdmParams`].
//! - [`leader`]: the nearest object whose footprint overlaps the corridor the
//!   agent will sweep along its route, signals and stop signs as stop lines.

pub mod agent;
pub mod leader;
pub mod model;
pub mod route;

pub use agent::{IdmAgent, SignalRow, SignalTable, World};
pub use leader::{Obstacle, ObstacleKind};
pub use model::{IdmParams, idm_acceleration};
pub use route::{LaneIndex, Route, RouteSource};
