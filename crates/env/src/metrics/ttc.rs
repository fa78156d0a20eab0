//! Time to collision under constant velocities (nuPlan's definition): both
//! boxes move on at their current velocity and heading; the TTC of an agent
//! is the first time within the horizon at which its box overlaps the box of
//! an agent ahead of it. Pairs whose centres never come within the sum of
//! their circumradii over the horizon are skipped without box tests.

use crate::geometry::{boxes_overlap, norm};
use crate::scenario::TrackState;
use crate::spatial::PointGrid;

/// Horizon of the projection (s).
pub const TTC_HORIZON_S: f32 = 1.0;
/// Time step of the projection (s).
pub const TTC_STEP_S: f32 = 0.1;
/// nuPlan's bound: a TTC below this is a violation (s).
pub const TTC_BOUND_S: f32 = 0.95;

/// TTC (s) of agent `i` against agents ahead of it, `f32::INFINITY` when
/// none within the horizon. `grid` holds the valid agents' centres;
/// `max_speed` and `max_radius` bound every agent's speed and circumradius.
pub fn time_to_collision(
    i: usize,
    states: &[TrackState],
    grid: &PointGrid,
    max_speed: f32,
    max_radius: f32,
) -> f32 {
    let a = &states[i];
    let (sin, cos) = a.heading.sin_cos();
    let ra = 0.5 * norm(a.length, a.width);
    let reach = ra + max_radius + (norm(a.vx, a.vy) + max_speed) * TTC_HORIZON_S;
    let mut ttc = f32::INFINITY;
    grid.for_each_near(a.x, a.y, reach, |j| {
        if j == i {
            return;
        }
        let b = &states[j];
        let (px, py) = (b.x - a.x, b.y - a.y);
        if px * cos + py * sin <= 0.0 {
            return; // behind
        }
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
