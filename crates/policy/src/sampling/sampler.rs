//! Sampling along a mask schedule: from noise under the fully noised mask,
//! each step predicts clean actions and re-noises them to the next mask of
//! the schedule ([`Mdg::sample`], [`Mdg::sample_many`], [`Mdg::sample_with`]),
//! and the joint futures of one scene as trajectories ([`trajectories`],
//! what `MDGPolicy.sample` returns).
//!
//! [`SampleOptions`] also carries:
//! - known rows ([`KnownRows`]): agents whose future is given (a logged
//!   agent in a non-reactive run) stay clean, level 0, at every step, their
//!   actions unchanged: conditional behaviour prediction;
//! - an initial plan ([`InitialPlan`], closed-loop reuse): sampling starts
//!   from the previous plan re-noised at the given levels (low where it
//!   is kept, `K` for the new tail), every mask of the schedule capped by
//!   those levels;
//! - guidance ([`crate::sampling::guidance::Guidance`], a separate argument).

use candle_core::{Device, Tensor};
use mdgsim_env::rng::Rng;
use rayon::prelude::*;

use crate::config::MdgConfig;
use crate::data::scene::SceneTensors;
use crate::error::{Error, Result};
use crate::model::denoiser::DenoiserContext;
use crate::model::masks::Mask;
use crate::model::mdg::{Mdg, Prepared};
use crate::sampling::guidance::{self, Guidance, Rollouts};
use crate::sampling::schedule::{Schedule, ScheduleKind};
use crate::sampling::separation::keep_apart;

/// How to sample: the schedule, one seed per sample, and optionally known
/// rows and an initial plan.
#[derive(Clone, Debug)]
pub struct SampleOptions {
    /// The mask schedule (masks of the model's `N x T_a`).
    pub schedule: Schedule,
    /// One seed per sample.
    pub seeds: Vec<u64>,
    /// Rows whose future actions are given.
    pub known: Option<KnownRows>,
    /// A plan to start from (reuse).
    pub init: Option<InitialPlan>,
}

/// Rows whose future actions are known: they are given clean (level 0) at
/// every denoising step and come back unchanged.
#[derive(Clone, Debug, PartialEq)]
pub struct KnownRows {
    /// Row indices into the batch's `B * N` agent rows, each once.
    pub rows: Vec<usize>,
    /// Their normalised actions, `[rows.len(), T_a, 2]`.
    pub actions: Vec<f32>,
}

/// A plan to start sampling from: every row's normalised actions
/// `[B * N, T_a, 2]` and the level each (row, action step) starts at
/// `[B * N * T_a]` (`K`: fresh noise, the plan's value unused).
#[derive(Clone, Debug, PartialEq)]
pub struct InitialPlan {
    /// `[B * N, T_a, 2]`.
    pub actions: Vec<f32>,
    /// `[B * N * T_a]`, each at most `K`.
    pub levels: Vec<u8>,
}

impl SampleOptions {
    /// `count` samples (1 to [`crate::config::limits::SAMPLES`]) along
    /// `schedule`, their seeds derived from `seed`.
    pub fn new(schedule: Schedule, count: usize, seed: u64) -> Result<Self> {
        let max = crate::config::limits::SAMPLES;
        if count == 0 || count > max {
            return Err(Error::Config(format!(
                "the number of samples must be between 1 and {max}, got {count}"
            )));
        }
        let seeds = (0..count as u64)
            .map(|s| seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ s)
            .collect();
        Ok(Self::with_seeds(schedule, seeds))
    }

    /// One sample per seed of `seeds` along `schedule`, nothing known, no
    /// initial plan.
    pub fn with_seeds(schedule: Schedule, seeds: Vec<u64>) -> Self {
        Self {
            schedule,
            seeds,
            known: None,
            init: None,
        }
    }

