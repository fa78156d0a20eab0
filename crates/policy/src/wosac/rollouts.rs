//! Rollouts of every sim agent from the simulator, as the submission
//! proto, and their scores.
//!
//! Each rollout depends only on its scenario's index in the set, its own
//! index and the seed, so results are bitwise the same on any number of
//! threads; rollouts of all scenarios run in parallel with rayon.

use std::sync::Arc;

use mdgsim_env::rng::mix;
use mdgsim_env::scenario::{ObjectType, Scenario, TrackState};
use mdgsim_env::sim::{BackgroundMode, Controller, Selector, SimConfig, Simulator};
use mdgsim_env::wosac::proto::{JointScene, ScenarioRollouts, SimulatedTrajectory};
use mdgsim_env::wosac::scene::{CURRENT, HISTORY_STEPS};
use mdgsim_env::wosac::{LogScene, MetricsConfig, SIM_STEPS, SimAgentMetrics, scenario_metrics};
use rayon::prelude::*;

use super::policy::SimAgentPolicy;
use crate::closed_loop::controller::{ControllerOptions, MdgController};
use crate::error::{Error, Result};

/// Settings of a rollout run; build with `..Default::default()`.
#[derive(Clone, Debug, PartialEq)]
pub struct WosacOptions {
    /// Rollouts per scenario (the challenge's 32; scoring needs 32).
    pub rollouts: usize,
    /// Seed of MDG's sampling noise, mixed with the scenario's index in the
    /// set and the rollout's.
    pub seed: u64,
}

impl Default for WosacOptions {
    fn default() -> Self {
        Self {
            rollouts: mdgsim_env::wosac::ROLLOUTS,
            seed: 0,
        }
    }
}

/// The most rollouts per scenario accepted.
pub const MAX_ROLLOUTS: usize = 1024;

/// One scenario of a set: its index (which seeds it), the scenario as the
/// simulator loads it and as the metrics read it.
#[derive(Clone, Debug)]
pub struct WosacJob {
    /// Position in the whole set.
    pub index: u64,
    /// The scenario.
    pub scenario: Arc<Scenario>,
    /// What the metrics read of it.
    pub scene: Arc<LogScene>,
}

fn trajectory(
    id: i64,
    object_type: i32,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    heading: Vec<f32>,
) -> SimulatedTrajectory {
    SimulatedTrajectory {
        center_x: x,
        center_y: y,
        center_z: z,
        heading,
        object_id: id as i32,
        object_type,
        ..Default::default()
    }
}

/// The logged future of every sim agent, raw values where invalid.
fn log_scene(scene: &LogScene) -> JointScene {
    let fut = |v: &[f32]| v[HISTORY_STEPS..].to_vec();
    JointScene {
        simulated_trajectories: scene
            .agents
            .iter()
            .map(|a| {
                trajectory(
                    a.id,
                    a.object_type,
                    fut(&a.log.x),
                    fut(&a.log.y),
                    fut(&a.log.z),
                    fut(&a.log.heading),
                )
            })
            .collect(),
    }
}

/// `p_k = p_10 + k 0.1 v_10` for k = 1..80, z and heading held.
fn constant_velocity_scene(scene: &LogScene) -> JointScene {
    JointScene {
        simulated_trajectories: scene
            .agents
            .iter()
            .map(|a| {
                let step = |p: f32, v: f32| -> Vec<f32> {
                    (1..=SIM_STEPS).map(|k| p + k as f32 * 0.1 * v).collect()
                };
                trajectory(
                    a.id,
                    a.object_type,
                    step(a.log.x[CURRENT], a.velocity[0]),
                    step(a.log.y[CURRENT], a.velocity[1]),
                    vec![a.log.z[CURRENT]; SIM_STEPS],
                    vec![a.log.heading[CURRENT]; SIM_STEPS],
                )
            })
            .collect(),
    }
}

