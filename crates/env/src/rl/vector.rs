//! Many scenes stepped together (rayon), every controlled agent of every
//! scene one row of flat arrays, with automatic resets: the style of
//! PufferLib and GPUDrive.
//!
//! Env `e` owns rows `e * slots .. (e + 1) * slots`; a scene with fewer
//! agents than `slots` leaves its last rows empty (mask false, zeros). When
//! a scene's episode ends, the rewards and done flags of its rows describe
//! that final step, while its observation and mask rows already belong to
//! the first step of its next episode (`episode_done[e]` says so). The next
//! scenario of env `e` is a pure function of the seed, `e` and its episode
//! count, so runs are reproducible on any number of threads. A batch
//! returns no per-agent infos, so its simulators compute only the metrics
//! that rewards and terminations need ([`crate::sim::MetricSet::Essential`]).

use std::sync::Arc;

use rayon::prelude::*;

use super::config::{EnvConfig, limits};
use super::multi_agent::MultiAgentEnv;
use super::observation::ObsLayout;
use super::prepared::{Prepared, PreparedScenes};
use crate::error::{Error, Result};
use crate::io::ScenarioSource;
use crate::rng::mix;
use crate::scenario::Scenario;
use crate::sim::Policy;

/// The flat outputs of one step, rows `[num_envs * slots]`.
pub struct VecOutputs<'a> {
    /// `[rows * obs_dim]`.
    pub obs: &'a mut [f32],
    /// `[rows]`.
    pub rewards: &'a mut [f32],
    /// `[rows]`.
    pub terminated: &'a mut [bool],
    /// `[rows]`.
    pub truncated: &'a mut [bool],
    /// `[rows]`: the row holds an agent that acts at the next step.
    pub mask: &'a mut [bool],
    /// `[num_envs]`: the env finished an episode at this step and was reset.
    pub episode_done: &'a mut [bool],
}

/// Where one scene of a batch stands: enough to rebuild it exactly
/// ([`VecEnv::snapshot`], [`VecEnv::restore`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSnapshot {
    /// Index of the scenario it is playing.
    pub scenario: usize,
    /// Episodes it has finished.
    pub episode: u64,
    /// The normalised actions of its current episode so far (see
    /// [`MultiAgentEnv::episode_actions`]).
    pub actions: Vec<f32>,
}

/// Finished envs kept for reuse by later episodes of their scenario (their
/// routes are already built), the oldest dropped first: at most
/// `capacity`, so memory stays bounded however many scenarios there are.
struct IdleEnvs {
    capacity: usize,
    envs: std::collections::VecDeque<(usize, MultiAgentEnv)>,
}

impl IdleEnvs {
    fn take(&mut self, scenario: usize) -> Option<MultiAgentEnv> {
        let k = self.envs.iter().position(|(j, _)| *j == scenario)?;
        self.envs.remove(k).map(|(_, e)| e)
    }

    fn put(&mut self, scenario: usize, env: MultiAgentEnv) {
        if self.envs.len() >= self.capacity {
            self.envs.pop_front();
        }
        self.envs.push_back((scenario, env));
    }
}

/// A batch of scenes with automatic resets.
pub struct VecEnv {
    config: EnvConfig,
    scenarios: PreparedScenes,
    envs: Vec<MultiAgentEnv>,
    idle: std::sync::Mutex<IdleEnvs>,
    /// Index into `scenarios` of each env's current episode.
    current: Vec<usize>,
    episodes: Vec<u64>,
    slots: usize,
    seed: u64,
    layout: ObsLayout,
    threads: usize,
    pool: rayon::ThreadPool,
    /// The background policy every scene gets a copy of.
    background: Option<Box<dyn Policy>>,
}

/// An env of one prepared scenario, with its own copy of the background policy.
fn new_env(
    scenarios: &PreparedScenes,
    k: usize,
    config: &EnvConfig,
    background: Option<&dyn Policy>,
) -> Result<MultiAgentEnv> {
    let (s, m, c): Prepared = scenarios.get(k, config)?;
    let mut env = MultiAgentEnv::new(s, m, c, config.clone())?;
    if let Some(p) = background {
        env.set_background(p.clone_box())?;
    }
    Ok(env)
}

impl VecEnv {
    /// `num_envs` scenes drawn from `scenarios`, at most `slots` controlled
    /// agents each, stepped on `threads` threads. Every scenario is checked
    /// here (a scenario whose selectors match nothing is an error naming it).
    pub fn new(
        scenarios: Vec<Arc<Scenario>>,
        config: EnvConfig,
        num_envs: usize,
        slots: usize,
        seed: u64,
        threads: usize,
    ) -> Result<Self> {
        Self::from_source(Arc::new(scenarios), config, num_envs, slots, seed, threads)
    }

