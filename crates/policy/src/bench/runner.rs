//! The benchmark runner: every (planner, background) pair on every
//! scenario of a set, in parallel over scenarios with rayon, one
//! [`ScenarioRow`] per scenario, ego, planner and background. Each
//! simulation depends only on its scenario, its index in the set and the
//! seed, so results are bitwise the same on any number of threads, in any
//! chunking of the set (the Python layer streams chunks and shards them
//! over Ray).

use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::metrics::NuplanScore;
use mdgsim_env::metrics::nuplan::{ClsComponents, ComfortLimits};
use mdgsim_env::rng::mix;
use mdgsim_env::scenario::{ObjectType, Scenario};
use mdgsim_env::sim::{Selector, SimConfig, Simulator};
use rayon::prelude::*;

use super::planner::{Background, Planner, episode_policy};
use crate::error::{Error, Result};

/// Settings of a benchmark run; build with `..Default::default()`.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// The egos (default: the SDC); each selected agent is scored.
    pub ego: Vec<Selector>,
    /// Steps to simulate after the current step; `None`: the log's.
    pub horizon: Option<usize>,
    /// Seed of MDG's sampling noise, mixed with each scenario's index.
    pub seed: u64,
    /// nuPlan's comfort bounds.
    pub comfort: ComfortLimits,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            ego: vec![Selector::Sdc],
            horizon: None,
            seed: 0,
            comfort: ComfortLimits::default(),
        }
    }
}

/// One scenario of a set: its index in the whole set (which seeds it) and the scenario.
#[derive(Clone, Debug)]
pub struct ScenarioJob {
    /// Position in the whole set.
    pub index: u64,
    /// The scenario.
    pub scenario: Arc<Scenario>,
}

/// A scenario of a set before it is made: loaded already, or a built-in
/// one to generate (in parallel, inside [`run_specs`]).
#[derive(Clone, Debug)]
pub enum ScenarioSpec {
    /// A scenario in memory.
    Loaded(Arc<Scenario>),
    /// The built-in scenario of a family and seed.
    Builtin(Family, u64),
}

/// Makes the jobs of `specs` (`(index, spec)`), generating built-in
/// scenarios in parallel on the current rayon pool.
pub fn jobs_of(specs: Vec<(u64, ScenarioSpec)>) -> Vec<ScenarioJob> {
    specs
        .into_par_iter()
        .map(|(index, spec)| ScenarioJob {
            index,
            scenario: match spec {
                ScenarioSpec::Loaded(s) => s,
                ScenarioSpec::Builtin(family, seed) => Arc::new(generate(family, seed)),
            },
        })
        .collect()
}

/// One ego's episode under one (planner, background).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScenarioRow {
    /// Position of the scenario in the set.
    pub index: u64,
    /// The scenario's id.
    pub scenario_id: String,
    /// The ego's track id.
    pub ego_id: i64,
    /// Planner name.
    pub planner: String,
    /// Background name.
    pub background: String,
    /// nuPlan's closed-loop score in [0, 1].
    pub cls: f32,
    /// The eight scores the CLS combines.
    #[serde(flatten)]
    pub components: ClsComponents,
    /// The ego touched any agent.
    pub ego_collision: bool,
    /// The ego had an at-fault collision.
    pub ego_at_fault_collision: bool,
    /// The ego left the drivable area (by more than nuPlan's 0.3 m).
    pub ego_offroad: bool,
    /// Smallest TTC (s); `None` when none within 3 s.
    pub min_ttc_s: Option<f32>,
    /// Mean distance to the expert (m); `None` without overlap.
    pub ade_m: Option<f32>,
    /// Background vehicle agent-steps after the start.
    pub background_agent_steps: u64,
    /// Of those, in collision.
    pub background_collisions: u64,
    /// Background vehicle agent-steps where off-road applies (vehicles on
    /// the road at the start).
    pub background_offroad_steps: u64,
    /// Of those, off-road.
    pub background_offroad: u64,
    /// Every agent-step simulated (all tracks valid at a step after the start).
    pub agent_steps: u64,
}