/// One closed-loop rollout in the simulator: MDG for every sim agent, or
/// IDM for vehicles and constant velocity for everyone else; objects not
/// valid at the current step are left out.
fn simulated_scene(job: &WosacJob, policy: &SimAgentPolicy, seed: u64) -> Result<JointScene> {
    let s = &job.scenario;
    let context = |e: mdgsim_env::Error| {
        Error::Config(format!(
            "scenario {} ({}), policy {}: {e}",
            job.index,
            s.scenario_id,
            policy.name()
        ))
    };
    // IDM drives vehicles; every other sim agent keeps its velocity.
    let idm_overrides = || {
        job.scene
            .agents
            .iter()
            .filter(|a| {
                s.tracks
                    .iter()
                    .any(|t| t.id == a.id && t.object_type != ObjectType::Vehicle)
            })
            .map(|a| (a.id, Controller::ConstantVelocity))
            .collect()
    };
    let (background, overrides, policy_agents, mut policy_box) = match policy {
        SimAgentPolicy::Idm => (BackgroundMode::Idm, idm_overrides(), Vec::new(), None),
        // MDG drives every sim agent: pedestrians and cyclists too, so that
        // they keep clear of the cars as the cars keep clear of them.
        SimAgentPolicy::Mdg { model, options, .. } => (
            BackgroundMode::Policy,
            Vec::new(),
            vec![Selector::AllValid],
            Some(MdgController::new(
                model.clone(),
                ControllerOptions {
                    seed,
                    ..options.clone()
                },
            )?),
        ),
        _ => unreachable!("log and constant velocity are not simulated"),
    };
    let config = SimConfig {
        controlled: Vec::new(),
        background,
        overrides,
        policy_agents,
        horizon: Some(SIM_STEPS),
        keep_metrics_history: false,
        // Objects the log shows only later do not exist for a sim agent
        // (it knows the scene up to the current step): nothing reacts to
        // the logged future.
        later_agents: false,
        ..Default::default()
    };
    let mut sim = Simulator::new(s.clone(), config).map_err(context)?;
    while !sim.done() {
        let p = policy_box
            .as_mut()
            .map(|p| p as &mut dyn mdgsim_env::sim::Policy);
        sim.step(&[], &[], p).map_err(context)?;
    }
    joint_scene_of(&sim, &job.scene)
}

/// The joint scene of a finished simulation of `scene`'s scenario (any
/// controllers: the rollouts', or an env driven from Python): every sim
/// agent's 80 steps in global `f32`; an agent the simulator dropped holds
/// its last state.
pub fn joint_scene_of(sim: &Simulator, scene: &LogScene) -> Result<JointScene> {
    let s = sim.scenario();
    let states = sim.episode_states();
    if states.len() != SIM_STEPS + 1 {
        return Err(Error::Config(format!(
            "scenario {}: the episode has run {} steps; a Sim Agents rollout has {SIM_STEPS}",
            s.scenario_id,
            states.len().saturating_sub(1)
        )));
    }
    let o = s.origin;
    let mut out = Vec::with_capacity(scene.agents.len());
    for a in &scene.agents {
        let i = s.tracks.iter().position(|t| t.id == a.id).ok_or_else(|| {
            Error::Config(format!("scenario {}: no track {}", s.scenario_id, a.id))
        })?;
        let mut last: TrackState = states[0][i];
        let (mut x, mut y, mut z, mut h) = (vec![], vec![], vec![], vec![]);
        for row in &states[1..] {
            if row[i].valid {
                last = row[i];
            }
            x.push((f64::from(last.x) + o.x) as f32);
            y.push((f64::from(last.y) + o.y) as f32);
            z.push((f64::from(last.z) + o.z) as f32);
            h.push(last.heading);
        }
        out.push(trajectory(a.id, a.object_type, x, y, z, h));
    }
    Ok(JointScene {
        simulated_trajectories: out,
    })
}

/// The rollouts of `job` under `policy` (rollouts in parallel on the
/// current rayon pool).
pub fn scenario_rollouts(
    job: &WosacJob,
    policy: &SimAgentPolicy,
    options: &WosacOptions,
) -> Result<ScenarioRollouts> {
    if options.rollouts == 0 || options.rollouts > MAX_ROLLOUTS {
        return Err(Error::Config(format!(
            "rollouts must be between 1 and {MAX_ROLLOUTS}, got {}",
            options.rollouts
        )));
    }
    let joint_scenes = match policy {
        SimAgentPolicy::Log => vec![log_scene(&job.scene); options.rollouts],
        SimAgentPolicy::ConstantVelocity => {
            vec![constant_velocity_scene(&job.scene); options.rollouts]
        }
        _ => (0..options.rollouts)
            .into_par_iter()
            .map(|r| {
                let seed = mix(options.seed ^ mix(job.index) ^ mix(r as u64 + 1).rotate_left(17));
                simulated_scene(job, policy, seed)
            })
            .collect::<Result<Vec<_>>>()?,
    };
    Ok(ScenarioRollouts {
        scenario_id: job.scene.scenario_id.clone(),
        joint_scenes,
    })
}

/// Simulates and scores every job (scenarios and their rollouts in
/// parallel on `threads` threads, 0: rayon's default); with `keep`, the
/// rollouts too (for writing a submission).
pub fn score_jobs(
    jobs: &[WosacJob],
    policy: &SimAgentPolicy,
    config: &MetricsConfig,
    options: &WosacOptions,
    threads: usize,
    keep: bool,
) -> Result<Vec<(SimAgentMetrics, Option<ScenarioRollouts>)>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Config(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let rollouts = scenario_rollouts(job, policy, options)?;
                let m = scenario_metrics(&job.scene, &rollouts, config).map_err(|e| {
                    Error::Config(format!(
                        "scenario {} ({}): {e}",
                        job.index, job.scene.scenario_id
                    ))
                })?;
                Ok((m, keep.then_some(rollouts)))
            })
            .collect()
    })
}
