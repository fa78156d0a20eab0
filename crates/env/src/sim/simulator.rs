//! [`Simulator`]: reset and step one scenario with per-agent controllers.

use std::sync::Arc;

use super::assignment::{Assignment, assign_controllers, goal_positions};
use super::config::{Controller, SimConfig};
use super::map_index::MapIndex;
use super::plan_cache::PlanCache;
use super::policy::Policy;
use super::reference::Reference;
use super::view::SceneView;
use crate::dynamics::{Action, DT, DynamicsModel};
use crate::error::{Error, Result};
use crate::geometry::Path;
use crate::idm::IdmAgent;
use crate::metrics::{AgentSummary, OffroadState, StepMetrics};
use crate::scenario::{ObjectType, Scenario, TrackState};
use crate::spatial::PointGrid;

/// Cell size of the per-step agent grid (m).
const AGENT_GRID_CELL_M: f32 = 12.0;

/// One running simulation of one scenario. Cloning copies the whole
/// state (the scenario and map indexes are shared): the clone continues
/// bitwise like the original.
#[derive(Clone)]
pub struct Simulator {
    pub(super) scenario: Arc<Scenario>,
    pub(super) map: Arc<MapIndex>,
    pub(super) config: SimConfig,
    pub(super) controllers: Vec<Controller>,
    /// Track indices the config's selectors chose, nearest the SDC first.
    pub(super) selected: Vec<usize>,
    pub(super) start: usize,
    pub(super) end: usize,
    pub(super) t: usize,
    pub(super) states: Vec<TrackState>,
    pub(super) history: Vec<Vec<TrackState>>,
    pub(super) idm: Vec<Option<IdmAgent>>,
    pub(super) spawned: Vec<bool>,
    /// Agents kept out of the scene (not valid at the start, without
    /// [`SimConfig::later_agents`]).
    pub(super) absent: Vec<bool>,
    pub(super) grid: PointGrid,
    pub(super) metrics: StepMetrics,
    pub(super) types: Vec<ObjectType>,
    pub(super) plan: Option<PlanCache>,
    pub(super) scratch_off: Vec<(bool, bool)>,
    pub(super) offroad: OffroadState,
    /// IDM agents as first started, with their routes, per agent by start
    /// step (an agent can start several times per episode when it
    /// reappears in the log).
    pub(super) start_cache: Vec<Vec<(usize, IdmAgent)>>,
    /// Reference routes built so far per agent, by start step (likewise).
    pub(super) reference_cache: Vec<Vec<(usize, Option<Reference>)>>,
    /// Metrics after every step since the start, `[steps]`.
    pub(super) metrics_history: Vec<StepMetrics>,
    /// Buffers of earlier episodes, reused so that steady stepping does not
    /// allocate: metrics, state rows, and per-step scratch.
    pub(super) spare_metrics: Vec<StepMetrics>,
    pub(super) spare_rows: Vec<Vec<TrackState>>,
    pub(super) next: Vec<TrackState>,
    pub(super) waiting: Vec<u32>,
    pub(super) cleared_at: Vec<u32>,
    /// Per driven agent: its reference route, the arc length where it
    /// started, and the last arc lengths of the agent and of its log on it.
    pub(super) reference: Vec<Option<Reference>>,
    pub(super) pairs: Vec<(usize, usize)>,
    /// Per track, its goal: the configured one, else its last logged position.
    pub(super) goal_xy: Vec<Option<[f32; 2]>>,
}

/// `(track index, action)` of every policy agent this step, and the
/// dynamics the actions are for when the policy has its own.
type PolicyActions = (Vec<(usize, Action)>, Option<DynamicsModel>);

impl Simulator {
    /// A simulator of `scenario` (indexes built here; see [`Simulator::with_index`]).
    pub fn new(scenario: Arc<Scenario>, config: SimConfig) -> Result<Self> {
        let map = Arc::new(MapIndex::new(&scenario));
        Self::with_index(scenario, map, config)
    }

