//! One scene as a multi-agent RL environment: the agents the config's
//! selectors choose (valid at the current time index) take normalised
//! actions; everyone else follows the background mode.
//!
//! An agent's episode ends when a termination rule fires (collision,
//! off-road, goal; each switchable) or, for everyone still running, at the
//! end of the horizon (truncation). Finished agents stay in the scene and
//! brake to a stop.

use std::sync::Arc;

use super::actions::ActionScale;
use super::config::EnvConfig;
use super::map_chunks::MapChunks;
use super::observation::{ObsLayout, ObsScratch};
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sim::{Controller, MapIndex, Policy, Selector, SimConfig, Simulator, select_agents};

/// Names of the per-agent info values, in the order of [`MultiAgentEnv::info`].
/// Booleans are 0 / 1; values that do not apply are NaN.
pub const INFO_NAMES: [&str; 12] = [
    "collision",
    "offroad",
    "at_fault_collision",
    "goal_reached",
    "progress_m",
    "goal_distance_m",
    "log_displacement_m",
    "ttc_s",
    "speed_excess_mps",
    "wrong_way_m",
    "comfortable",
    "kinematic_infeasible",
];

/// Which of [`INFO_NAMES`] are flags (0 / 1), the others being measures.
pub const INFO_IS_FLAG: [bool; INFO_NAMES.len()] = [
    true, true, true, true, false, false, false, false, false, false, true, true,
];

/// Columns of [`MultiAgentEnv::state`]: x, y (m, scenario frame), heading
/// (rad), vx, vy (m/s), length, width (m), valid (0 / 1).
pub const STATE_FEATURES: usize = 8;

/// One scene with controlled agents. Cloning copies the episode's whole
/// state (the clone continues bitwise like the original); the normalised
/// actions of the episode so far ([`MultiAgentEnv::episode_actions`])
/// rebuild it from a reset ([`MultiAgentEnv::replay`]).
#[derive(Clone)]
pub struct MultiAgentEnv {
    sim: Simulator,
    chunks: Arc<MapChunks>,
    config: EnvConfig,
    layout: ObsLayout,
    bounds: (Vec<f32>, Vec<f32>),
    scale: ActionScale,
    /// Track indices of the controlled agents, nearest the SDC first.
    agents: Vec<usize>,
    running: Vec<bool>,
    goal_reached: Vec<bool>,
    last_progress: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    scratch: ObsScratch,
    physical: Vec<f32>,
    /// Every normalised action row given since the reset, `[steps * num_agents * action_dim]`.
    log: Vec<f32>,
    /// The policy driving the background's policy agents
    /// ([`crate::sim::BackgroundMode::Policy`]).
    background: Option<Box<dyn Policy>>,
}

impl MultiAgentEnv {
    /// An environment over `scenario` with its prebuilt map indexes
    /// ([`MapIndex::new`], [`MapChunks::new`] with `config.obs`), reset.
    pub fn new(
        scenario: Arc<Scenario>,
        map: Arc<MapIndex>,
        chunks: Arc<MapChunks>,
        config: EnvConfig,
    ) -> Result<Self> {
        if config.sim.controller != Controller::External {
            return Err(Error::Config(format!(
                "an RL environment drives its agents by external actions, not `{}`",
                config.sim.controller.name()
            )));
        }
        config.validate()?;
        let scale = ActionScale::new(&config.sim.dynamics)?;
        let agents = Self::controlled(&scenario, &config)?;
        if agents.is_empty() {
            return Err(Error::Selection {
                selector: format!("{:?}", config.sim.controlled),
                detail: format!(
                    "no selected agent is valid at the current step of scenario {}",
                    scenario.scenario_id
                ),
            });
        }
        let ids: Vec<i64> = agents.iter().map(|&i| scenario.tracks[i].id).collect();
        let sim_config = SimConfig {
            controlled: vec![Selector::TrackIds(ids)],
            max_controlled: None,
            ..config.sim.clone()
        };
        let sim = Simulator::with_index(scenario, map, sim_config)?;
        // The simulator orders its selection by distance to the SDC, as `agents` is.
        let agents = sim.selected().to_vec();
        let layout = ObsLayout::new(&config.obs);
        let n = agents.len();
        let mut env = Self {
            sim,
            chunks,
            bounds: layout.bounds(),
            layout,
            config,
            scale,
            agents,
            running: vec![true; n],
            goal_reached: vec![false; n],
            last_progress: vec![0.0; n],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            scratch: ObsScratch::default(),
            physical: Vec::new(),
            log: Vec::new(),
            background: None,
        };
        env.reset()?;
        Ok(env)
    }

