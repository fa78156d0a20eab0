//! Building blocks of the encoder and denoiser. Norms, softmax, GELU and
//! biases are the fused kernels of [`crate::model::kernels`] with their own
//! gradients (candle's fused layer norm and `softmax_last_dim` have none;
//! see the stack notes); products are candle's:
//!
//! - [`Norm`]: layer norm over the last dimension;
//! - [`Mlp`]: two linear layers with GELU;
//! - [`MixerLayer`]: an MLP-Mixer layer (mixing along tokens, then features);
//! - [`FourierEmbedding`]: MLP of Fourier features of a relative pose
//!   `(dx, dy, dheading)`, the relation encoding `e_ij`;
//! - [`RelativeAttention`]: multi-head attention of queries `i` over keys
//!   `j` with `attention(q_i, k_j + e_ij, v_j + e_ij)` and a key mask;
//! - [`Dropout`]: dropout on residual branches in training, its masks drawn
//!   from a seeded generator.
//!
//! Shapes are stated per function; `B` is a batch of query sets (for
//! example agents), `Q` queries, `K` keys, `D` the model width.

use candle_core::{DType, Tensor};
use candle_nn::{Linear, VarBuilder, linear};

use crate::error::{Error, Result};
use crate::model::kernels;
use crate::model::relation_memo::{PoseBits, RelationMemo};

/// `x` `[..., in]` through `layer` (weight `[out, in]`, bias `[out]`):
/// one product over all leading dimensions folded into rows, and the bias
/// added by [`kernels::add_bias_owned`]. Returns `[..., out]`.
pub fn dense(layer: &Linear, x: &Tensor) -> Result<Tensor> {
    let dims = x.dims().to_vec();
    let (lead, k) = dims.split_at(dims.len().saturating_sub(1));
    let rows: usize = lead.iter().product();
    let w = layer.weight();
    let y = x
        .contiguous()?
        .reshape((rows, k.first().copied().unwrap_or(1)))?
        .matmul(&w.t()?)?;
    let y = match layer.bias() {
        Some(b) => kernels::add_bias_owned(y, b)?,
        None => y,
    };
    let mut shape = lead.to_vec();
    shape.push(w.dim(0)?);
    Ok(y.reshape(shape)?)
}

/// Dropout of probability `p` on the residual branches of a module's
/// layers while training is on ([`Dropout::begin`] to [`Dropout::end`],
/// per thread: shards of a batch train on threads of their own); the
/// identity otherwise (sampling, evaluation). Masks come from a generator
/// seeded per optimiser step and shard, so that a run, and a resumed run,
/// are reproducible (candle's own dropout draws from its CPU generator,
/// which cannot be seeded). Clones share the state: one per module,
/// cloned into its layers.
#[derive(Clone, Debug)]
pub struct Dropout {
    p: f32,
    rng: std::sync::Arc<std::sync::Mutex<DropoutStreams>>,
}

type DropoutStreams = std::collections::HashMap<std::thread::ThreadId, mdgsim_env::rng::Rng>;

impl Dropout {
    /// Dropout of probability `p` in `[0, 1)`, off until [`Dropout::begin`].
    pub fn new(p: f32) -> Self {
        Self {
            p,
            rng: Default::default(),
        }
    }

    /// Training on for the calling thread: masks from a generator seeded
    /// by `(seed, stream)`.
    pub fn begin(&self, seed: u64, stream: u64) {
        if self.p > 0.0 {
            self.rng.lock().unwrap_or_else(|e| e.into_inner()).insert(
                std::thread::current().id(),
                mdgsim_env::rng::Rng::new(seed, stream),
            );
        }
    }

