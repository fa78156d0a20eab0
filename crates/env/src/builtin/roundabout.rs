//! A single-lane roundabout with four arms: traffic circulates
//! counter-clockwise; entering vehicles give way (stop-controlled entries,
//! served when the ring near them is clear) and merge onto the ring, then
//! leave at the first, second or third exit.
//!
//! Drawn per seed (from a layout stream of its own): the ring's radius
//! (16-24 m) and lane width (4.0-4.8 m), the arms' angles (a quarter turn
//! apart, +-0.12 rad), lane widths (3.3-3.8 m) and speed limits, the
//! arrival rates.

use std::f32::consts::{FRAC_PI_2, TAU};

use super::map_builder::MapBuilder;
use super::recorder::{Entry, TrafficSpec};
use super::shapes::{bezier, join, line};
use crate::rng::Rng;
use crate::scenario::{LaneType, RoadEdgeType, RoadLineType};

/// Distance of each arm's far end from the centre (m).
const ARM: f32 = 130.0;
/// Angle from an arm's axis to its merge and diverge points on the ring (rad).
const ALPHA: f32 = 0.35;
/// Bezier handles of the entry and exit connectors, per metre of chord.
const HANDLE: f32 = 0.35;
/// How far past the merge and diverge points the outer edge meets the ring
/// (rad): the flare that holds the turning vehicles. Two arms a quarter
/// turn apart (less their jitter) leave room for both flares.
const FLARE: f32 = 0.15;

fn polar(r: f32, a: f32) -> [f32; 2] {
    [r * a.cos(), r * a.sin()]
}

/// A point `along` metres out on the axis of the arm at angle `phi`,
/// `lateral` metres to the counter-clockwise side.
fn arm_point(phi: f32, along: f32, lateral: f32) -> [f32; 2] {
    let (s, c) = phi.sin_cos();
    [along * c - lateral * s, along * s + lateral * c]
}

/// The counter-clockwise arc of radius `r` from angle `a` to `b`, points
/// about 1.5 m apart.
fn arc(r: f32, a: f32, b: f32) -> Vec<[f32; 2]> {
    let b = if b < a { b + TAU } else { b };
    let n = ((b - a) * r / 1.5).ceil().max(2.0) as usize;
    (0..=n)
        .map(|k| polar(r, a + (b - a) * k as f32 / n as f32))
        .collect()
}

