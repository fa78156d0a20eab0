//! The real WOMD and GPUDrive fixtures in `../shared/data` load and
//! reproduce every fact listed in `shared/data/README.md`.
//!
//! Each test prints a clear message and returns early when the folder is
//! absent (a user's fresh clone); CI and development machines have it.

use crate::common::fixture;

use mdgsim_env::scenario::{ObjectType, Scenario};
use mdgsim_env::{Format, ScenarioReader, load_scenario};

fn count(s: &Scenario, t: ObjectType) -> usize {
    s.tracks.iter().filter(|x| x.object_type == t).count()
}

#[test]
fn womd_fixture_reproduces_published_facts() {
    let Some(path) = fixture("womd/motion_data_one_scenario.tfrecord") else {
        return;
    };
    let all: Vec<Scenario> = ScenarioReader::open(&path, None)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(all.len(), 1, "one record");
    let s = &all[0];
    assert_eq!(s.scenario_id, "637f20cafde22ff8");
    assert_eq!(s.num_timesteps(), 91);
    for w in s.timestamps.windows(2) {
        assert!((w[1] - w[0] - 0.1).abs() < 1e-3, "0.1 s steps, got {w:?}");
    }
    assert_eq!(s.current_time_index, 10);
    assert_eq!(s.sdc_track_index, Some(82));
    assert_eq!(s.tracks.len(), 83);
    assert_eq!(count(s, ObjectType::Vehicle), 70);
    assert_eq!(count(s, ObjectType::Pedestrian), 10);
    assert_eq!(count(s, ObjectType::Cyclist), 3);
    assert!(s.tracks.iter().all(|t| t.states.len() == 91));
    assert_eq!(s.tracks.iter().map(|t| t.num_valid()).sum::<usize>(), 4596);
    let ttp: Vec<usize> = s.tracks_to_predict.iter().map(|p| p.track_index).collect();
    assert_eq!(ttp, vec![72, 43, 42]);
    let m = &s.map;
    assert_eq!(m.num_features(), 301);
    assert_eq!(
        [
            m.lanes.len(),
            m.road_lines.len(),
            m.road_edges.len(),
            m.crosswalks.len(),
            m.speed_bumps.len(),
            m.stop_signs.len(),
            m.driveways.len()
        ],
        [199, 59, 28, 4, 3, 8, 0]
    );
    assert_eq!(m.num_polyline_points(), 19_628);
    assert_eq!(s.dynamic_map_states.len(), 91);
    assert!(
        s.dynamic_map_states
            .iter()
            .all(|d| d.lane_states.len() == 12)
    );

    // Re-centred on the SDC at the current step, which sits kilometres away.
    let sdc = &s.tracks[82].states[10];
    assert!(sdc.valid && sdc.x == 0.0 && sdc.y == 0.0);
    assert!((s.origin.x + 7786.0).abs() < 50.0 && (s.origin.y + 6683.0).abs() < 50.0);
    // Lane graph references resolve.
    let lanes_with_exits = m.lanes.iter().filter(|l| !l.exit_lanes.is_empty()).count();
    assert!(lanes_with_exits > 100);
    for l in &m.lanes {
        for id in l.exit_lanes.iter().chain(&l.entry_lanes) {
            assert!(
                m.lane_index(*id).is_some(),
                "lane {} links to unknown lane {id}",
                l.id
            );
        }
    }
    assert!(
        m.lanes
            .iter()
            .all(|l| l.speed_limit_mps >= 0.0 && l.speed_limit_mps < 40.0)
    );

    let summary = s.summary();
    assert_eq!(summary.valid_states, 4596);
    assert_eq!(summary.map_polyline_points, 19_628);
    assert_eq!(load_scenario(&path, Some(Format::Womd), 0).unwrap(), *s);
}

#[test]
fn gpudrive_fixture_reproduces_published_facts() {
    let Some(path) = fixture("gpudrive/tfrecord-00000-of-01000_4.json") else {
        return;
    };
    let s = load_scenario(&path, None, 0).unwrap();
    assert_eq!(s.scenario_id, "db4edc9bd0c9d18c");
    assert_eq!(s.tracks.len(), 81);
    assert_eq!(count(&s, ObjectType::Vehicle), 68);
    assert_eq!(count(&s, ObjectType::Pedestrian), 12);
    assert_eq!(count(&s, ObjectType::Cyclist), 1);
    assert!(s.tracks.iter().all(|t| t.states.len() == 91));
    assert_eq!(s.tracks.iter().map(|t| t.num_valid()).sum::<usize>(), 4802);
    let m = &s.map;
    assert_eq!(m.num_features(), 102);
    assert_eq!(
        [
            m.lanes.len(),
            m.road_lines.len(),
            m.road_edges.len(),
            m.crosswalks.len(),
            m.stop_signs.len(),
            m.driveways.len(),
            m.speed_bumps.len()
        ],
        [37, 7, 18, 5, 5, 30, 0]
    );
    assert_eq!(m.num_polyline_points(), 5383);
    assert_eq!(s.sdc_track_index, Some(80));
    assert!(s.dynamic_map_states.is_empty(), "tl_states is empty");
    // Invalid steps hold -10000 sentinels in the file: they must not leak.
    for t in &s.tracks {
        for st in t.states.iter().filter(|st| !st.valid) {
            assert_eq!(*st, Default::default());
        }
        for st in t.states.iter().filter(|st| st.valid) {
            assert!(
                st.x.abs() < 1000.0 && st.y.abs() < 1000.0,
                "re-centred: {st:?}"
            );
        }
    }
    // Connectivity was derived from geometry: some lanes chain.
    assert!(m.lanes.iter().any(|l| !l.exit_lanes.is_empty()));
    assert!(load_scenario(&path, None, 1).is_err());
}
