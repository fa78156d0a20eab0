//! The integration tests of `mdgsim-env`, one binary (one link of the
//! crate) with a module per area. Run one area with
//! `cargo test -p mdgsim-env --test it mutation::`.

mod common;

mod bad_input;
mod batch;
mod builtin;
mod dataset;
mod fixtures;
mod idm;
mod later_agents;
mod metrics;
mod mutation;
mod nuplan;
mod policy;
mod properties;
mod rl;
mod roundtrip;
mod sim_errors;
mod sim_fixture;
mod wosac;