    /// Track indices of the agents `config` controls in `scenario`: those
    /// its selectors choose that are valid at the current step, nearest
    /// the SDC first, at most `max_controlled` (an empty list is not an
    /// error here).
    pub fn controlled(scenario: &Scenario, config: &EnvConfig) -> Result<Vec<usize>> {
        let t = scenario.current_time_index;
        let mut agents = if config.sim.controlled.is_empty() {
            Vec::new()
        } else {
            select_agents(scenario, &config.sim.controlled, None)?
        };
        // Only agents present at the start are controlled.
        agents.retain(|&i| scenario.tracks[i].states[t].valid);
        if let Some(m) = config.sim.max_controlled {
            agents.truncate(m);
        }
        Ok(agents)
    }

    /// The normalised actions given since the last reset, `[steps *
    /// num_agents * action_dim]`, exactly as [`MultiAgentEnv::step`] took them.
    pub fn episode_actions(&self) -> &[f32] {
        &self.log
    }

    /// Resets and steps through `actions` (what
    /// [`MultiAgentEnv::episode_actions`] returned): the env ends in the
    /// state it was in then, bit for bit. On error the env is reset.
    pub fn replay(&mut self, actions: &[f32]) -> Result<()> {
        self.reset()?;
        let row = self.agents.len() * self.scale.dim();
        if !actions.len().is_multiple_of(row) {
            return Err(Error::Config(format!(
                "an action log of {} values is not whole steps of {row} values",
                actions.len()
            )));
        }
        for step in actions.chunks(row) {
            if let Err(e) = self.step(step) {
                self.reset()?;
                return Err(e);
            }
        }
        Ok(())
    }

    /// Sets the policy that drives the background's policy agents (with
    /// [`crate::sim::BackgroundMode::Policy`]) and resets the episode.
    pub fn set_background(&mut self, policy: Box<dyn Policy>) -> Result<()> {
        self.background = Some(policy);
        self.reset()
    }

    /// The background policy, if any.
    pub fn background(&self) -> Option<&dyn Policy> {
        self.background.as_deref()
    }

    /// Back to the scenario's current time index.
    pub fn reset(&mut self) -> Result<()> {
        if let Some(p) = self.background.as_mut() {
            p.reset();
        }
        self.sim.reset()?;
        self.running.fill(true);
        self.goal_reached.fill(false);
        self.rewards.fill(0.0);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.log.clear();
        let m = self.sim.metrics();
        for (k, &i) in self.agents.iter().enumerate() {
            self.last_progress[k] = m.progress_m[i].unwrap_or(0.0);
        }
        Ok(())
    }

    /// The simulator.
    pub fn sim(&self) -> &Simulator {
        &self.sim
    }

    /// The config.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Observation layout.
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// Observation bounds, `[dim]` each.
    pub fn bounds(&self) -> (&[f32], &[f32]) {
        (&self.bounds.0, &self.bounds.1)
    }

    /// Action scaling.
    pub fn action_scale(&self) -> &ActionScale {
        &self.scale
    }

    /// Track indices of the controlled agents, `[num_agents]`.
    pub fn agents(&self) -> &[usize] {
        &self.agents
    }

    /// Whether each agent still acts, `[num_agents]`.
    pub fn running(&self) -> &[bool] {
        &self.running
    }

    /// Rewards of the last step, `[num_agents]`.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    /// Agents whose episode a termination rule ended at the last step, `[num_agents]`.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// Agents truncated by the horizon at the last step, `[num_agents]`.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// Whether the episode is over: every agent finished, or the horizon reached.
    pub fn episode_over(&self) -> bool {
        self.sim.done() || !self.running.contains(&true)
    }

    /// Checks normalised `actions` (`[num_agents * action_dim]`; rows of
    /// agents no longer running are ignored) without stepping.
    pub fn check(&self, actions: &[f32]) -> Result<()> {
        let dim = self.scale.dim();
        let id = |k: usize| self.sim.scenario().tracks[self.agents[k]].id;
        if self.episode_over() {
            return Err(Error::State(
                "the episode is over: reset before stepping again".into(),
            ));
        }
        if self.background.is_none() && self.sim.controllers().contains(&Controller::Policy) {
            return Err(Error::Config(
                "the background is \"policy\" but no background policy was set (set_background)"
                    .into(),
            ));
        }
        if actions.len() != self.agents.len() * dim {
            return Err(Error::InvalidAction {
                agent: id(0),
                detail: format!(
                    "expected {} values ({} agents x {dim} for the {} model), got {}",
                    self.agents.len() * dim,
                    self.agents.len(),
                    self.config.sim.dynamics.name(),
                    actions.len()
                ),
            });
        }
        for (k, a) in actions.chunks(dim).enumerate() {
            if !self.running[k] {
                continue;
            }
            if let Some(v) = a.iter().find(|v| !v.is_finite()) {
                return Err(Error::InvalidAction {
                    agent: id(k),
                    detail: format!("non-finite value {v} in {a:?}"),
                });
            }
        }
        Ok(())
    }

