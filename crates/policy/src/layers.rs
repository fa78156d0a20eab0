//! Building blocks of the encoder and denoiser, written with operations
//! whose gradients candle implements (its fused layer norm and
//! `softmax_last_dim` have none; see the stack notes):
//!
//! - [`Norm`]: layer norm over the last dimension;
//! - [`Mlp`]: two linear layers with GELU;
//! - [`MixerLayer`]: an MLP-Mixer layer (mixing along tokens, then features);
//! - [`FourierEmbedding`]: MLP of Fourier features of a relative pose
//!   `(dx, dy, dheading)`, the relation encoding `e_ij`;
//! - [`RelativeAttention`]: multi-head attention of queries `i` over keys
//!   `j` with `attention(q_i, k_j + e_ij, v_j + e_ij)` and a key mask.
//!
//! Shapes are stated per function; `B` is a batch of query sets (for
//! example agents), `Q` queries, `K` keys, `D` the model width.

use candle_core::{D, Module, Tensor};
use candle_nn::{Linear, VarBuilder, linear};

use crate::error::{Error, Result};

/// Layer norm over the last dimension (learned scale and shift).
#[derive(Clone, Debug)]
pub struct Norm {
    scale: Tensor,
    shift: Tensor,
}

impl Norm {
    /// A norm over `dim` features.
    pub fn new(dim: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            scale: vb.get_with_hints(dim, "weight", candle_nn::Init::Const(1.0))?,
            shift: vb.get_with_hints(dim, "bias", candle_nn::Init::Const(0.0))?,
        })
    }

    /// `[..., dim]` to the same shape.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(candle_nn::ops::layer_norm_slow(
            x,
            &self.scale,
            &self.shift,
            1e-5,
        )?)
    }
}

/// `Linear -> GELU -> Linear`.
#[derive(Clone, Debug)]
pub struct Mlp {
    a: Linear,
    b: Linear,
}

impl Mlp {
    /// `input -> hidden -> output` features.
    pub fn new(input: usize, hidden: usize, output: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            a: linear(input, hidden, vb.pp("a"))?,
            b: linear(hidden, output, vb.pp("b"))?,
        })
    }

    /// `[..., input]` to `[..., output]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(self.b.forward(&self.a.forward(x)?.gelu_erf()?)?)
    }
}

/// One MLP-Mixer layer over `[B, T, D]`: a residual MLP across the `T`
/// tokens (time steps or waypoints), then a residual MLP across features.
#[derive(Clone, Debug)]
pub struct MixerLayer {
    norm_tokens: Norm,
    tokens: Mlp,
    norm_features: Norm,
    features: Mlp,
}

impl MixerLayer {
    /// A layer for `t` tokens of `dim` features.
    pub fn new(t: usize, dim: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            norm_tokens: Norm::new(dim, vb.pp("norm_tokens"))?,
            tokens: Mlp::new(t, 2 * t, t, vb.pp("tokens"))?,
            norm_features: Norm::new(dim, vb.pp("norm_features"))?,
            features: Mlp::new(dim, 2 * dim, dim, vb.pp("features"))?,
        })
    }

    /// `[B, T, D]` to `[B, T, D]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = self.norm_tokens.forward(x)?.transpose(1, 2)?.contiguous()?;
        let x = (x + self.tokens.forward(&y)?.transpose(1, 2)?)?;
        let y = self.norm_features.forward(&x)?;
        Ok((&x + self.features.forward(&y)?)?)
    }
}

/// Fourier features of a relative pose, `[..., 3]` to `[..., D]`: for each
/// of dx, dy (scaled by `1 / 50 m`) and dheading, `sin` and `cos` of
/// `2 pi f x` at `bands` learned frequencies, with the raw value, then an MLP.
#[derive(Clone, Debug)]
pub struct FourierEmbedding {
    freqs: Tensor,
    mlp: Mlp,
    bands: usize,
}

impl FourierEmbedding {
    /// An embedding to `dim` features with `bands` frequencies per input.
    pub fn new(bands: usize, dim: usize, vb: VarBuilder) -> Result<Self> {
        let freqs = vb.get_with_hints(
            (3, bands),
            "freqs",
            candle_nn::Init::Randn {
                mean: 0.0,
                stdev: 1.0,
            },
        )?;
        let mlp = Mlp::new(3 * (2 * bands + 1), dim, dim, vb.pp("mlp"))?;
        Ok(Self { freqs, mlp, bands })
    }

