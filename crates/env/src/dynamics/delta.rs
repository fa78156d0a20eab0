//! Delta: action `(dx, dy, dheading)` per step in the scenario frame.

use super::{Action, DT};
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

/// Bounds of the delta model.
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaConfig {
    /// Largest displacement per step along each axis (m).
    pub max_step: f32,
    /// Largest heading change per step (rad).
    pub max_dheading: f32,
}

impl Default for DeltaConfig {
    fn default() -> Self {
        Self {
            max_step: 6.0,
            max_dheading: 1.0,
        }
    }
}

pub(super) fn step(s: &TrackState, a: &Action) -> TrackState {
    TrackState {
        x: s.x + a[0],
        y: s.y + a[1],
        heading: wrap_angle(s.heading + a[2]),
        vx: a[0] / DT,
        vy: a[1] / DT,
        ..*s
    }
}

pub(super) fn expert(s: &TrackState, next: &TrackState) -> Action {
    [
        next.x - s.x,
        next.y - s.y,
        wrap_angle(next.heading - s.heading),
        0.0,
    ]
}
