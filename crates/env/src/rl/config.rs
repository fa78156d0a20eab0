//! Settings of the RL environments; plain structs with `Default`.

use crate::sim::SimConfig;

/// What an agent observes (see [`super::ObsLayout`] for the layout).
#[derive(Clone, Debug, PartialEq)]
pub struct ObsConfig {
    /// Nearest other agents observed (K).
    pub max_agents: usize,
    /// Agents farther than this are not observed (m).
    pub agent_radius_m: f32,
    /// Nearest map pieces observed (M).
    pub map_chunks: usize,
    /// Points per map piece (P >= 2).
    pub chunk_points: usize,
    /// Longest map piece (m): polylines are cut into pieces of at most this arc length.
    pub chunk_length_m: f32,
    /// Map pieces farther than this are not observed (m).
    pub map_radius_m: f32,
    /// Distances ahead along the agent's route at which route points are observed (m).
    pub route_lookahead_m: Vec<f32>,
}

impl Default for ObsConfig {
    fn default() -> Self {
        Self {
            max_agents: 8,
            agent_radius_m: 50.0,
            map_chunks: 16,
            chunk_points: 4,
            chunk_length_m: 10.0,
            map_radius_m: 50.0,
            route_lookahead_m: vec![5.0, 10.0, 20.0, 30.0, 50.0],
        }
    }
}

/// Reward weights, per agent and step: `progress * (metres gained along
/// the route) + collision * [collided] + offroad * [off-road] + goal *
/// [reached the goal at this step, first time]`.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardConfig {
    /// Per metre of progress along the agent's route.
    pub progress: f32,
    /// Per step in collision.
    pub collision: f32,
    /// Per step off-road.
    pub offroad: f32,
    /// Once, when the agent comes within the goal radius.
    pub goal: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            progress: 0.01,
            collision: -1.0,
            offroad: -1.0,
            goal: 1.0,
        }
    }
}

/// Which events end an agent's episode (terminated); the end of the
/// episode's horizon truncates everyone still running.
#[derive(Clone, Debug, PartialEq)]
pub struct TerminationConfig {
    /// A collision ends the agent's episode.
    pub collision: bool,
    /// Going off-road ends it.
    pub offroad: bool,
    /// Reaching the goal ends it.
    pub goal: bool,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self {
            collision: true,
            offroad: true,
            goal: true,
        }
    }
}

/// An RL environment: the simulator's config (selectors choose the agents
/// the caller controls, which must be driven by `external`) plus
/// observation, reward and termination settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnvConfig {
    /// The simulation; its `controller` must be [`crate::sim::Controller::External`].
    pub sim: SimConfig,
    /// Observations.
    pub obs: ObsConfig,
    /// Rewards.
    pub reward: RewardConfig,
    /// Terminations.
    pub termination: TerminationConfig,
}

/// Upper bounds on the sizes an RL config may ask for: each is checked
/// before anything of that size is allocated.
pub mod limits {
    /// Nearest agents per observation (K).
    pub const OBS_AGENTS: usize = 256;
    /// Map pieces per observation (M).
    pub const OBS_MAP_CHUNKS: usize = 1024;
    /// Points per map piece (P).
    pub const OBS_CHUNK_POINTS: usize = 64;
    /// Route points per observation (R).
    pub const OBS_ROUTE_POINTS: usize = 64;
    /// Any distance setting (m): radii, piece length, route look-ahead.
    pub const DISTANCE_M: f32 = 10_000.0;
    /// Controlled agents per scene (agent slots).
    pub const AGENTS_PER_SCENE: usize = 4096;
    /// Steps per episode (10,000 steps are 1,000 s).
    pub const HORIZON: usize = 10_000;
    /// Absolute value of a reward weight (keeps every reward finite).
    pub const REWARD_WEIGHT: f32 = 1.0e6;
    /// Scenes in a batch.
    pub const NUM_ENVS: usize = 65_536;
    /// Rows (scenes x agents per scene) in a batch.
    pub const BATCH_ROWS: usize = 1 << 20;
    /// Observation values in a batch (1 GiB of float32).
    pub const BATCH_OBS_VALUES: usize = 1 << 28;
    /// Worker threads of a batch.
    pub const THREADS: usize = 256;
    /// Rows of an env's global state.
    pub const STATE_ROWS: usize = 65_536;
}

impl EnvConfig {
    /// Checks every size and weight against [`limits`]; the error names the
    /// setting and its limit.
    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::error::Error;
        let count = |name: &str, v: usize, lo: usize, hi: usize| {
            if v < lo || v > hi {
                Err(Error::Config(format!(
                    "{name} must be between {lo} and {hi}, got {v}"
                )))
            } else {
                Ok(())
            }
        };
        let distance = |name: &str, v: f32, zero_ok: bool| {
            let lo_ok = if zero_ok { v >= 0.0 } else { v > 0.0 };
            if !(v.is_finite() && lo_ok && v <= limits::DISTANCE_M) {
                Err(Error::Config(format!(
                    "{name} must be a finite distance in {}{}] m, got {v}",
                    if zero_ok { "[0, " } else { "(0, " },
                    limits::DISTANCE_M
                )))
            } else {
                Ok(())
            }
        };
        let o = &self.obs;
        count("obs_agents", o.max_agents, 0, limits::OBS_AGENTS)?;
        count("obs_map_chunks", o.map_chunks, 0, limits::OBS_MAP_CHUNKS)?;
        count(
            "obs_chunk_points",
            o.chunk_points,
            2,
            limits::OBS_CHUNK_POINTS,
        )?;
        count(
            "obs_route_lookahead_m (number of route points)",
            o.route_lookahead_m.len(),
            0,
            limits::OBS_ROUTE_POINTS,
        )?;
        distance("obs_agent_radius_m", o.agent_radius_m, false)?;
        distance("obs_map_radius_m", o.map_radius_m, false)?;
        distance("obs_chunk_length_m", o.chunk_length_m, false)?;
        for &d in &o.route_lookahead_m {
            distance("obs_route_lookahead_m", d, true)?;
        }
        distance("goal_radius_m", self.sim.goal_radius_m, true)?;
        if let Some(m) = self.sim.max_controlled {
            count("max_agents", m, 1, limits::AGENTS_PER_SCENE)?;
        }
        if let Some(h) = self.sim.horizon {
            count("horizon", h, 1, limits::HORIZON)?;
        }
        let r = &self.reward;
        for (name, w) in [
            ("reward_progress", r.progress),
            ("reward_collision", r.collision),
            ("reward_offroad", r.offroad),
            ("reward_goal", r.goal),
        ] {
            if !(w.is_finite() && w.abs() <= limits::REWARD_WEIGHT) {
                return Err(Error::Config(format!(
                    "{name} must be a finite weight with |w| <= {:e} (larger ones make rewards overflow), got {w}",
                    limits::REWARD_WEIGHT
                )));
            }
        }
        Ok(())
    }
}
