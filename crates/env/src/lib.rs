//! # mdgsim-env
//!
//! The simulation core of mdgsim, free of Python: the [`scenario`] model of
//! a recorded driving scene and the [`io`] loaders that build it from real
//! data (Waymo Open Motion Dataset TFRecord files, GPUDrive / Nocturne
//! JSON).
//!
//! ```no_run
//! use mdgsim_env::io::ScenarioReader;
//!
//! # fn main() -> mdgsim_env::Result<()> {
//! for scenario in ScenarioReader::open("training.tfrecord-00000-of-01000", None)? {
//!     let s = scenario?;
//!     println!("{}: {} tracks", s.scenario_id, s.tracks.len());
//! }
//! # Ok(())
//! # }
//! ```

pub mod builtin;
pub mod dynamics;
pub mod error;
pub mod geometry;
pub mod idm;
pub mod io;
pub mod lanes;
pub mod metrics;
pub mod names;
pub mod render;
pub mod rl;
pub mod rng;
pub mod scenario;
pub mod sim;
pub mod spatial;
pub mod wosac;

pub use error::{CrcKind, Error, Result};
pub use io::{Format, ScenarioDataset, ScenarioReader, ScenarioSource, load_scenario};
pub use scenario::Scenario;
