//! The denoiser `D(z, m, scene)`: noised actions rolled out into states
//! (in each agent's start frame) and embedded with the noise level and time
//! step; blocks of layers that apply intra-agent temporal self-attention,
//! inter-agent cross-attention with relation encodings, and agent-scene
//! cross-attention with relation encodings, each residual; an MLP head
//! predicts the clean actions in one pass.
//!
//! Shapes: `B` scenes, `N` agents, `T_a` action steps, `N_m` map pieces, `D` width.

use candle_core::{D, Device, Tensor};
use candle_nn::{Embedding, Module, VarBuilder, embedding};

use crate::config::MdgConfig;
use crate::error::Result;
use crate::model::dynamics::DynamicsLayer;
use crate::model::layers::{Dropout, Mlp, Norm, Relations, RelativeAttention, mask_bias};

/// One denoiser layer: three residual attentions and a feed-forward.
#[derive(Clone, Debug)]
struct DenoiserLayer {
    norm_time: Norm,
    time: RelativeAttention,
    norm_agents: Norm,
    agents: RelativeAttention,
    norm_scene: Norm,
    scene: RelativeAttention,
    norm_ff: Norm,
    ff: Mlp,
    drop: Dropout,
}

impl DenoiserLayer {
    fn new(c: &MdgConfig, drop: Dropout, vb: VarBuilder) -> Result<Self> {
        let (d, h) = (c.dim, c.heads);
        Ok(Self {
            norm_time: Norm::new(d, vb.pp("norm_time"))?,
            time: RelativeAttention::new(d, h, vb.pp("time"))?,
            norm_agents: Norm::new(d, vb.pp("norm_agents"))?,
            agents: RelativeAttention::new(d, h, vb.pp("agents"))?,
            norm_scene: Norm::new(d, vb.pp("norm_scene"))?,
            scene: RelativeAttention::new(d, h, vb.pp("scene"))?,
            norm_ff: Norm::new(d, vb.pp("norm_ff"))?,
            ff: Mlp::new(d, c.feed_forward, d, vb.pp("ff"))?,
            drop,
        })
    }
}

/// The context the denoiser reads from the encoder, prepared once per
/// scene batch and reused by every denoising step.
#[derive(Clone, Debug)]
pub struct DenoiserContext {
    /// Agent tokens `[B, N, D]`.
    pub agent_tokens: Tensor,
    /// Map tokens `[B, N_m, D]`.
    map_tokens: Tensor,
    /// Agent-agent relations `[B, N, N, D]`, split for attention.
    agent_rel: Relations,
    /// Agent-agent attention bias `[B, N, N]`.
    agent_bias: Tensor,
    /// Agent-map relations `[B, N, N_m, D]`.
    map_rel: Tensor,
    /// Agent-map attention bias `[B, N, N_m]`.
    map_bias: Tensor,
    /// Current states `[B * N, 4]`.
    state: Tensor,
    /// Box lengths `[B * N]` (m).
    lengths: Tensor,
}

impl DenoiserContext {
    /// From the encoder's tokens `[B, N + N_m + R, D]`, relations `[B, T, T, D]`,
    /// its attention mask `[B, T, T]` (which lets only the ego see the route)
    /// and the agents' states `[B * N, 4]` and box lengths `[B * N]`. The scene keys of the
    /// agent-scene attention are the map and route pieces.
    pub fn new(
        tokens: &Tensor,
        relations: &Tensor,
        attend: &Tensor,
        state: &Tensor,
        lengths: &Tensor,
        config: &MdgConfig,
    ) -> Result<Self> {
        let (b, t, _) = tokens.dims3()?;
        let n = config.agents;
        let nm = t - n;
        let agent_rows = relations.narrow(1, 0, n)?;
        let agent_rel = Relations::new(&agent_rows.narrow(2, 0, n)?, config.heads)?;
        let agent_bias = mask_bias(&attend.narrow(1, 0, n)?.narrow(2, 0, n)?.contiguous()?)?;
        // Every agent may see every real map piece; the first piece is always
        // allowed, so that no query row is empty in a scene without a map.
        let map_mask = attend.narrow(1, 0, n)?.narrow(2, n, nm)?;
        let first = Tensor::ones((b, n, 1), map_mask.dtype(), map_mask.device())?;
        let map_mask = Tensor::cat(&[first, map_mask.narrow(2, 1, nm - 1)?], 2)?;
        Ok(Self {
            agent_tokens: tokens.narrow(1, 0, n)?,
            map_tokens: tokens.narrow(1, n, nm)?,
            agent_rel,
            agent_bias,
            map_rel: agent_rows.narrow(2, n, nm)?.contiguous()?,
            map_bias: mask_bias(&map_mask)?,
            state: state.clone(),
            lengths: lengths.clone(),
        })
    }

    /// Scenes `B` this context covers.
    pub fn scenes(&self) -> Result<usize> {
        Ok(self.agent_tokens.dim(0)?)
    }
}

