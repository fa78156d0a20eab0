//! Decoding throughput: TFRecord framing + CRC checks + proto decode +
//! conversion to the scenario model, on the real WOMD fixture (or, when
//! `../shared/data` is absent, on a synthetic file of similar size), and
//! GPUDrive JSON parsing on its fixture.
//!
//! `cargo bench -p mdgsim-env --bench decode`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mdgsim_env::io::{
    JsonFlavor, TfRecordReader, TfRecordWriter, decode_scenario, encode_scenario,
    parse_json_scenario,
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

criterion_group!(benches, bench_womd, bench_json);
criterion_main!(benches);
