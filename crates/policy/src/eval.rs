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
use mdgsim_env::metrics::offroad::{OffroadState, offroad_flags};
use mdgsim_env::metrics::overlap::collision_flags;
use mdgsim_env::scenario::{ObjectType, Scenario, TrackState};
use mdgsim_env::sim::{Controller, SimConfig, Simulator};
use mdgsim_env::spatial::PointGrid;

use crate::data::{SceneSource, scene_of};
use crate::error::{Error, Result};
use crate::model::Mdg;
use crate::schedule::Schedule;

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

/// Classes of scored agents, where errors concentrate: the SDC (the agent
/// a planner controls), agents that turn (their logged heading changes by
/// more than [`TURNING_RAD`] over the horizon) and agents far from the
/// SDC (more than [`FAR_M`] at the current step); the last two exclude the
/// SDC and may overlap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentClass {
    /// The self-driving car.
    Sdc,
    /// Other agents whose logged heading turns by more than [`TURNING_RAD`].
    Turning,
    /// Other agents more than [`FAR_M`] from the SDC now.
    Far,
    /// Every other agent: not the SDC, not turning, not far.
    Other,
}

/// Heading change over the logged horizon that makes an agent
/// [`AgentClass::Turning`] (rad).
pub const TURNING_RAD: f32 = 0.5;

/// Distance from the SDC that makes an agent [`AgentClass::Far`] (m).
pub const FAR_M: f32 = 80.0;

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

const CLASSES: [AgentClass; 4] = [
    AgentClass::Sdc,
    AgentClass::Turning,
    AgentClass::Far,
    AgentClass::Other,
];

/// Running sums of one class.
#[derive(Clone, Copy, Default)]
struct ClassTally {
    agents: usize,
    ade: f64,
    ade_count: usize,
    offroad: usize,
    road_samples: usize,
}

