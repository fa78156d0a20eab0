//! State: action `(x, y, heading, speed)`, the next pose and signed speed.

use super::{Action, signed_speed, with_motion};
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

pub(super) fn step(s: &TrackState, a: &Action) -> TrackState {
    with_motion(s, a[0], a[1], wrap_angle(a[2]), a[3])
}

pub(super) fn expert(next: &TrackState) -> Action {
    [next.x, next.y, next.heading, signed_speed(next)]
}
