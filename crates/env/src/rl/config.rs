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
