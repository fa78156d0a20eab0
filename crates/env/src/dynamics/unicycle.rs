//! Unicycle: action `(acceleration, yaw rate)`.
//!
//! `v' = v + a dt`, `heading' = heading + w dt`, then the position moves by
//! `v' dt` along `heading'` (semi-implicit Euler), which makes the model
//! exactly invertible from two consecutive positions.

use super::{Action, DT, displacement_motion, signed_speed, with_motion};
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

/// Bounds of the unicycle model.
#[derive(Clone, Debug, PartialEq)]
pub struct UnicycleConfig {
    /// Largest acceleration (m/s^2).
    pub max_accel: f32,
    /// Largest deceleration, positive (m/s^2).
    pub max_decel: f32,
    /// Largest yaw rate magnitude (rad/s).
    pub max_yaw_rate: f32,
    /// Speed range (m/s): `[-max_reverse_speed, max_speed]`.
    pub max_speed: f32,
    /// Largest reverse speed, positive (m/s).
    pub max_reverse_speed: f32,
}

impl Default for UnicycleConfig {
    fn default() -> Self {
        Self {
            max_accel: 6.0,
            max_decel: 10.0,
            max_yaw_rate: 3.0,
            max_speed: 50.0,
            max_reverse_speed: 10.0,
        }
    }
}

pub(super) fn step(c: &UnicycleConfig, s: &TrackState, a: &Action) -> TrackState {
    let v = (signed_speed(s) + a[0] * DT).clamp(-c.max_reverse_speed, c.max_speed);
    let h = wrap_angle(s.heading + a[1] * DT);
    let (sin, cos) = h.sin_cos();
    with_motion(s, s.x + v * cos * DT, s.y + v * sin * DT, h, v)
}

pub(super) fn expert(s: &TrackState, next: &TrackState) -> Action {
    let v0 = signed_speed(s);
    match displacement_motion(s, next) {
        Some((v1, h1)) => [(v1 - v0) / DT, wrap_angle(h1 - s.heading) / DT, 0.0, 0.0],
        None => [-v0 / DT, 0.0, 0.0, 0.0],
    }
}
