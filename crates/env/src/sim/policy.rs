//! The interface a learned policy (such as MDG) implements to drive agents:
//! it reads the step's [`SceneView`] and returns a [`Plan`].

use super::view::SceneView;
use crate::dynamics::{Action, DynamicsModel};
use crate::error::Result;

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
pub trait Policy: Send + Sync + PolicyClone {
    /// Plans actions for `view.agents`.
    fn plan(&mut self, view: &SceneView<'_>) -> Result<Plan>;

    /// The dynamics the plan's actions are meant for, when the policy has
    /// its own (a learned model trained on one action space); `None`: the
    /// simulator's `SimConfig::dynamics`, as for external agents.
    fn dynamics(&self) -> Option<&DynamicsModel> {
        None
    }

    /// Steps between replans (1 = every step).
    fn replan_interval(&self) -> usize {
        1
    }

    /// Forgets what it kept from the episode (its last plan, counters):
    /// called when the simulation it drives is reset.
    fn reset(&mut self) {}
}

/// Copies a boxed [`Policy`] (so that environments holding one can be
/// cloned); implemented for every `Policy + Clone`.
pub trait PolicyClone {
    /// A copy that continues exactly like `self`.
    fn clone_box(&self) -> Box<dyn Policy>;
}

impl<T: Policy + Clone + 'static> PolicyClone for T {
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

impl Clone for Box<dyn Policy> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}