impl ScenarioRow {
    /// The row of ego `ego` of a finished simulation of `job` (any
    /// controllers: the runner's, or an env driven from Python); `egos`
    /// are every ego of the simulation (not background).
    pub fn of_simulation(
        job: &ScenarioJob,
        sim: &Simulator,
        ego: usize,
        egos: &[usize],
        planner: &str,
        background: &str,
        comfort: &ComfortLimits,
    ) -> Self {
        let s: NuplanScore = sim.nuplan_score(ego, comfort);
        let tracks = &job.scenario.tracks;
        let history = sim.metrics_history();
        // Off-road counts the vehicles on the road at the first step (parked
        // cars beyond the mapped edges are not scored, as in eval-closedloop).
        let on_road: Vec<bool> = history
            .first()
            .map(|m| {
                (0..tracks.len())
                    .map(|i| m.offroad_valid[i] && !m.offroad[i])
                    .collect()
            })
            .unwrap_or_default();
        let (mut bg_steps, mut bg_coll, mut bg_off_steps, mut bg_off, mut steps) =
            (0u64, 0u64, 0u64, 0u64, 0u64);
        for m in history {
            for i in 0..tracks.len() {
                if !m.live[i] {
                    continue;
                }
                steps += 1;
                if egos.contains(&i) || tracks[i].object_type != ObjectType::Vehicle {
                    continue;
                }
                bg_steps += 1;
                bg_coll += u64::from(m.collision[i]);
                if m.offroad_valid[i] && on_road[i] {
                    bg_off_steps += 1;
                    bg_off += u64::from(m.offroad[i]);
                }
            }
        }
        Self {
            index: job.index,
            scenario_id: job.scenario.scenario_id.clone(),
            ego_id: tracks[ego].id,
            planner: planner.to_string(),
            background: background.to_string(),
            cls: s.cls(),
            components: s.components,
            ego_collision: s.collided,
            ego_at_fault_collision: s.at_fault(),
            ego_offroad: s.components.drivable_area_compliance == 0.0,
            min_ttc_s: s.min_ttc_s.is_finite().then_some(s.min_ttc_s),
            ade_m: s.ade_m,
            background_agent_steps: bg_steps,
            background_collisions: bg_coll,
            background_offroad_steps: bg_off_steps,
            background_offroad: bg_off,
            agent_steps: steps,
        }
    }
}

/// Runs one scenario under one (planner, background): one row per ego.
pub fn run_scenario(
    job: &ScenarioJob,
    planner: &Planner,
    background: &Background,
    options: &BenchOptions,
) -> Result<Vec<ScenarioRow>> {
    let s = &job.scenario;
    let context = |e: mdgsim_env::Error| {
        Error::Config(format!(
            "scenario {} ({}), planner {}, background {}: {e}",
            job.index,
            s.scenario_id,
            planner.name(),
            background.name()
        ))
    };
    let config = SimConfig {
        controlled: options.ego.clone(),
        controller: planner.controller(),
        background: background.mode(),
        horizon: options.horizon,
        ..Default::default()
    };
    let mut sim = Simulator::new(s.clone(), config).map_err(context)?;
    let egos = sim.selected().to_vec();
    let seed = mix(options.seed ^ mix(job.index));
    let mut policy = episode_policy(planner, background, &egos, seed)?;
    while !sim.done() {
        let p = policy
            .as_mut()
            .map(|p| p.as_mut() as &mut dyn mdgsim_env::sim::Policy);
        sim.step(&[], &[], p).map_err(context)?;
    }
    Ok(egos
        .iter()
        .map(|&e| {
            ScenarioRow::of_simulation(
                job,
                &sim,
                e,
                &egos,
                planner.name(),
                background.name(),
                &options.comfort,
            )
        })
        .collect())
}

/// Runs every (planner, background) on every job on `threads` threads
/// (0: rayon's default): rows ordered by job, then planner, then
/// background, the same on any number of threads.
pub fn run(
    jobs: &[ScenarioJob],
    planners: &[Planner],
    backgrounds: &[Background],
    options: &BenchOptions,
    threads: usize,
) -> Result<Vec<ScenarioRow>> {
    pool(threads)?.install(|| run_in_pool(jobs, planners, backgrounds, options))
}

/// [`run`] on scenario specs: built-in scenarios are generated on the same
/// threads first.
pub fn run_specs(
    specs: Vec<(u64, ScenarioSpec)>,
    planners: &[Planner],
    backgrounds: &[Background],
    options: &BenchOptions,
    threads: usize,
) -> Result<Vec<ScenarioRow>> {
    pool(threads)?.install(|| run_in_pool(&jobs_of(specs), planners, backgrounds, options))
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Config(format!("cannot start {threads} worker threads: {e}")))
}

fn run_in_pool(
    jobs: &[ScenarioJob],
    planners: &[Planner],
    backgrounds: &[Background],
    options: &BenchOptions,
) -> Result<Vec<ScenarioRow>> {
    if jobs.is_empty() {
        return Err(Error::Config(
            "the benchmark's scenario set is empty".into(),
        ));
    }
    if planners.is_empty() || backgrounds.is_empty() {
        return Err(Error::Config(
            "a benchmark needs at least one planner and one background".into(),
        ));
    }
    let work: Vec<(usize, usize, usize)> = (0..jobs.len())
        .flat_map(|j| {
            (0..planners.len()).flat_map(move |p| (0..backgrounds.len()).map(move |b| (j, p, b)))
        })
        .collect();
    let parts: Vec<Result<Vec<ScenarioRow>>> = work
        .par_iter()
        .map(|&(j, p, b)| run_scenario(&jobs[j], &planners[p], &backgrounds[b], options))
        .collect();
    let mut rows = Vec::new();
    for p in parts {
        rows.extend(p?);
    }
    Ok(rows)
}
