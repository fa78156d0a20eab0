//! The main job: reactive (IDM) against non-reactive (log replay) traffic on
//! the built-in scenarios, with the SDC replaying its log in both modes.
//!
//! For each family, runs `--seeds N` scenarios (default 20) in both modes and
//! prints the vehicles' collision and off-road rates (per agent-step), their
//! mean displacement from the log, the SDC's collisions, and throughput.
//!
//! `cargo run --release -p mdgsim-env --example reactive_vs_log -- --seeds 20`

use std::sync::Arc;
use std::time::Instant;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::scenario::ObjectType;
use mdgsim_env::sim::{BackgroundMode, Controller, Selector, SimConfig, Simulator};

#[derive(Default)]
struct Tally {
    agent_steps: usize,
    collisions: usize,
    offroad: usize,
    offroad_valid: usize,
    displacement: f64,
    displacement_n: usize,
    sdc_collisions: usize,
    seconds: f64,
}

fn run(family: Family, seeds: u64, background: BackgroundMode) -> Tally {
    let mut t = Tally::default();
    for seed in 0..seeds {
        let s = Arc::new(generate(family, seed));
        let config = SimConfig {
            controlled: vec![Selector::Sdc],
            controller: Controller::Log,
            background,
            ..Default::default()
        };
        let start = Instant::now();
        let mut sim =
            Simulator::new(s.clone(), config).expect("built-in scenarios have lanes and an SDC");
        let sdc = s.sdc_track_index.expect("an SDC");
        let mut sdc_hit = false;
        while !sim.done() {
            sim.step(&[], &[], None).expect("no external agents");
            let m = sim.metrics();
            for i in 0..s.tracks.len() {
                if !sim.states()[i].valid || s.tracks[i].object_type != ObjectType::Vehicle {
                    continue;
                }
                t.agent_steps += 1;
                t.collisions += usize::from(m.collision[i]);
                if m.offroad_valid[i] {
                    t.offroad_valid += 1;
                    t.offroad += usize::from(m.offroad[i]);
                }
                if m.log_displacement_valid[i] {
                    t.displacement += f64::from(m.log_displacement[i]);
                    t.displacement_n += 1;
                }
            }
            sdc_hit |= m.collision[sdc];
        }
        t.seconds += start.elapsed().as_secs_f64();
        t.sdc_collisions += usize::from(sdc_hit);
    }
    t
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = match args.iter().position(|a| a == "--seeds") {
        Some(k) => match args.get(k + 1).and_then(|v| v.parse().ok()) {
            Some(n) if n > 0 => n,
            _ => {
                eprintln!("reactive_vs_log: --seeds takes a positive integer");
                std::process::exit(2);
            }
        },
        None => 20,
    };
    println!(
        "mdgsim: reactive (IDM) vs non-reactive (log) traffic, {seeds} built-in scenarios per family, SDC on its log"
    );
    println!(
        "(vehicles only; collision and off-road per agent-step; * throughput includes building each simulator)\n"
    );
    println!(
        "{:<13} {:<9} {:>12} {:>10} {:>10} {:>12} {:>14} {:>16}",
        "family",
        "traffic",
        "agent-steps",
        "collision",
        "off-road",
        "log ADE (m)",
        "SDC collided",
        "agent-steps/s*"
    );
    for family in Family::ALL {
        for (name, mode) in [("log", BackgroundMode::Log), ("idm", BackgroundMode::Idm)] {
            let t = run(family, seeds, mode);
            println!(
                "{:<13} {:<9} {:>12} {:>9.3}% {:>9.3}% {:>12.2} {:>11}/{:<2} {:>16.0}",
                family.name(),
                name,
                t.agent_steps,
                100.0 * t.collisions as f64 / t.agent_steps.max(1) as f64,
                100.0 * t.offroad as f64 / t.offroad_valid.max(1) as f64,
                t.displacement / t.displacement_n.max(1) as f64,
                t.sdc_collisions,
                seeds,
                t.agent_steps as f64 / t.seconds
            );
        }
    }
}
