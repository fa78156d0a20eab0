//! Seeded mutation testing of the loaders: bit flips, truncations,
//! protobuf field-level mutations (inside TFRecord framing with both CRCs
//! recomputed, so that the decoder sees them), JSON value-level and
//! byte-level mutations. Every input must give a scenario or an error,
//! never a panic; a sample of the decoded scenarios is also simulated.
//!
//! `MDGSIM_FUZZ_CASES` sets the number of inputs (default 3,000 for CI;
//! the closing note's 100,000-input run: `MDGSIM_FUZZ_CASES=100000 cargo
//! test --release -p mdgsim-env --test it mutation:: -- --nocapture`).

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::io::{
    JsonFlavor, TfRecordReader, TfRecordWriter, decode_scenario, encode_scenario,
    parse_json_scenario,
};
use mdgsim_env::scenario::Scenario;
use mdgsim_env::sim::{SimConfig, Simulator};
use serde_json::{Value, json};

/// xorshift64*: small, seeded, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn cases() -> usize {
    std::env::var("MDGSIM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3000)
}

/// A GPUDrive-layout JSON document of `s` (written here, independently of the loader).
fn to_json(s: &Scenario) -> Value {
    let objects: Vec<Value> = s
        .tracks
        .iter()
        .map(|t| {
            json!({
                "id": t.id,
                "type": t.object_type.as_str(),
                "position": t.states.iter().map(|x| json!({"x": x.x, "y": x.y, "z": x.z})).collect::<Vec<_>>(),
                "heading": t.states.iter().map(|x| x.heading).collect::<Vec<_>>(),
                "velocity": t.states.iter().map(|x| json!({"x": x.vx, "y": x.vy})).collect::<Vec<_>>(),
                "valid": t.states.iter().map(|x| x.valid).collect::<Vec<_>>(),
                "length": t.states.iter().find(|x| x.valid).map_or(4.0, |x| x.length),
                "width": t.states.iter().find(|x| x.valid).map_or(2.0, |x| x.width),
                "height": 1.5,
            })
        })
        .collect();
    let pts = |p: &[mdgsim_env::scenario::MapPoint]| {
        p.iter()
            .map(|q| json!({"x": q.x, "y": q.y, "z": q.z}))
            .collect::<Vec<_>>()
    };
    let mut roads: Vec<Value> = Vec::new();
    for l in &s.map.lanes {
        roads.push(json!({"id": l.id, "type": "lane", "geometry": pts(&l.polyline)}));
    }
    for e in &s.map.road_edges {
        roads.push(json!({"id": e.id, "type": "road_edge", "geometry": pts(&e.polyline)}));
    }
    for c in &s.map.crosswalks {
        roads.push(json!({"id": c.id, "type": "crosswalk", "geometry": pts(&c.polygon)}));
    }
    for st in &s.map.stop_signs {
        roads.push(json!({"id": st.id, "type": "stop_sign", "geometry": pts(std::slice::from_ref(&st.position))}));
    }
    json!({
        "scenario_id": s.scenario_id,
        "objects": objects,
        "roads": roads,
        "tl_states": {},
        "metadata": {"sdc_track_index": s.sdc_track_index},
    })
}

fn mutate_bytes(rng: &mut Rng, mut b: Vec<u8>) -> Vec<u8> {
    match rng.below(5) {
        0 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
        }
        1 => b.truncate(rng.below(b.len())),
        2 => {
            // A varint-sized run overwritten with random bytes (field values, tags, lengths).
            let i = rng.below(b.len());
            for k in i..(i + 1 + rng.below(10)).min(b.len()) {
                b[k] = rng.next() as u8;
            }
        }
        3 => {
            let i = rng.below(b.len());
            let n = rng.below(64).min(b.len() - i);
            b.drain(i..i + n);
        }
        _ => {
            let i = rng.below(b.len());
            let extra: Vec<u8> = (0..1 + rng.below(16)).map(|_| rng.next() as u8).collect();
            b.splice(i..i, extra);
        }
    }
    b
}

fn random_leaf(rng: &mut Rng) -> Value {
    match rng.below(9) {
        0 => json!(-10000.0),
        1 => json!(1e300),
        2 => json!(-1),
        3 => json!(0),
        4 => json!("NaN"),
        5 => Value::Null,
        6 => json!([]),
        7 => json!({}),
        _ => json!(u64::MAX),
    }
}

