//! Training: the trainer (warm-up and decay, gradient clipping, seeded
//! masks and noise, shards over the cores), AdamW with checkpointed
//! moments, the moving average of the weights, a whole resumable run
//! (losses, learning curve, checkpoints), its CSV records and its plots.

pub mod ema;
pub mod optimizer;
pub mod plot;
pub mod records;
pub mod run;
pub mod trainer;

pub use ema::Ema;
pub use optimizer::AdamW;
pub use run::{Progress, TrainOptions, TrainSummary, train};
pub use trainer::Trainer;
