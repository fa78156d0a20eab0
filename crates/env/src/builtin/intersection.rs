//! A signalised four-way intersection with left-turn lanes and crosswalks.
//!
//! Each of the four arms (150 m) has two inbound lanes (a left-turn lane and
//! a through / right lane, 3.7 m) and one outbound lane; stop lines lie 16 m
//! from the centre, crosswalks 12.5-15.5 m out. A fixed-time program runs
//! north-south through, north-south protected left, east-west through,
//! east-west protected left (green, 3 s yellow, 1 s all-red each);
//! pedestrians cross the arms parallel to the through phase that is green.

use super::map_builder::MapBuilder;
use super::recorder::{Entry, Phase, TrafficSpec, Walkway};
use super::shapes::{bezier, line, quarter, rot, rot_all};
use crate::scenario::{LaneType, RoadEdgeType, RoadLineType, SignalState};

const ARM: f32 = 150.0;
const STOP: f32 = 16.0;
const W: f32 = 3.7;
const LIMIT: f32 = 13.4;

/// The intersection's traffic spec.
pub fn spec() -> TrafficSpec {
    let mut m = MapBuilder::default();
    let h = 0.5 * W;
    let (mut thru_in, mut left_in, mut out) = ([0; 4], [0; 4], [0; 4]);
    for k in 0..4 {
        let kk = k as i64;
        thru_in[k] = m.lane(
            100 + kk,
            &rot_all(&line([W + h, -ARM], [W + h, -STOP], 2.0), k),
            LIMIT,
            LaneType::SurfaceStreet,
            false,
        );
        left_in[k] = m.lane(
            110 + kk,
            &rot_all(&line([h, -ARM], [h, -STOP], 2.0), k),
            LIMIT,
            LaneType::SurfaceStreet,
            false,
        );
        out[k] = m.lane(
            120 + kk,
            &rot_all(&line([-h, -STOP], [-h, -ARM], 2.0), k),
            LIMIT,
            LaneType::SurfaceStreet,
            false,
        );
    }
    let (mut thru, mut right, mut left) = ([0; 4], [0; 4], [0; 4]);
    for k in 0..4 {
        let kk = k as i64;
        let t = bezier([W + h, -STOP], [W + h, 0.0], [h, 0.0], [h, STOP], 32);
        thru[k] = m.lane(
            200 + kk,
            &rot_all(&t, k),
            LIMIT,
            LaneType::SurfaceStreet,
            true,
        );
        let r = quarter([STOP, -STOP], [W + h, -STOP], [STOP, -h], 16);
        right[k] = m.lane(
            210 + kk,
            &rot_all(&r, k),
            LIMIT,
            LaneType::SurfaceStreet,
            true,
        );
        let l = quarter([-STOP, -STOP], [h, -STOP], [-STOP, h], 28);
        left[k] = m.lane(
            220 + kk,
            &rot_all(&l, k),
            LIMIT,
            LaneType::SurfaceStreet,
            true,
        );
    }
    for k in 0..4 {
        m.connect(thru_in[k], thru[k]);
        m.connect(thru_in[k], right[k]);
        m.connect(left_in[k], left[k]);
        m.connect(thru[k], out[(k + 2) % 4]);
        m.connect(right[k], out[(k + 1) % 4]);
        m.connect(left[k], out[(k + 3) % 4]);
    }
    let mut walkways = Vec::new();
    for k in 0..4 {
        let kk = k as i64;
        // Corner between arm k (its right side) and arm k + 1, road on the left.
        let corner = [
            line([2.0 * W, -ARM], [2.0 * W, -STOP], 5.0),
            quarter([STOP, -STOP], [2.0 * W, -STOP], [STOP, -W], 16),
            line([STOP, -W], [ARM, -W], 5.0),
        ]
        .concat();
        m.edge(
            300 + kk,
            &super::shapes::join(&[rot_all(&corner, k)]),
            RoadEdgeType::Boundary,
        );
        m.crosswalk(
            400 + kk,
            &rot_all(
                &[[-W, -12.5], [2.0 * W, -12.5], [2.0 * W, -15.5], [-W, -15.5]],
                k,
            ),
        );
        walkways.push(Walkway {
            a: rot([-W - 1.2, -14.0], k),
            b: rot([2.0 * W + 1.2, -14.0], k),
        });
        m.road_line(
            500 + kk,
            &rot_all(&line([0.0, -ARM], [0.0, -STOP], 5.0), k),
            RoadLineType::SolidDoubleYellow,
        );
        m.road_line(
            510 + kk,
            &rot_all(&line([W, -ARM], [W, -STOP], 5.0), k),
            RoadLineType::BrokenSingleWhite,
        );
    }
    // Arms: 0 south (northbound traffic), 1 east, 2 north, 3 west.
    let phase = |steps: usize,
                 thru_state: Option<(usize, usize, SignalState)>,
                 left_state: Option<(usize, usize, SignalState)>,
                 walk: Vec<usize>| {
        let mut lanes = Vec::new();
        for k in 0..4 {
            let t = thru_state
                .filter(|p| p.0 == k || p.1 == k)
                .map_or(SignalState::Stop, |p| p.2);
            let l = left_state
                .filter(|p| p.0 == k || p.1 == k)
                .map_or(SignalState::ArrowStop, |p| p.2);
            lanes.push((thru_in[k], t));
            lanes.push((left_in[k], l));
        }
        Phase { steps, lanes, walk }
    };
    let mut phases = Vec::new();
    for (a, b) in [(0, 2), (1, 3)] {
        // Pedestrians cross the two arms whose traffic is stopped.
        let walk = vec![(a + 1) % 4, (b + 1) % 4];
        phases.push(phase(200, Some((a, b, SignalState::Go)), None, walk));
        phases.push(phase(30, Some((a, b, SignalState::Caution)), None, vec![]));
        phases.push(phase(10, None, None, vec![]));
        phases.push(phase(80, None, Some((a, b, SignalState::ArrowGo)), vec![]));
        phases.push(phase(
            30,
            None,
            Some((a, b, SignalState::ArrowCaution)),
            vec![],
        ));
        phases.push(phase(10, None, None, vec![]));
    }
    let entries = (0..4)
        .flat_map(|k| {
            [
                Entry {
                    rate: 0.14,
                    routes: vec![
                        (vec![thru_in[k], thru[k], out[(k + 2) % 4]], 0.75),
                        (vec![thru_in[k], right[k], out[(k + 1) % 4]], 0.25),
                    ],
                    open_end: true,
                },
                Entry {
                    rate: 0.05,
                    routes: vec![(vec![left_in[k], left[k], out[(k + 3) % 4]], 1.0)],
                    open_end: true,
                },
            ]
        })
        .collect();
    TrafficSpec {
        map: m.build(),
        entries,
        walkways,
        phases,
        lane_changes: false,
        changeable: Vec::new(),
        must_leave: Vec::new(),
        speed_range: (9.0, 13.4),
        truck_share: 0.05,
        cyclist_share: 0.05,
        warmup: 600,
        parked: Vec::new(),
    }
}
