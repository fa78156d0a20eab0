//! MDG in the loop: simulator steps per second of wall time with MDG
//! (the shipped `cpu-small` checkpoint) driving 64 vehicles of a dense
//! built-in intersection, and 256 vehicles of three dense arterials side
//! by side, with reuse and route guidance, its defaults, replanning at
//! 1 Hz (the default), 0.5 Hz and 0.25 Hz (`replan_every` 10, 20 and 40
//! steps); each iteration runs two plans' worth of steps (20, 40 or 80),
//! so the latency per replan is at most half an iteration. IDM driving
//! the same vehicles is measured beside it (20 steps). Throughput is in
//! agent-steps.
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

/// Plans per iteration.
const PLANS: usize = 2;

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
        for (name, controller, replan_every) in [
            ("mdg_1hz", Controller::Policy, 10),
            ("mdg_0.5hz", Controller::Policy, 20),
            ("mdg_0.25hz", Controller::Policy, 40),
            ("idm", Controller::Idm, 10),
        ] {
            let steps = PLANS * replan_every;
            group.throughput(Throughput::Elements((agents * steps) as u64));
            let config = SimConfig {
                controlled: vec![Selector::Vehicles],
                max_controlled: Some(agents),
                controller,
                horizon: Some(steps),
                keep_metrics_history: false,
                ..Default::default()
            };
            let mut sim = Simulator::new(scenario.clone(), config).unwrap();
            assert_eq!(
                sim.selected().len(),
                agents,
                "the scene must hold {agents} vehicles"
            );
            let options = ControllerOptions {
                replan_every,
                ..Default::default()
            };
            let mut mdg = MdgController::new(model.clone(), options).unwrap();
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