    /// [`VecEnv::new`] over any source. A source that decodes on demand
    /// ([`crate::io::ScenarioDataset`]) is not read up front: each scenario
    /// is decoded and checked when a scene first draws it (an error then
    /// names it), the next draws are prefetched, and at most a few times
    /// `num_envs` prepared scenarios are kept.
    pub fn from_source(
        scenarios: Arc<dyn ScenarioSource>,
        config: EnvConfig,
        num_envs: usize,
        slots: usize,
        seed: u64,
        threads: usize,
    ) -> Result<Self> {
        if scenarios.is_empty() || num_envs == 0 || slots == 0 {
            return Err(Error::Config(format!(
                "a batch needs scenarios, envs and slots: got {} scenarios, {num_envs} envs, {slots} slots",
                scenarios.len()
            )));
        }
        config.validate()?;
        check_batch_size(num_envs, slots, ObsLayout::new(&config.obs).dim, threads)?;
        let pool = thread_pool(threads)?;
        let mut config = config;
        // A batch returns no infos: only the metrics of rewards and terminations are needed.
        config.sim.metrics = crate::sim::MetricSet::Essential;
        config.sim.keep_metrics_history = false;
        config.sim.max_controlled = Some(config.sim.max_controlled.map_or(slots, |m| m.min(slots)));
        let scenarios = pool.install(|| PreparedScenes::new(scenarios, &config, 4 * num_envs))?;
        let layout = ObsLayout::new(&config.obs);
        let mut out = Self {
            envs: Vec::with_capacity(num_envs),
            idle: std::sync::Mutex::new(IdleEnvs {
                capacity: 2 * num_envs,
                envs: Default::default(),
            }),
            current: Vec::new(),
            episodes: vec![0; num_envs],
            config,
            scenarios,
            slots,
            seed,
            layout,
            threads,
            pool,
            background: None,
        };
        out.current = (0..num_envs).map(|e| out.pick(e, 0)).collect();
        out.prefetch_next();
        out.envs = out.make_envs(out.current.clone())?;
        Ok(out)
    }

    fn pick(&self, env: usize, episode: u64) -> usize {
        let n = self.scenarios.len() as u64;
        (mix(self.seed ^ mix(env as u64 ^ mix(episode))) % n) as usize
    }

    /// Hints a lazy source at every scene's next episode's scenario.
    fn prefetch_next(&self) {
        let next: Vec<usize> = (0..self.episodes.len())
            .map(|e| self.pick(e, self.episodes[e] + 1))
            .collect();
        self.scenarios.prefetch(&next);
    }

    fn make_envs(&self, picks: Vec<usize>) -> Result<Vec<MultiAgentEnv>> {
        self.make_envs_with(picks, self.background.as_deref())
    }

    /// Index (into the scenarios given to [`VecEnv::new`]) of the scenario
    /// each scene is playing, `[num_envs]`.
    pub fn scenario_indices(&self) -> &[usize] {
        &self.current
    }

    /// Number of scenes.
    pub fn num_envs(&self) -> usize {
        self.episodes.len()
    }

    /// Rows per scene.
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// Observation layout.
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// The scenes.
    pub fn envs(&self) -> &[MultiAgentEnv] {
        &self.envs
    }

    /// Action components per row.
    pub fn action_dim(&self) -> usize {
        self.envs[0].action_scale().dim()
    }

