//! nuPlan's closed-loop score (CLS) as nuPlan's devkit computes it, for one
//! ego over a finished episode, from the states it went through:
//!
//! - [`savgol`]: the Savitzky-Golay filter (SciPy's `interp` mode);
//! - [`comfort`]: the six filtered motion series and their bounds;
//! - [`lanes`]: the ego's lane, connectors and "in common or connected
//!   lanes" at each step;
//! - [`collisions`]: at-fault collisions, each track once at first contact;
//! - [`ttc`]: time to collision over 3 s;
//! - [`route`]: progress along the expert's route and driving direction;
//! - [`score`]: [`NuplanScore`], drivable area, speed limit and the CLS.

pub mod collisions;
pub mod comfort;
pub mod lanes;
pub mod route;
pub mod savgol;
pub mod score;
pub mod ttc;

pub use comfort::{ComfortLimits, ComfortSeries};
pub use score::{ClsComponents, EgoEpisode, NuplanScore, score_episode};