    /// Checks the known rows and the initial plan against a batch of
    /// `rows` agent rows of `ta` action steps with `K = levels`.
    fn validate(&self, rows: usize, ta: usize, levels: usize) -> Result<()> {
        if let Some(k) = &self.known {
            if k.actions.len() != k.rows.len() * ta * 2 {
                return Err(Error::Shape {
                    what: "known actions".into(),
                    expected: format!("[{}, {ta}, 2]", k.rows.len()),
                    got: format!("{} values", k.actions.len()),
                });
            }
            for (j, &r) in k.rows.iter().enumerate() {
                if r >= rows || k.rows[..j].contains(&r) {
                    return Err(Error::Config(format!(
                        "known row {r} is out of range 0..{rows} or repeated"
                    )));
                }
            }
            if k.actions.iter().any(|v| !v.is_finite()) {
                return Err(Error::Config("known actions must be finite".into()));
            }
        }
        if let Some(p) = &self.init {
            if p.actions.len() != rows * ta * 2 || p.levels.len() != rows * ta {
                return Err(Error::Shape {
                    what: "initial plan".into(),
                    expected: format!("actions [{rows}, {ta}, 2] and levels [{rows}, {ta}]"),
                    got: format!("{} actions, {} levels", p.actions.len(), p.levels.len()),
                });
            }
            if let Some(l) = p.levels.iter().find(|&&l| l as usize > levels) {
                return Err(Error::Config(format!(
                    "initial plan level {l} exceeds K = {levels}"
                )));
            }
            if p.actions.iter().any(|v| !v.is_finite()) {
                return Err(Error::Config("initial plan actions must be finite".into()));
            }
        }
        Ok(())
    }
}

/// Joint futures of one scene's agent rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectories {
    /// `[S, rows, T, 3]` flattened: x, y (m, scenario frame) and heading
    /// (rad) after each 0.1 s simulator step.
    pub values: Vec<f32>,
    /// Samples `S`.
    pub samples: usize,
    /// Agent rows (the scene's real agents, padding left out).
    pub rows: usize,
    /// Simulator steps `T` (the model's horizon).
    pub steps: usize,
}

/// Samples the real agent rows of one scene: prepares it, samples every
/// seed of `opts` sharing one pass of the encoder (guided by `guidance`
/// when given), rolls the actions out.
pub fn trajectories(
    model: &Mdg,
    scene: &SceneTensors,
    opts: &SampleOptions,
    guidance: Option<&mut Guidance<'_>>,
) -> Result<Trajectories> {
    let rows = scene.agents.iter().flatten().count();
    let p = model.prepare(std::slice::from_ref(scene), &Device::Cpu)?;
    let t = model.config.horizon;
    let mut values = Vec::with_capacity(opts.seeds.len() * rows * t * 3);
    for actions in model.sample_with(&p, opts, guidance)? {
        let states = model.rollout(&p, &actions)?.squeeze(0)?.to_vec3::<f32>()?;
        for row in states.into_iter().take(rows) {
            for s in row {
                values.extend_from_slice(&s[..3]);
            }
        }
    }
    Ok(Trajectories {
        values,
        samples: opts.seeds.len(),
        rows,
        steps: t,
    })
}

/// The order of the agent axis for an agents schedule: the rows of the
/// track ids `want` (each once, each among the scene's rows `ids`), then
/// every other row of the model's `agents` in row order.
pub fn rows_in_order(ids: &[i64], want: &[i64], agents: usize) -> Result<Vec<usize>> {
    let mut order = rows_of(ids, want, "order")?;
    order.extend(
        (0..agents)
            .filter(|r| !order.contains(r))
            .collect::<Vec<_>>(),
    );
    Ok(order)
}

/// The rows of the track ids `targets` among a scene's agent rows `ids`
/// (guidance targets), each once.
pub fn target_rows(ids: &[i64], targets: &[i64]) -> Result<Vec<usize>> {
    rows_of(ids, targets, "guidance")
}

