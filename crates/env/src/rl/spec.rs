//! [`EnvSpec`]: the flat, named settings of an RL env as the Python layer
//! and config files spell them (`EnvConfig.to_core()` in `mdgsim`), read
//! with serde and turned into an [`EnvConfig`] with every check of
//! [`EnvConfig::validate`]. Unknown keys and ill-typed values are errors
//! naming the key.

use serde::Deserialize;

use super::config::EnvConfig;
use crate::error::{Error, Result};
use crate::sim::{BackgroundMode, Controller, Selector};

/// The settings of an RL env by name; every field is optional (defaults
/// of [`EnvConfig`]). Units: metres, reward per metre / step / event.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvSpec {
    /// Selectors of the agents the caller drives (union).
    pub controlled: Vec<Selector>,
    /// At most this many controlled agents, nearest the SDC first.
    pub max_agents: Option<usize>,
    /// `"log"`, `"idm"` or `"policy"` ([`BackgroundMode`]).
    pub background: String,
    /// Which background agents a policy background drives (default: its
    /// types' agents).
    pub policy_agents: Vec<Selector>,
    /// `"unicycle"`, `"bicycle"`, `"delta"` or `"state"`.
    pub dynamics: String,
    /// Steps per episode; `None` runs to the end of the log.
    pub horizon: Option<usize>,
    /// Distance to the goal that counts as reaching it (m).
    pub goal_radius_m: f32,
    /// Reward per metre of progress along the route.
    pub reward_progress: f32,
    /// Reward per step in collision.
    pub reward_collision: f32,
    /// Reward per step off-road.
    pub reward_offroad: f32,
    /// Reward once on reaching the goal.
    pub reward_goal: f32,
    /// A collision ends the agent's episode.
    pub terminate_on_collision: bool,
    /// Leaving the road ends the agent's episode.
    pub terminate_on_offroad: bool,
    /// Reaching the goal ends the agent's episode.
    pub terminate_on_goal: bool,
    /// K nearest agents observed.
    pub obs_agents: usize,
    /// Radius of the observed agents (m).
    pub obs_agent_radius_m: f32,
    /// M nearest map pieces observed.
    pub obs_map_chunks: usize,
    /// P points per map piece.
    pub obs_chunk_points: usize,
    /// Longest map piece (m).
    pub obs_chunk_length_m: f32,
    /// Radius of the observed map pieces (m).
    pub obs_map_radius_m: f32,
    /// Distances along the route of the observed route points (m).
    pub obs_route_lookahead_m: Vec<f32>,
}

impl Default for EnvSpec {
    fn default() -> Self {
        let c = EnvConfig::default();
        Self {
            controlled: c.sim.controlled,
            max_agents: c.sim.max_controlled,
            background: "log".into(),
            policy_agents: c.sim.policy_agents,
            dynamics: "unicycle".into(),
            horizon: c.sim.horizon,
            goal_radius_m: c.sim.goal_radius_m,
            reward_progress: c.reward.progress,
            reward_collision: c.reward.collision,
            reward_offroad: c.reward.offroad,
            reward_goal: c.reward.goal,
            terminate_on_collision: c.termination.collision,
            terminate_on_offroad: c.termination.offroad,
            terminate_on_goal: c.termination.goal,
            obs_agents: c.obs.max_agents,
            obs_agent_radius_m: c.obs.agent_radius_m,
            obs_map_chunks: c.obs.map_chunks,
            obs_chunk_points: c.obs.chunk_points,
            obs_chunk_length_m: c.obs.chunk_length_m,
            obs_map_radius_m: c.obs.map_radius_m,
            obs_route_lookahead_m: c.obs.route_lookahead_m,
        }
    }
}

impl EnvSpec {
    /// Reads a spec from any serde source; an error names the key path
    /// (`controlled[1]`, `obs_agents`) and what was wrong with it.
    pub fn from_deserializer<'de, D>(d: D) -> Result<Self>
    where
        D: serde::Deserializer<'de>,
        D::Error: std::fmt::Display,
    {
        serde_path_to_error::deserialize(d).map_err(|e| {
            let path = e.path().to_string();
            Error::Config(format!("env config key {path}: {}", e.into_inner()))
        })
    }

    /// The [`EnvConfig`]: the caller's actions drive the controlled agents
    /// ([`Controller::External`]); checked by [`EnvConfig::validate`].
    pub fn into_config(self) -> Result<EnvConfig> {
        let mut c = EnvConfig::default();
        c.sim.controller = Controller::External;
        c.sim.controlled = self.controlled;
        c.sim.max_controlled = self.max_agents;
        c.sim.background = self.background.parse::<BackgroundMode>()?;
        c.sim.policy_agents = self.policy_agents;
        c.sim.dynamics = self.dynamics.parse()?;
        c.sim.horizon = self.horizon;
        c.sim.goal_radius_m = self.goal_radius_m;
        c.reward.progress = self.reward_progress;
        c.reward.collision = self.reward_collision;
        c.reward.offroad = self.reward_offroad;
        c.reward.goal = self.reward_goal;
        c.termination.collision = self.terminate_on_collision;
        c.termination.offroad = self.terminate_on_offroad;
        c.termination.goal = self.terminate_on_goal;
        c.obs.max_agents = self.obs_agents;
        c.obs.agent_radius_m = self.obs_agent_radius_m;
        c.obs.map_chunks = self.obs_map_chunks;
        c.obs.chunk_points = self.obs_chunk_points;
        c.obs.chunk_length_m = self.obs_chunk_length_m;
        c.obs.map_radius_m = self.obs_map_radius_m;
        c.obs.route_lookahead_m = self.obs_route_lookahead_m;
        c.validate()?;
        Ok(c)
    }
}