/// Replaces, deletes or retypes one value somewhere in the document.
fn mutate_json(rng: &mut Rng, v: &mut Value, depth: usize) {
    match v {
        Value::Object(m) if !m.is_empty() => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let k = &keys[rng.below(keys.len())];
            if depth > 0 && rng.below(6) == 0 {
                m.remove(k);
            } else if rng.below(4) == 0 {
                m.insert(k.clone(), random_leaf(rng));
            } else {
                mutate_json(rng, m.get_mut(k).unwrap(), depth + 1);
            }
        }
        Value::Array(a) if !a.is_empty() => {
            let i = rng.below(a.len());
            if rng.below(8) == 0 {
                a.remove(i);
            } else if rng.below(4) == 0 {
                a[i] = random_leaf(rng);
            } else {
                mutate_json(rng, &mut a[i], depth + 1);
            }
        }
        _ => *v = random_leaf(rng),
    }
}

fn framed(payload: &[u8]) -> Vec<u8> {
    let mut w = TfRecordWriter::new(Vec::new());
    w.write_record(payload).unwrap();
    w.into_inner().unwrap()
}

/// Decodes one framed input; a decoded scenario is simulated a few steps when `simulate`.
fn run_womd(bytes: &[u8], simulate: bool) {
    let mut r = TfRecordReader::new(Cursor::new(bytes.to_vec()), "fuzz.tfrecord");
    let mut buf = Vec::new();
    while let Ok(true) = r.read_record(&mut buf) {
        if let Ok(s) = decode_scenario(&buf, "fuzz.tfrecord", 0) {
            exercise(s, simulate);
        }
    }
}

fn exercise(s: Scenario, simulate: bool) {
    if !simulate {
        return;
    }
    if let Ok(mut sim) = Simulator::new(Arc::new(s), SimConfig::reactive()) {
        for _ in 0..3 {
            if sim.done() || sim.step(&[], &[], None).is_err() {
                break;
            }
        }
    }
}

#[test]
fn mutated_inputs_never_panic() {
    let base = generate(Family::Intersection, 11);
    let proto = encode_scenario(&base);
    let mut womd = vec![proto];
    let shared = std::env::var_os("MDGSIM_SHARED_DATA")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
            std::path::PathBuf::from,
        )
        .join("womd/motion_data_one_scenario.tfrecord");
    if let Ok(file) = std::fs::read(&shared) {
        // The real record's payload: 8-byte length, 4-byte CRC, payload, 4-byte CRC.
        let n = u64::from_le_bytes(file[..8].try_into().unwrap()) as usize;
        womd.push(file[12..12 + n].to_vec());
    }
    let json_doc = to_json(&generate(Family::TJunction, 5));
    let json_text = serde_json::to_vec(&json_doc).unwrap();
    assert!(
        parse_json_scenario(
            std::str::from_utf8(&json_text).unwrap(),
            "base.json",
            JsonFlavor::GpuDrive
        )
        .is_ok()
    );

    let n = cases();
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let (mut panics, mut decoded) = (Vec::new(), 0usize);
    for case in 0..n {
        let simulate = case % 50 == 0;
        let kind = case % 4;
        let result = catch_unwind(AssertUnwindSafe(|| -> bool {
            match kind {
                // Payload mutations with valid framing (CRCs recomputed).
                0 | 1 => {
                    let src = &womd[rng.below(womd.len())];
                    let payload = mutate_bytes(&mut rng, src.clone());
                    let ok = decode_scenario(&payload, "fuzz", 0).is_ok();
                    run_womd(&framed(&payload), simulate);
                    ok
                }
                // Framing mutations (the CRCs must catch them).
                2 => {
                    let src = &womd[rng.below(womd.len())];
                    let bytes = mutate_bytes(&mut rng, framed(src));
                    run_womd(&bytes, false);
                    false
                }
                // JSON: value-level or byte-level.
                _ => {
                    let bytes = if rng.below(2) == 0 {
                        let mut doc = json_doc.clone();
                        for _ in 0..1 + rng.below(3) {
                            mutate_json(&mut rng, &mut doc, 0);
                        }
                        serde_json::to_vec(&doc).unwrap()
                    } else {
                        mutate_bytes(&mut rng, json_text.clone())
                    };
                    let flavor = if rng.below(2) == 0 {
                        JsonFlavor::GpuDrive
                    } else {
                        JsonFlavor::Nocturne
                    };
                    match std::str::from_utf8(&bytes) {
                        Ok(text) => match parse_json_scenario(text, "fuzz.json", flavor) {
                            Ok(s) => {
                                exercise(s, simulate);
                                true
                            }
                            Err(_) => false,
                        },
                        Err(_) => false,
                    }
                }
            }
        }));
        match result {
            Ok(ok) => decoded += ok as usize,
            Err(_) => panics.push(case),
        }
    }
    println!(
        "{n} mutated inputs: {decoded} decoded, {} panics",
        panics.len()
    );
    assert!(panics.is_empty(), "panics on cases {panics:?}");
}
