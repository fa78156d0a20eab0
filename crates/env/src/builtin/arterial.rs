//! An urban arterial: a two-way road of two lanes each way, 640 m along an
//! alignment with two opposite bends, a parking strip along each curb with
//! parked cars, and a signalised mid-block crosswalk that pedestrians cross
//! on their walk phase (vehicles queue, wait and start from rest there).
//! Cyclists ride among the traffic and vehicles change lanes past slower
//! ones.
//!
//! Drawn per seed (from a layout stream of its own): lane width 3.1-3.9 m,
//! speed limit 11-20 m/s, each bend's radius (70-220 m) and angle
//! (0.15-0.75 rad), the parking occupancy and the gaps between parked cars,
//! the signal's green and walk durations, and the arrival rates.

use super::map_builder::MapBuilder;
use super::recorder::{Entry, ParkedCar, Phase, TrafficSpec, Walkway};
use super::shapes::offset;
use crate::rng::Rng;
use crate::scenario::{LaneType, RoadEdgeType, RoadLineType, SignalState};

/// Road length (m).
const LENGTH: f32 = 640.0;
/// Arc length of the crosswalk's centre (m).
const CROSSING: f32 = 320.0;
/// Half the crosswalk's width along the road (m).
const CROSS_HALF: f32 = 1.5;
/// Stop lines this far before the crosswalk's centre (m).
const STOP: f32 = 5.0;
/// Width of each parking strip (m).
const PARKING: f32 = 2.4;
/// Spacing of the centreline points (m).
const STEP: f32 = 2.0;

/// The centreline: points every [`STEP`] metres, with their headings.
struct Alignment {
    pts: Vec<[f32; 2]>,
    headings: Vec<f32>,
}

impl Alignment {
    /// Straight, a bend of curvature `k1` over `[s1, e1]`, straight, a bend
    /// of `k2` over `[s2, e2]`, straight (heading integrated along s).
    fn new(bends: [(f32, f32, f32); 2]) -> Self {
        let n = (LENGTH / STEP) as usize;
        let (mut pts, mut headings) = (vec![[-0.5 * LENGTH, 0.0]], vec![0.0f32]);
        let mut h = 0.0f32;
        for k in 0..n {
            let s = (k as f32 + 0.5) * STEP;
            let kappa: f32 = bends
                .iter()
                .filter(|b| s >= b.0 && s < b.1)
                .map(|b| b.2)
                .sum();
            let p = pts[k];
            let mid = h + 0.5 * kappa * STEP;
            h += kappa * STEP;
            pts.push([p[0] + STEP * mid.cos(), p[1] + STEP * mid.sin()]);
            headings.push(h);
        }
        Self { pts, headings }
    }

    /// Points from arc length `a` to `b` (multiples of [`STEP`] nearest).
    fn slice(&self, a: f32, b: f32) -> Vec<[f32; 2]> {
        let (i, j) = (self.index(a), self.index(b));
        self.pts[i..=j].to_vec()
    }

    fn index(&self, s: f32) -> usize {
        ((s / STEP).round() as usize).min(self.pts.len() - 1)
    }

    /// Point and heading `d` metres left of the centreline at `s`
    /// (interpolated between the points).
    fn at(&self, s: f32, d: f32) -> ([f32; 2], f32) {
        let u = (s / STEP).clamp(0.0, (self.pts.len() - 1) as f32);
        let i = (u.floor() as usize).min(self.pts.len() - 2);
        let f = u - i as f32;
        let (a, b) = (self.pts[i], self.pts[i + 1]);
        let p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
        let h = self.headings[i] + f * (self.headings[i + 1] - self.headings[i]);
        let (sin, cos) = h.sin_cos();
        ([p[0] - d * sin, p[1] + d * cos], h)
    }
}

fn reversed(mut v: Vec<[f32; 2]>) -> Vec<[f32; 2]> {
    v.reverse();
    v
}

