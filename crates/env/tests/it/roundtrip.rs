//! Encode synthetic scenarios into TFRecord + proto bytes (plain and gzip)
//! and decode them back field for field, including packed and unpacked
//! repeated fields, unknown fields, empty maps, tracks invalid at every
//! step and files of several records.

use crate::common;

use std::io::Write;

use mdgsim_env::io::{
    TfRecordReader, TfRecordWriter, decode_scenario, encode_scenario, to_proto, womd_proto as pb,
};
use mdgsim_env::{Format, Scenario, ScenarioReader, load_scenario};
use prost::Message;
use prost::encoding::{WireType, encode_key, encode_varint};

fn write_records(scenarios: &[Scenario]) -> Vec<u8> {
    let mut w = TfRecordWriter::new(Vec::new());
    for s in scenarios {
        w.write_record(&encode_scenario(s)).unwrap();
    }
    w.into_inner().unwrap()
}

fn samples() -> Vec<Scenario> {
    vec![
        common::synthetic(0, 5, 91, true),
        // Empty map, no signals, a single (SDC) track.
        common::synthetic(1, 1, 20, false),
        common::synthetic(2, 9, 91, true),
    ]
}

#[test]
fn several_records_round_trip_field_for_field() {
    let originals = samples();
    let bytes = write_records(&originals);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.tfrecord");
    std::fs::write(&path, &bytes).unwrap();
    let decoded: Vec<Scenario> = ScenarioReader::open(&path, None)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(decoded, originals);
    // The last track of the multi-track samples is invalid everywhere and stays so.
    assert_eq!(decoded[2].tracks[8].num_valid(), 0);
    assert!(decoded[1].map.lanes.is_empty() && decoded[1].dynamic_map_states.is_empty());
    // Random access skips records without decoding them.
    assert_eq!(
        load_scenario(&path, Some(Format::Womd), 2).unwrap(),
        originals[2]
    );
    let err = load_scenario(&path, None, 3).unwrap_err().to_string();
    assert!(
        err.contains("index 3 out of range") && err.contains("3 scenario"),
        "{err}"
    );
}

#[test]
fn gzip_files_round_trip() {
    let originals = samples();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.tfrecord.gz");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(&write_records(&originals)).unwrap();
    std::fs::write(&path, gz.finish().unwrap()).unwrap();
    let decoded: Vec<Scenario> = ScenarioReader::open(&path, None)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(decoded, originals);
}

fn key(tag: u32, wt: WireType, buf: &mut Vec<u8>) {
    encode_key(tag, wt, buf);
}

fn length_delimited(tag: u32, body: &[u8], buf: &mut Vec<u8>) {
    key(tag, WireType::LengthDelimited, buf);
    encode_varint(body.len() as u64, buf);
    buf.extend_from_slice(body);
}

#[test]
fn packed_and_unpacked_encodings_decode_alike() {
    let original = common::synthetic(3, 4, 30, true);
    let proto = to_proto(&original);
    // Our writer emits timestamps unpacked and entry/exit lanes packed, as the
    // .proto declares them; re-encode with the opposite choices by hand.
    let mut stripped = proto.clone();
    stripped.timestamps_seconds.clear();
    let lane_feature = stripped.map_features.remove(0);
    let Some(pb::FeatureData::Lane(mut lane)) = lane_feature.feature_data.clone() else {
        panic!("first feature is a lane");
    };
    let (entry, exit) = (
        std::mem::take(&mut lane.entry_lanes),
        std::mem::take(&mut lane.exit_lanes),
    );
    let mut bytes = stripped.encode_to_vec();
    // timestamps_seconds (1) packed.
    let mut packed = Vec::new();
    for t in &proto.timestamps_seconds {
        packed.extend_from_slice(&t.to_le_bytes());
    }
    length_delimited(1, &packed, &mut bytes);
    // entry_lanes (9) and exit_lanes (10) unpacked.
    let mut lane_bytes = lane.encode_to_vec();
    for (tag, ids) in [(9, &entry), (10, &exit)] {
        for id in ids.iter() {
            key(tag, WireType::Varint, &mut lane_bytes);
            encode_varint(*id as u64, &mut lane_bytes);
        }
    }
    let mut feature = Vec::new();
    key(1, WireType::Varint, &mut feature);
    encode_varint(lane_feature.id as u64, &mut feature);
    length_delimited(3, &lane_bytes, &mut feature);
    length_delimited(8, &feature, &mut bytes);

    let decoded = pb::Scenario::decode(&bytes[..]).unwrap();
    let mut expected = proto.clone();
    let lane = expected.map_features.remove(0);
    expected.map_features.push(lane);
    assert_eq!(decoded, expected);
    let decoded = decode_scenario(&bytes, "mem", 0).unwrap();
    let mut expected = original.clone();
    // The lane feature moved to the end of the map feature list; lanes keep their order
    // among themselves, except that this one now comes last.
    let lane = expected.map.lanes.remove(0);
    expected.map.lanes.push(lane);
    assert_eq!(decoded, expected);
}

#[test]
fn unknown_fields_are_skipped() {
    let original = common::synthetic(4, 3, 15, true);
    let proto = to_proto(&original);
    let mut without_tracks = proto.clone();
    without_tracks.tracks.clear();
    let mut bytes = without_tracks.encode_to_vec();
    // Tracks appended in order; the second carries a field 7 that Track lacks.
    for (i, t) in proto.tracks.iter().enumerate() {
        let mut track = t.encode_to_vec();
        if i == 1 {
            length_delimited(7, b"future-extension", &mut track);
        }
        length_delimited(2, &track, &mut bytes);
    }
    // Lidar / camera tokens (12, 13) and unknown fields of every wire type.
    length_delimited(12, b"compressed-lidar", &mut bytes);
    length_delimited(13, &[1, 2, 3], &mut bytes);
    key(99, WireType::Varint, &mut bytes);
    encode_varint(123_456, &mut bytes);
    key(100, WireType::SixtyFourBit, &mut bytes);
    bytes.extend_from_slice(&1.5f64.to_le_bytes());
    key(101, WireType::ThirtyTwoBit, &mut bytes);
    bytes.extend_from_slice(&2.5f32.to_le_bytes());
    assert_eq!(pb::Scenario::decode(&bytes[..]).unwrap(), proto);
    assert_eq!(decode_scenario(&bytes, "mem", 0).unwrap(), original);
}

#[test]
fn reader_reads_from_any_stream() {
    let originals = samples();
    let bytes = write_records(&originals);
    let mut r = TfRecordReader::new(&bytes[..], "mem");
    let mut buf = Vec::new();
    let mut n = 0;
    while r.read_record(&mut buf).unwrap() {
        assert_eq!(decode_scenario(&buf, "mem", n).unwrap(), originals[n]);
        n += 1;
    }
    assert_eq!(n, 3);
}
