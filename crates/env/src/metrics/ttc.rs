//! The per-step time to collision of every driven agent (RL infos), under
//! constant velocities over 1 s: both boxes move on at their current
//! velocity and heading; the TTC of an agent is the first time within the
//! horizon at which its box overlaps the box of an agent ahead of it.
//! nuPlan's scoring TTC (3 s, heading cones, at-fault collisions) is
//! [`super::nuplan::ttc`]'s. Pairs whose centres never come within the sum of
//! their circumradii over the horizon are skipped without box tests.

use crate::geometry::{boxes_apart_moving, boxes_overlap, norm};
use crate::scenario::TrackState;
use crate::spatial::PointGrid;

/// Horizon of the projection (s).
pub const TTC_HORIZON_S: f32 = 1.0;
/// Time step of the projection (s).
pub const TTC_STEP_S: f32 = 0.1;

/// Bounds over the valid agents that limit where a TTC partner can be:
/// the ranges of their velocity components and their largest circumradius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TtcBounds {
    /// `[vx_min, vx_max, vy_min, vy_max]` (m/s).
    pub velocity: [f32; 4],
    /// Largest half diagonal of a box (m).
    pub max_radius: f32,
}

impl TtcBounds {
    /// Bounds over the valid agents of `states` (all zero when none is valid).
    pub fn of(states: &[TrackState]) -> Self {
        let mut v = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        let mut max_radius = 0.0f32;
        for s in states.iter().filter(|s| s.valid) {
            v = [
                v[0].min(s.vx),
                v[1].max(s.vx),
                v[2].min(s.vy),
                v[3].max(s.vy),
            ];
            max_radius = max_radius.max(0.5 * norm(s.length, s.width));
        }
        if v[0] > v[1] {
            v = [0.0; 4];
        }
        Self {
            velocity: v,
            max_radius,
        }
    }
}

/// TTC (s) of agent `i` against agents ahead of it, `f32::INFINITY` when
/// none within the horizon. `grid` holds the valid agents' centres;
/// `bounds` comes from [`TtcBounds::of`] over the same states.
///
/// Only agents whose centres can come within the sum of circumradii of
/// `i`'s centre over the horizon are visited: with relative velocity
/// `w = v_j - v_i` inside the box of velocity differences, `j`'s current
/// offset from `i` lies within `R` of `-w t` for some `t` in the horizon.
pub fn time_to_collision(
    i: usize,
    states: &[TrackState],
    grid: &PointGrid,
    bounds: &TtcBounds,
) -> f32 {
    let a = &states[i];
    let (sin, cos) = a.heading.sin_cos();
    let ra = 0.5 * norm(a.length, a.width);
    let r = ra + bounds.max_radius;
    let h = TTC_HORIZON_S;
    let [vx0, vx1, vy0, vy1] = bounds.velocity;
    let query = [
        a.x - r - ((vx1 - a.vx) * h).max(0.0),
        a.y - r - ((vy1 - a.vy) * h).max(0.0),
        a.x + r + ((a.vx - vx0) * h).max(0.0),
        a.y + r + ((a.vy - vy0) * h).max(0.0),
    ];
    let mut ttc = f32::INFINITY;
    // The grid holds each valid agent's centre: the ones behind are passed
    // over without reading their states.
    grid.for_each_in_box_xy(query, |j, x, y| {
        let (px, py) = (x - a.x, y - a.y);
        if j == i || px * cos + py * sin <= 0.0 {
            return; // itself, or behind
        }
        let b = &states[j];
        let rb = 0.5 * norm(b.length, b.width);
        let (wx, wy) = (b.vx - a.vx, b.vy - a.vy);
        let w2 = wx * wx + wy * wy;
        let t_star = if w2 > 1e-9 {
            (-(px * wx + py * wy) / w2).clamp(0.0, TTC_HORIZON_S)
        } else {
            0.0
        };
        if norm(px + wx * t_star, py + wy * t_star) > ra + rb {
            return;
        }
        // Apart along one of a's axes over the whole horizon (side by side
        // in the next lane, or well ahead): every overlap test below would
        // say apart, so none is made.
        let (ba, bb) = (
            [a.x, a.y, a.heading, a.length, a.width],
            [b.x, b.y, b.heading, b.length, b.width],
        );
        if boxes_apart_moving(ba, (sin, cos), bb, [wx, wy], TTC_HORIZON_S) {
            return;
        }
        let boxes = |t: f32| {
            (
                [a.x + a.vx * t, a.y + a.vy * t, a.heading, a.length, a.width],
                [b.x + b.vx * t, b.y + b.vy * t, b.heading, b.length, b.width],
            )
        };
        let (ba, bb) = boxes(0.0);
        if boxes_overlap(ba, bb) {
            return; // already colliding: a collision, not a TTC event
        }
        let steps = (TTC_HORIZON_S / TTC_STEP_S).round() as usize;
        for k in 1..=steps {
            let t = k as f32 * TTC_STEP_S;
            if t >= ttc {
                break;
            }
            let (ba, bb) = boxes(t);
            if boxes_overlap(ba, bb) {
                ttc = t;
                break;
            }
        }
    });
    ttc
}
