//! The interface a learned policy (such as MDG) implements to drive agents.

use crate::dynamics::{Action, DynamicsModel};
use crate::error::Result;
use crate::scenario::{Scenario, TrackState};

/// What a policy sees: the scenario, the simulated states so far and which
/// agents it drives.
pub struct SceneView<'a> {
    /// The scenario (map, signals, logged tracks).
    pub scenario: &'a Scenario,
    /// Simulated states of every track at steps `0..=t`, `[t + 1][num_tracks]`
    /// (steps up to the start are the log).
    pub history: &'a [Vec<TrackState>],
    /// The current step index.
    pub t: usize,
    /// Track indices the policy drives, live at this step.
    pub agents: &'a [usize],
    /// The dynamics model its actions are for.
    pub dynamics: &'a DynamicsModel,
}

/// Actions planned for several steps: `actions[k][i]` is the action at step
/// `t + k` for `agents[i]`; `actions.len() >= 1`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// `[steps][agents]`.
    pub actions: Vec<Vec<Action>>,
}

/// A policy driving any subset of the agents. The simulator calls [`Policy::plan`]
/// every [`Policy::replan_interval`] steps (or when the plan runs out, or the
/// set of live agents changes) and applies the cached plan in between.
pub trait Policy: Send {
    /// Plans actions for `view.agents`.
    fn plan(&mut self, view: &SceneView<'_>) -> Result<Plan>;

    /// Steps between replans (1 = every step).
    fn replan_interval(&self) -> usize {
        1
    }
}
