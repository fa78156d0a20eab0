//! Lane-aware Intelligent Driver Model agents.
//!
//! Agents drive along a [`crate::lanes::Route`].
//!
//! - [`model`]: the IDM acceleration law and its per-agent [`IdmParams`].
//! - [`leader`]: the nearest object whose footprint overlaps the corridor the
//!   agent will sweep along its route, signals and stop signs as stop lines.

pub mod agent;
pub mod leader;
pub mod model;

pub use agent::{IdmAgent, SignalRow, SignalTable, World};
pub use leader::{Obstacle, ObstacleKind};
pub use model::{IdmParams, idm_acceleration};
