//! The scene encoder: one MLP-Mixer per modality (agent histories mixed
//! along time, map pieces along waypoints, then max-pooled), type and
//! signal embeddings, then query-centric Transformer layers over all
//! tokens with relative attention `attention(q_i, k_j + e_ij, v_j + e_ij)`,
//! `e_ij` the Fourier embedding of token `j`'s pose in token `i`'s frame.
//!
//! Tokens: the `N` agents, the `N_m` map pieces, then (for planning) the
//! `R` pieces of the ego's route, encoded like map pieces with a route
//! embedding of their own, then the `N_s` traffic lights (an embedding of
//! their state, placed at their stop point by the relations). Only the ego
//! (row 0) and the route pieces themselves attend to route pieces.

use candle_core::{DType, Device, Tensor};
use candle_nn::{Embedding, Module, VarBuilder, embedding};

use crate::config::MdgConfig;
use crate::data::scene::{AGENT_FEATURES, POLYLINE_FEATURES, SceneTensors, relative_poses};
use crate::error::Result;
use crate::model::layers::{
    Dropout, FourierEmbedding, MixerLayer, Mlp, Norm, Relations, RelativeAttention, mask_bias,
};

/// Frequencies per input of the relation embedding.
const FOURIER_BANDS: usize = 8;

/// A batch of scenes as tensors (`B` scenes, `T = N + N_m + R + N_s` tokens).
#[derive(Clone, Debug)]
pub struct SceneBatch {
    /// `[B, N, H, 7]`.
    pub history: Tensor,
    /// `[B, N]` u32 agent types.
    pub agent_type: Tensor,
    /// `[B, N_m, N_w, 3]`.
    pub polylines: Tensor,
    /// `[B, N_m]` u32 piece kinds.
    pub polyline_type: Tensor,
    /// `[B, N_m]` u32 signal codes.
    pub polyline_signal: Tensor,
    /// `[B, R, N_w, 3]` route pieces (`None` when `R = 0`).
    pub route: Option<Tensor>,
    /// `[B, N_s]` u32 traffic-light states (`None` when `N_s = 0`).
    pub signal_state: Option<Tensor>,
    /// `[B, T, T, 3]`: pose of token `j` in token `i`'s frame.
    pub relations: Tensor,
    /// `[B, T, T]` u8: token `i` may attend to token `j` (valid keys, and itself).
    pub attend: Tensor,
    /// Per scene and token, whether it is real (`[B][T]`).
    pub valid: Vec<Vec<bool>>,
}

impl SceneBatch {
    /// Stacks scenes of one config's sizes.
    pub fn new(scenes: &[SceneTensors], config: &MdgConfig, dev: &Device) -> Result<Self> {
        let (b, n, h, nm, nw) = (
            scenes.len(),
            config.agents,
            config.history,
            config.polylines,
            config.waypoints,
        );
        let (r, ns) = (config.route_pieces, config.signals);
        let t = n + nm + r + ns;
        let cat_f = |f: &dyn Fn(&SceneTensors) -> &[f32]| -> Vec<f32> {
            scenes.iter().flat_map(|s| f(s).iter().copied()).collect()
        };
        let cat_u = |f: &dyn Fn(&SceneTensors) -> &[u8]| -> Vec<u32> {
            scenes
                .iter()
                .flat_map(|s| f(s).iter().map(|&v| v as u32))
                .collect()
        };
        let mut rel = Vec::with_capacity(b * t * t * 3);
        let mut attend = Vec::with_capacity(b * t * t);
        let mut valid = Vec::with_capacity(b);
        for s in scenes {
            if s.route_valid.len() != r || s.signal_valid.len() != ns {
                return Err(crate::Error::Shape {
                    what: "scene tensors".into(),
                    expected: format!("{r} route pieces and {ns} traffic lights (this config)"),
                    got: format!("{} and {}", s.route_valid.len(), s.signal_valid.len()),
                });
            }
            let poses: Vec<[f32; 3]> = s
                .agent_pose
                .iter()
                .chain(&s.polyline_pose)
                .chain(&s.route_pose)
                .chain(&s.signal_pose)
                .copied()
                .collect();
            rel.extend(relative_poses(&poses, &poses).into_iter().flatten());
            let v: Vec<bool> = s
                .agents
                .iter()
                .map(|a| a.is_some())
                .chain(s.polyline_valid.iter().copied())
                .chain(s.route_valid.iter().copied())
                .chain(s.signal_valid.iter().copied())
                .collect();
            let is_route = |j: usize| (n + nm..n + nm + r).contains(&j);
            for i in 0..t {
                // Route keys: for the ego and the route itself only.
                let sees_route = i == 0 || is_route(i);
                attend.extend(
                    v.iter()
                        .enumerate()
                        .map(|(j, &ok)| ((ok && (!is_route(j) || sees_route)) || i == j) as u8),
                );
            }
            valid.push(v);
        }
        Ok(Self {
            history: Tensor::from_vec(cat_f(&|s| &s.history), (b, n, h, AGENT_FEATURES), dev)?,
            agent_type: Tensor::from_vec(cat_u(&|s| &s.agent_type), (b, n), dev)?,
            polylines: Tensor::from_vec(
                cat_f(&|s| &s.polylines),
                (b, nm, nw, POLYLINE_FEATURES),
                dev,
            )?,
            polyline_type: Tensor::from_vec(cat_u(&|s| &s.polyline_type), (b, nm), dev)?,
            polyline_signal: Tensor::from_vec(cat_u(&|s| &s.polyline_signal), (b, nm), dev)?,
            route: if r == 0 {
                None
            } else {
                Some(Tensor::from_vec(
                    cat_f(&|s| &s.route),
                    (b, r, nw, POLYLINE_FEATURES),
                    dev,
                )?)
            },
            signal_state: if ns == 0 {
                None
            } else {
                Some(Tensor::from_vec(cat_u(&|s| &s.signal_state), (b, ns), dev)?)
            },
            relations: Tensor::from_vec(rel, (b, t, t, 3), dev)?,
            attend: Tensor::from_vec(attend, (b, t, t), dev)?,
            valid,
        })
    }