/// The classes of each row agent (several for a far agent that turns).
fn classes_of(
    scenario: &Scenario,
    now: &[TrackState],
    rows: &[usize],
    t0: usize,
) -> Vec<[bool; 4]> {
    let sdc = scenario.sdc_track_index;
    let sdc_pos = sdc
        .and_then(|i| scenario.tracks[i].states.get(t0))
        .filter(|s| s.valid);
    rows.iter()
        .zip(now)
        .map(|(&i, s)| {
            if Some(i) == sdc {
                return [true, false, false, false];
            }
            let st = &scenario.tracks[i].states;
            let turn = st.iter().skip(t0 + 1).rfind(|g| g.valid).is_some_and(|g| {
                let d = (g.heading - s.heading).rem_euclid(std::f32::consts::TAU);
                d.min(std::f32::consts::TAU - d) > TURNING_RAD
            });
            let far = sdc_pos.is_some_and(|p| (s.x - p.x).hypot(s.y - p.y) > FAR_M);
            [false, turn, far, !turn && !far]
        })
        .collect()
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

/// Predicted poses `[rows][T]` of one sample: `[x, y, heading]`, `None`
/// where the agent is absent (only the log has gaps).
pub(crate) type Future = Vec<Vec<Option<[f32; 3]>>>;

/// Running sums of one method.
#[derive(Default)]
pub(crate) struct Tally {
    pub(crate) collided: usize,
    pub(crate) agent_samples: usize,
    offroad: usize,
    road_samples: usize,
    pub(crate) sade: f64,
    min_sade: f64,
    pub(crate) scenes: usize,
    agents: usize,
    seconds: f64,
    samples: usize,
    classes: [ClassTally; 4],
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

/// One MDG sample's poses for the first `rows` rows.
pub(crate) fn mdg_future(
    model: &Mdg,
    p: &crate::model::Prepared,
    actions: &candle_core::Tensor,
    rows: usize,
) -> Result<Future> {
    let states = model.rollout(p, actions)?.squeeze(0)?.to_vec3::<f32>()?;
    Ok(states
        .into_iter()
        .take(rows)
        .map(|steps| {
            steps
                .into_iter()
                .map(|s| Some([s[0], s[1], s[2]]))
                .collect()
        })
        .collect())
}

pub(crate) fn constant_velocity(sim: &Simulator, rows: &[usize], horizon: usize) -> Future {
    let dt = mdgsim_env::dynamics::DT;
    rows.iter()
        .map(|&i| {
            let s = sim.states()[i];
            (1..=horizon)
                .map(|k| {
                    let t = k as f32 * dt;
                    Some([s.x + s.vx * t, s.y + s.vy * t, s.heading])
                })
                .collect()
        })
        .collect()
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

/// Adds one scene's predictions to the tally.
// Steps index every agent's future at once (`future[r][k]`).
#[allow(clippy::needless_range_loop)]
pub(crate) fn score(
    scenario: &Scenario,
    sim: &Simulator,
    rows: &[usize],
    futures: &[Future],
    t0: usize,
    tally: &mut Tally,
) {
    let n = rows.len();
    let now: Vec<TrackState> = rows.iter().map(|&i| sim.states()[i]).collect();
    let types: Vec<ObjectType> = rows
        .iter()
        .map(|&i| scenario.tracks[i].object_type)
        .collect();
    let edges = &sim.map_index().edges;
    // Who is scored: agents not colliding now (CR), vehicles and cyclists
    // on the road now (OR).
    let (mut grid, mut hits, mut pairs) = (PointGrid::new(12.0), Vec::new(), Vec::new());
    grid.rebuild(
        now.iter()
            .enumerate()
            .filter(|(_, s)| s.valid)
            .map(|(r, s)| (r, s.x, s.y)),
    );
    collision_flags(&now, &grid, &mut hits, &mut pairs);
    let colliding_now = hits.clone();
    let mut flags = Vec::new();
    offroad_flags(
        &now,
        &types,
        edges,
        &mut OffroadState::default(),
        &mut flags,
    );
    let on_road_now: Vec<bool> = flags.iter().map(|&(off, valid)| valid && !off).collect();
    let classes = classes_of(scenario, &now, rows, t0);
    for member in &classes {
        for (c, &m) in member.iter().enumerate() {
            tally.classes[c].agents += usize::from(m);
        }
    }
    let mut scene_ades = Vec::with_capacity(futures.len());
    for future in futures {
        let horizon = future.first().map_or(0, |f| f.len());
        let mut collided = vec![false; n];
        let mut offroad = vec![false; n];
        let mut offroad_valid = vec![false; n];
        let mut cache = OffroadState::default();
        let mut states = now.clone();
        for k in 0..horizon {
            for (r, s) in states.iter_mut().enumerate() {
                match future[r][k] {
                    Some([x, y, h]) => (s.x, s.y, s.heading, s.valid) = (x, y, h, true),
                    None => s.valid = false,
                }
            }
            // The simulator's collision test over the scored agents.
            grid.rebuild(
                states
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.valid && s.x.is_finite() && s.y.is_finite())
                    .map(|(r, s)| (r, s.x, s.y)),
            );
            collision_flags(&states, &grid, &mut hits, &mut pairs);
            for (c, &hit) in collided.iter_mut().zip(&hits) {
                *c |= hit;
            }
            offroad_flags(&states, &types, edges, &mut cache, &mut flags);
            for (r, &(off, valid)) in flags.iter().enumerate() {
                offroad[r] |= off && valid && on_road_now[r];
                offroad_valid[r] |= valid && on_road_now[r];
            }
        }
        let scored = colliding_now.iter().filter(|&&c| !c).count();
        tally.collided += collided
            .iter()
            .zip(&colliding_now)
            .filter(|&(&c, &now)| c && !now)
            .count();
        tally.agent_samples += scored;
        tally.offroad += offroad.iter().filter(|&&c| c).count();
        tally.road_samples += offroad_valid.iter().filter(|&&c| c).count();
        for (r, member) in classes.iter().enumerate() {
            for (c, _) in member.iter().enumerate().filter(|(_, m)| **m) {
                tally.classes[c].offroad += usize::from(offroad[r]);
                tally.classes[c].road_samples += usize::from(offroad_valid[r]);
            }
        }
        // Scene ADE against the log.
        let (mut sum, mut agents) = (0.0f64, 0usize);
        for (r, &i) in rows.iter().enumerate() {
            let st = &scenario.tracks[i].states;
            let (mut d, mut m) = (0.0f64, 0usize);
            for (k, p) in future[r].iter().enumerate() {
                let Some(p) = p else { continue };
                if let Some(g) = st.get(t0 + k + 1).filter(|g| g.valid) {
                    d += ((p[0] - g.x) as f64).hypot((p[1] - g.y) as f64);
                    m += 1;
                }
            }
            if m > 0 {
                sum += d / m as f64;
                agents += 1;
                for (c, _) in classes[r].iter().enumerate().filter(|(_, m)| **m) {
                    tally.classes[c].ade += d / m as f64;
                    tally.classes[c].ade_count += 1;
                }
            }
        }
        scene_ades.push(if agents == 0 {
            0.0
        } else {
            sum / agents as f64
        });
    }
    tally.sade += scene_ades.iter().sum::<f64>() / scene_ades.len().max(1) as f64;
    tally.min_sade += scene_ades.iter().copied().fold(f64::INFINITY, f64::min);
    tally.scenes += 1;
    tally.agents += n;
    tally.samples = futures.len();
}

/// The table as Markdown: method, CR %, OR %, SADE m, minSADE m, samples.
pub fn markdown_table(scores: &[Scores]) -> String {
    let mut out = String::from(
        "| method | CR (%) | OR (%) | SADE (m) | minSADE (m) | samples | scenes | s / scene |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for s in scores {
        out.push_str(&format!(
            "| {} | {:.2} | {:.2} | {:.3} | {:.3} | {} | {} | {:.3} |\n",
            s.method,
            100.0 * s.collision_rate,
            100.0 * s.offroad_rate,
            s.sade,
            s.min_sade,
            s.samples,
            s.scenes,
            s.seconds_per_scene
        ));
    }
    out
}
