//! Closed-loop episodes with every vehicle on IDM and every metric, the
//! work of criterion's `all_vehicles_idm` bench, in a plain program: for
//! counting instructions (a figure the noisy development VM cannot move),
//! e.g. with callgrind, counting only inside the episodes:
//!
//! ```sh
//! cargo build --release -p mdgsim-env --example idm_episodes
//! valgrind --tool=callgrind --toggle-collect='idm_episodes::episode' \
//!     target/release/examples/idm_episodes highway 3
//! ```
//!
//! Scenes: `highway` (a dense built-in highway, 71 tracks), `two_highways`
//! (two of them side by side, 142 tracks) or a path to a WOMD TFRecord
//! (its first scenario). The first episode also builds the lazy per-cell
//! lists of the map; the difference between runs of 1 and 3 episodes,
//! halved, is the cost of one later episode.

use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate_with_density, tiled};
use mdgsim_env::sim::{BackgroundMode, SimConfig, Simulator};
use mdgsim_env::{Scenario, load_scenario};

/// One episode from the start; returns its steps.
#[inline(never)]
fn episode(sim: &mut Simulator) -> mdgsim_env::Result<usize> {
    sim.reset()?;
    sim.run_to_end()?;
    std::hint::black_box(sim.metrics());
    Ok(sim.t())
}

fn scene(name: &str) -> Result<Scenario, String> {
    let dense = || generate_with_density(Family::Highway, 1, 4.0);
    match name {
        "highway" => Ok(dense()),
        "two_highways" => Ok(tiled(&dense(), 1, true, 150.0)),
        path => load_scenario(Path::new(path), None, 0).map_err(|e| e.to_string()),
    }
}

fn run(args: &[String]) -> Result<(), String> {
    let [name, episodes] = args else {
        return Err("usage: idm_episodes SCENE EPISODES (SCENE: highway, two_highways or a WOMD TFRecord path)".into());
    };
    let episodes: usize = episodes
        .parse()
        .ok()
        .filter(|&n| (1..=10_000).contains(&n))
        .ok_or_else(|| {
            format!("EPISODES must be a whole number from 1 to 10000, got {episodes:?}")
        })?;
    let config = SimConfig {
        controlled: vec![],
        background: BackgroundMode::Idm,
        ..Default::default()
    };
    let mut sim = Simulator::new(Arc::new(scene(name)?), config).map_err(|e| e.to_string())?;
    let mut steps = 0;
    for _ in 0..episodes {
        steps += episode(&mut sim).map_err(|e| e.to_string())?;
    }
    println!("{name}: {episodes} episodes, {steps} steps");
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("idm_episodes: {e}");
            ExitCode::FAILURE
        }
    }
}
