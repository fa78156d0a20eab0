//! [`SceneView`], the one read-only view of the current step that every
//! controller reads: IDM's [`World`] is built from it
//! ([`SceneView::idm_world`]), and so are MDG's scene tensors.

use super::config::Controller;
use super::map_index::MapIndex;
use super::reference::Reference;
use crate::dynamics::DynamicsModel;
use crate::geometry::Path;
use crate::idm::{IdmAgent, SignalTable, World};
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
    /// The same view with `agents` as the policy's agents (a policy that
    /// hands groups of its agents to other policies).
    pub fn with_agents<'b>(&self, agents: &'b [usize]) -> SceneView<'b>
    where
        'a: 'b,
    {
        SceneView { agents, ..*self }
    }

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

    /// The world of this step for IDM agents stepping to the next one,
    /// with their stop-line bookkeeping (`waiting`, `cleared_at`, `[num_tracks]`).
    pub fn idm_world(&self, waiting: &'a [u32], cleared_at: &'a [u32]) -> World<'a> {
        World {
            states: self.states,
            grid: self.grid,
            lanes: &self.map.lanes,
            signals: self.signals(),
            stop_lanes: &self.map.stop_lanes,
            types: self.types,
            crosswalks: &self.map.crosswalks,
            waiting,
            cleared_at,
            t: self.t as u32 + 1,
            max_radius: self.max_radius(),
        }
    }
}
