//! Bad input gets a clear error naming what is wrong, never a panic.

use crate::common;

use std::io::Write;
use std::path::{Path, PathBuf};

use mdgsim_env::io::{TfRecordWriter, encode_scenario};
use mdgsim_env::{CrcKind, Error, Format, Scenario, ScenarioReader, load_scenario};

fn three_record_file(dir: &Path) -> (PathBuf, Vec<u8>, Vec<usize>) {
    let mut w = TfRecordWriter::new(Vec::new());
    let mut starts = Vec::new();
    let mut at = 0;
    for seed in 0..3 {
        let payload = encode_scenario(&common::synthetic(seed, 4, 40, true));
        starts.push(at);
        at += 16 + payload.len();
        w.write_record(&payload).unwrap();
    }
    let bytes = w.into_inner().unwrap();
    let path = dir.join("three.tfrecord");
    std::fs::write(&path, &bytes).unwrap();
    (path, bytes, starts)
}

fn read_all(path: &Path) -> Vec<Result<Scenario, Error>> {
    ScenarioReader::open(path, None).unwrap().collect()
}

#[test]
fn flipped_payload_byte_names_record_and_crc() {
    let dir = tempfile::tempdir().unwrap();
    let (path, mut bytes, starts) = three_record_file(dir.path());
    bytes[starts[1] + 12 + 40] ^= 0x5a;
    std::fs::write(&path, &bytes).unwrap();
    let out = read_all(&path);
    assert!(out[0].is_ok());
    let err = out[1].as_ref().unwrap_err();
    assert!(
        matches!(
            err,
            Error::CorruptRecord {
                record: 1,
                which: CrcKind::Payload,
                ..
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("record 1") && msg.contains("payload CRC mismatch"),
        "{msg}"
    );
    assert_eq!(out.len(), 2, "reading stops after a corrupt record");
}

#[test]
fn flipped_length_byte_names_record_and_crc() {
    let dir = tempfile::tempdir().unwrap();
    let (path, mut bytes, starts) = three_record_file(dir.path());
    bytes[starts[2] + 1] ^= 0x01;
    std::fs::write(&path, &bytes).unwrap();
    let out = read_all(&path);
    let err = out[2].as_ref().unwrap_err();
    assert!(
        matches!(
            err,
            Error::CorruptRecord {
                record: 2,
                which: CrcKind::Length,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn truncated_file_says_which_record() {
    let dir = tempfile::tempdir().unwrap();
    let (path, bytes, starts) = three_record_file(dir.path());
    for cut in [
        starts[2] + 5,
        starts[2] + 10,
        starts[2] + 100,
        bytes.len() - 2,
    ] {
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let out = read_all(&path);
        assert!(out[0].is_ok() && out[1].is_ok());
        let err = out[2].as_ref().unwrap_err();
        assert!(
            matches!(err, Error::Truncated { record: 2, .. }),
            "cut {cut}: {err:?}"
        );
        assert!(err.to_string().contains("truncated at record 2"), "{err}");
        // Random access reports it too.
        let err = load_scenario(&path, None, 2).unwrap_err();
        assert!(err.to_string().contains("truncated at record 2"), "{err}");
    }
}

#[test]
fn truncated_gzip_file_says_which_record() {
    let dir = tempfile::tempdir().unwrap();
    let (_, bytes, _) = three_record_file(dir.path());
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&bytes).unwrap();
    let gz = gz.finish().unwrap();
    let path = dir.path().join("cut.tfrecord.gz");
    std::fs::write(&path, &gz[..gz.len() * 3 / 4]).unwrap();
    let out = read_all(&path);
    let err = out.last().unwrap().as_ref().unwrap_err();
    assert!(matches!(err, Error::Truncated { .. }), "{err:?}");
}

#[test]
fn non_tfrecord_file_is_rejected_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.tfrecord");
    std::fs::write(&path, "these are my notes, not a TFRecord file at all\n").unwrap();
    let err = load_scenario(&path, None, 0).unwrap_err();
    assert!(matches!(err, Error::Format { .. }), "{err:?}");
    assert!(err.to_string().contains("not a TFRecord file"), "{err}");
    // Shorter than one header.
    std::fs::write(&path, "abc").unwrap();
    let err = load_scenario(&path, None, 0).unwrap_err();
    assert!(err.to_string().contains("truncated at record 0"), "{err}");
}

#[test]
fn valid_record_that_is_not_a_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("junk.tfrecord");
    let mut w = TfRecordWriter::new(Vec::new());
    w.write_record(&encode_scenario(&common::synthetic(0, 2, 20, false)))
        .unwrap();
    // Wire type 7 does not exist.
    w.write_record(&[0x0f, 0x00, 0x01]).unwrap();
    std::fs::write(&path, w.into_inner().unwrap()).unwrap();
    let err = load_scenario(&path, None, 1).unwrap_err();
    assert!(matches!(err, Error::Decode { record: 1, .. }), "{err:?}");
    assert!(
        err.to_string()
            .contains("record 1: not a Scenario protobuf"),
        "{err}"
    );
}

#[test]
fn decodable_proto_with_bad_references_names_the_field() {
    let mut s = common::synthetic(0, 3, 20, false);
    s.sdc_track_index = Some(7);
    let bytes = encode_scenario(&s);
    let err = mdgsim_env::io::decode_scenario(&bytes, "mem", 4).unwrap_err();
    assert!(
        err.to_string()
            .contains("record 4: sdc_track_index: 7 is out of range for 3 tracks"),
        "{err}"
    );
}

fn json_fixture() -> serde_json::Value {
    serde_json::json!({
        "name": "tiny.json",
        "scenario_id": "tiny",
        "objects": (0..3).map(|k| serde_json::json!({
            "position": [{"x": 1.0 + k as f64, "y": 2.0, "z": 0.5}, {"x": 1.5 + k as f64, "y": 2.0, "z": 0.5}],
            "heading": [0.0, 0.1],
            "velocity": [{"x": 5.0, "y": 0.0}, {"x": 5.0, "y": 0.0}],
            "valid": [true, k != 2],
            "width": 2.0, "length": 4.5, "height": 1.6,
            "goalPosition": {"x": 10.0, "y": 2.0, "z": 0.5},
            "type": "vehicle", "id": k, "mark_as_expert": false
        })).collect::<Vec<_>>(),
        "roads": [
            {"geometry": [{"x": 0.0, "y": 0.0, "z": 0.0}, {"x": 10.0, "y": 0.0, "z": 0.0}], "type": "lane", "map_element_id": 2, "id": 0},
            {"geometry": [{"x": 10.0, "y": 0.0, "z": 0.0}, {"x": 20.0, "y": 0.0, "z": 0.0}], "type": "lane", "map_element_id": 2, "id": 1},
            {"geometry": [{"x": 0.0, "y": -2.0, "z": 0.0}, {"x": 20.0, "y": -2.0, "z": 0.0}], "type": "road_edge", "map_element_id": 15, "id": 2}
        ],
        "tl_states": {},
        "metadata": {"sdc_track_index": 0, "objects_of_interest": [], "tracks_to_predict": [{"track_index": 1, "difficulty": 0}]}
    })
}

fn load_json(dir: &Path, doc: &serde_json::Value, format: Format) -> Result<Scenario, Error> {
    let path = dir.join("doc.json");
    std::fs::write(&path, serde_json::to_string(doc).unwrap()).unwrap();
    load_scenario(&path, Some(format), 0)
}

#[test]
fn json_well_formed_document_loads_with_derived_connectivity() {
    let dir = tempfile::tempdir().unwrap();
    let s = load_json(dir.path(), &json_fixture(), Format::GpuDrive).unwrap();
    assert_eq!(s.tracks.len(), 3);
    assert_eq!(s.map.lanes[0].exit_lanes, vec![1]);
    assert_eq!(s.map.lanes[1].entry_lanes, vec![0]);
    // Nocturne flavour: degrees.
    let s = load_json(dir.path(), &json_fixture(), Format::Nocturne).unwrap();
    assert!((s.tracks[0].states[1].heading - 0.1f32.to_radians()).abs() < 1e-7);
}

#[test]
fn json_missing_key_names_key_and_object_index() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = json_fixture();
    doc["objects"][1].as_object_mut().unwrap().remove("heading");
    let err = load_json(dir.path(), &doc, Format::GpuDrive).unwrap_err();
    assert!(matches!(err, Error::Schema { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("objects[1].heading") && msg.contains("missing key `heading`"),
        "{msg}"
    );
}

#[test]
fn json_wrong_type_names_key_and_object_index() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = json_fixture();
    doc["objects"][2]["length"] = serde_json::json!("long");
    let err = load_json(dir.path(), &doc, Format::GpuDrive)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("objects[2].length: expected a number, found a string"),
        "{err}"
    );

    let mut doc = json_fixture();
    doc["roads"][1]["geometry"][0]["y"] = serde_json::json!(null);
    let err = load_json(dir.path(), &doc, Format::GpuDrive)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("roads[1].geometry[0].y") && err.contains("missing key"),
        "{err}"
    );

    let mut doc = json_fixture();
    doc["objects"][0]["valid"] = serde_json::json!([true]);
    let err = load_json(dir.path(), &doc, Format::GpuDrive)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("objects[0].valid: 1 entries, expected 2"),
        "{err}"
    );

    let mut doc = json_fixture();
    doc["metadata"]["tracks_to_predict"][0]["track_index"] = serde_json::json!(9);
    let err = load_json(dir.path(), &doc, Format::GpuDrive)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("tracks_to_predict[0].track_index: 9 is out of range"),
        "{err}"
    );
}

