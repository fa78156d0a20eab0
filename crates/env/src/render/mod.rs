//! Top-down rendering of a simulator's current step into an RGB frame, and
//! GIF animations of rollouts.
//!
//! - [`palette`]: the fixed colours (frames are drawn in palette indices,
//!   so a GIF needs no colour quantisation);
//! - [`canvas`]: an indexed-colour raster with lines and filled polygons;
//! - [`scene`]: drawing lanes, road edges and lines, crosswalks, signals,
//!   agents as oriented boxes coloured by controller, and the SDC's route;
//! - [`animation`]: writing frames as a GIF;
//! - [`rollout`]: a closed-loop rollout drawn into a GIF.

pub mod animation;
pub mod canvas;
pub mod palette;
pub mod rollout;
pub mod scene;

pub use animation::write_gif;
pub use canvas::Canvas;
pub use palette::{Colour, PALETTE};
pub use rollout::{RolloutOptions, render_rollout};
pub use scene::{RenderConfig, View, render};
