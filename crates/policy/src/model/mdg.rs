//! The whole model: encoder, denoiser and the auxiliary multi-modal
//! predictor, and the training loss (sampling along a mask schedule is
//! [`crate::sampling`]).
//!
//! Loss: `L = L_d + lambda L_p`. `L_d` is the mean over valid (agent, step)
//! of `|s_hat - s|^2`, the states of the denoised and the target actions
//! rolled out by the unicycle layer. `L_p`: the predictor (an MLP on the
//! encoder's agent tokens) proposes `M` future trajectories `[N, M, T_a, 3]`
//! (x, y, heading in the agent's start frame at the action steps) with mode
//! logits; smooth-L1 on the mode closest to the target, plus cross-entropy
//! on that mode's logit.

use candle_core::{D, DType, Device, Tensor};
use candle_nn::VarBuilder;

use crate::config::MdgConfig;
use crate::data::scene::SceneTensors;
use crate::error::{Error, Result};
use crate::model::denoiser::{Denoiser, DenoiserContext};
use crate::model::encoder::{SceneBatch, SceneEncoder};
use crate::model::layers::Mlp;
use crate::model::noise::NoiseSchedule;

/// MDG: encoder, denoiser, predictor.
#[derive(Clone, Debug)]
pub struct Mdg {
    /// The settings.
    pub config: MdgConfig,
    encoder: SceneEncoder,
    pub(crate) denoiser: Denoiser,
    predictor: Mlp,
    pub(crate) noise: NoiseSchedule,
}

/// The tensors of one scene batch that every forward pass needs.
#[derive(Clone, Debug)]
pub struct Prepared {
    batch: SceneBatch,
    /// `[B * N, 4]`.
    pub(crate) state: Tensor,
    /// Box lengths `[B * N]` (m).
    pub(crate) lengths: Tensor,
    /// Box widths `[B * N]` (m).
    pub(crate) widths: Vec<f32>,
    /// Normalised target actions `[B * N, T_a, 2]`.
    target: Tensor,
    /// `[B * N, T_a, 1]` 0 / 1.
    valid: Tensor,
    pub(crate) scenes: usize,
    /// `[B * N]`: the row holds an agent (not padding).
    pub(crate) present: Vec<bool>,
}

/// What the loss sums are divided by: the counts of valid (agent, step)
/// pairs and of valid agents of a batch, at least 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalisers {
    /// Valid (agent, action step) pairs.
    pub steps: f64,
    /// Agents with at least one valid step.
    pub agents: f64,
}

impl Normalisers {
    /// The counts of two batches together.
    pub fn plus(self, other: Self) -> Self {
        Self {
            steps: self.steps + other.steps,
            agents: self.agents + other.agents,
        }
    }
}

/// The two losses of one batch.
#[derive(Clone, Debug)]
pub struct Losses {
    /// `L_d + lambda L_p` (backpropagate this).
    pub total: Tensor,
    /// `L_d`.
    pub denoise: f32,
    /// `L_p`.
    pub predict: f32,
}

impl Prepared {
    /// Scenes in the batch.
    pub fn scenes(&self) -> usize {
        self.scenes
    }

    /// The raw counts of this batch (valid (agent, step) pairs, valid
    /// agents), unclamped, to add over shards.
    pub fn counts(&self) -> Result<Normalisers> {
        let steps = self.valid.sum_all()?.to_scalar::<f32>()? as f64;
        let agents = self
            .valid
            .sum(1)?
            .squeeze(1)?
            .gt(0.0)?
            .to_dtype(DType::F32)?
            .sum_all()?
            .to_scalar::<f32>()? as f64;
        Ok(Normalisers { steps, agents })
    }

    /// [`Prepared::counts`] clamped to at least 1 (what the loss divides by).
    pub fn normalisers(&self) -> Result<Normalisers> {
        Ok(Normalisers::clamped(self.counts()?))
    }
}

impl Normalisers {
    /// Each count at least 1.
    pub fn clamped(self) -> Self {
        Self {
            steps: self.steps.max(1.0),
            agents: self.agents.max(1.0),
        }
    }
}

