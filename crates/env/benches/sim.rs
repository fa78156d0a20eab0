//! Simulator throughput, reported as steps/s (criterion's element
//! throughput is set to agent-steps, the number of live agents per step):
//!
//! - (a) log replay with collision and off-road metrics;
//! - (b) every vehicle on IDM with collision, off-road and all metrics;
//! - (c) scaling: IDM on built-in highway scenes of growing density, then
//!   several dense highways side by side (agents), and with growing maps
//!   (extra copies of the map away from the traffic);
//! - (d) the batched stepper on 1 and 2 threads (16 built-in scenes);
//! - (e) observations alone: every vehicle of a scene observed once, with
//!   the default settings, at a step of an IDM rollout (the RL envs'
//!   largest cost);
//! - (f) the Rust work under one step of the PettingZoo env that
//!   `benches/python_env.py` times: 64 controlled vehicles of the dense
//!   built-in highway (density 6), IDM background, no terminations; the
//!   step and the observations, without the Python layer (resets excluded,
//!   as there).
//!
//! On the WOMD fixture (83 tracks, 19,628 map points; skipped when
//! `../shared/data` is absent), a dense built-in highway (71 tracks) and two
//! such highways side by side (142 tracks).
//!
//! `cargo bench -p mdgsim-env --bench sim`

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mdgsim_env::builtin::{Family, generate_with_density, tiled};
use mdgsim_env::sim::{BackgroundMode, BatchSimulator, SimConfig, Simulator};
use mdgsim_env::{Scenario, load_scenario};

fn womd() -> Option<Arc<Scenario>> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/womd/motion_data_one_scenario.tfrecord");
    p.exists()
        .then(|| Arc::new(load_scenario(&p, None, 0).unwrap()))
}

/// Live agent-steps of one episode.
fn agent_steps(s: &Arc<Scenario>, config: &SimConfig) -> u64 {
    let mut sim = Simulator::new(s.clone(), config.clone()).unwrap();
    let mut n = 0;
    while !sim.done() {
        sim.step(&[], &[], None).unwrap();
        n += sim.states().iter().filter(|s| s.valid).count() as u64;
    }
    n
}

fn episode(sim: &mut Simulator) {
    sim.reset().unwrap();
    sim.run_to_end().unwrap();
    black_box(sim.metrics());
}

fn scenes() -> Vec<(String, Arc<Scenario>)> {
    let mut v = Vec::new();
    if let Some(s) = womd() {
        v.push(("womd_fixture".to_string(), s));
    }
    let dense = Arc::new(generate_with_density(Family::Highway, 1, 4.0));
    v.push((format!("highway_{}tracks", dense.tracks.len()), dense));
    let big = big_highway();
    v.push((format!("two_highways_{}tracks", big.tracks.len()), big));
    v
}

fn bench_modes(c: &mut Criterion) {
    for (mode, background) in [
        ("log_replay", BackgroundMode::Log),
        ("all_vehicles_idm", BackgroundMode::Idm),
    ] {
        let mut group = c.benchmark_group(mode);
        group.sample_size(20);
        for (name, s) in scenes() {
            let config = SimConfig {
                controlled: vec![],
                background,
                ..Default::default()
            };
            group.throughput(Throughput::Elements(agent_steps(&s, &config)));
            let mut sim = Simulator::new(s.clone(), config).unwrap();
            group.bench_function(&name, |b| b.iter(|| episode(&mut sim)));
        }
        group.finish();
    }
}

fn bench_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("scaling_idm_highway");
    group.sample_size(10);
    // Density grows the traffic on one highway up to its capacity; beyond
    // it, copies of the densest highway side by side.
    let densest = generate_with_density(Family::Highway, 2, 4.0);
    let scenes = [0.5f32, 1.0, 2.0]
        .into_iter()
        .map(|d| generate_with_density(Family::Highway, 2, d))
        .chain([0usize, 1, 3].map(|c| tiled(&densest, c, true, 150.0)));
    for (k, s) in scenes.enumerate() {
        let s = Arc::new(s);
        let config = SimConfig::reactive();
        let steps = agent_steps(&s, &config);
        group.throughput(Throughput::Elements(steps));
        let mut sim = Simulator::new(s.clone(), config).unwrap();
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{}tracks", s.tracks.len())),
            &k,
            |b, _| b.iter(|| episode(&mut sim)),
        );
    }
    group.finish();
}

/// A built-in highway with about 128 or more tracks: two copies of a dense
/// highway side by side (one highway saturates at about 85 vehicles).
fn big_highway() -> Arc<Scenario> {
    Arc::new(tiled(
        &generate_with_density(Family::Highway, 1, 4.0),
        1,
        true,
        150.0,
    ))
}

