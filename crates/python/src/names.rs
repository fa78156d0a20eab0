//! The names and limits that Rust owns, by name, for the Python layer to
//! read (`mdgsim._core.names()`, `mdgsim._core.limits()`) instead of
//! copying them.

use mdgsim_env::builtin::Family;
use mdgsim_env::dynamics::DynamicsModel;
use mdgsim_env::names::Named;
use mdgsim_env::render::View;
use mdgsim_env::sim::{BackgroundMode, Controller, NamedSelector, Selector};
use mdgsim_policy::closed_loop::RouteFrom;
use mdgsim_policy::data::SceneSource;
use mdgsim_policy::sampling::ScheduleKind;
use pyo3::prelude::*;

/// Every list of names a setting accepts, by setting: `selectors` (and
/// `selector_kinds`, the ones that take a value), `backgrounds`,
/// `controllers` (and `builtin_controllers`, those that need no input),
/// `dynamics` (and `env_dynamics`, those an RL env can
/// normalise), `render_views`, `formats`, `families`,
/// `schedules`, `closed_loop_schedules`, `data_kinds`, `route_sources`.
#[pyfunction]
pub fn names() -> Vec<(&'static str, Vec<&'static str>)> {
    vec![
        ("selectors", NamedSelector::names()),
        ("selector_kinds", Selector::VALUE_KINDS.to_vec()),
        ("backgrounds", BackgroundMode::names()),
        ("controllers", Controller::names()),
        (
            "builtin_controllers",
            Controller::NAMES
                .iter()
                .filter(|(_, c)| c.is_builtin())
                .map(|(n, _)| *n)
                .collect(),
        ),
        ("dynamics", DynamicsModel::NAMES.to_vec()),
        ("env_dynamics", DynamicsModel::NORMALISABLE.to_vec()),
        ("render_views", View::NAMES.to_vec()),
        ("formats", mdgsim_env::Format::NAMES.to_vec()),
        ("families", Family::ALL.map(Family::name).to_vec()),
        ("schedules", ScheduleKind::names()),
        (
            "closed_loop_schedules",
            ScheduleKind::CLOSED_LOOP.map(ScheduleKind::name).to_vec(),
        ),
        ("data_kinds", SceneSource::KINDS.to_vec()),
        ("route_sources", RouteFrom::NAMES.to_vec()),
    ]
}

/// The size limits of the RL layer (`mdgsim_env::rl::limits`), rendering,
/// built-in scenes and sampling (`mdgsim_policy::config::limits`), by name.
#[pyfunction]
pub fn limits() -> Vec<(&'static str, f64)> {
    use mdgsim_env::rl::limits as l;
    use mdgsim_policy::config::limits as p;
    vec![
        ("obs_agents", l::OBS_AGENTS as f64),
        ("obs_map_chunks", l::OBS_MAP_CHUNKS as f64),
        ("obs_chunk_points", l::OBS_CHUNK_POINTS as f64),
        ("obs_route_points", l::OBS_ROUTE_POINTS as f64),
        ("distance_m", l::DISTANCE_M as f64),
        ("agents_per_scene", l::AGENTS_PER_SCENE as f64),
        ("horizon", l::HORIZON as f64),
        ("reward_weight", l::REWARD_WEIGHT as f64),
        ("num_envs", l::NUM_ENVS as f64),
        ("batch_rows", l::BATCH_ROWS as f64),
        ("batch_obs_values", l::BATCH_OBS_VALUES as f64),
        ("threads", l::THREADS as f64),
        ("state_rows", l::STATE_ROWS as f64),
        (
            "render_side",
            mdgsim_env::render::RenderConfig::MAX_SIDE as f64,
        ),
        (
            "render_fps",
            mdgsim_env::render::RolloutOptions::MAX_FPS as f64,
        ),
        ("density", mdgsim_env::builtin::MAX_DENSITY as f64),
        ("samples", p::SAMPLES as f64),
        ("schedule_steps", p::SCHEDULE_STEPS as f64),
    ]
}
