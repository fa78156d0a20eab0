//! Controllable-generation evaluation (the paper's Table 5): the target
//! agents get their logged positions at the end of the horizon as goals;
//! every other agent row is generated. Per method and seed:
//!
//! - **CR**: as in open loop ([`crate::eval`]), over every agent row;
//! - **GR** (goal reached): the share of targets whose final predicted
//!   position is within [`GOAL_RADIUS_M`] of the goal (the paper's 1 m);
//! - **SADE**: scene ADE against the log over every agent row.
//!
//! Targets: the scenario's objects of interest among the agent rows,
//! else (files) its tracks to predict, else (built-ins) up to
//! [`MAX_TARGETS`] vehicles nearest the SDC; only agents logged at the end
//! of the horizon. Methods: MDG unguided (1-step and along agents),
//! guided along agents with `L` steps (targets first in the order), the
//! auxiliary predictor's mode nearest each goal (the other rows on their
//! most likely mode; our analogue of the paper's "MTR (goal)"), and
//! constant velocity. Each scores the mean and spread over the seeds, and
//! the wall time per scene.

use candle_core::{D, Device, Tensor};

use super::scoring::{Future, Tally, constant_velocity, mdg_future, score};
use crate::data::sources::{SceneSource, scene_of};
use crate::error::{Error, Result};
use crate::model::mdg::Mdg;
use crate::sampling::guidance::{GoalReaching, Guidance};
use crate::sampling::sampler::SampleOptions;
use crate::sampling::schedule::Schedule;

/// Distance to the goal within which it counts as reached (m).
pub const GOAL_RADIUS_M: f64 = 1.0;
/// Most targets of a built-in scene.
pub const MAX_TARGETS: usize = 8;

/// What generates the scene.
#[derive(Clone, Debug, PartialEq)]
pub enum GuidanceMethod {
    /// MDG along agents (`steps = 1`: one-step), guided or not.
    Mdg {
        /// Denoising steps.
        steps: usize,
        /// Goal guidance on the targets.
        guided: bool,
        /// Guidance also keeps the targets' boxes apart from their
        /// neighbours' ([`crate::sampling::separation`]).
        keep_apart: bool,
    },
    /// The auxiliary predictor's mode nearest each target's goal.
    PredictorGoal,
    /// Constant velocity for every agent.
    ConstantVelocity,
}

impl GuidanceMethod {
    /// The method's name in tables.
    pub fn name(&self) -> String {
        match self {
            Self::Mdg {
                steps,
                guided,
                keep_apart,
            } => format!(
                "MDG {} {steps}-step",
                match (guided, keep_apart) {
                    (false, _) => "unguided",
                    (true, false) => "guide",
                    (true, true) => "guide + apart",
                }
            ),
            Self::PredictorGoal => "predictor (goal)".into(),
            Self::ConstantVelocity => "constant velocity".into(),
        }
    }

    fn steps(&self) -> usize {
        match self {
            Self::Mdg { steps, .. } => *steps,
            _ => 1,
        }
    }
}