fn bench_map_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("scaling_map_points_idm_highway");
    group.sample_size(10);
    let base = generate_with_density(Family::Highway, 2, 2.0);
    for copies in [1usize, 3, 7, 15, 21] {
        let s = Arc::new(tiled(&base, copies, false, 150.0));
        let config = SimConfig::reactive();
        group.throughput(Throughput::Elements(agent_steps(&s, &config)));
        let mut sim = Simulator::new(s.clone(), config).unwrap();
        let points = s.map.num_polyline_points();
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{points}points")),
            &copies,
            |b, _| b.iter(|| episode(&mut sim)),
        );
    }
    group.finish();
}

fn bench_batch(c: &mut Criterion) {
    let mut group = c.benchmark_group("batched_idm");
    group.sample_size(10);
    let config = SimConfig::reactive();
    let scenes: Vec<Arc<Scenario>> = (0..16u64)
        .map(|k| {
            Arc::new(generate_with_density(
                Family::ALL[(k % 3) as usize],
                10 + k,
                2.0,
            ))
        })
        .collect();
    let steps: u64 = scenes.iter().map(|s| agent_steps(s, &config)).sum();
    group.throughput(Throughput::Elements(steps));
    for threads in [1usize, 2] {
        let sims = scenes
            .iter()
            .map(|s| Simulator::new(s.clone(), config.clone()).unwrap())
            .collect();
        let mut batch = BatchSimulator::new(sims, Some(threads)).unwrap();
        group.bench_function(format!("16_scenes_{threads}_threads"), |b| {
            b.iter(|| {
                for sim in batch.sims_mut() {
                    sim.reset().unwrap();
                }
                while !batch.sims().iter().all(|s| s.done()) {
                    black_box(batch.step_all(false).unwrap());
                }
            })
        });
    }
    group.finish();
}

fn bench_observe(c: &mut Criterion) {
    use mdgsim_env::rl::observation::ObsScratch;
    use mdgsim_env::rl::{MapChunks, ObsConfig, ObsLayout};
    let mut group = c.benchmark_group("observe");
    let obs = ObsConfig::default();
    let layout = ObsLayout::new(&obs);
    let (lo, hi) = layout.bounds();
    let mut cases = vec![(
        "highway_density_6".to_string(),
        Arc::new(generate_with_density(Family::Highway, 1, 6.0)),
    )];
    if let Some(s) = womd() {
        cases.push(("womd_fixture".to_string(), s));
    }
    for (name, s) in cases {
        let chunks = MapChunks::new(&s.map, &obs);
        let mut sim = Simulator::new(s.clone(), SimConfig::reactive()).unwrap();
        for _ in 0..20 {
            sim.step(&[], &[], None).unwrap();
        }
        let agents: Vec<usize> = (0..s.tracks.len())
            .filter(|&i| sim.states()[i].valid)
            .collect();
        let mut scratch = ObsScratch::default();
        let mut out = vec![0f32; layout.dim];
        group.throughput(Throughput::Elements(agents.len() as u64));
        group.bench_function(format!("{name}_{}_agents", agents.len()), |b| {
            b.iter(|| {
                for &i in &agents {
                    layout.observe(&sim, &chunks, i, (&lo, &hi), &mut scratch, &mut out);
                    black_box(&out);
                }
            })
        });
    }
    group.finish();
}

fn bench_pettingzoo_core(c: &mut Criterion) {
    use mdgsim_env::rl::{EnvSpec, MapChunks, MultiAgentEnv};
    use mdgsim_env::sim::{MapIndex, Selector};
    use std::time::{Duration, Instant};
    let mut group = c.benchmark_group("pettingzoo_core");
    let spec = EnvSpec {
        controlled: vec![Selector::Vehicles],
        max_agents: Some(64),
        background: "idm".into(),
        terminate_on_collision: false,
        terminate_on_offroad: false,
        terminate_on_goal: false,
        ..Default::default()
    };
    let config = spec.into_config().unwrap();
    let s = Arc::new(generate_with_density(Family::Highway, 1, 6.0));
    let map = Arc::new(MapIndex::new(&s));
    let chunks = Arc::new(MapChunks::new(&s.map, &config.obs));
    let mut env = MultiAgentEnv::new(s.clone(), map, chunks, config).unwrap();
    let n = env.agents().len();
    let dim = env.action_scale().dim();
    // The bench's random actions in [-0.3, 0.3], from a fixed stream.
    let mut rng = mdgsim_env::rng::Rng::new(0, 0);
    let actions: Vec<f32> = (0..n * dim)
        .map(|_| (rng.next_u64() % 601) as f32 / 1000.0 - 0.3)
        .collect();
    let mut out = vec![0f32; n * env.layout().dim];
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function(
        format!("highway_{}tracks_{n}_agents", s.tracks.len()),
        |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    if env.episode_over() {
                        env.reset().unwrap();
                    }
                    let t = Instant::now();
                    env.step(&actions).unwrap();
                    env.observe(&mut out);
                    spent += t.elapsed();
                    black_box(&out);
                }
                spent
            })
        },
    );
    group.finish();
}

criterion_group!(
    benches,
    bench_modes,
    bench_scaling,
    bench_map_scaling,
    bench_batch,
    bench_observe,
    bench_pettingzoo_core
);
criterion_main!(benches);