/// The roundabout's traffic spec for a layout drawn from `rng`.
pub fn spec(rng: &mut Rng) -> TrafficSpec {
    let r = rng.range(16.0, 24.0);
    let ring_w = rng.range(4.0, 4.8);
    let w = rng.range(3.3, 3.8);
    let limit = rng.range(11.0, 15.0);
    let ring_limit = rng.range(6.0, 8.0);
    let phis: Vec<f32> = (0..4)
        .map(|k| k as f32 * FRAC_PI_2 + rng.range(-0.12, 0.12))
        .collect();
    // Where the arms' lanes meet their connectors (m from the centre): the
    // give-way line, close enough to the ring that circulating traffic near
    // the merge point is traffic near the line (what a waiting IDM driver
    // checks before it goes).
    let dc = r + 7.0;
    // Where the exit connectors meet the outbound lanes: farther out, so
    // that leaving vehicles turn gently.
    let dx = r + 13.0;
    let st = LaneType::SurfaceStreet;
    let mut m = MapBuilder::default();
    let (mut inb, mut outb, mut ent, mut exc, mut ring_a, mut ring_b) =
        ([0; 4], [0; 4], [0; 4], [0; 4], [0; 4], [0; 4]);
    for (k, &phi) in phis.iter().enumerate() {
        let kk = k as i64;
        inb[k] = m.lane(
            10 + kk,
            &line(
                arm_point(phi, ARM, 0.5 * w),
                arm_point(phi, dc, 0.5 * w),
                2.0,
            ),
            limit,
            st,
            false,
        );
        outb[k] = m.lane(
            60 + kk,
            &line(
                arm_point(phi, dx, -0.5 * w),
                arm_point(phi, ARM, -0.5 * w),
                2.0,
            ),
            limit,
            st,
            false,
        );
        // Entry: from the stop line, turning right onto the ring.
        let p0 = arm_point(phi, dc, 0.5 * w);
        let p3 = polar(r, phi + ALPHA);
        let inward = [-phi.cos(), -phi.sin()];
        let tangent_in = [-(phi + ALPHA).sin(), (phi + ALPHA).cos()];
        // Handles a third of the chord long: no kink where the turn is tight.
        let hl = HANDLE * (p3[0] - p0[0]).hypot(p3[1] - p0[1]);
        ent[k] = m.lane(
            20 + kk,
            &bezier(
                p0,
                [p0[0] + hl * inward[0], p0[1] + hl * inward[1]],
                [p3[0] - hl * tangent_in[0], p3[1] - hl * tangent_in[1]],
                p3,
                16,
            ),
            ring_limit,
            st,
            true,
        );
        // Exit: from the ring, turning right out onto the arm.
        let q0 = polar(r, phi - ALPHA);
        let q3 = arm_point(phi, dx, -0.5 * w);
        let tangent_out = [-(phi - ALPHA).sin(), (phi - ALPHA).cos()];
        let hl = HANDLE * (q3[0] - q0[0]).hypot(q3[1] - q0[1]);
        exc[k] = m.lane(
            50 + kk,
            &bezier(
                q0,
                [q0[0] + hl * tangent_out[0], q0[1] + hl * tangent_out[1]],
                [q3[0] - hl * phi.cos(), q3[1] - hl * phi.sin()],
                q3,
                16,
            ),
            ring_limit,
            st,
            true,
        );
    }
    for k in 0..4 {
        let next = phis[(k + 1) % 4];
        ring_a[k] = m.lane(
            30 + k as i64,
            &arc(r, phis[k] + ALPHA, next - ALPHA),
            ring_limit,
            st,
            false,
        );
        ring_b[k] = m.lane(
            40 + k as i64,
            &arc(r, next - ALPHA, next + ALPHA),
            ring_limit,
            st,
            false,
        );
    }
    for k in 0..4 {
        let k1 = (k + 1) % 4;
        m.connect(inb[k], ent[k]);
        m.connect(ent[k], ring_a[k]);
        m.connect(ring_a[k], ring_b[k]);
        m.connect(ring_a[k], exc[k1]);
        m.connect(ring_b[k], ring_a[k1]);
        m.connect(exc[k], outb[k]);
        let id = 10 + k as i64;
        m.stop_sign(70 + k as i64, arm_point(phis[k], dc, 0.5 * w), vec![id]);
    }
    // Road edges: the central island (clockwise, the road on its left) and
    // the outer boundary (counter-clockwise), flared where the arms meet the
    // ring so that entering and leaving vehicles stay on the pavement.
    let island = r - 0.5 * ring_w - 0.3;
    let mut inner = arc(island, 0.0, TAU - 0.01);
    inner.reverse();
    inner.push(inner[0]);
    m.edge(80, &inner, RoadEdgeType::Median);
    let outer = r + 0.5 * ring_w + 0.3;
    let e = w + 0.4;
    let mut parts = Vec::new();
    for (k, &phi) in phis.iter().enumerate() {
        let next = phis[(k + 1) % 4];
        // Out along the arm's clockwise side, across its end, back in.
        parts.push(line(
            arm_point(phi, dc + 8.0, -e),
            arm_point(phi, ARM, -e),
            5.0,
        ));
        parts.push(line(arm_point(phi, ARM, -e), arm_point(phi, ARM, e), 1.0));
        parts.push(line(
            arm_point(phi, ARM, e),
            arm_point(phi, dc + 8.0, e),
            5.0,
        ));
        // The flare down to the ring, the ring to the next arm, the flare up.
        let from = phi + ALPHA + FLARE;
        let to = next - ALPHA - FLARE;
        parts.push(line(arm_point(phi, dc + 8.0, e), polar(outer, from), 1.0));
        parts.push(arc(outer, from, to));
        parts.push(line(polar(outer, to), arm_point(next, dc + 8.0, -e), 1.0));
    }
    let mut boundary = join(&parts);
    boundary.push(boundary[0]);
    m.edge(81, &boundary, RoadEdgeType::Boundary);
    for (k, &phi) in phis.iter().enumerate() {
        m.road_line(
            90 + k as i64,
            &line(arm_point(phi, dc, 0.0), arm_point(phi, ARM, 0.0), 5.0),
            RoadLineType::SolidDoubleYellow,
        );
    }
    let rate = rng.range(0.05, 0.09);
    let entries = (0..4)
        .map(|k| {
            let ring = |exits: usize| {
                let mut lanes = vec![inb[k], ent[k]];
                for j in 0..exits {
                    let a = (k + j) % 4;
                    lanes.push(ring_a[a]);
                    if j + 1 < exits {
                        lanes.push(ring_b[a]);
                    }
                }
                let out = (k + exits) % 4;
                lanes.extend([exc[out], outb[out]]);
                lanes
            };
            Entry {
                rate,
                routes: vec![(ring(1), 0.3), (ring(2), 0.45), (ring(3), 0.25)],
                open_end: true,
            }
        })
        .collect();
    TrafficSpec {
        map: m.build(),
        entries,
        walkways: Vec::new(),
        phases: Vec::new(),
        lane_changes: false,
        changeable: Vec::new(),
        must_leave: Vec::new(),
        // Drivers keep to speeds the ring and its connectors can take.
        speed_range: (0.8 * ring_limit, 1.1 * ring_limit),
        truck_share: 0.04,
        cyclist_share: 0.04,
        warmup: 600,
        parked: Vec::new(),
    }
}