/// The table's methods for guided step counts `steps` (e.g. 1, 5, 10):
/// MDG unguided one-step and with each `L > 1` (the runtime baseline),
/// MDG guided with each `L` (goal only, then goal and boxes kept apart),
/// the predictor's goal mode, constant velocity.
pub fn methods_for(steps: &[usize]) -> Vec<GuidanceMethod> {
    let mdg = |steps, guided, keep_apart| GuidanceMethod::Mdg {
        steps,
        guided,
        keep_apart,
    };
    let mut out = vec![mdg(1, false, false)];
    out.extend(
        steps
            .iter()
            .filter(|&&l| l > 1)
            .map(|&l| mdg(l, false, false)),
    );
    out.extend(steps.iter().map(|&l| mdg(l, true, false)));
    out.extend(steps.iter().map(|&l| mdg(l, true, true)));
    out.extend([
        GuidanceMethod::PredictorGoal,
        GuidanceMethod::ConstantVelocity,
    ]);
    out
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GuidanceRow {
    /// Method name.
    pub method: String,
    /// Denoising steps.
    pub steps: usize,
    /// Whether goal guidance was on.
    pub guided: bool,
    /// Whether guidance also kept the targets' boxes apart.
    pub keep_apart: bool,
    /// Collision rate (0..1), mean over seeds.
    pub collision_rate: f64,
    /// Its standard deviation over seeds.
    pub collision_rate_std: f64,
    /// Goal-reach rate (0..1), mean over seeds.
    pub goal_reach_rate: f64,
    /// Its standard deviation over seeds.
    pub goal_reach_rate_std: f64,
    /// Scene ADE (m), mean over seeds.
    pub sade: f64,
    /// Its standard deviation over seeds.
    pub sade_std: f64,
    /// Mean wall time of one scene's sample (ms).
    pub ms_per_scene: f64,
    /// Scenes scored.
    pub scenes: usize,
    /// Targets over those scenes.
    pub targets: usize,
}

/// Settings of [`guidance_table`].
#[derive(Clone, Debug)]
pub struct GuidanceOptions {
    /// Scenes to score (from scene index `first`).
    pub scenes: usize,
    /// First scene index of the source.
    pub first: u64,
    /// Seeds per scene (the spread is over them).
    pub seeds: usize,
    /// Seed of the samples.
    pub seed: u64,
    /// Guidance alpha.
    pub alpha: f32,
    /// Whether the source is built-in (targets: nearest vehicles).
    pub builtin: bool,
}

impl Default for GuidanceOptions {
    fn default() -> Self {
        Self {
            scenes: 100,
            first: 0,
            seeds: 3,
            seed: 0,
            alpha: 0.8,
            builtin: true,
        }
    }
}

#[derive(Default)]
struct Counts {
    tally: Tally,
    reached: usize,
    targets: usize,
}

/// Scores `methods` on `opts.scenes` scenes of `source`; `progress(done)`
/// after each scene, `false` stops early.
pub fn guidance_table(
    model: &Mdg,
    methods: &[GuidanceMethod],
    source: &mut SceneSource,
    opts: &GuidanceOptions,
    mut progress: impl FnMut(usize) -> bool,
) -> Result<Vec<GuidanceRow>> {
    if opts.scenes == 0 || opts.seeds == 0 {
        return Err(Error::Config("scenes and seeds must be positive".into()));
    }
    let c = &model.config;
    let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
    let mut counts: Vec<Vec<Counts>> = methods
        .iter()
        .map(|_| (0..opts.seeds).map(|_| Counts::default()).collect())
        .collect();
    let mut seconds = vec![0.0f64; methods.len()];
    let mut scored = 0usize;
    for s in 0..opts.scenes {
        let scenario = source.scenario(opts.first + s as u64)?;
        let (sim, tensors) = scene_of(scenario.clone(), c)?;
        let rows: Vec<usize> = tensors.agents.iter().flatten().copied().collect();
        let t0 = sim.t();
        let t_end = t0 + c.horizon;
        let logged_at_end = |i: usize| {
            scenario.tracks[i]
                .states
                .get(t_end)
                .is_some_and(|st| st.valid)
        };
        let pick = |ids: Vec<usize>| -> Vec<usize> {
            ids.into_iter()
                .filter_map(|i| rows.iter().position(|&r| r == i))
                .filter(|&r| logged_at_end(rows[r]))
                .collect()
        };
        let ooi: Vec<usize> = scenario
            .objects_of_interest
            .iter()
            .filter_map(|&id| scenario.track_index(id))
            .collect();
        let mut targets = pick(ooi);
        if targets.is_empty() && !opts.builtin {
            targets = pick(
                scenario
                    .tracks_to_predict
                    .iter()
                    .map(|p| p.track_index)
                    .collect(),
            );
        }
        if targets.is_empty() {
            targets = (0..rows.len())
                .filter(|&r| {
                    scenario.tracks[rows[r]].object_type
                        == mdgsim_env::scenario::ObjectType::Vehicle
                        && logged_at_end(rows[r])
                })
                .take(MAX_TARGETS)
                .collect();
        }
        if targets.is_empty() {
            continue;
        }
        let goals: Vec<[f32; 2]> = targets
            .iter()
            .map(|&r| {
                let st = scenario.tracks[rows[r]].states[t_end];
                [st.x, st.y]
            })
            .collect();
        let p = model.prepare(std::slice::from_ref(&tensors), &Device::Cpu)?;
        let mut order = targets.clone();
        order.extend((0..n).filter(|r| !targets.contains(r)));
        scored += 1;
        for (mi, m) in methods.iter().enumerate() {
            for (seed_k, cnt) in counts[mi].iter_mut().enumerate() {
                let seed = opts.seed ^ ((opts.first + s as u64) << 20) ^ seed_k as u64;
                let start = std::time::Instant::now();
                let future: Future = match m {
                    GuidanceMethod::Mdg {
                        steps,
                        guided,
                        keep_apart,
                    } => {
                        let schedule = if *steps == 1 {
                            Schedule::one_step(n, ta, k)
                        } else {
                            Schedule::along_agents(&order, ta, k, *steps)?
                        };
                        let opts_s = SampleOptions::new(schedule, 1, seed)?;
                        let mut objective = GoalReaching {
                            goals: goals.clone(),
                        };
                        let mut g = Guidance {
                            rows: targets.clone(),
                            alpha: opts.alpha,
                            objective: &mut objective,
                            keep_apart: *keep_apart,
                        };
                        let actions = model
                            .sample_with(&p, &opts_s, guided.then_some(&mut g))?
                            .remove(0);
                        mdg_future(model, &p, &actions, rows.len())?
                    }
                    GuidanceMethod::PredictorGoal => predictor_future(
                        model,
                        &p,
                        &tensors.agent_state,
                        rows.len(),
                        &targets,
                        &goals,
                    )?,
                    GuidanceMethod::ConstantVelocity => constant_velocity(&sim, &rows, c.horizon),
                };
                seconds[mi] += start.elapsed().as_secs_f64();
                score(
                    &scenario,
                    &sim,
                    &rows,
                    std::slice::from_ref(&future),
                    t0,
                    &mut cnt.tally,
                );
                for (&r, goal) in targets.iter().zip(&goals) {
                    if let Some(Some(q)) = future[r].last() {
                        let d = f64::from(q[0] - goal[0]).hypot(f64::from(q[1] - goal[1]));
                        cnt.reached += usize::from(d <= GOAL_RADIUS_M);
                    }
                    cnt.targets += 1;
                }
            }
        }
        if !progress(s + 1) {
            break;
        }
    }
    Ok(methods
        .iter()
        .zip(&counts)
        .zip(&seconds)
        .map(|((m, per_seed), &secs)| {
            let stat = |f: &dyn Fn(&Counts) -> f64| -> (f64, f64) {
                let v: Vec<f64> = per_seed.iter().map(f).collect();
                let mean = v.iter().sum::<f64>() / v.len() as f64;
                let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
                (mean, var.sqrt())
            };
            let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
            let cr = stat(&|c| ratio(c.tally.collided, c.tally.agent_samples));
            let gr = stat(&|c| ratio(c.reached, c.targets));
            let sade = stat(&|c| c.tally.sade / c.tally.scenes.max(1) as f64);
            GuidanceRow {
                method: m.name(),
                steps: m.steps(),
                guided: matches!(m, GuidanceMethod::Mdg { guided: true, .. }),
                keep_apart: matches!(
                    m,
                    GuidanceMethod::Mdg {
                        guided: true,
                        keep_apart: true,
                        ..
                    }
                ),
                collision_rate: cr.0,
                collision_rate_std: cr.1,
                goal_reach_rate: gr.0,
                goal_reach_rate_std: gr.1,
                sade: sade.0,
                sade_std: sade.1,
                ms_per_scene: 1e3 * secs / (scored.max(1) * opts.seeds) as f64,
                scenes: scored,
                targets: per_seed.first().map_or(0, |c| c.targets),
            }
        })
        .collect())
}

/// The predictor's modes as poses at every simulator step (linear between
/// action steps, from the current state): each target on its mode ending
/// nearest its goal, every other row on its most likely mode.
fn predictor_future(
    model: &Mdg,
    p: &crate::model::mdg::Prepared,
    state: &[[f32; 4]],
    rows: usize,
    targets: &[usize],
    goals: &[[f32; 2]],
) -> Result<Future> {
    let c = &model.config;
    let (ta, chunk) = (c.action_steps(), c.chunk);
    let (traj, logits): (Tensor, Tensor) = model.predict(p)?;
    let best = logits.argmax(D::Minus1)?.to_vec1::<u32>()?;
    let traj = traj.to_dtype(candle_core::DType::F32)?;
    let mut out = Vec::with_capacity(rows);
    for r in 0..rows {
        let modes = traj.get(r)?.to_vec3::<f32>()?; // [M][T_a][3], start frame
        let [x0, y0, h0, _] = state[r];
        let (sin, cos) = h0.sin_cos();
        let world = |q: &[f32]| -> [f32; 3] {
            [
                x0 + q[0] * cos - q[1] * sin,
                y0 + q[0] * sin + q[1] * cos,
                h0 + q[2],
            ]
        };
        let mode = match targets.iter().position(|&t| t == r) {
            Some(k) => (0..modes.len())
                .min_by(|&a, &b| {
                    let d = |m: usize| {
                        let e = world(&modes[m][ta - 1]);
                        (e[0] - goals[k][0]).hypot(e[1] - goals[k][1])
                    };
                    d(a).total_cmp(&d(b))
                })
                .unwrap_or(0),
            None => best[r] as usize,
        };
        let pts: Vec<[f32; 3]> = modes[mode].iter().map(|q| world(q)).collect();
        let mut poses = Vec::with_capacity(ta * chunk);
        let mut prev = [x0, y0, h0];
        for q in &pts {
            for s in 1..=chunk {
                let w = s as f32 / chunk as f32;
                poses.push(Some([
                    prev[0] + w * (q[0] - prev[0]),
                    prev[1] + w * (q[1] - prev[1]),
                    prev[2] + w * (q[2] - prev[2]),
                ]));
            }
            prev = *q;
        }
        out.push(poses);
    }
    Ok(out)
}