    /// A simulator sharing prebuilt map indexes; resolves the controllers and
    /// resets to the scenario's current time index.
    pub fn with_index(
        scenario: Arc<Scenario>,
        map: Arc<MapIndex>,
        config: SimConfig,
    ) -> Result<Self> {
        let n = scenario.tracks.len();
        let Assignment {
            controllers,
            selected,
        } = assign_controllers(&scenario, &map, &config)?;
        let start = scenario.current_time_index;
        let end = match config.horizon {
            Some(h) => start + h,
            None => scenario.num_timesteps() - 1,
        };
        if end <= start {
            return Err(Error::Config(format!(
                "nothing to simulate: the episode would end at step {end}, not after the current step {start}"
            )));
        }
        let types = scenario.tracks.iter().map(|t| t.object_type).collect();
        let goal_xy = goal_positions(&scenario, &config);
        let mut sim = Self {
            scenario,
            map,
            config,
            controllers,
            selected,
            start,
            end,
            t: start,
            states: Vec::with_capacity(n),
            history: Vec::new(),
            idm: vec![None; n],
            spawned: vec![false; n],
            absent: vec![false; n],
            grid: PointGrid::new(AGENT_GRID_CELL_M),
            metrics: StepMetrics::default(),
            types,
            plan: None,
            scratch_off: Vec::new(),
            offroad: OffroadState::default(),
            start_cache: vec![Vec::new(); n],
            reference_cache: vec![Vec::new(); n],
            metrics_history: Vec::new(),
            spare_metrics: Vec::new(),
            spare_rows: Vec::new(),
            next: Vec::new(),
            waiting: Vec::new(),
            cleared_at: Vec::new(),
            reference: vec![None; n],
            pairs: Vec::new(),
            goal_xy,
        };
        sim.reset()?;
        Ok(sim)
    }

    /// Resets to the scenario's current time index, with the history steps
    /// `0..=current_time_index` taken from the log.
    pub fn reset(&mut self) -> Result<()> {
        let s = self.scenario.clone();
        self.t = self.start;
        self.spare_rows.append(&mut self.history);
        for t in 0..=self.start {
            let mut row = self.spare_rows.pop().unwrap_or_default();
            row.clear();
            row.extend(s.tracks.iter().map(|tr| tr.states[t]));
            self.history.push(row);
        }
        self.states.clear();
        self.states.extend_from_slice(&self.history[self.start]);
        self.plan = None;
        self.offroad.clear();
        self.spare_metrics.append(&mut self.metrics_history);
        for i in 0..s.tracks.len() {
            self.idm[i] = None;
            self.spawned[i] = self.states[i].valid;
            self.absent[i] = !self.config.later_agents && !self.states[i].valid;
            self.reference[i] = None;
            if self.states[i].valid {
                self.start_agent(i, self.start)?;
                if self.controllers[i] != Controller::Log {
                    self.set_reference(i, self.start);
                }
            }
        }
        self.compute_metrics();
        Ok(())
    }

    /// The scenario.
    pub fn scenario(&self) -> &Arc<Scenario> {
        &self.scenario
    }

    /// The shared map indexes.
    pub fn map_index(&self) -> &Arc<MapIndex> {
        &self.map
    }

    /// The config.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Controller of every track, `[num_tracks]`.
    pub fn controllers(&self) -> &[Controller] {
        &self.controllers
    }

    /// Current step index (absolute, in the scenario's timeline).
    pub fn t(&self) -> usize {
        self.t
    }

    /// Step index at which the episode ends.
    pub fn end(&self) -> usize {
        self.end
    }

    /// Step index at which the episode starts (the scenario's current time index).
    pub fn start(&self) -> usize {
        self.start
    }

    /// The states of the episode so far, `[steps][num_tracks]`: the start
    /// state and one row per step since.
    pub fn episode_states(&self) -> &[Vec<TrackState>] {
        &self.history[self.start..]
    }

    /// The nuPlan score of track `ego` over the episode so far
    /// ([`crate::metrics::nuplan`]).
    pub fn nuplan_score(
        &self,
        ego: usize,
        comfort: &crate::metrics::nuplan::ComfortLimits,
    ) -> crate::metrics::NuplanScore {
        crate::metrics::score_episode(
            &crate::metrics::EgoEpisode {
                scenario: &self.scenario,
                lanes: &self.map.lanes,
                edges: &self.map.edges,
                ego,
                states: self.episode_states(),
                start: self.start,
            },
            comfort,
        )
    }

    /// Whether the episode has reached its end.
    pub fn done(&self) -> bool {
        self.t >= self.end
    }

    /// Track indices that the config's selectors chose (and no override
    /// took over), nearest the SDC first: the agents its controller drives.
    pub fn selected(&self) -> &[usize] {
        &self.selected
    }

    /// Grid over the valid agents' centres at the current step.
    pub fn agent_grid(&self) -> &PointGrid {
        &self.grid
    }