#[test]
fn json_syntax_error_gives_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.json");
    std::fs::write(&path, "{\"objects\": [1, 2,,]}").unwrap();
    let err = load_scenario(&path, None, 0).unwrap_err().to_string();
    assert!(err.contains("invalid JSON at line 1, column"), "{err}");
}

#[test]
fn missing_file_is_reported_for_every_format() {
    for (name, format) in [
        ("missing.tfrecord", None),
        ("missing.json", None),
        ("missing.json", Some(Format::Nocturne)),
    ] {
        let err = ScenarioReader::open(Path::new("/nonexistent/dir").join(name), format)
            .err()
            .unwrap();
        assert!(matches!(err, Error::FileNotFound { .. }), "{err:?}");
        assert!(err.to_string().contains("no such file"), "{err}");
    }
}

#[test]
fn unknown_extension_asks_for_a_format() {
    let err = ScenarioReader::open("scene.bin", None)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("cannot infer the format"), "{err}");
}

#[test]
fn real_fixture_with_flipped_byte_is_rejected() {
    let src = std::env::var_os("MDGSIM_SHARED_DATA")
        .map_or_else(
            || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
            PathBuf::from,
        )
        .join("womd/motion_data_one_scenario.tfrecord");
    if !src.exists() {
        eprintln!("SKIPPED: {} is absent", src.display());
        return;
    }
    let mut bytes = std::fs::read(&src).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flipped.tfrecord");
    std::fs::write(&path, &bytes).unwrap();
    let err = load_scenario(&path, None, 0).unwrap_err().to_string();
    assert!(err.contains("record 0: payload CRC mismatch"), "{err}");
}