impl Mdg {
    /// A model of `config`'s sizes with variables from `vb`.
    pub fn new(config: &MdgConfig, vb: VarBuilder) -> Result<Self> {
        config.validate()?;
        let (d, m, ta) = (config.dim, config.modes, config.action_steps());
        Ok(Self {
            config: config.clone(),
            encoder: SceneEncoder::new(config, vb.pp("encoder"))?,
            denoiser: Denoiser::new(config, vb.pp("denoiser"))?,
            predictor: Mlp::new(d, 2 * d, m * (ta * 3 + 1), vb.pp("predictor"))?,
            noise: NoiseSchedule::new(config.levels)?,
        })
    }

    /// The memo of relation encodings the encoder fills when the weights
    /// are constant (a model loaded for inference); see
    /// [`crate::model::relation_memo`].
    pub fn relation_memo(&self) -> &crate::model::relation_memo::RelationMemo {
        self.encoder.relation_memo()
    }

    /// Dropout on (masks seeded by `(seed, step)`) or, with `None`, off
    /// (the default: sampling and evaluation never drop).
    pub fn set_training(&self, seeded: Option<(u64, u64)>) {
        match seeded {
            Some((seed, step)) => {
                self.encoder
                    .dropout
                    .begin(seed, 0x656e_6300_0000_0000 ^ step);
                self.denoiser
                    .dropout
                    .begin(seed, 0x6465_6e00_0000_0000 ^ step);
            }
            None => {
                self.encoder.dropout.end();
                self.denoiser.dropout.end();
            }
        }
    }

    /// Tensors of `scenes` for [`Mdg::loss`] and [`Mdg::sample`].
    pub fn prepare(&self, scenes: &[SceneTensors], dev: &Device) -> Result<Prepared> {
        let c = &self.config;
        let (b, n, ta) = (scenes.len(), c.agents, c.action_steps());
        if scenes
            .iter()
            .any(|s| s.agents.len() != n || s.target_actions.len() != n * ta * 2)
        {
            return Err(Error::Shape {
                what: "scene tensors".into(),
                expected: format!("{n} agents and {ta} action steps (this config)"),
                got: "scenes built for another config".into(),
            });
        }
        let state: Vec<f32> = scenes
            .iter()
            .flat_map(|s| s.agent_state.iter().flatten().copied())
            .collect();
        let target: Vec<f32> = scenes
            .iter()
            .flat_map(|s| s.target_actions.iter().copied())
            .collect();
        let lengths: Vec<f32> = scenes
            .iter()
            .flat_map(|s| s.agent_length.iter().copied())
            .collect();
        let valid: Vec<f32> = scenes
            .iter()
            .flat_map(|s| s.target_valid.iter().map(|&v| v as u8 as f32))
            .collect();
        Ok(Prepared {
            batch: SceneBatch::new(scenes, c, dev)?,
            state: Tensor::from_vec(state, (b * n, 4), dev)?,
            lengths: Tensor::from_vec(lengths, b * n, dev)?,
            widths: scenes
                .iter()
                .flat_map(|s| s.agent_width.iter().copied())
                .collect(),
            target: Tensor::from_vec(target, (b * n, ta, 2), dev)?,
            valid: Tensor::from_vec(valid, (b * n, ta, 1), dev)?,
            scenes: b,
            present: scenes
                .iter()
                .flat_map(|s| s.agents.iter().map(Option::is_some))
                .collect(),
        })
    }

    /// Splits a batch of prepared scenes into consecutive shards of
    /// `sizes` scenes each (summing to the batch).
    pub fn prepare_shards(
        &self,
        scenes: &[SceneTensors],
        sizes: &[usize],
        dev: &Device,
    ) -> Result<Vec<Prepared>> {
        let mut start = 0;
        sizes
            .iter()
            .map(|&k| {
                let p = self.prepare(&scenes[start..start + k], dev);
                start += k;
                p
            })
            .collect()
    }