    /// Training off for the calling thread: the identity again.
    pub fn end(&self) {
        self.rng
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&std::thread::current().id());
    }

    /// `x` with each value zeroed with probability `p` and the others
    /// scaled by `1 / (1 - p)` in training; `x` itself otherwise.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        if self.p <= 0.0 {
            return Ok(x.clone());
        }
        let keep = 1.0 - self.p;
        let mask: Vec<f32> = {
            let mut guard = self.rng.lock().unwrap_or_else(|e| e.into_inner());
            let Some(rng) = guard.get_mut(&std::thread::current().id()) else {
                return Ok(x.clone());
            };
            (0..x.elem_count())
                .map(|_| if rng.unit() < keep { 1.0 / keep } else { 0.0 })
                .collect()
        };
        let mask = Tensor::from_vec(mask, x.shape(), x.device())?.to_dtype(x.dtype())?;
        Ok((x * mask)?)
    }
}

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
        kernels::layer_norm(x, &self.scale, &self.shift, 1e-5)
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
        dense(&self.b, &kernels::gelu_erf_owned(dense(&self.a, x)?)?)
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
/// [`FourierEmbedding::forward_memoised`] looks poses up in a
/// [`RelationMemo`] shared by the embedding's clones.
#[derive(Clone, Debug)]
pub struct FourierEmbedding {
    freqs: Tensor,
    mlp: Mlp,
    bands: usize,
    dim: usize,
    memo: std::sync::Arc<RelationMemo>,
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
        Ok(Self {
            freqs,
            mlp,
            bands,
            dim,
            memo: Default::default(),
        })
    }

    /// `[..., 3]` (dx m, dy m, dheading rad) to `[..., D]`.
    pub fn forward(&self, rel: &Tensor) -> Result<Tensor> {
        self.compute(rel)
    }

    /// [`FourierEmbedding::forward`], where the poses of the rows (of
    /// `rel` flattened to `[n, 3]`) that `memoise` accepts are looked up
    /// in the memo, and memoised once computed, when the weights are
    /// constant (inference); the same values.
    pub fn forward_memoised(
        &self,
        rel: &Tensor,
        memoise: &dyn Fn(usize) -> bool,
    ) -> Result<Tensor> {
        if self.freqs.track_op() {
            return self.compute(rel);
        }
        let dims = rel.dims().to_vec();
        let d = self.dim;
        let poses = rel.flatten_all()?.to_vec1::<f32>()?;
        let keys: Vec<PoseBits> = poses
            .chunks_exact(3)
            .map(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()])
            .collect();
        let mut out = vec![0f32; keys.len() * d];
        let missing = self.memo.fill(&keys, memoise, d, &mut out);
        if !missing.rows.is_empty() {
            let m = missing.rows.len();
            let x: Vec<f32> = missing
                .rows
                .iter()
                .flat_map(|&r| poses[3 * r..3 * r + 3].iter().copied())
                .collect();
            let computed = self
                .compute(&Tensor::from_vec(x, (m, 3), rel.device())?)?
                .flatten_all()?
                .to_vec1::<f32>()?;
            for &(row, k) in &missing.fills {
                out[row * d..(row + 1) * d].copy_from_slice(&computed[k * d..(k + 1) * d]);
            }
            let new: Vec<PoseBits> = missing.rows.iter().map(|&r| keys[r]).collect();
            self.memo.insert(&new, &missing.memoise, d, &computed);
        }
        let mut shape = dims;
        *shape.last_mut().expect("rank >= 1") = d;
        Ok(Tensor::from_vec(out, shape, rel.device())?)
    }

    /// The embedding computed for every pose of `rel` `[..., 3]`.
    fn compute(&self, rel: &Tensor) -> Result<Tensor> {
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

    /// The memo of this embedding's poses (filled only with constant weights).
    pub fn memo(&self) -> &RelationMemo {
        &self.memo
    }
}

/// Relation encodings `e_ij` `[B, Q, K, D]` split into heads and laid out
/// for batched products, prepared once and shared by every attention layer
/// that reads them: keys `[B * Q, H, dh, K]` and values `[B * Q, H, K, dh]`
/// (candle's CPU matmul takes at most two batch dimensions).
#[derive(Clone, Debug)]
pub struct Relations {
    keys: Tensor,
    values: Tensor,
}

impl Relations {
    /// From `rel` `[B, Q, K, D]` for attention with `heads` heads.
    pub fn new(rel: &Tensor, heads: usize) -> Result<Self> {
        let (b, q, k, d) = rel.dims4()?;
        if heads == 0 || !d.is_multiple_of(heads) {
            return Err(Error::Config(format!(
                "relation width {d} is not a multiple of {heads} heads"
            )));
        }
        let split = rel.reshape((b * q, k, heads, d / heads))?;
        Ok(Self {
            keys: split.permute((0, 2, 3, 1))?.contiguous()?,
            values: split.permute((0, 2, 1, 3))?.contiguous()?,
        })
    }
}