    /// The route agent `i` follows, its arc length on it now and a segment
    /// index near that arc length (a hint for [`Path::at_near`]): an IDM
    /// agent's route, else the reference route of a driven agent (its log
    /// map-matched onto the lanes); `None` for log-replayed agents.
    pub fn route_of(&self, i: usize) -> Option<(&Path, f32, usize)> {
        self.view(&[]).route_of(i)
    }

    /// Goal of track `i` (scenario frame, m): its configured goal, else its
    /// last logged position.
    pub fn goal(&self, i: usize) -> Option<[f32; 2]> {
        self.goal_xy.get(i).copied().flatten()
    }

    /// The read-only view of the current step that controllers read, with
    /// `agents` as the policy's agents (track indices).
    pub fn view<'a>(&'a self, agents: &'a [usize]) -> SceneView<'a> {
        SceneView {
            scenario: &self.scenario,
            map: &self.map,
            states: &self.states,
            history: &self.history,
            t: self.t,
            grid: &self.grid,
            types: &self.types,
            controllers: &self.controllers,
            goals: &self.goal_xy,
            agents,
            dynamics: &self.config.dynamics,
            idm: &self.idm,
            reference: &self.reference,
        }
    }

    /// Current states of every track, `[num_tracks]`.
    pub fn states(&self) -> &[TrackState] {
        &self.states
    }

    /// States at every step so far, `[t + 1][num_tracks]`.
    pub fn history(&self) -> &[Vec<TrackState>] {
        &self.history
    }

    /// Metrics at the current step.
    pub fn metrics(&self) -> &StepMetrics {
        self.metrics_history.last().unwrap_or(&self.metrics)
    }

    /// The IDM agent driving track `i`, if any.
    pub fn idm_agent(&self, i: usize) -> Option<&IdmAgent> {
        self.idm[i].as_ref()
    }

    /// Tracks driven by `controller` and live now, in index order.
    pub fn live_agents(&self, controller: Controller) -> Vec<usize> {
        (0..self.states.len())
            .filter(|&i| self.controllers[i] == controller && self.states[i].valid)
            .collect()
    }

    fn log_state(&self, i: usize, t: usize) -> TrackState {
        self.scenario.tracks[i]
            .states
            .get(t)
            .copied()
            .unwrap_or_default()
    }

    /// Steps to the end of the episode with no external actions (every
    /// agent driven by a built-in controller).
    pub fn run_to_end(&mut self) -> Result<()> {
        while !self.done() {
            self.step(&[], &[], None)?;
        }
        Ok(())
    }

    /// Checks a step's inputs without stepping (what [`Simulator::step`]
    /// checks before it changes anything).
    pub fn check_step(&self, agents: &[usize], values: &[f32]) -> Result<()> {
        if self.done() {
            return Err(Error::State(format!(
                "the episode ended at step {}: reset before stepping again",
                self.end
            )));
        }
        self.check_actions(agents, values)
    }

    /// Advances one step of 0.1 s.
    ///
    /// `agents` lists the live [`Controller::External`] agents (track
    /// indices) and `values` their actions, `[agents.len() * action_dim]`,
    /// clipped to the dynamics model's bounds. `policy` drives the
    /// [`Controller::Policy`] agents. On error nothing changes.
    pub fn step(
        &mut self,
        agents: &[usize],
        values: &[f32],
        policy: Option<&mut dyn Policy>,
    ) -> Result<()> {
        self.check_step(agents, values)?;
        self.advance(agents, values, policy)
    }

