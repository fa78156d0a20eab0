//! MDG inference latency per scene (encoder plus every denoising step), on
//! built-in scenes with 32 and 64 agents, one-step and 5-step (along time)
//! schedules, for both presets; and training samples/s for `cpu-small`.
//! Weights are freshly initialised: latency does not depend on their values.
//! The paper preset takes seconds per scene here, so the whole run takes
//! several minutes; `-- cpu_small` runs the small preset only.
//!
//! The `mdg_replan` group splits one closed-loop replan of the shipped
//! checkpoint at its batch shape for 64 driven vehicles (4 scenes of 32
//! rows) into the encoder's pass and one denoising step.
//!
//! The `matmul_precision` group times the denoiser's dense products at the
//! shipped checkpoint's shapes (one scene: 32 agents x 40 action steps =
//! 1,280 rows, width 64, feed-forward 128) in f32, bf16 and f16 (candle's
//! CPU products) and with the weights quantised to Q8_0 and Q4_0 (candle's
//! `QMatMul`): whether lower precision would buy MDG speed on this CPU.
//! Throughput is in floating-point operations (2 m k n per product).
//!
//! `cargo bench -p mdgsim-policy --bench inference`

mod common;

use std::hint::black_box;
use std::path::Path;

use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use criterion::{Criterion, Throughput, criterion_group};
use mdgsim_policy::data::sources::BuiltinScenes;
use mdgsim_policy::model::checkpoint;
use mdgsim_policy::train::trainer::Trainer;
use mdgsim_policy::{Mdg, MdgConfig, Schedule};

/// The allocator of the Python extension (`crates/python`), which runs
/// training and sampling for users.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn bench_inference(c: &mut Criterion) {
    let dev = Device::Cpu;
    let mut group = c.benchmark_group("mdg_inference_per_scene");
    group.sample_size(10);
    for (preset, base) in [
        ("cpu_small", MdgConfig::cpu_small()),
        ("paper", MdgConfig::paper()),
    ] {
        for agents in [32usize, 64] {
            let config = MdgConfig {
                agents,
                ..base.clone()
            };
            let vm = VarMap::new();
            let model = Mdg::new(&config, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
            let scenes = BuiltinScenes::default().batch(0, 1, &config).unwrap();
            let prepared = model.prepare(&scenes, &dev).unwrap();
            let (n, ta, k) = (config.agents, config.action_steps(), config.levels as u8);
            for (name, schedule) in [
                ("one_step", Schedule::one_step(n, ta, k)),
                ("time_5_step", Schedule::along_time(n, ta, k, 5).unwrap()),
            ] {
                group.bench_function(format!("{preset}/{agents}_agents/{name}"), |b| {
                    b.iter(|| black_box(model.sample(&prepared, &schedule, 0).unwrap()))
                });
            }
        }
    }
    group.finish();
}

/// One replan's model work for 64 driven vehicles: 4 scenes of the shipped
/// checkpoint's 32 rows (the closed-loop controller's groups of 16 driven
/// rows and 16 context rows) of dense built-in scenes.
fn bench_replan(c: &mut Criterion) {
    let dev = Device::Cpu;
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    let model = checkpoint::load_model(&file).unwrap().0;
    let config = model.config.clone();
    let builtin = BuiltinScenes {
        densities: vec![4.0],
        ..Default::default()
    };
    let scenes = builtin.batch(0, 4, &config).unwrap();
    let prepared = model.prepare(&scenes, &dev).unwrap();
    let (n, ta, k) = (config.agents, config.action_steps(), config.levels as u8);
    let schedule = Schedule::one_step(n, ta, k);
    let ctx = model.contexts(&prepared).unwrap();
    let rows = prepared.scenes() * n;
    let z = candle_core::Tensor::zeros((rows, ta, 2), DType::F32, &dev).unwrap();
    let levels = vec![k; rows * ta];
    let mut group = c.benchmark_group("mdg_replan");
    group.sample_size(10);
    group.bench_function("encoder/4_scenes", |b| {
        b.iter(|| black_box(model.contexts(&prepared).unwrap()))
    });
    group.bench_function("denoise_step/4_scenes", |b| {
        b.iter(|| black_box(model.denoise(&z, &levels, &ctx).unwrap()))
    });
    group.bench_function("one_step_sample/4_scenes", |b| {
        b.iter(|| black_box(model.sample(&prepared, &schedule, 0).unwrap()))
    });
    group.finish();
}

fn bench_training(c: &mut Criterion) {
    let dev = Device::Cpu;
    let config = MdgConfig::cpu_small();
    let batch = 4;
    let vm = VarMap::new();
    let model = Mdg::new(&config, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let mut trainer = Trainer::new(model, vm, 0).unwrap();
    let scenes = BuiltinScenes::default().batch(0, batch, &config).unwrap();
    let mut group = c.benchmark_group("mdg_training");
    group.sample_size(10);
    group.throughput(Throughput::Elements(batch as u64));
    group.bench_function("cpu_small/batch_4", |b| {
        b.iter(|| black_box(trainer.step(&scenes, &dev).unwrap()))
    });
    group.finish();
}

/// The denoiser's dense products `[rows, k] x [k, n]` in each precision.
fn bench_matmul_precision(c: &mut Criterion) {
    use candle_core::Module;
    use candle_core::quantized::{GgmlDType, QMatMul, QTensor};
    let dev = Device::Cpu;
    let mut group = c.benchmark_group("matmul_precision");
    group.sample_size(20);
    // Attention projections, then the feed-forward's two products.
    for (m, k, n) in [
        (1280usize, 64usize, 64usize),
        (1280, 64, 128),
        (1280, 128, 64),
    ] {
        let x = candle_core::Tensor::randn(0f32, 1.0, (m, k), &dev).unwrap();
        let w = candle_core::Tensor::randn(0f32, 1.0, (n, k), &dev).unwrap();
        group.throughput(Throughput::Elements((2 * m * k * n) as u64));
        let shape = format!("{m}x{k}x{n}");
        for dtype in [DType::F32, DType::BF16, DType::F16] {
            let (x, w) = (x.to_dtype(dtype).unwrap(), w.to_dtype(dtype).unwrap());
            group.bench_function(format!("{shape}/{dtype:?}"), |b| {
                b.iter(|| black_box(x.matmul(&w.t().unwrap()).unwrap()))
            });
        }
        for q in [GgmlDType::Q8_0, GgmlDType::Q4_0] {
            let qm = QMatMul::from_qtensor(QTensor::quantize(&w, q).unwrap()).unwrap();
            group.bench_function(format!("{shape}/{q:?}"), |b| {
                b.iter(|| black_box(qm.forward(&x).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_inference,
    bench_replan,
    bench_matmul_precision,
    bench_training
);

/// Runs in the extension's environment ([`common::run_in_extension_env`]).
fn main() {
    common::run_in_extension_env(benches);
}
