//! The simulator: per-agent controllers over a scenario, stepped at 0.1 s.
//!
//! - [`config`]: [`SimConfig`], agent [`Selector`]s, [`BackgroundMode`], [`Controller`].
//! - [`select`]: resolving selectors to track indices.
//! - [`policy`]: the [`Policy`] trait a learned model implements.
//! - [`simulator`]: [`Simulator`] (reset / step, metrics per step).
//! - [`batch`]: [`BatchSimulator`], many simulations stepped in parallel.

pub mod batch;
pub mod config;
pub mod policy;
pub mod select;
pub mod simulator;

pub use batch::BatchSimulator;
pub use config::{BackgroundMode, Controller, MetricSet, Selector, SimConfig};
pub use policy::{Plan, Policy, SceneView};
pub use select::select_agents;
pub use simulator::{MapIndex, Simulator};