    /// Restarts every scene from episode 0 of `seed`; writes the first
    /// observations and masks.
    pub fn reset(&mut self, seed: u64, obs: &mut [f32], mask: &mut [bool]) -> Result<()> {
        self.check_outputs(obs.len(), mask.len(), None)?;
        let saved = self.seed;
        self.seed = seed;
        let picks: Vec<usize> = (0..self.num_envs()).map(|e| self.pick(e, 0)).collect();
        match self.make_envs(picks.clone()) {
            Ok(envs) => {
                self.envs = envs;
                self.current = picks;
            }
            Err(e) => {
                self.seed = saved;
                return Err(e);
            }
        }
        self.episodes.fill(0);
        self.prefetch_next();
        let (slots, d) = (self.slots, self.layout.dim);
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(slots * d))
                .zip(mask.par_chunks_mut(slots))
                .for_each(|((env, o), m)| write_start(env, o, m, slots));
        });
        Ok(())
    }

    fn check_outputs(&self, obs: usize, mask: usize, actions: Option<usize>) -> Result<()> {
        let rows = self.num_envs() * self.slots;
        let want = [
            ("observations", obs, rows * self.layout.dim),
            ("mask", mask, rows),
        ];
        for (name, got, want) in want {
            if got != want {
                return Err(Error::Config(format!(
                    "{name} buffer holds {got} values, expected {want}"
                )));
            }
        }
        if let Some(a) = actions
            && a != rows * self.action_dim()
        {
            return Err(Error::InvalidAction {
                agent: -1,
                detail: format!(
                    "expected actions of shape ({rows}, {}) ({} values), got {a} values",
                    self.action_dim(),
                    rows * self.action_dim()
                ),
            });
        }
        Ok(())
    }

    /// Steps every scene with `actions` (`[rows * action_dim]`, normalised;
    /// rows that are not live are ignored) and writes the outputs. All
    /// actions are checked before any scene moves; on error nothing changes.
    pub fn step(&mut self, actions: &[f32], out: VecOutputs<'_>) -> Result<()> {
        self.check_outputs(out.obs.len(), out.mask.len(), Some(actions.len()))?;
        let rows = self.num_envs() * self.slots;
        if out.rewards.len() != rows
            || out.terminated.len() != rows
            || out.truncated.len() != rows
            || out.episode_done.len() != self.num_envs()
        {
            return Err(Error::Config("output buffers of the wrong length".into()));
        }
        let (slots, dim, d) = (self.slots, self.action_dim(), self.layout.dim);
        for (e, env) in self.envs.iter().enumerate() {
            let n = env.agents().len();
            let a = &actions[e * slots * dim..(e * slots + n) * dim];
            env.check(a).map_err(|err| match err {
                Error::InvalidAction { agent, detail } => Error::InvalidAction {
                    agent,
                    detail: format!("env {e}: {detail}"),
                },
                other => other,
            })?;
        }
        // One parallel pass: each scene steps and is observed while its data
        // are in cache; a scene whose episode ended restarts on its next
        // scenario first (an idle env of that scenario reset, its routes
        // already built, or a new one: either gives the same episode).
        let picks: Vec<usize> = (0..self.num_envs())
            .map(|e| self.pick(e, self.episodes[e] + 1))
            .collect();
        let (scenarios, config, idle) = (&self.scenarios, &self.config, &self.idle);
        let background = self.background.as_deref();
        let lock = || idle.lock().unwrap_or_else(|p| p.into_inner());
        let (envs, current, episodes) = (&mut self.envs, &mut self.current, &mut self.episodes);
        let results: Vec<Result<bool>> = self.pool.install(|| {
            envs.par_iter_mut()
                .zip(current.par_iter_mut())
                .zip(episodes.par_iter_mut())
                .zip(picks.par_iter())
                .zip(actions.par_chunks(slots * dim))
                .zip(out.rewards.par_chunks_mut(slots))
                .zip(out.terminated.par_chunks_mut(slots))
                .zip(out.truncated.par_chunks_mut(slots))
                .zip(out.obs.par_chunks_mut(slots * d))
                .zip(out.mask.par_chunks_mut(slots))
                .map(|(((((((((env, cur), ep), &j), a), r), te), tr), o), m)| {
                    let n = env.agents().len();
                    env.step(&a[..n * dim])?;
                    r.fill(0.0);
                    te.fill(false);
                    tr.fill(false);
                    r[..n].copy_from_slice(env.rewards());
                    te[..n].copy_from_slice(env.terminated());
                    tr[..n].copy_from_slice(env.truncated());
                    let over = env.episode_over();
                    if over {
                        let reused = lock().take(j);
                        let fresh = match reused {
                            Some(mut e) => {
                                e.reset()?;
                                e
                            }
                            None => new_env(scenarios, j, config, background)?,
                        };
                        let old = std::mem::replace(env, fresh);
                        lock().put(*cur, old);
                        *cur = j;
                        *ep += 1;
                    }
                    write_start(env, o, m, slots);
                    Ok(over)
                })
                .collect()
        });
        let over: Vec<bool> = results.into_iter().collect::<Result<_>>()?;
        out.episode_done.copy_from_slice(&over);
        if over.iter().any(|&o| o) {
            self.prefetch_next();
        }
        Ok(())
    }
}

impl VecEnv {
    /// Sets the policy that drives the background's policy agents of every
    /// scene (each scene gets its own copy) and restarts every scene's
    /// current episode.
    pub fn set_background(&mut self, policy: Box<dyn Policy>) -> Result<()> {
        let envs = self.make_envs_with(self.current.clone(), Some(policy.as_ref()))?;
        self.envs = envs;
        self.idle
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .envs
            .clear();
        self.background = Some(policy);
        Ok(())
    }

    fn make_envs_with(
        &self,
        picks: Vec<usize>,
        p: Option<&dyn Policy>,
    ) -> Result<Vec<MultiAgentEnv>> {
        self.pool.install(|| {
            picks
                .into_par_iter()
                .map(|j| new_env(&self.scenarios, j, &self.config, p))
                .collect()
        })
    }

