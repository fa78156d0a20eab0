//! The simulator: per-agent controllers over a scenario, stepped at 0.1 s.
//!
//! - [`config`]: [`SimConfig`], agent [`Selector`]s, [`BackgroundMode`], [`Controller`].
//! - [`selector`]: [`Selector`], by name or with a value.
//! - [`select`]: resolving selectors to track indices.
//! - `assignment`: the controller of every agent, and its goal.
//! - [`view`]: [`SceneView`], the one read-only view of a step every controller reads.
//! - [`policy`]: the [`Policy`] trait a learned model implements.
//! - [`simulator`]: [`Simulator`] (reset / step).
//! - [`map_index`]: [`MapIndex`], the static indexes of a scenario's map.
//! - `reference`: a driven agent's reference route (progress metrics).
//! - `routing`: the routes an agent starts with, cached per start step.
//! - [`step_metrics`]: the metrics of each step.
//! - [`action_check`]: checks of the actions passed to a step.
//! - [`plan_cache`]: [`PlanCache`], a policy's plan being applied.
//! - [`batch`]: [`BatchSimulator`], many simulations stepped in parallel.

pub mod action_check;
mod assignment;
pub mod batch;
pub mod config;
pub mod map_index;
pub mod plan_cache;
pub mod policy;
mod reference;
mod routing;
pub mod select;
pub mod selector;
pub mod simulator;
pub mod step_metrics;
pub mod view;

pub use batch::BatchSimulator;
pub use config::{BackgroundMode, Controller, MetricSet, SimConfig};
pub use map_index::MapIndex;
pub use plan_cache::PlanCache;
pub use policy::{Plan, Policy};
pub use select::select_agents;
pub use selector::{NamedSelector, Selector};
pub use simulator::Simulator;
pub use view::SceneView;
