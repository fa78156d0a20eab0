//! # mdgsim-policy
//!
//! MDG (Masked Denoising Generation, Huang et al., CVPR 2026) for mdgsim:
//! a multi-agent behaviour model that denoises the future actions of all
//! agents, `x: [N agents, T_a action steps, 2]` (acceleration, yaw rate or curvature,
//! normalised), under a noise-level mask `m: [N, T_a]` in `0..=K`.
//!
//! The modules follow the dependency order, each using only those above it:
//! - [`config`] and [`error`]: model and training settings (presets `paper`
//!   and `cpu-small`, limits) and the crate's one error type;
//! - [`data`]: scene tensors (agent histories in their own frames, map
//!   pieces in their first point's frame, relative poses, training
//!   targets) from a simulator state at any step, and scene sources
//!   (built-in families, scenario files);
//! - [`model`]: the noise schedule and masks, the per-modality MLP-Mixer
//!   encoder with query-centric relative attention, the denoiser over
//!   actions rolled out by the differentiable dynamics layer (proven equal
//!   to the simulator's by test), layers and fused kernels with working
//!   gradients, the whole model with its auxiliary predictor and loss
//!   `L_d + lambda L_p`, and safetensors checkpoints checked tensor by tensor;
//! - [`sampling`]: inference mask schedules (one-step, along time, along
//!   agents, user-given), sampling with known rows and an initial plan
//!   (reuse), guidance imposition (goal reaching, route keeping, user
//!   objectives);
//! - [`closed_loop`]: [`closed_loop::MdgController`], MDG driving any
//!   subset of agents in the simulator, and [`closed_loop::MdgActor`], MDG
//!   acting for an RL env's own agents;
//! - [`eval`]: open-loop (CR, OR, SADE, minSADE), controllable-generation
//!   and closed-loop evaluations against constant velocity, IDM and the log;
//! - [`train`]: the trainer (warm-up and decay, clipping, seeded masks and
//!   noise), AdamW with checkpointed moments, the moving average of the
//!   weights, a whole resumable run and its plots.
//!
//! The ego's route pieces (planning) are an option of the config
//! (`route_pieces`, off in both presets). Traffic lights are not separate
//! tokens: each signal state rides on the lane pieces it controls.

pub mod bench;
pub mod closed_loop;
pub mod config;
pub mod data;
pub mod error;
pub mod eval;
pub mod model;
pub mod sampling;
pub mod train;
pub mod wosac;

pub use config::{ActionSpace, MapAround, MdgConfig};
pub use error::{Error, Result};
pub use model::{Mask, MaskKind, Mdg, NoiseSchedule, training_masks};
pub use sampling::Schedule;
