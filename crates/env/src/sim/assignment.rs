//! Who drives each agent: the selectors' agents get the configured
//! controller, the background mode assigns the rest, per-track overrides
//! win; and each agent's goal. Every id a config names is checked here.

use super::config::{BackgroundMode, Controller, SimConfig};
use super::map_index::MapIndex;
use super::select::select_agents;
use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// The controllers of a simulation.
pub(crate) struct Assignment {
    /// What drives every track, `[num_tracks]`.
    pub controllers: Vec<Controller>,
    /// The selected agents that kept the configured controller (overrides
    /// may take some), nearest the SDC first.
    pub selected: Vec<usize>,
}

/// Assigns a controller to every track of `scenario` under `config`;
/// errors name the selector or track id that is wrong, or say that IDM
/// agents have no lanes to drive on.
pub(crate) fn assign_controllers(
    scenario: &Scenario,
    map: &MapIndex,
    config: &SimConfig,
) -> Result<Assignment> {
    let selected = if config.controlled.is_empty() {
        Vec::new()
    } else {
        select_agents(scenario, &config.controlled, config.max_controlled)?
    };
    let policy_agents = match config.background {
        BackgroundMode::Policy if !config.policy_agents.is_empty() => {
            Some(select_agents(scenario, &config.policy_agents, None)?)
        }
        _ => None,
    };
    let mut controllers: Vec<Controller> = scenario
        .tracks
        .iter()
        .enumerate()
        .map(|(i, t)| match config.background {
            BackgroundMode::Idm if config.idm_types.contains(&t.object_type) => Controller::Idm,
            BackgroundMode::Policy => match &policy_agents {
                Some(chosen) if chosen.contains(&i) => Controller::Policy,
                None if config.idm_types.contains(&t.object_type) => Controller::Policy,
                _ => Controller::Log,
            },
            _ => Controller::Log,
        })
        .collect();
    for &i in &selected {
        controllers[i] = config.controller;
    }
    for &(id, c) in &config.overrides {
        let i = scenario.track_index(id).ok_or_else(|| {
            Error::Config(format!(
                "override names track id {id}, which does not exist"
            ))
        })?;
        controllers[i] = c;
    }
    let selected: Vec<usize> = selected
        .into_iter()
        .filter(|&i| controllers[i] == config.controller)
        .collect();
    for (id, _) in &config.idm_overrides {
        if scenario.track_index(*id).is_none() {
            return Err(Error::Config(format!(
                "IDM override names track id {id}, which does not exist"
            )));
        }
    }
    for &(id, _) in &config.goals {
        if scenario.track_index(id).is_none() {
            return Err(Error::Config(format!(
                "goal names track id {id}, which does not exist"
            )));
        }
    }
    if controllers.contains(&Controller::Idm) && map.lanes.is_empty() {
        return Err(Error::CannotRoute {
            scenario: scenario.scenario_id.clone(),
            detail: "IDM agents need lanes and the map has none (log replay needs none)".into(),
        });
    }
    Ok(Assignment {
        controllers,
        selected,
    })
}

/// Per track, its goal (scenario frame, m): the configured one, else its
/// last logged position (`None` for a track never valid).
pub(crate) fn goal_positions(scenario: &Scenario, config: &SimConfig) -> Vec<Option<[f32; 2]>> {
    scenario
        .tracks
        .iter()
        .map(|track| {
            config
                .goals
                .iter()
                .find(|g| g.0 == track.id)
                .map(|g| g.1)
                .or_else(|| {
                    track
                        .states
                        .iter()
                        .rev()
                        .find(|st| st.valid)
                        .map(|st| [st.x, st.y])
                })
        })
        .collect()
}
