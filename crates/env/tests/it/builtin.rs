//! Built-in procedural scenarios: valid, deterministic, and physically
//! plausible logs (no collisions, no off-road vehicles, bounded
//! accelerations and yaw rates) over many seeds; all-IDM closed loop stays
//! under 1% collisions and off-road.

use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::geometry::wrap_angle;
use mdgsim_env::scenario::ObjectType;
use mdgsim_env::sim::{SimConfig, Simulator};

const SEEDS: u64 = 12;

#[test]
fn generation_is_deterministic_per_family_and_seed() {
    for f in Family::ALL {
        assert_eq!(generate(f, 7), generate(f, 7), "{f:?}");
        assert_ne!(
            generate(f, 7).tracks,
            generate(f, 8).tracks,
            "{f:?}: seeds differ"
        );
    }
}

#[test]
fn scenarios_are_complete() {
    for f in Family::ALL {
        let s = generate(f, 1);
        s.validate("builtin", 0).unwrap();
        assert_eq!(s.num_timesteps(), 91);
        assert_eq!(s.current_time_index, 10);
        let sdc = s.sdc_track_index.expect("an SDC");
        assert!(s.tracks[sdc].states[10].valid);
        assert!(!s.tracks_to_predict.is_empty());
        let m = &s.map;
        assert!(!m.lanes.is_empty() && !m.road_edges.is_empty() && !m.road_lines.is_empty());
        assert!(m.lanes.iter().all(|l| l.speed_limit_mps > 0.0));
        for l in &m.lanes {
            for id in l.exit_lanes.iter().chain(&l.entry_lanes) {
                assert!(m.lane_index(*id).is_some());
            }
        }
        match f {
            Family::Intersection => {
                assert_eq!(m.crosswalks.len(), 4);
                assert_eq!(s.dynamic_map_states.len(), 91);
                assert!(
                    s.dynamic_map_states
                        .iter()
                        .all(|d| d.lane_states.len() == 8)
                );
                assert!(
                    s.tracks
                        .iter()
                        .any(|t| t.object_type == ObjectType::Pedestrian)
                        || s.scenario_id.ends_with('1')
                );
            }
            Family::TJunction => assert_eq!(m.stop_signs.len(), 3),
            Family::Highway => assert!(
                m.lanes
                    .iter()
                    .any(|l| l.exit_lanes.is_empty() && l.polyline.len() < 200)
            ),
            Family::Arterial => {
                assert_eq!(m.crosswalks.len(), 1);
                assert_eq!(m.road_edges.len(), 2);
                assert_eq!(s.dynamic_map_states.len(), 91);
                assert!(
                    s.dynamic_map_states
                        .iter()
                        .all(|d| d.lane_states.len() == 4)
                );
            }
            Family::Roundabout => {
                assert_eq!(m.stop_signs.len(), 4);
                assert_eq!(m.road_edges.len(), 2);
                assert!(s.dynamic_map_states.is_empty());
                // The ring's eight pieces form one cycle.
                let ring: Vec<i64> = (30..34).chain(40..44).collect();
                let mut at = 30;
                for _ in 0..8 {
                    let lane = &m.lanes[m.lane_index(at).unwrap()];
                    at = *lane
                        .exit_lanes
                        .iter()
                        .find(|e| ring.contains(e))
                        .expect("the ring continues");
                }
                assert_eq!(at, 30);
            }
        }
    }
}

