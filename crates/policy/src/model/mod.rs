//! The network and the arithmetic that fixes the method: the noise
//! schedule and noise-level masks, the scene encoder, the denoiser over
//! actions rolled out by the differentiable dynamics layer, the layers and
//! fused kernels they are built of, the whole model with its auxiliary
//! predictor and loss, and its checkpoints.

pub mod checkpoint;
pub mod denoiser;
pub mod dynamics;
pub mod encoder;
pub mod kernels;
pub mod layers;
pub mod masks;
pub mod mdg;
pub mod noise;
pub mod relation_memo;

pub use checkpoint::Metadata;
pub use dynamics::DynamicsLayer;
pub use masks::{Mask, MaskKind, training_masks};
pub use mdg::{Losses, Mdg, Prepared};
pub use noise::NoiseSchedule;
