//! # mdgsim-policy
//!
//! MDG (Masked Denoising Generation, Huang et al., CVPR 2026) for mdgsim:
//! a multi-agent behaviour model that denoises the future actions of all
//! agents, `x: [N agents, T_a action steps, 2]` (acceleration, yaw rate,
//! normalised), under a noise-level mask `m: [N, T_a]` in `0..=K`.
//!
//! This crate holds the parts that fix the method's arithmetic:
//! - [`config`]: model and training settings, presets `paper` and `cpu-small`;
//! - [`noise`]: the noise schedule `a(m)` and the corruption / re-noising formula;
//! - [`masks`]: training masks (temporal and agent masking, rates spread over a batch);
//! - [`schedule`]: inference mask schedules (one-step, along time, along
//!   agents, user-given);
//! - [`dynamics`]: the differentiable unicycle layer (actions to states),
//!   proven equal to the simulator's unicycle model by test;
//! - [`layers`]: layer norm, MLP, MLP-Mixer, Fourier relation embedding and
//!   relative multi-head attention, all with working gradients;
//! - [`encoder`]: the scene encoder (per-modality MLP-Mixers, type and
//!   signal embeddings, query-centric relative-attention layers);
//! - [`denoiser`]: the denoiser (noised actions rolled out and embedded
//!   with level and step; temporal, inter-agent and agent-scene attention);
//! - [`model`]: the whole model with the auxiliary predictor and the
//!   training loss `L_d + lambda L_p`;
//! - [`sampling`]: sampling along a mask schedule, with known rows, an
//!   initial plan (reuse) and guidance;
//! - [`data`]: scene tensors of built-in scenarios, a pure function of their seeds;
//! - [`optimizer`]: AdamW whose moments are checkpointed (exact resume);
//! - [`train`]: warm-up and decay, gradient clipping, seeded masks and noise;
//! - [`guidance`]: guidance imposition (goal reaching, route keeping, user
//!   objectives);
//! - [`closed_loop`]: [`closed_loop::MdgController`], MDG driving any subset of
//!   agents in the simulator (replanning, known rows, reuse, route guidance);
//! - [`actor`]: [`actor::MdgActor`], MDG acting for an RL env's own agents;
//! - [`eval_guidance`]: controllable generation (goal reach, collisions)
//!   with and without guidance; [`eval_closed_loop`]: collisions and off-road
//!   of MDG driving every vehicle in the simulator, against IDM and the log;
//! - [`eval`]: open-loop evaluation (CR, OR, SADE, minSADE) of MDG
//!   schedules against constant velocity, IDM and the log;
//! - [`run`]: a whole training run (CSV of losses, PNG curve, checkpoints,
//!   resume) and [`plot`], its loss curve;
//! - [`checkpoint`]: safetensors checkpoints with the config beside them,
//!   checked tensor by tensor on load;
//! - [`scene`]: scene tensors (agent histories in their own frames, map
//!   pieces in their first point's frame, relative poses) and the training
//!   targets, from a simulator state at any step.
//!
//! The ego's route pieces (planning) are an option of the config
//! (`route_pieces`, off in both presets). Traffic lights are not separate
//! tokens: each signal state rides on the lane pieces it controls.

pub mod actor;
pub mod checkpoint;
pub mod closed_loop;
pub mod config;
pub mod data;
pub mod denoiser;
pub mod dynamics;
pub mod ema;
pub mod encoder;
pub mod error;
pub mod eval;
pub mod eval_closed_loop;
pub mod eval_guidance;
pub mod guidance;
pub mod kernels;
pub mod layers;
pub mod masks;
pub mod model;
pub mod noise;
pub mod optimizer;
pub mod plot;
pub mod run;
pub mod sampling;
pub mod scene;
pub mod schedule;
pub mod train;

pub use config::{MapAround, MdgConfig};
pub use error::{Error, Result};
pub use masks::{Mask, MaskKind, training_masks};
pub use model::Mdg;
pub use noise::NoiseSchedule;
pub use schedule::Schedule;
