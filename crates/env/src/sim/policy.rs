//! The interface a learned policy (such as MDG) implements to drive agents,
//! and [`SceneView`], the one read-only view of the current step that every
//! controller reads (IDM's [`crate::idm::World`] is built from it, and so
//! are MDG's scene tensors).

use super::config::Controller;
use super::map_index::MapIndex;
use super::reference::Reference;
use crate::dynamics::{Action, DynamicsModel};
use crate::error::Result;
use crate::geometry::Path;
use crate::idm::{IdmAgent, SignalTable};
use crate::scenario::{ObjectType, Scenario, TrackState};
use crate::spatial::PointGrid;

/// The simulator's state at the current step, read-only: what every
/// controller sees. Built by [`super::Simulator::view`].
#[derive(Clone, Copy)]
pub struct SceneView<'a> {
    /// The scenario (map, signals, logged tracks).
    pub scenario: &'a Scenario,
    /// The map's static indexes (lanes, road edges, stop lines, signals per step).
    pub map: &'a MapIndex,
    /// Current state of every track, `[num_tracks]`.
    pub states: &'a [TrackState],
    /// Simulated states of every track at steps `0..=t`, `[t + 1][num_tracks]`
    /// (steps up to the start are the log).
    pub history: &'a [Vec<TrackState>],
    /// The current step index (absolute, in the scenario's timeline).
    pub t: usize,
    /// Grid over the valid agents' centres now.
    pub grid: &'a PointGrid,
    /// Every track's type, `[num_tracks]`.
    pub types: &'a [ObjectType],
    /// What drives every track, `[num_tracks]`.
    pub controllers: &'a [Controller],
    /// Per track, its goal (scenario frame, m): the configured one, else
    /// its last logged position, `[num_tracks]`.
    pub goals: &'a [Option<[f32; 2]>],
    /// Track indices the policy drives, live at this step (empty outside a
    /// policy's call).
    pub agents: &'a [usize],
    /// The dynamics model of policy and external agents.
    pub dynamics: &'a DynamicsModel,
    pub(crate) idm: &'a [Option<IdmAgent>],
    pub(crate) reference: &'a [Option<Reference>],
}

impl<'a> SceneView<'a> {
    /// Signal states at the current step, by lane index (empty past the log).
    pub fn signals(&self) -> &'a SignalTable {
        self.map.signals.get(self.t).map_or(&[], |s| s.as_slice())
    }

    /// The route agent `i` follows, its arc length on it now and a segment
    /// index near that arc length (a hint for [`Path::at_near`]): an IDM
    /// agent's route, else the reference route of a driven agent (its log
    /// map-matched onto the lanes); `None` for log-replayed agents.
    pub fn route_of(&self, i: usize) -> Option<(&'a Path, f32, usize)> {
        match (self.idm.get(i)?, self.reference.get(i)?) {
            (Some(a), _) => Some((&a.route.path, a.s, a.segment())),
            (None, Some(r)) => Some((&r.path, r.last.0, r.last.1)),
            (None, None) => None,
        }
    }

    /// The IDM agent driving track `i`, if any.
    pub fn idm_agent(&self, i: usize) -> Option<&'a IdmAgent> {
        self.idm.get(i)?.as_ref()
    }

    /// Largest half diagonal of any valid agent's box now (m).
    pub fn max_radius(&self) -> f32 {
        self.states
            .iter()
            .filter(|s| s.valid)
            .map(|s| 0.5 * crate::geometry::norm(s.length, s.width))
            .fold(0.0f32, f32::max)
    }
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
pub trait Policy: Send + Sync + PolicyClone {
    /// Plans actions for `view.agents`.
    fn plan(&mut self, view: &SceneView<'_>) -> Result<Plan>;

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
