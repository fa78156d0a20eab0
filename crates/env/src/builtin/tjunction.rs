//! A stop-controlled T-junction: an east-west main road (one lane each way)
//! met from the south by a minor road, with stop signs on all three
//! approaches (an all-way stop, served first come first served).

use super::map_builder::MapBuilder;
use super::recorder::{Entry, TrafficSpec};
use super::shapes::{line, quarter};
use crate::scenario::{LaneType, RoadEdgeType, RoadLineType};

const ARM: f32 = 150.0;
const STOP: f32 = 10.0;
const W: f32 = 3.7;
const LIMIT: f32 = 11.2;

/// The T-junction's traffic spec.
pub fn spec() -> TrafficSpec {
    let mut m = MapBuilder::default();
    let h = 0.5 * W;
    let st = LaneType::SurfaceStreet;
    let eb_in = m.lane(1, &line([-ARM, -h], [-STOP, -h], 2.0), LIMIT, st, false);
    let eb_out = m.lane(2, &line([STOP, -h], [ARM, -h], 2.0), LIMIT, st, false);
    let wb_in = m.lane(3, &line([ARM, h], [STOP, h], 2.0), LIMIT, st, false);
    let wb_out = m.lane(4, &line([-STOP, h], [-ARM, h], 2.0), LIMIT, st, false);
    let nb_in = m.lane(5, &line([h, -ARM], [h, -STOP], 2.0), LIMIT, st, false);
    let sb_out = m.lane(6, &line([-h, -STOP], [-h, -ARM], 2.0), LIMIT, st, false);
    let eb_thru = m.lane(10, &line([-STOP, -h], [STOP, -h], 1.0), LIMIT, st, true);
    let eb_right = m.lane(
        11,
        &quarter([-STOP, -STOP], [-STOP, -h], [-h, -STOP], 16),
        LIMIT,
        st,
        true,
    );
    let wb_thru = m.lane(12, &line([STOP, h], [-STOP, h], 1.0), LIMIT, st, true);
    let wb_left = m.lane(
        13,
        &quarter([STOP, -STOP], [STOP, h], [-h, -STOP], 20),
        LIMIT,
        st,
        true,
    );
    let nb_left = m.lane(
        14,
        &quarter([-STOP, -STOP], [h, -STOP], [-STOP, h], 20),
        LIMIT,
        st,
        true,
    );
    let nb_right = m.lane(
        15,
        &quarter([STOP, -STOP], [h, -STOP], [STOP, -h], 16),
        LIMIT,
        st,
        true,
    );
    for (a, b) in [
        (eb_in, eb_thru),
        (eb_in, eb_right),
        (eb_thru, eb_out),
        (eb_right, sb_out),
        (wb_in, wb_thru),
        (wb_in, wb_left),
        (wb_thru, wb_out),
        (wb_left, sb_out),
        (nb_in, nb_left),
        (nb_in, nb_right),
        (nb_left, wb_out),
        (nb_right, eb_out),
    ] {
        m.connect(a, b);
    }
    m.edge(20, &line([ARM, W], [-ARM, W], 5.0), RoadEdgeType::Boundary);
    let sw = [
        line([-ARM, -W], [-STOP, -W], 5.0),
        quarter([-STOP, -STOP], [-STOP, -W], [-W, -STOP], 16),
        line([-W, -STOP], [-W, -ARM], 5.0),
    ]
    .concat();
    m.edge(21, &super::shapes::join(&[sw]), RoadEdgeType::Boundary);
    let se = [
        line([W, -ARM], [W, -STOP], 5.0),
        quarter([STOP, -STOP], [W, -STOP], [STOP, -W], 16),
        line([STOP, -W], [ARM, -W], 5.0),
    ]
    .concat();
    m.edge(22, &super::shapes::join(&[se]), RoadEdgeType::Boundary);
    m.road_line(
        30,
        &line([-ARM, 0.0], [-STOP, 0.0], 5.0),
        RoadLineType::SolidDoubleYellow,
    );
    m.road_line(
        31,
        &line([STOP, 0.0], [ARM, 0.0], 5.0),
        RoadLineType::SolidDoubleYellow,
    );
    m.road_line(
        32,
        &line([0.0, -ARM], [0.0, -STOP], 5.0),
        RoadLineType::SolidDoubleYellow,
    );
    m.stop_sign(40, [-STOP, -W - 0.5], vec![1]);
    m.stop_sign(41, [STOP, W + 0.5], vec![3]);
    m.stop_sign(42, [W + 0.5, -STOP], vec![5]);
    let entries = vec![
        Entry {
            rate: 0.12,
            routes: vec![
                (vec![eb_in, eb_thru, eb_out], 0.7),
                (vec![eb_in, eb_right, sb_out], 0.3),
            ],
            open_end: true,
        },
        Entry {
            rate: 0.12,
            routes: vec![
                (vec![wb_in, wb_thru, wb_out], 0.7),
                (vec![wb_in, wb_left, sb_out], 0.3),
            ],
            open_end: true,
        },
        Entry {
            rate: 0.09,
            routes: vec![
                (vec![nb_in, nb_left, wb_out], 0.5),
                (vec![nb_in, nb_right, eb_out], 0.5),
            ],
            open_end: true,
        },
    ];
    TrafficSpec {
        map: m.build(),
        entries,
        walkways: Vec::new(),
        phases: Vec::new(),
        lane_changes: false,
        changeable: Vec::new(),
        must_leave: Vec::new(),
        speed_range: (8.0, 11.2),
        truck_share: 0.05,
        cyclist_share: 0.05,
        warmup: 500,
        parked: Vec::new(),
    }
}