    /// The encoder's pass over a prepared batch: what every denoising
    /// step of a sample reads (agent and map tokens, relations, masks).
    pub fn context(&self, p: &Prepared) -> Result<DenoiserContext> {
        self.encode(&p.batch, &p.state, &p.lengths)
    }

    /// The encoder's pass over `batch`, whose agents have states `state`
    /// `[B * N, 4]` and box lengths `lengths` `[B * N]`.
    fn encode(
        &self,
        batch: &SceneBatch,
        state: &Tensor,
        lengths: &Tensor,
    ) -> Result<DenoiserContext> {
        let (tokens, rel) = self.encoder.forward(batch)?;
        DenoiserContext::new(&tokens, &rel, &batch.attend, state, lengths, &self.config)
    }

    /// [`Mdg::context`] of each scene of `p` on its own, the scenes spread
    /// over rayon's threads: `[B]` contexts of one scene each, what
    /// sampling reads. Every value equals the batch's own (a scene's
    /// products, norms and softmaxes do not depend on the other scenes).
    pub fn contexts(&self, p: &Prepared) -> Result<Vec<DenoiserContext>> {
        use rayon::prelude::*;
        let n = self.config.agents;
        (0..p.scenes)
            .into_par_iter()
            .map(|i| {
                self.encode(
                    &p.batch.scene(i)?,
                    &p.state.narrow(0, i * n, n)?,
                    &p.lengths.narrow(0, i * n, n)?,
                )
            })
            .collect()
    }

    /// The training loss of a prepared batch under noise levels `levels`
    /// (`[B * N * T_a]`, e.g. from [`crate::training_masks`]) and noise `eps`
    /// `[B * N, T_a, 2]`.
    pub fn loss(&self, p: &Prepared, levels: &[u8], eps: &Tensor) -> Result<Losses> {
        self.loss_normalised(p, levels, eps, p.normalisers()?)
    }

    /// [`Mdg::loss`] with the sums divided by `norm` (valid (agent, step)
    /// pairs and valid agents) instead of this batch's own counts: the loss
    /// of one shard of a larger batch, so that the shards' losses add up
    /// to the whole batch's.
    pub fn loss_normalised(
        &self,
        p: &Prepared,
        levels: &[u8],
        eps: &Tensor,
        norm: Normalisers,
    ) -> Result<Losses> {
        let c = &self.config;
        let (b, n, ta, m) = (p.scenes, c.agents, c.action_steps(), c.modes);
        let dev = p.state.device();
        let ctx = self.context(p)?;
        let z = self.noise.corrupt(&p.target, levels, eps)?;
        let lv = Tensor::from_vec(
            levels.iter().map(|&l| l as u32).collect::<Vec<_>>(),
            (b, n, ta),
            dev,
        )?;
        let x_hat = self
            .denoiser
            .forward(&z.reshape((b, n, ta, 2))?, &lv, &ctx)?;
        let dynamics = self.denoiser.dynamics();
        let s_hat = dynamics.rollout(&p.state, &p.lengths, &x_hat.reshape((b * n, ta, 2))?)?;
        let s = dynamics.rollout(&p.state, &p.lengths, &p.target)?;
        let count = norm.steps;
        // Headings compared through their sine and cosine would be gentler;
        // the simulator's headings are wrapped the same way on both sides.
        let ld = ((&s_hat - &s)?.sqr()?.broadcast_mul(&p.valid)?.sum_all()? / count)?;
        // Predictor: M trajectories in the agent's start frame.
        let out = self
            .predictor
            .forward(&ctx.agent_tokens.reshape((b * n, c.dim))?)?;
        let out = out.reshape((b * n, m, ta * 3 + 1))?;
        let traj = out.narrow(2, 0, ta * 3)?.reshape((b * n, m, ta, 3))?;
        let logits = out.narrow(2, ta * 3, 1)?.squeeze(2)?;
        let local = to_start_frame(&s, &p.state)?; // [B*N, T_a, 3]
        let diff = traj.broadcast_sub(&local.unsqueeze(1)?)?;
        let valid = p.valid.unsqueeze(1)?; // [B*N, 1, T_a, 1]
        let per_mode = smooth_l1(&diff)?
            .broadcast_mul(&valid)?
            .sum(D::Minus1)?
            .sum(D::Minus1)?; // [B*N, M]
        let best = per_mode.argmin_keepdim(1)?; // [B*N, 1]
        let agent_valid = p.valid.sum(1)?.squeeze(1)?.gt(0.0)?.to_dtype(DType::F32)?; // [B*N]
        let agents = norm.agents;
        let reg = (per_mode
            .gather(&best, 1)?
            .squeeze(1)?
            .mul(&agent_valid)?
            .sum_all()?
            / (count.max(1.0)))?;
        let log_p = candle_nn::ops::log_softmax(&logits, D::Minus1)?;
        let ce = ((log_p
            .gather(&best, 1)?
            .squeeze(1)?
            .mul(&agent_valid)?
            .sum_all()?
            * -1.0)?
            / agents)?;
        let lp = (reg + ce)?;
        let total = (&ld + (&lp * c.prediction_weight as f64)?)?;
        Ok(Losses {
            denoise: ld.to_scalar()?,
            predict: lp.to_scalar()?,
            total,
        })
    }