    /// Scene `i` of the batch on its own (a batch of one).
    pub fn scene(&self, i: usize) -> Result<Self> {
        let one = |t: &Tensor| -> Result<Tensor> { Ok(t.narrow(0, i, 1)?) };
        Ok(Self {
            history: one(&self.history)?,
            agent_type: one(&self.agent_type)?,
            polylines: one(&self.polylines)?,
            polyline_type: one(&self.polyline_type)?,
            polyline_signal: one(&self.polyline_signal)?,
            route: self.route.as_ref().map(one).transpose()?,
            signal_state: self.signal_state.as_ref().map(one).transpose()?,
            relations: one(&self.relations)?,
            attend: one(&self.attend)?,
            valid: vec![self.valid[i].clone()],
        })
    }
}

/// One query-centric layer: pre-norm relative self-attention and feed-forward.
#[derive(Clone, Debug)]
struct EncoderLayer {
    norm_attn: Norm,
    attn: RelativeAttention,
    norm_ff: Norm,
    ff: Mlp,
    drop: Dropout,
}

impl EncoderLayer {
    fn new(c: &MdgConfig, drop: Dropout, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            norm_attn: Norm::new(c.dim, vb.pp("norm_attn"))?,
            attn: RelativeAttention::new(c.dim, c.heads, vb.pp("attn"))?,
            norm_ff: Norm::new(c.dim, vb.pp("norm_ff"))?,
            ff: Mlp::new(c.dim, c.feed_forward, c.dim, vb.pp("ff"))?,
            drop,
        })
    }

    fn forward(&self, x: &Tensor, rel: &Relations, bias: &Tensor) -> Result<Tensor> {
        let y = self.norm_attn.forward(x)?;
        let x = (x + self.drop.forward(&self.attn.forward(&y, &y, rel, bias)?)?)?;
        let y = self.norm_ff.forward(&x)?;
        Ok((&x + self.drop.forward(&self.ff.forward(&y)?)?)?)
    }
}

/// The scene encoder.
#[derive(Clone, Debug)]
pub struct SceneEncoder {
    agent_in: Mlp,
    agent_mix: Vec<MixerLayer>,
    map_in: Mlp,
    map_mix: Vec<MixerLayer>,
    agent_type: Embedding,
    map_type: Embedding,
    signal: Embedding,
    /// Added to every route token (`None` without route pieces).
    route: Option<Tensor>,
    /// Traffic-light tokens by state (`None` without traffic lights).
    signal_token: Option<Embedding>,
    relation: FourierEmbedding,
    layers: Vec<EncoderLayer>,
    /// Dropout of every layer (see [`Dropout`]).
    pub dropout: Dropout,
    dim: usize,
    heads: usize,
}