/// The rows of the track ids `want` among `ids`, each once; errors name
/// `what` asked for them.
fn rows_of(ids: &[i64], want: &[i64], what: &str) -> Result<Vec<usize>> {
    let mut rows = Vec::with_capacity(want.len());
    for id in want {
        let row = ids.iter().position(|x| x == id).ok_or_else(|| {
            Error::Config(format!(
                "{what} names track {id}, which is not among the scene's agent rows {ids:?}"
            ))
        })?;
        if rows.contains(&row) {
            return Err(Error::Config(format!("{what} names track {id} twice")));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// A schedule by name for a model of `c`: `"one_step"`, `"time"` or
/// `"agents"` with `steps` denoising steps (agents fixed in row order, or
/// in `order`), or `"custom"` with the user's masks `[L + 1][N * T_a]`.
pub fn named_schedule(
    c: &MdgConfig,
    name: &str,
    steps: usize,
    order: Option<Vec<usize>>,
    masks: Option<Vec<Vec<u8>>>,
) -> Result<Schedule> {
    let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
    match name.parse::<ScheduleKind>()? {
        ScheduleKind::OneStep => Ok(Schedule::one_step(n, ta, k)),
        ScheduleKind::Time => Schedule::along_time(n, ta, k, steps),
        ScheduleKind::Agents => {
            let order = order.unwrap_or_else(|| (0..n).collect());
            Schedule::along_agents(&order, ta, k, steps)
        }
        ScheduleKind::Custom => {
            let masks = masks.ok_or_else(|| {
                Error::Config("schedule \"custom\" needs masks [L + 1, N, T_a]".into())
            })?;
            if masks.iter().any(|m| m.len() != n * ta) {
                return Err(Error::Config(format!(
                    "masks must have shape [L + 1, {n}, {ta}]"
                )));
            }
            Schedule::custom(
                masks
                    .into_iter()
                    .map(|levels| Mask {
                        agents: n,
                        steps: ta,
                        levels,
                    })
                    .collect(),
                k,
            )
        }
    }
}

impl Mdg {
    /// Samples the agents' future actions along `schedule` (masks of
    /// `N x T_a`, the same for every scene of the batch): from noise under
    /// the fully noised mask, each step predicts clean actions and re-noises
    /// them to the next mask. Returns normalised actions `[B, N, T_a, 2]`,
    /// deterministic for `seed`.
    pub fn sample(&self, p: &Prepared, schedule: &Schedule, seed: u64) -> Result<Tensor> {
        let ctx = self.contexts(p)?;
        let opts = SampleOptions::with_seeds(schedule.clone(), vec![seed]);
        self.sample_in(p, &ctx, &opts, seed, None)
    }

    /// One sample per seed of `seeds`, sharing one pass of the encoder:
    /// `[S][B, N, T_a, 2]`, each equal to [`Mdg::sample`] with that seed.
    pub fn sample_many(
        &self,
        p: &Prepared,
        schedule: &Schedule,
        seeds: &[u64],
    ) -> Result<Vec<Tensor>> {
        self.sample_with(
            p,
            &SampleOptions::with_seeds(schedule.clone(), seeds.to_vec()),
            None,
        )
    }

    /// One sample per seed of `opts`, sharing one pass of the encoder, with
    /// its known rows and initial plan, and `guidance` when given:
    /// `[S][B, N, T_a, 2]` normalised actions.
    ///
    /// With guidance, after each denoising step the guided rows' clean
    /// estimate is replaced by `J(x_hat)` and re-noised at signal fraction
    /// `min(a(m_(l-1)), alpha)`, their level input `max(m_(l-1), g)` with
    /// `g` the highest level whose `a(g) >= alpha`; the other rows follow
    /// the schedule, so the steps after the guided rows are fixed generate
    /// the others around them. After the last step the guided rows are
    /// `J` of the last clean estimate, un-noised (the output is clean).
    pub fn sample_with(
        &self,
        p: &Prepared,
        opts: &SampleOptions,
        mut guidance: Option<&mut Guidance<'_>>,
    ) -> Result<Vec<Tensor>> {
        let rows = p.scenes * self.config.agents;
        opts.validate(rows, self.config.action_steps(), self.config.levels)?;
        if let Some(g) = guidance.as_deref() {
            g.validate(rows)?;
        }
        let ctx = self.contexts(p)?;
        opts.seeds
            .iter()
            .map(|&s| self.sample_in(p, &ctx, opts, s, guidance.as_deref_mut()))
            .collect()
    }

    fn sample_in(
        &self,
        p: &Prepared,
        ctx: &[DenoiserContext],
        opts: &SampleOptions,
        seed: u64,
        mut guidance: Option<&mut Guidance<'_>>,
    ) -> Result<Tensor> {
        let c = &self.config;
        let (b, n, ta) = (p.scenes, c.agents, c.action_steps());
        let masks = opts.schedule.masks();
        if masks[0].agents != n || masks[0].steps != ta {
            return Err(Error::Shape {
                what: "schedule masks".into(),
                expected: format!("{n} x {ta}"),
                got: format!("{} x {}", masks[0].agents, masks[0].steps),
            });
        }
        let dev = p.state.device();
        let shape = (b * n, ta, 2);
        let mut rng = Rng::new(seed, 0x004d_4447);
        let mut normal = |len: usize| -> Result<Tensor> {
            // From the seeded generator (candle's randn is not seedable on the CPU).
            let v: Vec<f32> = (0..len).map(|_| rng.normal()).collect();
            Ok(Tensor::from_vec(v, shape, dev)?)
        };
        // The levels of every mask over the batch, capped by the initial
        // plan's, with the known rows clean.
        let mut levels: Vec<Vec<u8>> = masks
            .iter()
            .map(|m| (0..b).flat_map(|_| m.levels.iter().copied()).collect())
            .collect();
        for lv in &mut levels {
            if let Some(init) = &opts.init {
                for (l, &cap) in lv.iter_mut().zip(&init.levels) {
                    *l = (*l).min(cap);
                }
            }
            if let Some(known) = &opts.known {
                for &r in &known.rows {
                    lv[r * ta..(r + 1) * ta].fill(0);
                }
            }
        }
        let k_max = c.levels as u8;
        let mut z = normal(b * n * ta * 2)?;
        if let Some(init) = &opts.init {
            // Kept steps re-noised at their level, the new tail fresh noise.
            let alphas: Vec<f32> = init
                .levels
                .iter()
                .map(|&l| {
                    if l >= k_max {
                        0.0
                    } else {
                        self.noise.alpha(l as usize)
                    }
                })
                .collect();
            let plan = Tensor::from_vec(init.actions.clone(), shape, dev)?;
            z = self.noise.corrupt_alphas(&plan, &alphas, &z)?;
        }
        if let Some(known) = &opts.known {
            z = put_rows(&z, &known.rows, &known.actions, ta)?;
        }
        let g_level = guidance
            .as_deref()
            .map(|g| self.noise.level_at_least(g.alpha) as u8);
        let guided_rows: Vec<usize> = guidance.as_deref().map_or(Vec::new(), |g| g.rows.clone());
        let held = |lv: &[u8]| match g_level {
            Some(g) => guidance::held_levels(lv, &guided_rows, ta, g),
            None => lv.to_vec(),
        };
        let steps = levels.len() - 1;
        for k in 0..steps {
            let input = if k == 0 {
                levels[0].clone()
            } else {
                held(&levels[k])
            };
            let mut x_hat = self.denoise(&z, &input, ctx)?;
            if let Some(known) = &opts.known {
                x_hat = put_rows(&x_hat, &known.rows, &known.actions, ta)?;
            }
            let eps = normal(b * n * ta * 2)?;
            let next = &levels[k + 1];
            let mut alphas: Vec<f32> = next.iter().map(|&l| self.noise.alpha(l as usize)).collect();
            if let Some(g) = guidance.as_deref_mut() {
                x_hat = self.impose(p, &x_hat, g)?;
                for &r in &g.rows {
                    for a in &mut alphas[r * ta..(r + 1) * ta] {
                        // The last step hands J(x_hat) over un-noised.
                        *a = if k + 1 == steps { 1.0 } else { a.min(g.alpha) };
                    }
                }
            }
            z = self.noise.corrupt_alphas(&x_hat, &alphas, &eps)?;
        }
        Ok(z.reshape((b, n, ta, 2))?)
    }

    /// The denoiser's clean estimate of `z` `[B * N, T_a, 2]` (normalised
    /// actions) under `levels` `[B * N * T_a]`: one denoising step. `ctx`
    /// covers the `B` scenes in order, each context one or more scenes
    /// ([`Mdg::context`] of the batch or [`Mdg::contexts`], one per scene);
    /// the contexts' rows are denoised on rayon's threads, each with the
    /// values it would have in one batch.
    pub fn denoise(&self, z: &Tensor, levels: &[u8], ctx: &[DenoiserContext]) -> Result<Tensor> {
        let (n, ta) = (self.config.agents, self.config.action_steps());
        let mut parts = Vec::with_capacity(ctx.len());
        let mut row = 0;
        for c in ctx {
            let b = c.scenes()?;
            parts.push((c, row, b));
            row += b * n;
        }
        let (rows, ..) = z.dims3()?;
        if rows != row || levels.len() != rows * ta {
            return Err(Error::Shape {
                what: "denoiser input".into(),
                expected: format!("{row} rows of {ta} steps (the contexts' scenes)"),
                got: format!("{rows} rows, {} levels", levels.len()),
            });
        }
        let out: Vec<Tensor> = parts
            .into_par_iter()
            .map(|(c, row, b)| -> Result<Tensor> {
                let lv = Tensor::from_vec(
                    levels[row * ta..(row + b * n) * ta]
                        .iter()
                        .map(|&l| u32::from(l))
                        .collect::<Vec<_>>(),
                    (b, n, ta),
                    z.device(),
                )?;
                let zi = z.narrow(0, row, b * n)?.reshape((b, n, ta, 2))?;
                Ok(self
                    .denoiser
                    .forward(&zi, &lv, c)?
                    .reshape((b * n, ta, 2))?)
            })
            .collect::<Result<_>>()?;
        Ok(Tensor::cat(&out, 0)?)
    }

    /// `x_hat` `[B * N, T_a, 2]` with the guided rows replaced by `J` of
    /// them: rolled out from their start states, moved by the objective,
    /// tracked back into actions.
    fn impose(&self, p: &Prepared, x_hat: &Tensor, g: &mut Guidance<'_>) -> Result<Tensor> {
        let c = &self.config;
        let ta = c.action_steps();
        let values = x_hat.flatten_all()?.to_vec1::<f32>()?;
        let starts: Vec<[f32; 4]> = p
            .state
            .to_vec2::<f32>()?
            .into_iter()
            .map(|s| [s[0], s[1], s[2], s[3]])
            .collect();
        let lengths = p.lengths.to_vec1::<f32>()?;
        let model = c.actions.dynamics();
        let roll = |r: usize| {
            let phys: Vec<[f32; 2]> = values[r * ta * 2..(r + 1) * ta * 2]
                .chunks(2)
                .map(|a| c.physical_action([a[0], a[1]]))
                .collect();
            guidance::rollout(&model, starts[r], lengths[r], &phys, c.chunk)
        };
        let all: Vec<Vec<[f32; 4]>> = (0..p.present.len())
            .into_par_iter()
            .map(|r| if p.present[r] { roll(r) } else { Vec::new() })
            .collect();
        let mut states: Vec<Vec<[f32; 4]>> = g.rows.iter().map(|&r| all[r].clone()).collect();
        let rollouts = Rollouts {
            all: &all,
            starts: &starts,
            lengths: &lengths,
            widths: &p.widths,
            rows_per_scene: c.agents,
        };
        g.objective.apply(&g.rows, &mut states, &rollouts)?;
        if g.keep_apart {
            keep_apart(&g.rows, &mut states, &rollouts);
        }
        if states
            .iter()
            .any(|s| s.len() != ta * c.chunk || s.iter().flatten().any(|v| !v.is_finite()))
        {
            return Err(Error::Config(format!(
                "the guidance objective must leave {} finite states per target",
                ta * c.chunk
            )));
        }
        let moved: Vec<f32> = g
            .rows
            .par_iter()
            .zip(&states)
            .flat_map_iter(|(&r, s)| {
                guidance::actions_tracking(&model, starts[r], lengths[r], s, c.chunk)
                    .into_iter()
                    .flat_map(|a| c.normalised_action(a))
            })
            .collect();
        put_rows(x_hat, &g.rows, &moved, ta)
    }
}

/// `t` `[rows, T_a, 2]` with rows `rows` replaced by `values` `[rows.len(), T_a, 2]`.
fn put_rows(t: &Tensor, rows: &[usize], values: &[f32], ta: usize) -> Result<Tensor> {
    let mut all = t.flatten_all()?.to_vec1::<f32>()?;
    for (k, &r) in rows.iter().enumerate() {
        all[r * ta * 2..(r + 1) * ta * 2].copy_from_slice(&values[k * ta * 2..(k + 1) * ta * 2]);
    }
    Ok(Tensor::from_vec(all, t.dims(), t.device())?)
}
