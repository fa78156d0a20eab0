//! `mdgsim bench`: planners for the ego against log (non-reactive), IDM
//! and MDG (reactive) traffic, scored by nuPlan's closed-loop rules
//! ([`mdgsim_env::metrics::nuplan`]).
//!
//! - [`planner`]: [`Planner`], [`Background`] and the policy of an episode;
//! - [`runner`]: [`BenchOptions`], [`run`] over scenarios with rayon, one
//!   [`ScenarioRow`] per scenario, ego, planner and background;
//! - [`results`]: [`Summary`] per (planner, background) with a 95 % CI;
//! - [`plot`]: the PNG plots of a run.

pub mod planner;
pub mod plot;
pub mod results;
pub mod runner;

pub use planner::{Background, Planner};
pub use results::{Summary, summarise};
pub use runner::{
    BenchOptions, ScenarioJob, ScenarioRow, ScenarioSpec, jobs_of, run, run_scenario, run_specs,
};
