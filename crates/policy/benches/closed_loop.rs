//! MDG in the loop: simulator steps per second of wall time with MDG
//! (the shipped `cpu-small` checkpoint) driving 64 vehicles of a dense
//! built-in intersection, and 256 vehicles of three dense arterials side
//! by side, at 1 Hz with reuse and route guidance, its defaults; 20 steps
//! (two plans) per iteration, so the latency per replan is half an
//! iteration. IDM driving the same vehicles is measured beside it.
//! Throughput is in agent-steps.
//!
//! `cargo bench -p mdgsim-policy --bench closed_loop`

mod common;

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group};
use mdgsim_env::builtin::{Family, generate_with_density, tiled};
use mdgsim_env::sim::{Controller, Policy, Selector, SimConfig, Simulator};
use mdgsim_policy::closed_loop::controller::{ControllerOptions, MdgController};
use mdgsim_policy::model::checkpoint;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const STEPS: usize = 20;

fn bench_closed_loop(c: &mut Criterion) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    let model = Arc::new(checkpoint::load_model(&file).unwrap().0);
    let intersection = Arc::new(generate_with_density(Family::Intersection, 1_000_000, 4.0));
    // 126 vehicles per arterial valid at the current step: three side by side.
    let arterials = Arc::new(tiled(
        &generate_with_density(Family::Arterial, 1_000_000, 4.0),
        2,
        true,
        250.0,
    ));
    let mut group = c.benchmark_group("mdg_closed_loop");
    group.sample_size(10);
    for (scenario, agents) in [(intersection, 64usize), (arterials, 256)] {
        group.throughput(Throughput::Elements((agents * STEPS) as u64));
        for (name, controller) in [("mdg_1hz", Controller::Policy), ("idm", Controller::Idm)] {
            let config = SimConfig {
                controlled: vec![Selector::Vehicles],
                max_controlled: Some(agents),
                controller,
                horizon: Some(STEPS),
                keep_metrics_history: false,
                ..Default::default()
            };
            let mut sim = Simulator::new(scenario.clone(), config).unwrap();
            assert_eq!(
                sim.selected().len(),
                agents,
                "the scene must hold {agents} vehicles"
            );
            let mut mdg = MdgController::new(model.clone(), ControllerOptions::default()).unwrap();
            group.bench_function(format!("{name}/{agents}_agents"), |b| {
                b.iter(|| {
                    sim.reset().unwrap();
                    mdg.reset();
                    while !sim.done() {
                        let p = (controller == Controller::Policy)
                            .then_some(&mut mdg as &mut dyn Policy);
                        sim.step(&[], &[], p).unwrap();
                    }
                    black_box(sim.states()[0])
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_closed_loop);

/// Runs in the extension's environment ([`common::run_in_extension_env`]).
fn main() {
    common::run_in_extension_env(benches);
}
