//! Lanes and routes, shared by the simulator, IDM agents, metrics,
//! observations and the policy.
//!
//! - [`index`]: [`LaneIndex`], the lane graph with a spatial index.
//! - [`route`]: [`Route`], an arc-length path along lanes: map matching of
//!   a logged trajectory, extension past the log, goal routing.

pub mod index;
pub mod route;

pub use index::{IndexedLane, LaneIndex, MATCH_DISTANCE_M, MATCH_HEADING_RAD};
pub use route::{LaneSpan, Route, RouteSource};