    /// Steps with normalised `actions` (see [`MultiAgentEnv::check`]); on
    /// error nothing changes.
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        self.check(actions)?;
        let dim = self.scale.dim();
        let brake = self.scale.brake(&self.config.sim.dynamics);
        self.physical.clear();
        for (k, a) in actions.chunks(dim).enumerate() {
            let a = if self.running[k] { a } else { &brake[..] };
            self.physical
                .extend_from_slice(&self.scale.to_physical(a)[..dim]);
        }
        let background: Option<&mut dyn Policy> = match self.background.as_mut() {
            Some(p) => Some(p.as_mut()),
            None => None,
        };
        self.sim.step(&self.agents, &self.physical, background)?;
        self.log.extend_from_slice(actions);
        let m = self.sim.metrics();
        let (w, rules) = (&self.config.reward, &self.config.termination);
        let radius = self.config.sim.goal_radius_m;
        let horizon = self.sim.done();
        for (k, &i) in self.agents.iter().enumerate() {
            self.terminated[k] = false;
            self.truncated[k] = false;
            if !self.running[k] {
                self.rewards[k] = 0.0;
                continue;
            }
            let collided = m.collision[i];
            let offroad = m.offroad_valid[i] && m.offroad[i];
            let progress = m.progress_m[i].unwrap_or(self.last_progress[k]);
            let at_goal = m.goal_distance[i].is_some_and(|d| d <= radius);
            let first_goal = at_goal && !self.goal_reached[k];
            self.goal_reached[k] |= at_goal;
            self.rewards[k] = w.progress * (progress - self.last_progress[k])
                + w.collision * collided as u8 as f32
                + w.offroad * offroad as u8 as f32
                + w.goal * first_goal as u8 as f32;
            self.last_progress[k] = progress;
            self.terminated[k] = (rules.collision && collided)
                || (rules.offroad && offroad)
                || (rules.goal && at_goal);
            // At the horizon everyone still running is truncated, also an
            // agent that a rule terminates at that same step.
            self.truncated[k] = horizon;
            if self.terminated[k] || self.truncated[k] {
                self.running[k] = false;
            }
        }
        Ok(())
    }

    /// Writes every agent's observation into `out`, `[num_agents * dim]`.
    pub fn observe(&mut self, out: &mut [f32]) {
        let d = self.layout.dim;
        let bounds = (&self.bounds.0[..], &self.bounds.1[..]);
        for (k, row) in out.chunks_mut(d).enumerate().take(self.agents.len()) {
            self.layout.observe(
                &self.sim,
                &self.chunks,
                self.agents[k],
                bounds,
                &mut self.scratch,
                row,
            );
        }
    }

    /// The global state into `out`, `[rows * STATE_FEATURES]`: row `k <
    /// slots` holds controlled agent `k` (zeros past the last agent), the
    /// rows after them the other tracks valid now, nearest the first agent
    /// first (ties by track index); rows left over are zeros. Tracks beyond
    /// the rows are left out.
    pub fn state(&self, slots: usize, out: &mut [f32]) {
        const F: usize = STATE_FEATURES;
        out.fill(0.0);
        let st = self.sim.states();
        let row = |i: usize| {
            let s = &st[i];
            [
                s.x,
                s.y,
                s.heading,
                s.vx,
                s.vy,
                s.length,
                s.width,
                s.valid as u8 as f32,
            ]
        };
        let rows = out.len() / F;
        for (k, &i) in self.agents.iter().enumerate().take(rows.min(slots)) {
            out[k * F..(k + 1) * F].copy_from_slice(&row(i));
        }
        let Some(&first) = self.agents.first() else {
            return;
        };
        let (cx, cy) = (st[first].x, st[first].y);
        let mut others: Vec<(f32, usize)> = (0..st.len())
            .filter(|i| st[*i].valid && !self.agents.contains(i))
            .map(|i| ((st[i].x - cx).hypot(st[i].y - cy), i))
            .collect();
        others.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (k, (_, i)) in (slots..rows).zip(others) {
            out[k * F..(k + 1) * F].copy_from_slice(&row(i));
        }
    }

    /// Info values of agent `k` in the order of [`INFO_NAMES`].
    pub fn info(&self, k: usize) -> [f32; INFO_NAMES.len()] {
        let i = self.agents[k];
        let m = self.sim.metrics();
        let b = |v: bool| v as u8 as f32;
        let opt = |v: Option<f32>| v.unwrap_or(f32::NAN);
        let optb = |v: Option<bool>| v.map_or(f32::NAN, b);
        [
            b(m.collision[i]),
            if m.offroad_valid[i] {
                b(m.offroad[i])
            } else {
                f32::NAN
            },
            b(m.at_fault_with[i].is_some()),
            b(self.goal_reached[k]),
            opt(m.progress_m[i]),
            opt(m.goal_distance[i]),
            if m.log_displacement_valid[i] {
                m.log_displacement[i]
            } else {
                f32::NAN
            },
            m.ttc[i],
            opt(m.speed_excess[i]),
            opt(m.wrong_way_m[i]),
            optb(m.comfortable[i]),
            optb(m.infeasible[i]),
        ]
    }
}