/// The arterial's parked cars stand still for the whole log and are never
/// the SDC or a track to predict; cyclists ride; the layout (lane width,
/// speed limit, bends) differs between seeds.
#[test]
fn arterial_has_parked_cars_cyclists_and_a_layout_per_seed() {
    let mut widths = Vec::new();
    let mut limits = Vec::new();
    let mut cyclists = 0;
    for seed in 0..SEEDS {
        let s = generate(Family::Arterial, seed);
        let parked: Vec<usize> = (0..s.tracks.len())
            .filter(|&i| {
                let st = &s.tracks[i].states;
                s.tracks[i].object_type == ObjectType::Vehicle
                    && st.iter().all(|x| x.valid && x.speed() == 0.0)
                    && st.iter().all(|x| (x.x, x.y) == (st[0].x, st[0].y))
            })
            .collect();
        assert!(
            parked.len() >= 5,
            "seed {seed}: {} parked cars",
            parked.len()
        );
        let sdc = s.sdc_track_index.unwrap();
        assert!(
            !parked.contains(&sdc),
            "seed {seed}: a parked car is the SDC"
        );
        for p in &s.tracks_to_predict {
            assert!(!parked.contains(&p.track_index));
        }
        cyclists += s
            .tracks
            .iter()
            .filter(|t| t.object_type == ObjectType::Cyclist)
            .count();
        // The lane width: between the starts of the two eastbound lanes
        // (inner lane 100, outer lane 110).
        let start = |id: i64| s.map.lanes[s.map.lane_index(id).unwrap()].polyline[0];
        let (a, b) = (start(100), start(110));
        widths.push((a.x - b.x).hypot(a.y - b.y));
        limits.push(s.map.lanes[0].speed_limit_mps);
    }
    assert!(cyclists > 0, "no cyclist in {SEEDS} seeds");
    let spread = |v: &[f32]| {
        v.iter().copied().fold(f32::MIN, f32::max) - v.iter().copied().fold(f32::MAX, f32::min)
    };
    assert!(spread(&widths) > 0.3, "lane widths {widths:?}");
    assert!(spread(&limits) > 2.0, "speed limits {limits:?}");
    assert!(widths.iter().all(|w| (3.1..=3.9).contains(w)), "{widths:?}");
}

#[test]
fn recorded_logs_have_no_collisions_no_offroad_and_bounded_motion() {
    for f in Family::ALL {
        for seed in 0..SEEDS {
            let s = Arc::new(generate(f, seed));
            // Replaying the log measures the log.
            let mut sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
            while !sim.done() {
                sim.step(&[], &[], None).unwrap();
                let m = sim.metrics();
                for i in 0..s.tracks.len() {
                    assert!(
                        !m.collision[i],
                        "{f:?} seed {seed}: track {i} collides at step {}",
                        sim.t()
                    );
                    assert!(
                        !(m.offroad_valid[i] && m.offroad[i]),
                        "{f:?} seed {seed}: track {i} off-road at step {}",
                        sim.t()
                    );
                }
            }
            for tr in s
                .tracks
                .iter()
                .filter(|t| t.object_type != ObjectType::Pedestrian)
            {
                for w in tr.states.windows(2).filter(|w| w[0].valid && w[1].valid) {
                    let a = (w[1].speed() - w[0].speed()) / 0.1;
                    let yaw = wrap_angle(w[1].heading - w[0].heading) / 0.1;
                    assert!(
                        (-8.05..=6.0).contains(&a),
                        "{f:?} seed {seed} track {}: acceleration {a}",
                        tr.id
                    );
                    assert!(
                        yaw.abs() <= 1.5,
                        "{f:?} seed {seed} track {}: yaw rate {yaw}",
                        tr.id
                    );
                }
            }
        }
    }
}

#[test]
fn all_vehicles_idm_closed_loop_on_100_builtin_scenarios() {
    let (mut steps, mut coll, mut off, mut off_valid) = (0usize, 0usize, 0usize, 0usize);
    for k in 0..100u64 {
        let f = Family::ALL[(k % 3) as usize];
        let s = Arc::new(generate(f, 1000 + k));
        let config = SimConfig::reactive();
        let mut sim = Simulator::new(s.clone(), config).unwrap();
        while !sim.done() {
            sim.step(&[], &[], None).unwrap();
            let m = sim.metrics();
            for i in 0..s.tracks.len() {
                if sim.states()[i].valid && s.tracks[i].object_type == ObjectType::Vehicle {
                    steps += 1;
                    coll += usize::from(m.collision[i]);
                    if m.offroad_valid[i] {
                        off_valid += 1;
                        off += usize::from(m.offroad[i]);
                    }
                }
            }
        }
    }
    let (c, o) = (coll as f64 / steps as f64, off as f64 / off_valid as f64);
    eprintln!(
        "100 built-in scenarios, all vehicles IDM: {steps} agent-steps, collision {:.3}%, off-road {:.3}%",
        100.0 * c,
        100.0 * o
    );
    assert!(c <= 0.01 && o <= 0.01);
}