/// The denoiser.
#[derive(Clone, Debug)]
pub struct Denoiser {
    dynamics: DynamicsLayer,
    embed: Mlp,
    level: Embedding,
    step: Embedding,
    layers: Vec<DenoiserLayer>,
    norm_out: Norm,
    head: Mlp,
    /// Dropout of every layer (see [`Dropout`]).
    pub dropout: Dropout,
    config: MdgConfig,
}

impl Denoiser {
    /// A denoiser of `config`'s sizes.
    pub fn new(c: &MdgConfig, vb: VarBuilder) -> Result<Self> {
        let d = c.dim;
        let dropout = Dropout::new(c.dropout);
        Ok(Self {
            dynamics: DynamicsLayer::new(c),
            embed: Mlp::new(6, d, d, vb.pp("embed"))?,
            level: embedding(c.levels + 1, d, vb.pp("level"))?,
            step: embedding(c.action_steps(), d, vb.pp("step"))?,
            layers: (0..c.denoiser_blocks * c.layers_per_block)
                .map(|k| DenoiserLayer::new(c, dropout.clone(), vb.pp(format!("layer.{k}"))))
                .collect::<Result<_>>()?,
            norm_out: Norm::new(d, vb.pp("norm_out"))?,
            head: Mlp::new(d, d, 2, vb.pp("head"))?,
            dropout,
            config: c.clone(),
        })
    }

    /// Clean actions `[B, N, T_a, 2]` predicted from noised actions `z`
    /// (same shape) under `levels` `[B, N, T_a]` (u32).
    pub fn forward(&self, z: &Tensor, levels: &Tensor, ctx: &DenoiserContext) -> Result<Tensor> {
        let (b, n, ta, _) = z.dims4()?;
        let d = self.config.dim;
        let dev: &Device = z.device();
        // Noised actions as states in each agent's start frame.
        let zf = z.reshape((b * n, ta, 2))?;
        let states = self.dynamics.rollout(&ctx.state, &ctx.lengths, &zf)?;
        let col = |t: &Tensor, k: usize| t.narrow(D::Minus1, k, 1);
        let (x0, y0, h0) = (
            col(&ctx.state, 0)?.unsqueeze(1)?,
            col(&ctx.state, 1)?.unsqueeze(1)?,
            col(&ctx.state, 2)?.unsqueeze(1)?,
        );
        let (dx, dy) = (
            col(&states, 0)?.broadcast_sub(&x0)?,
            col(&states, 1)?.broadcast_sub(&y0)?,
        );
        let (cos, sin) = (h0.cos()?, h0.sin()?);
        let lx = (dx.broadcast_mul(&cos)? + dy.broadcast_mul(&sin)?)?;
        let ly = (dy.broadcast_mul(&cos)? - dx.broadcast_mul(&sin)?)?;
        let lh = col(&states, 2)?.broadcast_sub(&h0)?;
        let feats = Tensor::cat(
            &[
                (lx / 10.0)?,
                (ly / 10.0)?,
                lh,
                (col(&states, 3)? / 10.0)?,
                zf,
            ],
            D::Minus1,
        )?;
        let steps = Tensor::arange(0u32, ta as u32, dev)?;
        let mut x = (self
            .embed
            .forward(&feats)?
            .broadcast_add(&self.level.forward(&levels.reshape((b * n, ta))?)?)?
            .broadcast_add(&self.step.forward(&steps)?.unsqueeze(0)?)?
            .broadcast_add(&ctx.agent_tokens.reshape((b * n, 1, d))?))?;
        for l in &self.layers {
            // Along time, within each agent.
            let y = l.norm_time.forward(&x)?;
            x = (&x + l.drop.forward(&l.time.forward_plain(&y)?)?)?;
            // Across agents, at each step.
            let y = l.norm_agents.forward(&x)?;
            let y = y.reshape((b, n, ta, d))?.transpose(1, 2)?.contiguous()?;
            let a = l
                .agents
                .forward_grouped(&y, &ctx.agent_rel, &ctx.agent_bias)?
                .transpose(1, 2)?
                .reshape((b * n, ta, d))?;
            x = (&x + l.drop.forward(&a)?)?;
            // To the scene.
            let y = l.norm_scene.forward(&x)?.reshape((b, n, ta, d))?;
            let s = l
                .scene
                .forward_shared(&y, &ctx.map_tokens, &ctx.map_rel, &ctx.map_bias)?;
            x = (&x + l.drop.forward(&s.reshape((b * n, ta, d))?)?)?;
            let y = l.norm_ff.forward(&x)?;
            x = (&x + l.drop.forward(&l.ff.forward(&y)?)?)?;
        }
        let out = self.head.forward(&self.norm_out.forward(&x)?)?;
        Ok(out.reshape((b, n, ta, 2))?)
    }

    /// The dynamics layer (to roll predictions out for the state loss).
    pub fn dynamics(&self) -> &DynamicsLayer {
        &self.dynamics
    }
}
