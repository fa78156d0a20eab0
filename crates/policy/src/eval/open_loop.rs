//! Open-loop evaluation: from each held-out scene's current step, every
//! method predicts the joint future of the scene's agent rows (the `N`
//! agents nearest the SDC, as the model sees them) over the horizon, at
//! every 0.1 s simulator step, and is scored against the log:
//!
//! - **CR** (collision rate): the share of (agent, sample) pairs whose box
//!   overlaps another row agent's predicted box at any future step, over
//!   the agents not already overlapping one at the current step;
//! - **OR** (off-road rate): the share of (agent, sample) pairs whose box
//!   crosses a road edge (the simulator's off-road test) at any future
//!   step, over the vehicles and cyclists on the road at the current step:
//!   pedestrians and agents already off-road (parked beyond the mapped
//!   edges, say) are not counted, so the log itself scores about 0;
//! - **SADE**: scene average displacement error, the mean over the row
//!   agents (at steps where the log is valid) of the distance to the log,
//!   averaged over samples;
//! - **minSADE**: the smallest scene ADE among the `S` samples.
//!
//! Per-scene values are averaged over scenes (CR and OR pool agents).
//! Methods: MDG under any schedule, constant velocity (one sample), the
//! simulator's IDM (vehicles on IDM along routes matched to their logged
//! paths, other agents at constant velocity; one sample), and the log
//! itself as a reference for CR and OR.

use std::sync::Arc;

use candle_core::Device;
use mdgsim_env::scenario::{ObjectType, Scenario};
use mdgsim_env::sim::{Controller, SimConfig, Simulator};

use super::scoring::{AgentClass, CLASSES, Future, Tally, constant_velocity, mdg_future, score};
use crate::config::MdgConfig;
use crate::data::{SceneSource, scene_of};
use crate::error::{Error, Result};
use crate::model::Mdg;
use crate::sampling::{Schedule, named_schedule};
/// What predicts the future.
#[derive(Clone, Debug)]
pub enum Method {
    /// MDG sampled along a schedule (masks of the model's `N x T_a`).
    Mdg {
        /// Name in the table (e.g. `MDG 1-step`).
        name: String,
        /// The schedule.
        schedule: Schedule,
    },
    /// Every agent keeps its current velocity and heading.
    ConstantVelocity,
    /// The simulator's IDM for vehicles, constant velocity for the rest.
    Idm,
    /// The logged future (CR and OR of the data; displacement 0).
    Log,
}

impl Method {
    /// The method's name in tables.
    pub fn name(&self) -> String {
        match self {
            Self::Mdg { name, .. } => name.clone(),
            Self::ConstantVelocity => "constant velocity".into(),
            Self::Idm => "IDM".into(),
            Self::Log => "log".into(),
        }
    }
}

/// The methods of an open-loop table: MDG under each `(label, schedule
/// name, steps)` of `schedules`, then, with `baselines`, constant velocity,
/// IDM and the log. Schedules are checked against the model's `config`.
pub fn table_methods(
    config: &MdgConfig,
    schedules: &[(String, String, usize)],
    baselines: bool,
) -> Result<Vec<Method>> {
    let mut methods = Vec::with_capacity(schedules.len() + 3);
    for (label, name, steps) in schedules {
        methods.push(Method::Mdg {
            name: label.clone(),
            schedule: named_schedule(config, name, *steps, None, None)?,
        });
    }
    if baselines {
        methods.extend([Method::ConstantVelocity, Method::Idm, Method::Log]);
    }
    Ok(methods)
}

/// Scores of one method.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Scores {
    /// Method name.
    pub method: String,
    /// Collision rate (0..1).
    pub collision_rate: f64,
    /// Off-road rate (0..1).
    pub offroad_rate: f64,
    /// Mean scene ADE over samples (m).
    pub sade: f64,
    /// Smallest scene ADE among the samples (m).
    pub min_sade: f64,
    /// Samples per scene.
    pub samples: usize,
    /// Scenes scored.
    pub scenes: usize,
    /// Agent rows scored (over all scenes).
    pub agents: usize,
    /// Mean wall time of one scene's predictions (s).
    pub seconds_per_scene: f64,
    /// Displacement and off-road rate per class of agent ([`AgentClass`]).
    pub classes: Vec<ClassScores>,
}

/// Scores of one [`AgentClass`] of one method.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ClassScores {
    /// The class.
    pub class: AgentClass,
    /// Agents of the class scored (over all scenes).
    pub agents: usize,
    /// Mean ADE of an agent of the class over agents and samples (m).
    pub ade: f64,
    /// Off-road rate of (agent, sample) pairs of the class (0..1), over
    /// the vehicles and cyclists on the road now, as for the whole table.
    pub offroad_rate: f64,
}