#[test]
fn non_finite_values_are_rejected_with_their_field() {
    let mut s = common::synthetic(0, 3, 20, true);
    s.tracks[1].states[4].vx = f32::NAN;
    let err = mdgsim_env::io::decode_scenario(&encode_scenario(&s), "mem", 0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("tracks[1].states[4]") && err.contains("non-finite"),
        "{err}"
    );
    let mut s = common::synthetic(0, 3, 20, true);
    s.map.road_edges[0].polyline[1].x = f32::INFINITY;
    let err = mdgsim_env::io::decode_scenario(&encode_scenario(&s), "mem", 0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("map feature id 11") && err.contains("non-finite"),
        "{err}"
    );
}

#[test]
fn far_flung_coordinates_are_bounded_or_refused() {
    use mdgsim_env::builtin::{Family, generate};
    use mdgsim_env::scenario::MAX_COORDINATE_M;
    use mdgsim_env::sim::{SimConfig, Simulator};
    // Road edges at both ends of the allowed range: the edge grid coarsens
    // instead of allocating a cell per 4 m of a 2,000 km map.
    let mut s = generate(Family::Highway, 2);
    s.map.road_edges[0].polyline[0].x = 0.99 * MAX_COORDINATE_M;
    s.map.road_edges[1].polyline[0].x = -0.99 * MAX_COORDINATE_M;
    s.validate("far.json", 0).unwrap();
    let mut sim = Simulator::new(std::sync::Arc::new(s.clone()), SimConfig::reactive()).unwrap();
    sim.step(&[], &[], None).unwrap();
    // Beyond the bound: a schema error naming the feature.
    s.map.road_edges[0].polyline[0].x = 2.0 * MAX_COORDINATE_M;
    let err = s.validate("far.json", 0).unwrap_err().to_string();
    assert!(
        err.contains("map feature id") && err.contains("from the scenario origin"),
        "{err}"
    );
    let mut s = generate(Family::Highway, 2);
    let k = s.tracks[0].states.iter().position(|x| x.valid).unwrap();
    s.tracks[0].states[k].y = -1e30;
    let err = s.validate("far.json", 0).unwrap_err().to_string();
    assert!(err.contains("tracks[0].states"), "{err}");
}

