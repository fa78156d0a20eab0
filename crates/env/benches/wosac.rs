//! WOSAC scoring speed: the official test submission (32 rollouts of the
//! shared WOMD scenario, 50 sim agents, 4 evaluated) scored under the 2025
//! config, one scenario per iteration on one thread. Skipped without
//! `../shared/data` (there is no other real submission to score).
//!
//! `cargo bench -p mdgsim-env --bench wosac`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use mdgsim_env::wosac;

fn shared(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    p.exists().then_some(p)
}

fn bench_score(c: &mut Criterion) {
    let (Some(sub), Some(scen)) = (
        shared("wosac/test_submission.binproto"),
        shared("womd/motion_data_one_scenario.tfrecord"),
    ) else {
        eprintln!("no ../shared/data: nothing to score");
        return;
    };
    let sub = wosac::read_submission(&sub).unwrap();
    let scene = wosac::read_log_scenes(&scen, None).unwrap().remove(0).1;
    let config = wosac::MetricsConfig::challenge_2025();
    let rollouts = &sub.scenario_rollouts[0];
    let mut group = c.benchmark_group("wosac");
    group.sample_size(20);
    group.bench_function("score_32_rollouts", |b| {
        b.iter(|| black_box(wosac::scenario_metrics(&scene, rollouts, &config).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench_score);
criterion_main!(benches);
