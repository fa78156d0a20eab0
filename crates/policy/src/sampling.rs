//! Sampling along a mask schedule: from noise under the fully noised mask,
//! each step predicts clean actions and re-noises them to the next mask of
//! the schedule ([`Mdg::sample`], [`Mdg::sample_many`]), and the joint
//! futures of one scene as trajectories ([`trajectories`], what
//! `MDGPolicy.sample` returns).

use candle_core::{Device, Tensor};
use mdgsim_env::builtin::rng::Rng;

use crate::config::MdgConfig;
use crate::denoiser::DenoiserContext;
use crate::error::{Error, Result};
use crate::masks::Mask;
use crate::model::{Mdg, Prepared};
use crate::scene::SceneTensors;
use crate::schedule::Schedule;

/// How to sample one scene: the schedule and one seed per sample.
#[derive(Clone, Debug)]
pub struct SampleOptions {
    /// The mask schedule (masks of the model's `N x T_a`).
    pub schedule: Schedule,
    /// One seed per sample.
    pub seeds: Vec<u64>,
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
        Ok(Self { schedule, seeds })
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
/// seed of `opts` sharing one pass of the encoder, rolls the actions out.
pub fn trajectories(
    model: &Mdg,
    scene: &SceneTensors,
    opts: &SampleOptions,
) -> Result<Trajectories> {
    let rows = scene.agents.iter().flatten().count();
    let p = model.prepare(std::slice::from_ref(scene), &Device::Cpu)?;
    let t = model.config.horizon;
    let mut values = Vec::with_capacity(opts.seeds.len() * rows * t * 3);
    for actions in model.sample_many(&p, &opts.schedule, &opts.seeds)? {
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
    let mut order = Vec::with_capacity(agents);
    for id in want {
        let row = ids.iter().position(|x| x == id).ok_or_else(|| {
            Error::Config(format!(
                "order names track {id}, which is not among the scene's agent rows {ids:?}"
            ))
        })?;
        if order.contains(&row) {
            return Err(Error::Config(format!("order names track {id} twice")));
        }
        order.push(row);
    }
    order.extend(
        (0..agents)
            .filter(|r| !order.contains(r))
            .collect::<Vec<_>>(),
    );
    Ok(order)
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
    match name {
        "one_step" => Ok(Schedule::one_step(n, ta, k)),
        "time" => Schedule::along_time(n, ta, k, steps),
        "agents" => {
            let order = order.unwrap_or_else(|| (0..n).collect());
            Schedule::along_agents(&order, ta, k, steps)
        }
        "custom" => {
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
        other => Err(Error::Config(format!(
            "unknown schedule {other:?}: expected \"one_step\", \"time\", \"agents\" or \"custom\""
        ))),
    }
}

impl Mdg {
    /// Samples the agents' future actions along `schedule` (masks of
    /// `N x T_a`, the same for every scene of the batch): from noise under
    /// the fully noised mask, each step predicts clean actions and re-noises
    /// them to the next mask. Returns normalised actions `[B, N, T_a, 2]`,
    /// deterministic for `seed`.
    pub fn sample(&self, p: &Prepared, schedule: &Schedule, seed: u64) -> Result<Tensor> {
        let ctx = self.context(p)?;
        self.sample_in(p, &ctx, schedule, seed)
    }

    /// One sample per seed of `seeds`, sharing one pass of the encoder:
    /// `[S][B, N, T_a, 2]`, each equal to [`Mdg::sample`] with that seed.
    pub fn sample_many(
        &self,
        p: &Prepared,
        schedule: &Schedule,
        seeds: &[u64],
    ) -> Result<Vec<Tensor>> {
        let ctx = self.context(p)?;
        seeds
            .iter()
            .map(|&s| self.sample_in(p, &ctx, schedule, s))
            .collect()
    }

    fn sample_in(
        &self,
        p: &Prepared,
        ctx: &DenoiserContext,
        schedule: &Schedule,
        seed: u64,
    ) -> Result<Tensor> {
        let c = &self.config;
        let (b, n, ta) = (p.scenes, c.agents, c.action_steps());
        let masks = schedule.masks();
        if masks[0].agents != n || masks[0].steps != ta {
            return Err(Error::Shape {
                what: "schedule masks".into(),
                expected: format!("{n} x {ta}"),
                got: format!("{} x {}", masks[0].agents, masks[0].steps),
            });
        }
        let dev = p.state.device();
        let mut rng = Rng::new(seed, 0x004d_4447);
        let mut normal = |len: usize| -> Result<Tensor> {
            // Box-Muller from the seeded generator (candle's randn is not seedable on the CPU).
            let v: Vec<f32> = (0..len)
                .map(|_| {
                    let (u, w) = (rng.unit().max(1e-7), rng.unit());
                    (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * w).cos()
                })
                .collect();
            Ok(Tensor::from_vec(v, (b * n, ta, 2), dev)?)
        };
        let levels_of = |k: usize| -> Vec<u8> {
            (0..b)
                .flat_map(|_| masks[k].levels.iter().copied())
                .collect()
        };
        let mut z = normal(b * n * ta * 2)?;
        for k in 0..masks.len() - 1 {
            let lv = Tensor::from_vec(
                levels_of(k).into_iter().map(u32::from).collect::<Vec<_>>(),
                (b, n, ta),
                dev,
            )?;
            let x_hat = self
                .denoiser
                .forward(&z.reshape((b, n, ta, 2))?, &lv, ctx)?;
            let x_hat = x_hat.reshape((b * n, ta, 2))?;
            let eps = normal(b * n * ta * 2)?;
            z = self.noise.renoise(&x_hat, &levels_of(k + 1), &eps)?;
        }
        Ok(z.reshape((b, n, ta, 2))?)
    }
}