    /// Where every scene stands, `[num_envs]`.
    pub fn snapshot(&self) -> Vec<SceneSnapshot> {
        self.envs
            .iter()
            .zip(&self.current)
            .zip(&self.episodes)
            .map(|((e, &scenario), &episode)| SceneSnapshot {
                scenario,
                episode,
                actions: e.episode_actions().to_vec(),
            })
            .collect()
    }

    /// Rebuilds every scene from `snapshots` (what [`VecEnv::snapshot`]
    /// returned for a batch of the same scenarios, config and size) and
    /// sets the seed; on error nothing changes.
    pub fn restore(&mut self, seed: u64, snapshots: &[SceneSnapshot]) -> Result<()> {
        if snapshots.len() != self.num_envs() {
            return Err(Error::Config(format!(
                "{} scene snapshots for a batch of {} scenes",
                snapshots.len(),
                self.num_envs()
            )));
        }
        if let Some((e, s)) = snapshots
            .iter()
            .enumerate()
            .find(|(_, s)| s.scenario >= self.scenarios.len())
        {
            return Err(Error::Config(format!(
                "scene {e} plays scenario {} of a batch of {}",
                s.scenario,
                self.scenarios.len()
            )));
        }
        let (scenarios, config) = (&self.scenarios, &self.config);
        let background = self.background.as_deref();
        let envs: Vec<MultiAgentEnv> = self.pool.install(|| {
            snapshots
                .par_iter()
                .map(|s| {
                    let mut env = new_env(scenarios, s.scenario, config, background)?;
                    env.replay(&s.actions)?;
                    Ok(env)
                })
                .collect::<Result<_>>()
        })?;
        self.envs = envs;
        self.current = snapshots.iter().map(|s| s.scenario).collect();
        self.episodes = snapshots.iter().map(|s| s.episode).collect();
        self.seed = seed;
        Ok(())
    }

    /// The seed of the scenario draws.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// An independent copy that continues bitwise like this batch (the
    /// scenarios and map indexes are shared; the copy has its own threads
    /// and no idle envs).
    pub fn try_clone(&self) -> Result<Self> {
        Ok(Self {
            config: self.config.clone(),
            scenarios: self.scenarios.share(),
            envs: self.envs.clone(),
            idle: std::sync::Mutex::new(IdleEnvs {
                capacity: 2 * self.num_envs(),
                envs: Default::default(),
            }),
            current: self.current.clone(),
            episodes: self.episodes.clone(),
            slots: self.slots,
            seed: self.seed,
            layout: self.layout.clone(),
            threads: self.threads,
            pool: thread_pool(self.threads)?,
            background: self.background.clone(),
        })
    }
}

fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| Error::Config(format!("cannot start {threads} threads: {e}")))
}

/// Checks a batch's sizes against [`limits`] before anything is allocated.
pub fn check_batch_size(
    num_envs: usize,
    slots: usize,
    obs_dim: usize,
    threads: usize,
) -> Result<()> {
    let over = |what: String, limit: usize| {
        Err(Error::Config(format!(
            "{what} is over the limit of {limit}"
        )))
    };
    if num_envs > limits::NUM_ENVS {
        return over(format!("num_envs = {num_envs}"), limits::NUM_ENVS);
    }
    if slots > limits::AGENTS_PER_SCENE {
        return over(
            format!("agents_per_env = {slots}"),
            limits::AGENTS_PER_SCENE,
        );
    }
    let rows = num_envs * slots;
    if rows > limits::BATCH_ROWS {
        return over(
            format!("num_envs x agents_per_env = {num_envs} x {slots} = {rows} rows"),
            limits::BATCH_ROWS,
        );
    }
    if rows.saturating_mul(obs_dim) > limits::BATCH_OBS_VALUES {
        return over(
            format!("{rows} rows x {obs_dim} observation values"),
            limits::BATCH_OBS_VALUES,
        );
    }
    if threads == 0 || threads > limits::THREADS {
        return Err(Error::Config(format!(
            "threads must be between 1 and {}, got {threads}",
            limits::THREADS
        )));
    }
    Ok(())
}

/// Writes the observation and mask rows of one scene.
fn write_start(env: &mut MultiAgentEnv, obs: &mut [f32], mask: &mut [bool], slots: usize) {
    let n = env.agents().len().min(slots);
    let d = env.layout().dim;
    obs[n * d..].fill(0.0);
    env.observe(&mut obs[..n * d]);
    mask.fill(false);
    mask[..n].copy_from_slice(&env.running()[..n]);
}
