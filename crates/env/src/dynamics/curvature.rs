//! Curvature: action `(acceleration, curvature)`; the yaw rate is the new
//! speed times the curvature, so a car that does not move cannot turn.
//!
//! `v' = clamp(v + a dt)`, `heading' = heading + clamp(v' k, +-w_max) dt`
//! with the curvature `k` clipped to `1 / R_min(length)`, then the position
//! moves by `v' dt` along `heading'` (semi-implicit Euler, like the
//! unicycle, so the model is invertible from two consecutive positions
//! wherever the agent moves).
//!
//! The smallest turning radius depends on the class of agent, read from its
//! box length: `R_min = max(min_radius, radius_per_length * length)`, about
//! 5 m for a 4.5 m car, 13 m for a 12 m truck, 2 m for a bicycle and
//! `min_radius` for a pedestrian.

use super::{Action, DT, displacement_motion, signed_speed, with_motion};
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

/// Bounds of the curvature model.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvatureConfig {
    /// Largest acceleration (m/s^2).
    pub max_accel: f32,
    /// Largest deceleration, positive (m/s^2).
    pub max_decel: f32,
    /// Smallest turning radius of any agent (m); `1 / min_radius` is the
    /// largest curvature of all (1/m).
    pub min_radius: f32,
    /// Smallest turning radius per metre of box length.
    pub radius_per_length: f32,
    /// Largest yaw rate magnitude (rad/s), whatever the speed.
    pub max_yaw_rate: f32,
    /// Largest forward speed (m/s).
    pub max_speed: f32,
    /// Largest reverse speed, positive (m/s).
    pub max_reverse_speed: f32,
}

impl Default for CurvatureConfig {
    fn default() -> Self {
        Self {
            max_accel: 6.0,
            max_decel: 10.0,
            min_radius: 0.5,
            radius_per_length: 1.1,
            max_yaw_rate: 3.0,
            max_speed: 50.0,
            max_reverse_speed: 10.0,
        }
    }
}

impl CurvatureConfig {
    /// The largest curvature magnitude (1/m) of an agent `length` metres long.
    pub fn max_curvature(&self, length: f32) -> f32 {
        1.0 / self.min_radius.max(self.radius_per_length * length)
    }
}

pub(super) fn step(c: &CurvatureConfig, s: &TrackState, a: &Action) -> TrackState {
    let v = (signed_speed(s) + a[0] * DT).clamp(-c.max_reverse_speed, c.max_speed);
    let k_max = c.max_curvature(s.length);
    let w = (v * a[1].clamp(-k_max, k_max)).clamp(-c.max_yaw_rate, c.max_yaw_rate);
    let h = wrap_outside(s.heading + w * DT);
    let (sin, cos) = h.sin_cos();
    with_motion(s, s.x + v * cos * DT, s.y + v * sin * DT, h, v)
}

/// `a` wrapped into `[-pi, pi)` only when it lies outside (so a heading
/// that does not turn stays bit for bit the same).
pub fn wrap_outside(a: f32) -> f32 {
    if (-std::f32::consts::PI..std::f32::consts::PI).contains(&a) {
        a
    } else {
        wrap_angle(a)
    }
}

/// Speeds below this (m/s) carry no curvature in the expert inverse: the
/// heading change of an agent that hardly moves is noise it cannot steer.
const STILL: f32 = 1e-2;

pub(super) fn expert(c: &CurvatureConfig, s: &TrackState, next: &TrackState) -> Action {
    let v0 = signed_speed(s);
    match displacement_motion(s, next) {
        Some((v1, h1)) if v1.abs() >= STILL => {
            let k_max = c.max_curvature(s.length);
            let k = (wrap_angle(h1 - s.heading) / (v1 * DT)).clamp(-k_max, k_max);
            [(v1 - v0) / DT, k, 0.0, 0.0]
        }
        Some((v1, _)) => [(v1 - v0) / DT, 0.0, 0.0, 0.0],
        None => [-v0 / DT, 0.0, 0.0, 0.0],
    }
}