#[test]
fn zero_sizes_are_unknown_and_take_the_default_box_negative_ones_are_refused() {
    // Real WOMD and Nocturne logs hold objects of size 0 x 0: unknown.
    let mut s = common::synthetic(0, 3, 20, true);
    let kind = s.tracks[1].object_type;
    let valid = s.tracks[1].num_valid();
    for st in &mut s.tracks[1].states {
        (st.length, st.width) = (0.0, 0.0);
    }
    let back = mdgsim_env::io::decode_scenario(&encode_scenario(&s), "mem", 0).unwrap();
    let (length, width, _) = kind.default_box();
    assert!(
        back.tracks[1]
            .states
            .iter()
            .filter(|st| st.valid)
            .all(|st| st.length == length && st.width == width)
    );
    assert_eq!(back.unknown_sizes, valid);
    assert_eq!(back.summary().unknown_sizes, valid);
    let k = s.tracks[0].states.iter().position(|st| st.valid).unwrap();
    s.tracks[0].states[k].width = -1.0;
    let err = mdgsim_env::io::decode_scenario(&encode_scenario(&s), "mem", 0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("tracks[0].states[{k}]")) && err.contains("non-negative"),
        "{err}"
    );
}

#[test]
fn messages_that_state_a_limit_read_as_a_range() {
    use mdgsim_env::rl::EnvConfig;
    let mut c = EnvConfig::default();
    c.sim.goal_radius_m = -1.0;
    let err = c.validate().unwrap_err().to_string();
    assert!(
        err.contains("goal_radius_m must be a finite distance in [0, 10000] m, got -1"),
        "{err}"
    );
    let mut c = EnvConfig::default();
    c.obs.agent_radius_m = 0.0;
    let err = c.validate().unwrap_err().to_string();
    assert!(
        err.contains("obs_agent_radius_m must be a finite distance in (0, 10000] m, got 0"),
        "{err}"
    );
}
