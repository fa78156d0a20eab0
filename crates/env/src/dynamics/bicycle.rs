//! Kinematic bicycle: action `(acceleration, steering angle)`.
//!
//! `v' = v + a dt`, `heading' = heading + v' tan(steer) / L dt` with
//! wheelbase `L = wheelbase_fraction * length`, then the position moves by
//! `v' dt` along `heading'`.

use super::{Action, DT, displacement_motion, signed_speed, with_motion};
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

/// Bounds and geometry of the bicycle model.
#[derive(Clone, Debug, PartialEq)]
pub struct BicycleConfig {
    /// Largest acceleration (m/s^2).
    pub max_accel: f32,
    /// Largest deceleration, positive (m/s^2).
    pub max_decel: f32,
    /// Largest steering angle magnitude (rad).
    pub max_steer: f32,
    /// Wheelbase as a fraction of the box length.
    pub wheelbase_fraction: f32,
    /// Largest forward speed (m/s).
    pub max_speed: f32,
    /// Largest reverse speed, positive (m/s).
    pub max_reverse_speed: f32,
}

impl Default for BicycleConfig {
    fn default() -> Self {
        Self {
            max_accel: 6.0,
            max_decel: 10.0,
            max_steer: 0.7,
            wheelbase_fraction: 0.6,
            max_speed: 50.0,
            max_reverse_speed: 10.0,
        }
    }
}

fn wheelbase(c: &BicycleConfig, s: &TrackState) -> f32 {
    (c.wheelbase_fraction * s.length).max(0.5)
}

pub(super) fn step(c: &BicycleConfig, s: &TrackState, a: &Action) -> TrackState {
    let v = (signed_speed(s) + a[0] * DT).clamp(-c.max_reverse_speed, c.max_speed);
    let h = wrap_angle(s.heading + v * a[1].tan() / wheelbase(c, s) * DT);
    let (sin, cos) = h.sin_cos();
    with_motion(s, s.x + v * cos * DT, s.y + v * sin * DT, h, v)
}

pub(super) fn expert(c: &BicycleConfig, s: &TrackState, next: &TrackState) -> Action {
    let v0 = signed_speed(s);
    match displacement_motion(s, next) {
        Some((v1, h1)) => {
            let yaw = wrap_angle(h1 - s.heading);
            let steer = (yaw * wheelbase(c, s) / (v1 * DT)).atan();
            [(v1 - v0) / DT, steer, 0.0, 0.0]
        }
        None => [-v0 / DT, 0.0, 0.0, 0.0],
    }
}
