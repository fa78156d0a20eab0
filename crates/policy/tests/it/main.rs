//! The integration tests of `mdgsim-policy`, one binary (one link of
//! candle and the crate) with a module per area. Run one area with
//! `cargo test -p mdgsim-policy --test it closed_loop::`.

mod common;

mod bench;
mod closed_loop;
mod denoiser;
mod encoder;
mod layers;
mod method;
mod model;
mod route;
mod run;
mod sampling;
mod scene;
mod training;
mod wosac;