    /// Steps without re-checking `agents` and `values`, which the caller
    /// has passed through [`Simulator::check_step`] (the batch stepper checks
    /// every simulation before moving any).
    pub(crate) fn advance(
        &mut self,
        agents: &[usize],
        values: &[f32],
        policy: Option<&mut dyn Policy>,
    ) -> Result<()> {
        let (policy_actions, policy_dynamics) = self.policy_actions(policy)?;
        let policy_dynamics = policy_dynamics.unwrap_or_else(|| self.config.dynamics.clone());
        let dim = self.config.dynamics.action_dim();
        let n = self.states.len();
        let t1 = self.t + 1;
        let mut next = std::mem::take(&mut self.next);
        next.clear();
        next.extend_from_slice(&self.states);
        // The agent grid already holds `self.states`: the metrics of the
        // last step (or of the reset) rebuilt it, and nothing moves agents
        // in between.
        let (mut waiting, mut cleared_at) = (
            std::mem::take(&mut self.waiting),
            std::mem::take(&mut self.cleared_at),
        );
        waiting.clear();
        cleared_at.clear();
        for a in &self.idm {
            waiting.push(a.as_ref().map_or(0, |a| a.waiting_since));
            cleared_at.push(a.as_ref().map_or(0, |a| a.cleared_at));
        }
        // The IDM agents step mutably beside the view (whose own `idm` is
        // then empty: the world reads only the states and the map).
        let mut idm = std::mem::take(&mut self.idm);
        let view = self.view(&[]);
        let world = view.idm_world(&waiting, &cleared_at);
        let in_log = t1 < self.scenario.num_timesteps();
        for (i, out) in next.iter_mut().enumerate() {
            let cur = &self.states[i];
            *out = match self.controllers[i] {
                _ if self.absent[i] => TrackState::default(),
                Controller::Log => self.log_state(i, t1),
                // IDM agents exist while their log does (Waymax's convention:
                // occlusions and id switches do not leave phantoms behind);
                // past the log's end they carry on.
                Controller::Idm if in_log && !self.log_state(i, t1).valid => TrackState::default(),
                _ if !cur.valid => TrackState::default(),
                Controller::Static => TrackState {
                    vx: 0.0,
                    vy: 0.0,
                    ..*cur
                },
                Controller::ConstantVelocity => TrackState {
                    x: cur.x + cur.vx * DT,
                    y: cur.y + cur.vy * DT,
                    ..*cur
                },
                Controller::Idm => match idm[i].as_mut() {
                    Some(agent) => agent.step(i, &world),
                    None => *cur,
                },
                Controller::External => {
                    let k = agents.iter().position(|&a| a == i).expect("checked");
                    let mut a: Action = [0.0; 4];
                    a[..dim].copy_from_slice(&values[k * dim..(k + 1) * dim]);
                    self.config.dynamics.step(cur, &a)
                }
                Controller::Policy => {
                    let a = policy_actions
                        .iter()
                        .find(|(j, _)| *j == i)
                        .map_or([0.0; 4], |(_, a)| *a);
                    policy_dynamics.step(cur, &a)
                }
            };
        }
        self.idm = idm;
        self.waiting = waiting;
        self.cleared_at = cleared_at;
        self.t = t1;
        self.next = std::mem::replace(&mut self.states, next);
        // Spawn agents that appear in the log now (IDM agents also when they reappear).
        for i in 0..n {
            let c = self.controllers[i];
            let appears = match c {
                Controller::Log => false,
                Controller::Idm => !self.states[i].valid,
                _ => !self.spawned[i],
            };
            if appears && in_log && !self.absent[i] {
                let logged = self.log_state(i, t1);
                if logged.valid {
                    self.states[i] = logged;
                    self.spawned[i] = true;
                    self.start_agent(i, t1)?;
                    self.set_reference(i, t1);
                }
            }
            self.spawned[i] |= self.states[i].valid;
        }
        let mut row = self.spare_rows.pop().unwrap_or_default();
        row.clear();
        row.extend_from_slice(&self.states);
        self.history.push(row);
        self.compute_metrics();
        Ok(())
    }

    /// The policy agents' actions of this step, with the dynamics they are
    /// for when the policy has its own.
    fn policy_actions(&mut self, policy: Option<&mut dyn Policy>) -> Result<PolicyActions> {
        let live = self.live_agents(Controller::Policy);
        if live.is_empty() {
            return Ok((Vec::new(), None));
        }
        let Some(policy) = policy else {
            return Err(Error::State(format!(
                "{} agents are driven by a policy but none was given to step",
                live.len()
            )));
        };
        let stale = self
            .plan
            .as_ref()
            .is_none_or(|c| c.is_stale(&live, policy.replan_interval()));
        if stale {
            let plan = policy.plan(&self.view(&live))?;
            self.plan = Some(PlanCache::new(plan, live)?);
        }
        let out = self.plan.as_mut().expect("set above").next_actions();
        Ok((out, policy.dynamics().cloned()))
    }

    /// Puts the valid agents' current centres into the agent grid.
    pub(super) fn rebuild_grid(&mut self) {
        self.grid.rebuild(
            self.states
                .iter()
                .enumerate()
                .filter(|(_, s)| s.valid)
                .map(|(i, s)| (i, s.x, s.y)),
        );
    }

    /// Metrics after every step since the start, `[steps]`.
    pub fn metrics_history(&self) -> &[StepMetrics] {
        &self.metrics_history
    }

    /// Episode summary of track `i` over the steps so far.
    pub fn summary(&self, i: usize) -> AgentSummary {
        AgentSummary::new(i, &self.metrics_history, self.config.goal_radius_m)
    }
}
