//! A three-lane highway (one direction) with an on-ramp joining an
//! acceleration lane, from which vehicles must merge left within 200 m.

use super::map_builder::MapBuilder;
use super::recorder::{Entry, TrafficSpec};
use super::shapes::{bezier, join, line, offset};
use crate::scenario::{LaneType, RoadEdgeType, RoadLineType};

const START: f32 = -50.0;
const END: f32 = 1150.0;
const W: f32 = 3.7;
const GORE_TIP: f32 = 285.0;

/// The highway's traffic spec.
pub fn spec() -> TrafficSpec {
    let mut m = MapBuilder::default();
    let fw = LaneType::Freeway;
    let lanes: Vec<usize> = (0..3)
        .map(|k| {
            m.lane(
                1 + k as i64,
                &line([START, k as f32 * W], [END, k as f32 * W], 2.0),
                29.0,
                fw,
                false,
            )
        })
        .collect();
    let ramp_pts = bezier(
        [100.0, -40.0],
        [200.0, -40.0],
        [220.0, -W],
        [300.0, -W],
        120,
    );
    let ramp = m.lane(10, &ramp_pts, 20.0, fw, false);
    let accel = m.lane(11, &line([300.0, -W], [500.0, -W], 2.0), 29.0, fw, false);
    m.connect(ramp, accel);
    let h = 0.5 * W;
    m.edge(
        20,
        &line([END, 2.0 * W + h], [START, 2.0 * W + h], 10.0),
        RoadEdgeType::Boundary,
    );
    // The gore between the ramp and the highway closes at x = 285; past it
    // the ramp and lane 0 share one paved surface.
    let mut ramp_left: Vec<[f32; 2]> = offset(&ramp_pts, h)
        .into_iter()
        .filter(|p| p[0] <= GORE_TIP)
        .collect();
    ramp_left.reverse();
    let ramp_right = offset(&ramp_pts, -h);
    let right = join(&[
        line([START, -h], [GORE_TIP, -h], 10.0),
        ramp_left,
        line([100.0, -40.0 + h], [100.0, -40.0 - h], 1.0),
        ramp_right,
        line([300.0, -W - h], [500.0, -W - h], 10.0),
        line([500.0, -W - h], [520.0, -h], 2.0),
        line([520.0, -h], [END, -h], 10.0),
    ]);
    m.edge(21, &right, RoadEdgeType::Boundary);
    m.road_line(
        30,
        &line([START, h], [END, h], 10.0),
        RoadLineType::BrokenSingleWhite,
    );
    m.road_line(
        31,
        &line([START, W + h], [END, W + h], 10.0),
        RoadLineType::BrokenSingleWhite,
    );
    m.road_line(
        32,
        &line([300.0, -h], [500.0, -h], 10.0),
        RoadLineType::BrokenSingleWhite,
    );
    let mut entries: Vec<Entry> = lanes
        .iter()
        .map(|&l| Entry {
            rate: 0.22,
            routes: vec![(vec![l], 1.0)],
            open_end: true,
        })
        .collect();
    entries.push(Entry {
        rate: 0.12,
        routes: vec![(vec![ramp, accel], 1.0)],
        open_end: false,
    });
    let mut changeable = lanes.clone();
    changeable.push(accel);
    TrafficSpec {
        map: m.build(),
        entries,
        walkways: Vec::new(),
        phases: Vec::new(),
        lane_changes: true,
        changeable,
        must_leave: vec![accel],
        speed_range: (23.0, 31.0),
        truck_share: 0.1,
        cyclist_share: 0.0,
        warmup: 500,
        parked: Vec::new(),
    }
}
