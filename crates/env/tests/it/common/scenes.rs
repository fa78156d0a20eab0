//! Hand-built scenes for simulator tests: straight roads, a crossing road,
//! agents with logged constant-speed motion.

use mdgsim_env::scenario::*;

/// A lane along `points` (m) with a speed limit (m/s).
pub fn lane(
    id: i64,
    points: &[(f32, f32)],
    speed_limit: f32,
    exits: Vec<i64>,
    entries: Vec<i64>,
) -> Lane {
    Lane {
        entry_lanes: entries,
        exit_lanes: exits,
        ..Lane::new(
            id,
            LaneType::SurfaceStreet,
            speed_limit,
            points
                .iter()
                .map(|&(x, y)| MapPoint::new(x, y, 0.0))
                .collect(),
        )
    }
}

/// Points from `a` to `b` every `step` metres.
pub fn line(a: (f32, f32), b: (f32, f32), step: f32) -> Vec<(f32, f32)> {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = (len / step).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let t = k as f32 / n as f32;
            (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
        })
        .collect()
}

/// A road edge polyline (road on its left).
pub fn edge(id: i64, points: &[(f32, f32)]) -> RoadEdge {
    RoadEdge {
        id,
        edge_type: RoadEdgeType::Boundary,
        polyline: points
            .iter()
            .map(|&(x, y)| MapPoint::new(x, y, 0.0))
            .collect(),
    }
}

/// A track moving from `(x, y)` with heading `h` at constant speed `v`
/// (valid at every step), `length` x 2 m.
pub fn cruising(id: i64, x: f32, y: f32, h: f32, v: f32, length: f32, steps: usize) -> Track {
    Track {
        id,
        object_type: ObjectType::Vehicle,
        states: (0..steps)
            .map(|t| {
                let d = v * 0.1 * t as f32;
                TrackState {
                    x: x + d * h.cos(),
                    y: y + d * h.sin(),
                    z: 0.0,
                    heading: h,
                    vx: v * h.cos(),
                    vy: v * h.sin(),
                    length,
                    width: 2.0,
                    height: 1.5,
                    valid: true,
                }
            })
            .collect(),
    }
}

/// A straight two-lane road along +x (lane 1: x -50..100, lane 2: 100..2000,
/// speed limit 15 m/s) with edges at y = +-4, and the given tracks (the first
/// is the SDC). Current index 10.
pub fn straight_road(tracks: Vec<Track>, steps: usize) -> Scenario {
    let map = RoadMap {
        lanes: vec![
            lane(
                1,
                &line((-50.0, 0.0), (100.0, 0.0), 2.0),
                15.0,
                vec![2],
                vec![],
            ),
            lane(
                2,
                &line((100.0, 0.0), (2000.0, 0.0), 2.0),
                15.0,
                vec![],
                vec![1],
            ),
        ],
        road_edges: vec![
            edge(10, &line((-60.0, -4.0), (2010.0, -4.0), 5.0)),
            edge(11, &line((2010.0, 4.0), (-60.0, 4.0), 5.0)),
        ],
        ..Default::default()
    };
    Scenario {
        scenario_id: "straight-road".into(),
        timestamps: (0..steps).map(|t| t as f64 * 0.1).collect(),
        current_time_index: 10,
        sdc_track_index: Some(0),
        tracks,
        map,
        ..Default::default()
    }
}