impl SceneEncoder {
    /// An encoder of `config`'s sizes.
    pub fn new(c: &MdgConfig, vb: VarBuilder) -> Result<Self> {
        let d = c.dim;
        let dropout = Dropout::new(c.dropout);
        Ok(Self {
            agent_in: Mlp::new(AGENT_FEATURES, d, d, vb.pp("agent_in"))?,
            agent_mix: (0..c.mixer_layers)
                .map(|k| MixerLayer::new(c.history, d, vb.pp(format!("agent_mix.{k}"))))
                .collect::<Result<_>>()?,
            map_in: Mlp::new(POLYLINE_FEATURES, d, d, vb.pp("map_in"))?,
            map_mix: (0..c.mixer_layers)
                .map(|k| MixerLayer::new(c.waypoints, d, vb.pp(format!("map_mix.{k}"))))
                .collect::<Result<_>>()?,
            agent_type: embedding(4, d, vb.pp("agent_type"))?,
            map_type: embedding(4, d, vb.pp("map_type"))?,
            signal: embedding(4, d, vb.pp("signal"))?,
            route: if c.route_pieces == 0 {
                None
            } else {
                Some(vb.get_with_hints(
                    d,
                    "route",
                    candle_nn::Init::Randn {
                        mean: 0.0,
                        stdev: 1.0,
                    },
                )?)
            },
            signal_token: if c.signals == 0 {
                None
            } else {
                Some(embedding(4, d, vb.pp("signal_token"))?)
            },
            relation: FourierEmbedding::new(FOURIER_BANDS, d, vb.pp("relation"))?,
            layers: (0..c.encoder_layers)
                .map(|k| EncoderLayer::new(c, dropout.clone(), vb.pp(format!("layer.{k}"))))
                .collect::<Result<_>>()?,
            dropout,
            dim: d,
            heads: c.heads,
        })
    }

    /// The memo of the relation encodings of static token pairs.
    pub fn relation_memo(&self) -> &crate::model::relation_memo::RelationMemo {
        self.relation.memo()
    }

    /// Tokens of every agent, map piece, route piece and traffic light,
    /// `[B, N + N_m + R + N_s, D]`, and the relation encodings `[B, T, T, D]`
    /// (reused by the denoiser).
    pub fn forward(&self, batch: &SceneBatch) -> Result<(Tensor, Tensor)> {
        let (b, n, h, f) = batch.history.dims4()?;
        let (_, nm, nw, g) = batch.polylines.dims4()?;
        let d = self.dim;
        let mut a = self
            .agent_in
            .forward(&batch.history.reshape((b * n, h, f))?)?;
        for m in &self.agent_mix {
            a = m.forward(&a)?;
        }
        let a = (a.max(1)?.reshape((b, n, d))? + self.agent_type.forward(&batch.agent_type)?)?;
        let pieces = |x: &Tensor, count: usize| -> Result<Tensor> {
            let mut p = self.map_in.forward(&x.reshape((b * count, nw, g))?)?;
            for m in &self.map_mix {
                p = m.forward(&p)?;
            }
            Ok(p.max(1)?.reshape((b, count, d))?)
        };
        let p = (pieces(&batch.polylines, nm)?
            + self.map_type.forward(&batch.polyline_type)?
            + self.signal.forward(&batch.polyline_signal)?)?;
        let mut tokens = vec![a, p];
        if let (Some(route), Some(embed)) = (&batch.route, &self.route) {
            let r = route.dim(1)?;
            tokens.push(pieces(route, r)?.broadcast_add(embed)?);
        }
        if let (Some(states), Some(embed)) = (&batch.signal_state, &self.signal_token) {
            tokens.push(embed.forward(states)?);
        }
        let mut x = Tensor::cat(&tokens, 1)?;
        // The pairs of two static tokens (map and route pieces, traffic
        // lights: every token after the agents) keep their poses between
        // replans: memoised with constant weights.
        let t = x.dim(1)?;
        let rel = self.relation.forward_memoised(&batch.relations, &|row| {
            let (i, j) = ((row / t) % t, row % t);
            i >= n && j >= n
        })?;
        let split = Relations::new(&rel, self.heads)?;
        let bias = mask_bias(&batch.attend)?;
        for layer in &self.layers {
            x = layer.forward(&x, &split, &bias)?;
        }
        Ok((x, rel))
    }
}

/// `true` when `t` holds only finite values (a guard for tests and training).
pub fn all_finite(t: &Tensor) -> Result<bool> {
    let bad = t
        .to_dtype(DType::F32)?
        .flatten_all()?
        .to_vec1::<f32>()?
        .iter()
        .any(|v| !v.is_finite());
    Ok(!bad)
}
