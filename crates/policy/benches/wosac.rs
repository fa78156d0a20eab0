//! Sim Agents simulate-and-score: 32 rollouts of every sim agent of one
//! scenario, scored under the 2025 config, one thread. Constant velocity
//! and IDM on a held-out built-in scene and (with `../shared/data`) on the
//! real WOMD scene; MDG (1 Hz, reuse, the shipped weights) on the built-in
//! scene, whose 32 closed-loop rollouts take seconds, so the whole run
//! takes a few minutes. Scoring alone: `cargo bench -p mdgsim-env --bench wosac`.
//!
//! `cargo bench -p mdgsim-policy --bench wosac`

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::wosac::{self, LogScene, MetricsConfig};
use mdgsim_policy::model::checkpoint;
use mdgsim_policy::wosac::{SimAgentPolicy, WosacJob, WosacOptions, score_jobs};

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn jobs() -> Vec<(&'static str, WosacJob)> {
    let scenario = Arc::new(generate(Family::Intersection, 1_000_000));
    let scene = Arc::new(LogScene::from_scenario(&scenario).unwrap());
    let mut out = vec![(
        "builtin",
        WosacJob {
            index: 0,
            scenario,
            scene,
        },
    )];
    let real = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/womd/motion_data_one_scenario.tfrecord");
    if real.exists() {
        let (scenario, scene) = wosac::read_log_scenes(&real, None).unwrap().remove(0);
        out.push((
            "womd",
            WosacJob {
                index: 0,
                scenario: Arc::new(scenario),
                scene: Arc::new(scene),
            },
        ));
    }
    out
}

fn bench_simulate_and_score(c: &mut Criterion) {
    let config = MetricsConfig::challenge_2025();
    let options = WosacOptions::default();
    let weights = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    let model = Arc::new(checkpoint::load_model(&weights).unwrap().0);
    let mdg = SimAgentPolicy::from_name("mdg", Some(model)).unwrap();
    let mut group = c.benchmark_group("wosac_simulate_and_score");
    group.sample_size(10);
    for (name, job) in jobs() {
        let one = std::slice::from_ref(&job);
        for policy in [&SimAgentPolicy::ConstantVelocity, &SimAgentPolicy::Idm] {
            group.bench_function(format!("{}/{name}", policy.name()), |b| {
                b.iter(|| black_box(score_jobs(one, policy, &config, &options, 1, false).unwrap()))
            });
        }
        if name == "builtin" {
            group.bench_function(format!("mdg/{name}"), |b| {
                b.iter(|| black_box(score_jobs(one, &mdg, &config, &options, 1, false).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_simulate_and_score);
criterion_main!(benches);
