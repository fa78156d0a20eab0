//! A fingerprint of closed-loop rollouts and their metrics, for checking
//! that a change to the simulator (or to how it is built) keeps every
//! result the same bits:
//!
//! ```sh
//! cargo run --release -p mdgsim-env --example sim_fingerprint [-- WOMD_TFRECORD]
//! ```
//!
//! Every built-in family at density 4 and two dense highways side by side
//! (and the first scenario of a WOMD TFRecord, when given), each with
//! every vehicle on IDM, run for two episodes. Each step's states (their
//! bits) and metrics (their `Debug` text, which writes every float so that
//! it reads back exactly) are hashed with std's `DefaultHasher`, so two
//! builds are comparable when they use the same Rust release.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate_with_density, tiled};
use mdgsim_env::load_scenario;
use mdgsim_env::sim::{BackgroundMode, SimConfig, Simulator};

/// The hash of two IDM episodes of `scene`.
fn fingerprint(scene: mdgsim_env::Scenario) -> mdgsim_env::Result<u64> {
    let mut h = DefaultHasher::new();
    let config = SimConfig {
        controlled: vec![],
        background: BackgroundMode::Idm,
        ..Default::default()
    };
    let mut sim = Simulator::new(Arc::new(scene), config)?;
    for _ in 0..2 {
        sim.reset()?;
        while !sim.done() {
            sim.step(&[], &[], None)?;
            for s in sim.states() {
                for v in [s.x, s.y, s.heading, s.vx, s.vy] {
                    v.to_bits().hash(&mut h);
                }
                s.valid.hash(&mut h);
            }
            format!("{:?}", sim.metrics()).hash(&mut h);
        }
    }
    Ok(h.finish())
}

fn run(args: &[String]) -> Result<(), String> {
    let mut scenes: Vec<(String, mdgsim_env::Scenario)> = Family::ALL
        .iter()
        .enumerate()
        .map(|(k, &f)| {
            let name = f.name().to_string();
            (name, generate_with_density(f, 1 + k as u64, 4.0))
        })
        .collect();
    let dense = generate_with_density(Family::Highway, 1, 4.0);
    scenes.push(("two_highways".into(), tiled(&dense, 1, true, 150.0)));
    match args {
        [] => {}
        [path] => {
            let s = load_scenario(Path::new(path), None, 0).map_err(|e| e.to_string())?;
            scenes.push((path.clone(), s));
        }
        _ => return Err("usage: sim_fingerprint [WOMD_TFRECORD]".into()),
    }
    let mut total = DefaultHasher::new();
    for (name, scene) in scenes {
        let h = fingerprint(scene).map_err(|e| format!("{name}: {e}"))?;
        println!("{name}: {h:016x}");
        h.hash(&mut total);
    }
    println!("total {:016x}", total.finish());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sim_fingerprint: {e}");
            ExitCode::FAILURE
        }
    }
}