    /// `[..., 3]` (dx m, dy m, dheading rad) to `[..., D]`.
    pub fn forward(&self, rel: &Tensor) -> Result<Tensor> {
        let dims = rel.dims().to_vec();
        let n: usize = dims[..dims.len() - 1].iter().product();
        let scale = Tensor::new(&[1.0f32 / 50.0, 1.0 / 50.0, 1.0], rel.device())?;
        let x = rel.reshape((n, 3))?.broadcast_mul(&scale)?;
        // [n, 3, bands] phases.
        let phase = (x.unsqueeze(2)?.broadcast_mul(&self.freqs.unsqueeze(0)?)?
            * (2.0 * std::f64::consts::PI))?;
        let feats = Tensor::cat(
            &[
                phase.sin()?.reshape((n, 3 * self.bands))?,
                phase.cos()?.reshape((n, 3 * self.bands))?,
                x,
            ],
            1,
        )?;
        let mut shape = dims;
        let out = self.mlp.forward(&feats)?;
        *shape.last_mut().expect("rank >= 1") = out.dim(1)?;
        Ok(out.reshape(shape)?)
    }
}

/// Multi-head attention with relation encodings added to keys and values.
#[derive(Clone, Debug)]
pub struct RelativeAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    heads: usize,
}

impl RelativeAttention {
    /// Attention of width `dim` with `heads` heads (`dim % heads == 0`).
    pub fn new(dim: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        if heads == 0 || !dim.is_multiple_of(heads) {
            return Err(Error::Config(format!(
                "dim {dim} is not a multiple of {heads} heads"
            )));
        }
        Ok(Self {
            q: linear(dim, dim, vb.pp("q"))?,
            k: linear(dim, dim, vb.pp("k"))?,
            v: linear(dim, dim, vb.pp("v"))?,
            out: linear(dim, dim, vb.pp("out"))?,
            heads,
        })
    }

    /// Queries `x` `[B, Q, D]` attend to keys `y` `[B, K, D]` with relation
    /// encodings `rel` `[B, Q, K, D]` or `[B, 1, K, D]` (the same for every
    /// query; added to keys and values) where `mask` `[B, Q, K]` (u8, 1 =
    /// may attend) allows; every query row must allow at least one key.
    /// Returns `[B, Q, D]`.
    pub fn forward(&self, x: &Tensor, y: &Tensor, rel: &Tensor, mask: &Tensor) -> Result<Tensor> {
        let (b, q, d) = x.dims3()?;
        let k = y.dim(1)?;
        let h = self.heads;
        let dh = d / h;
        // [B, H, Q, 1, dh] queries; [B, H, Q, K, dh] keys and values with relations.
        let qs = self
            .q
            .forward(x)?
            .reshape((b, q, h, dh))?
            .transpose(1, 2)?
            .unsqueeze(3)?;
        let rq = rel.dim(1)?;
        let split = |t: Tensor| -> candle_core::Result<Tensor> {
            t.reshape((b, rq, k, h, dh))?.permute((0, 3, 1, 2, 4))
        };
        let rel_kv = split(rel.clone())?;
        let ks = self
            .k
            .forward(y)?
            .reshape((b, 1, k, h, dh))?
            .permute((0, 3, 1, 2, 4))?;
        let vs = self
            .v
            .forward(y)?
            .reshape((b, 1, k, h, dh))?
            .permute((0, 3, 1, 2, 4))?;
        let ks = ks.broadcast_add(&rel_kv)?;
        let vs = vs.broadcast_add(&rel_kv)?;
        // Scores [B, H, Q, K].
        let scores = (qs.broadcast_mul(&ks)?.sum(D::Minus1)? / (dh as f64).sqrt())?;
        let allow = mask.unsqueeze(1)?.broadcast_as(scores.shape())?;
        let neg = Tensor::full(-1e9f32, scores.shape(), scores.device())?;
        let scores = allow.where_cond(&scores, &neg)?;
        let weights = candle_nn::ops::softmax(&scores, D::Minus1)?;
        // [B, H, Q, dh] = sum_k w * v.
        let mixed = weights.unsqueeze(D::Minus1)?.broadcast_mul(&vs)?.sum(3)?;
        let mixed = mixed.transpose(1, 2)?.reshape((b, q, d))?;
        Ok(self.out.forward(&mixed)?)
    }
}
