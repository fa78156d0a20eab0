//! Decoding throughput: TFRecord framing + CRC checks + proto decode +
//! conversion to the scenario model, on the real WOMD fixture (or, when
//! `../shared/data` is absent, on a synthetic file of similar size), and
//! GPUDrive JSON parsing on its fixture; and opening a dataset of 10,000
//! synthetic scenarios in 10 shards once their record indexes exist, then
//! reading one scenario of it (`dataset`).
//!
//! `cargo bench -p mdgsim-env --bench decode`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mdgsim_env::ScenarioDataset;
use mdgsim_env::io::{
    DatasetConfig, JsonFlavor, TfRecordReader, TfRecordWriter, decode_scenario, encode_scenario,
    parse_json_scenario, write_scenarios,
};

#[path = "../tests/it/common/mod.rs"]
mod common;

fn shared(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    p.exists().then_some(p)
}

fn womd_bytes() -> (Vec<u8>, &'static str) {
    if let Some(p) = shared("womd/motion_data_one_scenario.tfrecord") {
        return (std::fs::read(p).unwrap(), "womd_fixture");
    }
    let mut w = TfRecordWriter::new(Vec::new());
    w.write_record(&encode_scenario(&common::synthetic(0, 128, 91, true)))
        .unwrap();
    (w.into_inner().unwrap(), "synthetic")
}

fn bench_womd(c: &mut Criterion) {
    let (bytes, name) = womd_bytes();
    let mut group = c.benchmark_group("womd_decode");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function(name, |b| {
        let mut buf = Vec::new();
        b.iter(|| {
            let mut r = TfRecordReader::new(&bytes[..], "bench");
            let mut n = 0;
            while r.read_record(&mut buf).unwrap() {
                black_box(decode_scenario(&buf, "bench", n).unwrap());
                n += 1;
            }
            n
        })
    });
    group.finish();
}

fn bench_json(c: &mut Criterion) {
    let Some(p) = shared("gpudrive/tfrecord-00000-of-01000_4.json") else {
        eprintln!("gpudrive fixture absent: skipping the JSON bench");
        return;
    };
    let text = std::fs::read_to_string(p).unwrap();
    let mut group = c.benchmark_group("gpudrive_json_parse");
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("gpudrive_fixture", |b| {
        b.iter(|| black_box(parse_json_scenario(&text, "bench", JsonFlavor::GpuDrive).unwrap()))
    });
    group.finish();
}

fn bench_dataset(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let scenes: Vec<_> = (0..8).map(|k| common::synthetic(k, 6, 91, true)).collect();
    let paths: Vec<PathBuf> = (0..10)
        .map(|s| {
            let p = dir.path().join(format!("train.tfrecord-{s:05}-of-00010"));
            write_scenarios(&p, (0..1000).map(|k| &scenes[(k + s) % 8]), false).unwrap();
            p
        })
        .collect();
    let config = DatasetConfig::default();
    // The first open builds and caches the indexes.
    assert_eq!(
        ScenarioDataset::open(&paths, &config).unwrap().len(),
        10_000
    );
    let mut group = c.benchmark_group("dataset");
    group.bench_function("open_10000_scenarios_10_shards", |b| {
        b.iter(|| black_box(ScenarioDataset::open(&paths, &config).unwrap().len()))
    });
    let uncached = DatasetConfig {
        cache_scenarios: 1,
        prefetch: 0,
        ..Default::default()
    };
    let ds = ScenarioDataset::open(&paths, &uncached).unwrap();
    let mut k = 0;
    group.bench_function("read_one_scenario_uncached", |b| {
        b.iter(|| {
            k = (k + 4999) % 10_000;
            black_box(ds.get(k).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, bench_womd, bench_json, bench_dataset);
criterion_main!(benches);