    /// The auxiliary predictor's `M` modes for every agent row: trajectories
    /// `[B * N, M, T_a, 3]` (x, y, heading after each action step, in the
    /// agent's start frame) and mode logits `[B * N, M]`.
    pub fn predict(&self, p: &Prepared) -> Result<(Tensor, Tensor)> {
        let c = &self.config;
        let (bn, m, ta) = (p.scenes * c.agents, c.modes, c.action_steps());
        let ctx = self.context(p)?;
        let out = self
            .predictor
            .forward(&ctx.agent_tokens.reshape((bn, c.dim))?)?
            .reshape((bn, m, ta * 3 + 1))?;
        let traj = out.narrow(2, 0, ta * 3)?.reshape((bn, m, ta, 3))?;
        let logits = out.narrow(2, ta * 3, 1)?.squeeze(2)?;
        Ok((traj, logits))
    }

    /// Rolls normalised actions `[B, N, T_a, 2]` out from the prepared
    /// scenes' current states: `[B, N, T_a * chunk, 4]` (x, y, heading,
    /// speed in the scenario frame after every simulator step).
    pub fn rollout(&self, p: &Prepared, actions: &Tensor) -> Result<Tensor> {
        let (b, n, ta, _) = actions.dims4()?;
        let s = self.denoiser.dynamics().rollout_every_step(
            &p.state,
            &p.lengths,
            &actions.reshape((b * n, ta, 2))?,
        )?;
        Ok(s.reshape((b, n, ta * self.config.chunk, 4))?)
    }
}

/// States `[B*N, T_a, 4]` as (x, y, heading) in each agent's start frame.
fn to_start_frame(s: &Tensor, state: &Tensor) -> Result<Tensor> {
    let col = |t: &Tensor, k: usize| t.narrow(D::Minus1, k, 1);
    let (x0, y0, h0) = (
        col(state, 0)?.unsqueeze(1)?,
        col(state, 1)?.unsqueeze(1)?,
        col(state, 2)?.unsqueeze(1)?,
    );
    let (dx, dy) = (
        col(s, 0)?.broadcast_sub(&x0)?,
        col(s, 1)?.broadcast_sub(&y0)?,
    );
    let (cos, sin) = (h0.cos()?, h0.sin()?);
    let lx = (dx.broadcast_mul(&cos)? + dy.broadcast_mul(&sin)?)?;
    let ly = (dy.broadcast_mul(&cos)? - dx.broadcast_mul(&sin)?)?;
    let lh = col(s, 2)?.broadcast_sub(&h0)?;
    Ok(Tensor::cat(&[lx, ly, lh], D::Minus1)?)
}

/// Elementwise smooth-L1 (Huber with delta 1).
fn smooth_l1(x: &Tensor) -> Result<Tensor> {
    let a = x.abs()?;
    let small = a.lt(1.0)?;
    let quad = (x.sqr()? * 0.5)?;
    let lin = (a - 0.5)?;
    Ok(small.where_cond(&quad, &lin)?)
}
