//! A fingerprint of MDG traffic in closed loop, for checking that a change
//! to the model's code (or to how it is built) keeps every plan the same
//! bits:
//!
//! ```sh
//! cargo run --release -p mdgsim-policy --example mdg_fingerprint
//! ```
//!
//! The shipped `cpu-small` checkpoint drives the vehicles of three dense
//! built-in scenes (64 of an intersection, 48 of an arterial, 40 of a
//! roundabout) for 30 steps with the controller's defaults (1 Hz, reuse,
//! route guidance, keeping apart). The states after every step are hashed
//! by their bits with std's `DefaultHasher`, as `sim_fingerprint` does in
//! crates/env (comparable between builds of one Rust release); the wall
//! time of the whole run is printed beside it.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate_with_density};
use mdgsim_env::sim::{Controller, Policy, Selector, SimConfig, Simulator};
use mdgsim_policy::closed_loop::controller::{ControllerOptions, MdgController};
use mdgsim_policy::model::checkpoint;

fn run() -> Result<(), String> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    let model = Arc::new(checkpoint::load_model(&file).map_err(|e| e.to_string())?.0);
    let mut h = DefaultHasher::new();
    let start = std::time::Instant::now();
    for (family, seed, vehicles) in [
        (Family::Intersection, 1_000_000u64, 64usize),
        (Family::Arterial, 1_000_001, 48),
        (Family::Roundabout, 1_000_002, 40),
    ] {
        let scene = Arc::new(generate_with_density(family, seed, 4.0));
        let config = SimConfig {
            controlled: vec![Selector::Vehicles],
            max_controlled: Some(vehicles),
            controller: Controller::Policy,
            horizon: Some(30),
            keep_metrics_history: false,
            ..Default::default()
        };
        let err = |e: &dyn std::fmt::Display| format!("{}: {e}", family.name());
        let mut sim = Simulator::new(scene, config).map_err(|e| err(&e))?;
        let mut mdg =
            MdgController::new(model.clone(), ControllerOptions::default()).map_err(|e| err(&e))?;
        sim.reset().map_err(|e| err(&e))?;
        while !sim.done() {
            sim.step(&[], &[], Some(&mut mdg as &mut dyn Policy))
                .map_err(|e| err(&e))?;
            for s in sim.states() {
                for v in [s.x, s.y, s.heading, s.vx, s.vy] {
                    v.to_bits().hash(&mut h);
                }
                s.valid.hash(&mut h);
            }
        }
    }
    println!("fingerprint {:016x} in {:.2?}", h.finish(), start.elapsed());
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mdg_fingerprint: {e}");
            ExitCode::FAILURE
        }
    }
}