/// The arterial's traffic spec for a layout drawn from `rng`.
pub fn spec(rng: &mut Rng) -> TrafficSpec {
    let w = rng.range(3.1, 3.9);
    let limit = rng.range(11.0, 20.0);
    let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
    let bend = |rng: &mut Rng, start: f32, room: f32, sign: f32| {
        let r = rng.range(70.0, 220.0);
        let angle = rng.range(0.15, 0.75).min(room / r);
        (start, start + angle * r, sign / r)
    };
    let start = rng.range(60.0, 110.0);
    let b1 = bend(rng, start, 160.0, side);
    let start = rng.range(360.0, 400.0);
    let b2 = bend(rng, start, 200.0, -side);
    let road = Alignment::new([b1, b2]);
    let mut m = MapBuilder::default();
    let st = LaneType::SurfaceStreet;
    let (before, after) = (CROSSING - STOP, CROSSING + STOP);
    // Lanes: eastbound (along s) right of the centre, westbound left.
    let mut entries = Vec::new();
    let mut changeable = Vec::new();
    let mut signalised = Vec::new();
    let rate = rng.range(0.08, 0.16);
    for (k, d) in [0.5 * w, 1.5 * w].into_iter().enumerate() {
        let kk = k as i64;
        // Eastbound.
        let east: Vec<usize> = [
            (0.0, before, false),
            (before, after, true),
            (after, LENGTH, false),
        ]
        .iter()
        .enumerate()
        .map(|(p, &(a, b, interp))| {
            m.lane(
                100 + 10 * kk + p as i64,
                &offset(&road.slice(a, b), -d),
                limit,
                st,
                interp,
            )
        })
        .collect();
        // Westbound (against s).
        let west: Vec<usize> = [
            (after, LENGTH, false),
            (before, after, true),
            (0.0, before, false),
        ]
        .iter()
        .enumerate()
        .map(|(p, &(a, b, interp))| {
            m.lane(
                200 + 10 * kk + p as i64,
                &reversed(offset(&road.slice(a, b), d)),
                limit,
                st,
                interp,
            )
        })
        .collect();
        for lanes in [&east, &west] {
            m.connect(lanes[0], lanes[1]);
            m.connect(lanes[1], lanes[2]);
            changeable.extend([lanes[0], lanes[2]]);
            signalised.push(lanes[0]);
            entries.push(Entry {
                rate,
                routes: vec![(lanes.clone(), 1.0)],
                open_end: true,
            });
        }
    }
    // Road edges beyond the parking strips (road on each edge's left).
    let outer = 2.0 * w + PARKING;
    m.edge(
        300,
        &offset(&road.slice(0.0, LENGTH), -outer),
        RoadEdgeType::Boundary,
    );
    m.edge(
        301,
        &reversed(offset(&road.slice(0.0, LENGTH), outer)),
        RoadEdgeType::Boundary,
    );
    let centre = road.slice(0.0, LENGTH);
    m.road_line(310, &centre, RoadLineType::SolidDoubleYellow);
    m.road_line(311, &offset(&centre, -w), RoadLineType::BrokenSingleWhite);
    m.road_line(312, &offset(&centre, w), RoadLineType::BrokenSingleWhite);
    m.road_line(
        313,
        &offset(&centre, -2.0 * w),
        RoadLineType::SolidSingleWhite,
    );
    m.road_line(
        314,
        &offset(&centre, 2.0 * w),
        RoadLineType::SolidSingleWhite,
    );
    // The crosswalk, curb to curb.
    let corner = |s: f32, d: f32| road.at(s, d).0;
    m.crosswalk(
        400,
        &[
            corner(CROSSING - CROSS_HALF, -outer),
            corner(CROSSING + CROSS_HALF, -outer),
            corner(CROSSING + CROSS_HALF, outer),
            corner(CROSSING - CROSS_HALF, outer),
        ],
    );
    let walkways = vec![Walkway {
        a: corner(CROSSING, -outer + 0.8),
        b: corner(CROSSING, outer - 0.8),
    }];
    // Parked cars along both curbs, clear of the crosswalk and of the
    // entries (where arriving traffic needs room).
    let mut parked = Vec::new();
    for sign in [-1.0f32, 1.0] {
        let occupancy = rng.range(0.2, 0.8);
        let mut s = rng.range(35.0, 45.0);
        while s < LENGTH - 40.0 {
            let len = rng.range(4.2, 5.0);
            let centre_s = s + 0.5 * len;
            if (centre_s - CROSSING).abs() > 20.0 && rng.chance(occupancy) {
                let (at, h) = road.at(centre_s, sign * (2.0 * w + 0.5 * PARKING));
                parked.push(ParkedCar {
                    at,
                    // Parked with the traffic of their side.
                    heading: if sign < 0.0 {
                        h
                    } else {
                        h + std::f32::consts::PI
                    },
                    size: (len, rng.range(1.8, 2.0), rng.range(1.4, 1.8)),
                });
            }
            s += len + rng.range(1.5, 8.0);
        }
    }
    // Signal: green, yellow, all red, then the walk phase.
    let all = |state: SignalState| signalised.iter().map(|&l| (l, state)).collect::<Vec<_>>();
    let green = (rng.range(20.0, 35.0) * 10.0) as usize;
    let walk = (rng.range(8.0, 14.0) * 10.0) as usize;
    let phases = vec![
        Phase {
            steps: green,
            lanes: all(SignalState::Go),
            walk: vec![],
        },
        Phase {
            steps: 30,
            lanes: all(SignalState::Caution),
            walk: vec![],
        },
        Phase {
            steps: 10,
            lanes: all(SignalState::Stop),
            walk: vec![],
        },
        Phase {
            steps: walk,
            lanes: all(SignalState::Stop),
            walk: vec![0],
        },
    ];
    TrafficSpec {
        map: m.build(),
        entries,
        walkways,
        phases,
        lane_changes: true,
        changeable,
        must_leave: Vec::new(),
        speed_range: (0.85 * limit, 1.05 * limit),
        truck_share: 0.06,
        cyclist_share: 0.08,
        warmup: 600,
        parked,
    }
}
