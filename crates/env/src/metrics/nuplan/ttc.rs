//! nuPlan's `time_to_collision_within_bound`: at every step where the ego
//! moves (speed above 0.005 m/s), the ego and every other track are
//! projected at constant velocity in steps of 0.1 s over 3 s; the TTC is
//! the first time the ego's box meets the box of a track ahead of it
//! (within 30 degrees of its heading from its rear axle, 150 degrees in an
//! intersection or between lanes) that it has not collided with yet. The
//! TTC is 0 at a step with an at-fault collision. The episode passes when
//! every step's TTC exceeds 0.95 s.

use super::collisions::{EGO_STOPPED_MPS, bearing_from_rear_axle};
use super::lanes::LanePlace;
use crate::geometry::{boxes_overlap, norm};
use crate::scenario::TrackState;

/// Projection step (s).
pub const TTC_STEP_S: f32 = 0.1;
/// Projection horizon (s).
pub const TTC_HORIZON_S: f32 = 3.0;
/// A TTC at or below this fails (s).
pub const TTC_BOUND_S: f32 = 0.95;

/// Smallest TTC over the episode (s; infinite when none): `states` is
/// `[steps][tracks]`, `places` the ego's place per step, `first_contact`
/// `[tracks]` the step the ego first touched each track, `at_fault`
/// `[steps]` whether a step has an at-fault collision.
pub fn min_ttc(
    ego: usize,
    states: &[Vec<TrackState>],
    places: &[LanePlace],
    first_contact: &[Option<usize>],
    at_fault: &[bool],
) -> f32 {
    let steps = (TTC_HORIZON_S / TTC_STEP_S).round() as usize;
    let mut best = f32::INFINITY;
    for (t, row) in states.iter().enumerate() {
        let e = &row[ego];
        if !e.valid {
            continue;
        }
        if at_fault[t] {
            return 0.0;
        }
        let ve = norm(e.vx, e.vy);
        if ve <= EGO_STOPPED_MPS {
            continue;
        }
        let wide = places[t].in_intersection || !places[t].common_or_connected;
        let cone = if wide { 150f32 } else { 30f32 }.to_radians();
        let re = 0.5 * norm(e.length, e.width);
        for (j, o) in row.iter().enumerate() {
            if j == ego || !o.valid || first_contact[j].is_some_and(|c| c <= t) {
                continue;
            }
            if bearing_from_rear_axle(e, o.x, o.y).abs() > cone {
                continue;
            }
            let ro = 0.5 * norm(o.length, o.width);
            let reach = re + ro + (ve + norm(o.vx, o.vy)) * TTC_HORIZON_S;
            if norm(o.x - e.x, o.y - e.y) > reach {
                continue;
            }
            for k in 0..=steps {
                let tau = k as f32 * TTC_STEP_S;
                if tau >= best {
                    break;
                }
                let eb = [
                    e.x + e.vx * tau,
                    e.y + e.vy * tau,
                    e.heading,
                    e.length,
                    e.width,
                ];
                let ob = [
                    o.x + o.vx * tau,
                    o.y + o.vy * tau,
                    o.heading,
                    o.length,
                    o.width,
                ];
                if boxes_overlap(eb, ob) {
                    best = tau;
                    break;
                }
            }
        }
    }
    best
}
