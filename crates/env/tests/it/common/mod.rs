//! Synthetic scenarios for round-trip tests and benches. Values are dyadic
//! fractions so that f32 <-> f64 conversions and re-centring are exact.

#![allow(dead_code)]

pub mod scenes;

use mdgsim_env::scenario::*;

/// Exactly representable coordinate.
fn q(i: usize, scale: f32) -> f32 {
    (i as f32) * scale
}

/// A scenario with `n_tracks` tracks over `steps` steps (the last track is
/// invalid at every step), a small map when `with_map`, and signal states.
pub fn synthetic(seed: usize, n_tracks: usize, steps: usize, with_map: bool) -> Scenario {
    let current = 10.min(steps - 1);
    let types = [
        ObjectType::Vehicle,
        ObjectType::Pedestrian,
        ObjectType::Cyclist,
        ObjectType::Other,
    ];
    let mut tracks = Vec::new();
    for k in 0..n_tracks {
        let all_invalid = k + 1 == n_tracks && n_tracks > 1;
        let states = (0..steps)
            .map(|t| {
                // Track 0 is the SDC and sits at the origin at the current step.
                let valid = !all_invalid && (k == 0 || !(t + k + seed).is_multiple_of(7));
                if !valid {
                    return TrackState::default();
                }
                let dt = t as f32 - current as f32;
                TrackState {
                    x: q(k, 4.0) + dt * 0.5,
                    y: q(k, -2.5) + dt * 0.25,
                    z: if k == 0 { 0.0 } else { 0.125 * k as f32 },
                    heading: 0.0625 * (k as f32) - 0.5,
                    vx: 5.0,
                    vy: 2.5,
                    length: 4.5 + 0.25 * k as f32,
                    width: 2.0,
                    height: 1.5,
                    valid,
                }
            })
            .collect();
        tracks.push(Track {
            id: 1000 + (k * 3 + seed) as i64,
            object_type: types[k % 4],
            states,
        });
    }
    let pt = |x: f32, y: f32| MapPoint::new(x, y, 0.5);
    let map = if with_map {
        let seg = |id: i64, t: RoadLineType| BoundarySegment {
            lane_start_index: 0,
            lane_end_index: 2,
            boundary_feature_id: id,
            boundary_type: t,
        };
        RoadMap {
            lanes: vec![
                Lane {
                    id: 1,
                    lane_type: LaneType::SurfaceStreet,
                    speed_limit_mps: 11.25,
                    interpolating: false,
                    polyline: vec![pt(0.0, 0.0), pt(0.5, 0.0), pt(1.0, 0.0)],
                    entry_lanes: vec![3],
                    exit_lanes: vec![2, 4],
                    left_neighbors: vec![LaneNeighbor {
                        feature_id: 5,
                        self_start_index: 0,
                        self_end_index: 2,
                        neighbor_start_index: 1,
                        neighbor_end_index: 3,
                        boundaries: vec![seg(10, RoadLineType::BrokenSingleWhite)],
                    }],
                    right_neighbors: vec![],
                    left_boundaries: vec![seg(10, RoadLineType::BrokenSingleWhite)],
                    right_boundaries: vec![seg(11, RoadLineType::SolidSingleWhite)],
                },
                Lane {
                    id: 2,
                    lane_type: LaneType::Freeway,
                    speed_limit_mps: 29.0,
                    interpolating: true,
                    polyline: vec![pt(1.0, 0.0), pt(2.0, 0.5)],
                    entry_lanes: vec![1],
                    exit_lanes: vec![],
                    left_neighbors: vec![],
                    right_neighbors: vec![],
                    left_boundaries: vec![],
                    right_boundaries: vec![],
                },
            ],
            road_lines: vec![RoadLine {
                id: 10,
                line_type: RoadLineType::PassingDoubleYellow,
                polyline: vec![pt(0.0, 1.5), pt(2.0, 1.5)],
            }],
            road_edges: vec![RoadEdge {
                id: 11,
                edge_type: RoadEdgeType::Median,
                polyline: vec![pt(2.0, -2.0), pt(0.0, -2.0)],
            }],
            crosswalks: vec![PolygonFeature {
                id: 20,
                polygon: vec![pt(3.0, 0.0), pt(4.0, 0.0), pt(4.0, 1.0), pt(3.0, 1.0)],
            }],
            speed_bumps: vec![PolygonFeature {
                id: 21,
                polygon: vec![pt(5.0, 0.0), pt(5.5, 0.0), pt(5.5, 1.0)],
            }],
            driveways: vec![PolygonFeature {
                id: 22,
                polygon: vec![pt(-3.0, 0.0), pt(-4.0, 0.0), pt(-4.0, 1.0)],
            }],
            stop_signs: vec![StopSign {
                id: 30,
                controlled_lanes: vec![1, 2],
                position: pt(1.25, -1.0),
            }],
            connectivity: ConnectivitySource::Recorded,
        }
    } else {
        RoadMap::default()
    };
    let dynamic_map_states = if with_map {
        (0..steps)
            .map(|t| DynamicMapState {
                lane_states: vec![SignalLaneState {
                    lane_id: 1,
                    state: SignalState::ALL[t % SignalState::ALL.len()],
                    stop_point: pt(1.0, 0.0),
                }],
            })
            .collect()
    } else {
        Vec::new()
    };
    Scenario {
        scenario_id: format!("synthetic-{seed:04}"),
        timestamps: (0..steps).map(|t| t as f64 * 0.125).collect(),
        current_time_index: current,
        sdc_track_index: Some(0),
        tracks_to_predict: (0..n_tracks.min(2))
            .map(|i| RequiredPrediction {
                track_index: i,
                difficulty: (i % 3) as u8,
            })
            .collect(),
        objects_of_interest: tracks.iter().take(2).map(|t| t.id).collect(),
        tracks,
        map,
        dynamic_map_states,
        origin: Origin {
            x: -7786.5,
            y: -6683.25,
            z: 12.5,
        },
        unknown_sizes: 0,
    }
}

/// The path of `rel` under `../shared/data` (or `MDGSIM_SHARED_DATA`);
/// `None`, with a message, where it is absent (a user's fresh clone).
pub fn fixture(rel: &str) -> Option<std::path::PathBuf> {
    let p = std::env::var_os("MDGSIM_SHARED_DATA")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
            std::path::PathBuf::from,
        )
        .join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "SKIPPED: fixture {} is absent (../shared/data not present)",
            p.display()
        );
        None
    }
}
