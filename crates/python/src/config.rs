//! Converting the Python layer's config dict into an `EnvConfig`.
//!
//! `mdgsim.env.EnvConfig` validates names and values first and passes a
//! flat dict of plain values; unknown or ill-typed keys here are still
//! reported as `ConfigError`s naming the key.

use mdgsim_env::dynamics::DynamicsModel;
use mdgsim_env::rl::EnvConfig;
use mdgsim_env::sim::{BackgroundMode, Controller, Selector};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::errors::raise;

fn config_error(message: String) -> PyErr {
    raise("ConfigError", message, &[])
}

/// Parses a selector: a name, `("ids", [track ids])` or `("within_m", radius)`.
pub fn parse_selector(item: &Bound<'_, PyAny>) -> PyResult<Selector> {
    if let Ok(name) = item.extract::<String>() {
        return Ok(match name.as_str() {
            "sdc" => Selector::Sdc,
            "tracks_to_predict" => Selector::TracksToPredict,
            "objects_of_interest" => Selector::ObjectsOfInterest,
            "all_valid" => Selector::AllValid,
            "vehicles" => Selector::Vehicles,
            other => {
                return Err(config_error(format!(
                    "unknown selector {other:?}: expected sdc, tracks_to_predict, objects_of_interest, all_valid, vehicles, (\"ids\", [...]) or (\"within_m\", r)"
                )));
            }
        });
    }
    if let Ok(t) = item.cast::<PyTuple>()
        && t.len() == 2
    {
        let kind: String = t.get_item(0)?.extract()?;
        let value = t.get_item(1)?;
        return match kind.as_str() {
            "ids" => Ok(Selector::TrackIds(value.extract().map_err(|_| {
                config_error("selector (\"ids\", ...) takes a list of integer track ids".into())
            })?)),
            "within_m" => {
                let r: f32 = value.extract().map_err(|_| {
                    config_error("selector (\"within_m\", r) takes a number of metres".into())
                })?;
                if !(r.is_finite() && r > 0.0) {
                    return Err(config_error(format!(
                        "selector (\"within_m\", r) needs a positive radius, got {r}"
                    )));
                }
                Ok(Selector::WithinRadiusOfSdc(r))
            }
            other => Err(config_error(format!(
                "unknown selector kind {other:?}: expected \"ids\" or \"within_m\""
            ))),
        };
    }
    Err(config_error(format!(
        "cannot read selector {}: expected a name or a (kind, value) tuple",
        item.repr()?
    )))
}

/// Parses a dynamics model name.
pub fn parse_dynamics(name: &str) -> PyResult<DynamicsModel> {
    Ok(match name {
        "unicycle" => DynamicsModel::Unicycle(Default::default()),
        "bicycle" => DynamicsModel::Bicycle(Default::default()),
        "delta" => DynamicsModel::Delta(Default::default()),
        "state" => DynamicsModel::State,
        other => {
            return Err(config_error(format!(
                "unknown dynamics {other:?}: expected unicycle, bicycle or delta"
            )));
        }
    })
}

/// Parses a background mode name.
pub fn parse_background(name: &str) -> PyResult<BackgroundMode> {
    match name {
        "log" => Ok(BackgroundMode::Log),
        "idm" => Ok(BackgroundMode::Idm),
        "policy" => Ok(BackgroundMode::Policy),
        other => Err(config_error(format!(
            "unknown background {other:?}: expected \"log\", \"idm\" or \"policy\""
        ))),
    }
}

/// Parses the flat config dict (see `mdgsim.env.EnvConfig.to_core`).
pub fn parse_env_config(d: &Bound<'_, PyDict>) -> PyResult<EnvConfig> {
    let mut c = EnvConfig::default();
    c.sim.controller = Controller::External;
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let bad = |what: &str| config_error(format!("config key {key:?} expects {what}"));
        match key.as_str() {
            "controlled" => {
                let items = v.cast::<PyList>().map_err(|_| bad("a list of selectors"))?;
                c.sim.controlled = items
                    .iter()
                    .map(|i| parse_selector(&i))
                    .collect::<PyResult<_>>()?;
            }
            "max_agents" => {
                c.sim.max_controlled = v.extract().map_err(|_| bad("an int or None"))?
            }
            "background" => c.sim.background = parse_background(&v.extract::<String>()?)?,
            // Read by the env constructors.
            "background_policy" => {}
            "policy_agents" => {
                let items = v.cast::<PyList>().map_err(|_| bad("a list of selectors"))?;
                c.sim.policy_agents = items
                    .iter()
                    .map(|i| parse_selector(&i))
                    .collect::<PyResult<_>>()?;
            }
            "dynamics" => c.sim.dynamics = parse_dynamics(&v.extract::<String>()?)?,
            "horizon" => c.sim.horizon = v.extract().map_err(|_| bad("an int or None"))?,
            "goal_radius_m" => c.sim.goal_radius_m = v.extract().map_err(|_| bad("a number"))?,
            "reward_progress" => c.reward.progress = v.extract().map_err(|_| bad("a number"))?,
            "reward_collision" => c.reward.collision = v.extract().map_err(|_| bad("a number"))?,
            "reward_offroad" => c.reward.offroad = v.extract().map_err(|_| bad("a number"))?,
            "reward_goal" => c.reward.goal = v.extract().map_err(|_| bad("a number"))?,
            "terminate_on_collision" => {
                c.termination.collision = v.extract().map_err(|_| bad("a bool"))?
            }
            "terminate_on_offroad" => {
                c.termination.offroad = v.extract().map_err(|_| bad("a bool"))?
            }
            "terminate_on_goal" => c.termination.goal = v.extract().map_err(|_| bad("a bool"))?,
            "obs_agents" => c.obs.max_agents = v.extract().map_err(|_| bad("an int"))?,
            "obs_agent_radius_m" => {
                c.obs.agent_radius_m = v.extract().map_err(|_| bad("a number"))?
            }
            "obs_map_chunks" => c.obs.map_chunks = v.extract().map_err(|_| bad("an int"))?,
            "obs_chunk_points" => c.obs.chunk_points = v.extract().map_err(|_| bad("an int"))?,
            "obs_chunk_length_m" => {
                c.obs.chunk_length_m = v.extract().map_err(|_| bad("a number"))?
            }
            "obs_map_radius_m" => c.obs.map_radius_m = v.extract().map_err(|_| bad("a number"))?,
            "obs_route_lookahead_m" => {
                c.obs.route_lookahead_m = v.extract().map_err(|_| bad("a list of numbers"))?
            }
            // Read by the `Env` binding itself (how infos show missing metrics).
            "info_fill" => {}
            other => return Err(config_error(format!("unknown config key {other:?}"))),
        }
    }
    if c.obs.chunk_points < 2 {
        return Err(config_error(format!(
            "obs_chunk_points must be at least 2, got {}",
            c.obs.chunk_points
        )));
    }
    Ok(c)
}