/// Settings of [`open_loop`].
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// Scenes to score (from scene index `first`).
    pub scenes: usize,
    /// First scene index of the source.
    pub first: u64,
    /// Samples per scene of the MDG methods.
    pub samples: usize,
    /// Seed of the MDG samples (scene `k`, sample `s` uses a seed derived
    /// from both).
    pub seed: u64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            scenes: 100,
            first: 0,
            samples: 6,
            seed: 0,
        }
    }
}

/// Scores `methods` on `opts.scenes` scenes of `source`; `model` sets the
/// agent rows (`N`) and the horizon of every method. `progress(done)` is
/// called after each scene; `false` from it stops early (the scores then
/// cover the scenes done).
pub fn open_loop(
    model: &Mdg,
    methods: &[Method],
    source: &mut SceneSource,
    opts: &EvalOptions,
    mut progress: impl FnMut(usize) -> bool,
) -> Result<Vec<Scores>> {
    if opts.scenes == 0 || opts.samples == 0 {
        return Err(Error::Config("scenes and samples must be positive".into()));
    }
    let c = &model.config;
    let dev = Device::Cpu;
    let mut tallies: Vec<Tally> = methods.iter().map(|_| Tally::default()).collect();
    for k in 0..opts.scenes {
        let scenario = source.scenario(opts.first + k as u64)?;
        let (sim, tensors) = scene_of(scenario.clone(), c)?;
        let rows: Vec<usize> = tensors.agents.iter().flatten().copied().collect();
        if rows.is_empty() {
            continue;
        }
        let t0 = sim.t();
        for (m, tally) in methods.iter().zip(&mut tallies) {
            let start = std::time::Instant::now();
            let futures = match m {
                Method::Mdg { schedule, .. } => {
                    let p = model.prepare(std::slice::from_ref(&tensors), &dev)?;
                    let seeds: Vec<u64> = (0..opts.samples as u64)
                        .map(|s| opts.seed ^ ((opts.first + k as u64) << 20) ^ s)
                        .collect();
                    let mut out = Vec::with_capacity(seeds.len());
                    for actions in model.sample_many(&p, schedule, &seeds)? {
                        out.push(mdg_future(model, &p, &actions, rows.len())?);
                    }
                    out
                }
                Method::ConstantVelocity => vec![constant_velocity(&sim, &rows, c.horizon)],
                Method::Idm => vec![idm(&scenario, &rows, c.horizon)?],
                Method::Log => vec![logged(&scenario, &rows, t0, c.horizon)],
            };
            tally.seconds += start.elapsed().as_secs_f64();
            score(&scenario, &sim, &rows, &futures, t0, tally);
        }
        if !progress(k + 1) {
            break;
        }
    }
    Ok(methods
        .iter()
        .zip(tallies)
        .map(|(m, t)| {
            let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
            let per_scene = |v: f64| {
                if t.scenes == 0 {
                    0.0
                } else {
                    v / t.scenes as f64
                }
            };
            Scores {
                method: m.name(),
                collision_rate: ratio(t.collided, t.agent_samples),
                offroad_rate: ratio(t.offroad, t.road_samples),
                sade: per_scene(t.sade),
                min_sade: per_scene(t.min_sade),
                samples: t.samples,
                scenes: t.scenes,
                agents: t.agents,
                seconds_per_scene: per_scene(t.seconds),
                classes: CLASSES
                    .iter()
                    .zip(&t.classes)
                    .map(|(&class, c)| ClassScores {
                        class,
                        agents: c.agents,
                        ade: if c.ade_count == 0 {
                            0.0
                        } else {
                            c.ade / c.ade_count as f64
                        },
                        offroad_rate: ratio(c.offroad, c.road_samples),
                    })
                    .collect(),
            }
        })
        .collect())
}

fn idm(scenario: &Arc<Scenario>, rows: &[usize], horizon: usize) -> Result<Future> {
    let t0 = scenario.current_time_index;
    let overrides = scenario
        .tracks
        .iter()
        .filter(|t| t.object_type != ObjectType::Vehicle)
        .filter(|t| t.states.get(t0).is_some_and(|s| s.valid))
        .map(|t| (t.id, Controller::ConstantVelocity))
        .collect();
    let config = SimConfig {
        overrides,
        horizon: Some(horizon),
        keep_metrics_history: false,
        ..SimConfig::reactive()
    };
    let mut sim = Simulator::new(scenario.clone(), config)?;
    let mut out = vec![Vec::with_capacity(horizon); rows.len()];
    for _ in 0..horizon {
        sim.step(&[], &[], None)?;
        for (r, &i) in rows.iter().enumerate() {
            let s = sim.states()[i];
            out[r].push(s.valid.then_some([s.x, s.y, s.heading]));
        }
    }
    Ok(out)
}

fn logged(scenario: &Scenario, rows: &[usize], t0: usize, horizon: usize) -> Future {
    rows.iter()
        .map(|&i| {
            let st = &scenario.tracks[i].states;
            (1..=horizon)
                .map(|k| {
                    st.get(t0 + k)
                        .filter(|s| s.valid)
                        .map(|s| [s.x, s.y, s.heading])
                })
                .collect()
        })
        .collect()
}