/// An additive attention bias from a u8 mask (1 = may attend): 0 where
/// allowed, -1e9 elsewhere, f32 of the mask's shape.
pub fn mask_bias(mask: &Tensor) -> Result<Tensor> {
    let zero = Tensor::zeros(mask.shape(), DType::F32, mask.device())?;
    let neg = Tensor::full(-1e9f32, mask.shape(), mask.device())?;
    Ok(mask.where_cond(&zero, &neg)?)
}

/// Multi-head attention with relation encodings added to keys and values,
/// `attention(q_i, k_j + e_ij, v_j + e_ij)`, in three layouts whose
/// relation terms are batched matrix products (no `[Q, K, D]` key tensor
/// per query is materialised):
///
/// - [`RelativeAttention::forward`]: a relation per (query, key);
/// - [`RelativeAttention::forward_grouped`]: self-attention within groups
///   (for example the agents at each time step) whose relations are the
///   same in every group;
/// - [`RelativeAttention::forward_shared`]: the queries of one row (for
///   example an agent's time steps) share that row's relations to a set of
///   keys (for example the map);
///
/// and [`RelativeAttention::forward_plain`] without relations.
/// Masks are additive biases from [`mask_bias`]; every query row must allow
/// at least one key.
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

    /// `[B, S, D]` through `proj`, split into heads: `[B, H, S, dh]`.
    fn split(&self, proj: &Linear, x: &Tensor) -> Result<Tensor> {
        let (b, s, d) = x.dims3()?;
        Ok(dense(proj, x)?
            .reshape((b, s, self.heads, d / self.heads))?
            .transpose(1, 2)?
            .contiguous()?)
    }

    /// `[B, H, S, dh]` back to `[B, S, D]` through the output projection.
    fn merge(&self, x: &Tensor) -> Result<Tensor> {
        let (b, h, s, dh) = x.dims4()?;
        dense(&self.out, &x.transpose(1, 2)?.reshape((b, s, h * dh))?)
    }

    fn scale(&self, d: usize) -> f64 {
        1.0 / ((d / self.heads) as f64).sqrt()
    }

    /// Queries `x` `[B, Q, D]` attend to keys `y` `[B, K, D]` with
    /// relations `rel` of `[B, Q, K, D]` and `bias` `[B, Q, K]`.
    /// Returns `[B, Q, D]`.
    pub fn forward(
        &self,
        x: &Tensor,
        y: &Tensor,
        rel: &Relations,
        bias: &Tensor,
    ) -> Result<Tensor> {
        let d = x.dim(2)?;
        let (q, k, v) = (
            self.split(&self.q, x)?,
            self.split(&self.k, y)?,
            self.split(&self.v, y)?,
        );
        // q_i . k_j, plus q_i . e_ij as [B, Q, H, 1, dh] x [B, Q, H, dh, K].
        let plain = q.matmul(&k.t()?)?;
        let (b, h, nq, dh) = q.dims4()?;
        let nk = k.dim(2)?;
        let qe = q
            .transpose(1, 2)?
            .contiguous()?
            .reshape((b * nq, h, 1, dh))?;
        let related = qe
            .matmul(&rel.keys)?
            .reshape((b, nq, h, nk))?
            .transpose(1, 2)?;
        let scores = ((plain + related)? * self.scale(d))?.broadcast_add(&bias.unsqueeze(1)?)?;
        let w = kernels::softmax_last(&scores)?;
        // sum_j w_ij v_j, plus sum_j w_ij e_ij as [B, Q, H, 1, K] x [B, Q, H, K, dh].
        let mixed = w.matmul(&v)?;
        let we = w
            .transpose(1, 2)?
            .contiguous()?
            .reshape((b * nq, h, 1, nk))?;
        let related = we
            .matmul(&rel.values)?
            .reshape((b, nq, h, dh))?
            .transpose(1, 2)?;
        self.merge(&(mixed + related)?)
    }

    /// Self-attention within each of `G` groups of `x` `[B, G, N, D]`
    /// with relations `rel` of `[B, N, N, D]` and `bias` `[B, N, N]`, the
    /// same in every group. Returns `[B, G, N, D]`.
    pub fn forward_grouped(&self, x: &Tensor, rel: &Relations, bias: &Tensor) -> Result<Tensor> {
        let (b, g, n, d) = x.dims4()?;
        let h = self.heads;
        let dh = d / h;
        let flat = x.reshape((b * g, n, d))?;
        let (q, k, v) = (
            self.split(&self.q, &flat)?,
            self.split(&self.k, &flat)?,
            self.split(&self.v, &flat)?,
        );
        let plain = q.matmul(&k.t()?)?; // [B*G, H, N, N]
        // Per query agent i: [B * N_i, H, G, dh] x [B * N_i, H, dh, N_j].
        let by_agent = |t: &Tensor, last: usize| -> candle_core::Result<Tensor> {
            t.reshape((b, g, h, n, last))?
                .permute((0, 3, 2, 1, 4))?
                .contiguous()?
                .reshape((b * n, h, g, last))
        };
        let back = |t: Tensor, last: usize| -> candle_core::Result<Tensor> {
            t.reshape((b, n, h, g, last))?
                .permute((0, 3, 2, 1, 4))?
                .reshape((b * g, h, n, last))
        };
        let related = back(by_agent(&q, dh)?.matmul(&rel.keys)?, n)?;
        let scores = ((plain + related)? * self.scale(d))?
            .reshape((b, g, h, n, n))?
            .broadcast_add(&bias.unsqueeze(1)?.unsqueeze(1)?)?
            .reshape((b * g, h, n, n))?;
        let w = kernels::softmax_last(&scores)?;
        let mixed = w.matmul(&v)?;
        let related = back(by_agent(&w, n)?.matmul(&rel.values)?, dh)?;
        Ok(self.merge(&(mixed + related)?)?.reshape((b, g, n, d))?)
    }

    /// The `Q` queries of each of `R` rows per scene, `x` `[B, R, Q, D]`,
    /// attend to the scene's keys `y` `[B, K, D]` with one relation per
    /// (row, key), `rel` `[B, R, K, D]`, and `bias` `[B, R, K]`.
    /// Returns `[B, R, Q, D]`.
    pub fn forward_shared(
        &self,
        x: &Tensor,
        y: &Tensor,
        rel: &Tensor,
        bias: &Tensor,
    ) -> Result<Tensor> {
        let (b, r, nq, d) = x.dims4()?;
        let nk = y.dim(1)?;
        let h = self.heads;
        let q = self.split(&self.q, &x.reshape((b * r, nq, d))?)?;
        let per_row = |proj: &Linear| -> Result<Tensor> {
            Ok(dense(proj, y)?
                .unsqueeze(1)?
                .broadcast_add(rel)?
                .reshape((b * r, nk, h, d / h))?
                .transpose(1, 2)?
                .contiguous()?)
        };
        let (k, v) = (per_row(&self.k)?, per_row(&self.v)?);
        let scores = (q.matmul(&k.t()?)? * self.scale(d))?.broadcast_add(&bias.reshape((
            b * r,
            1,
            1,
            nk,
        ))?)?;
        let w = kernels::softmax_last(&scores)?;
        Ok(self.merge(&w.matmul(&v)?)?.reshape((b, r, nq, d))?)
    }

    /// Plain self-attention of `x` `[B, Q, D]` over all of its queries.
    /// Returns `[B, Q, D]`.
    pub fn forward_plain(&self, x: &Tensor) -> Result<Tensor> {
        let d = x.dim(2)?;
        let (q, k, v) = (
            self.split(&self.q, x)?,
            self.split(&self.k, x)?,
            self.split(&self.v, x)?,
        );
        let scores = (q.matmul(&k.t()?)? * self.scale(d))?;
        let w = kernels::softmax_last(&scores)?;
        self.merge(&w.matmul(&v)?)
    }
}
