//! Motion quantities by finite differences of consecutive states (0.1 s),
//! with nuPlan's comfort bounds and a kinematic-feasibility check.

use crate::dynamics::{DT, UnicycleConfig};
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

/// nuPlan's comfort bounds (m/s^2, m/s^3, rad/s, rad/s^2).
#[derive(Clone, Debug, PartialEq)]
pub struct ComfortBounds {
    /// Largest longitudinal acceleration.
    pub max_lon_accel: f32,
    /// Smallest (most negative) longitudinal acceleration.
    pub min_lon_accel: f32,
    /// Largest lateral acceleration magnitude.
    pub max_abs_lat_accel: f32,
    /// Largest yaw rate magnitude.
    pub max_abs_yaw_rate: f32,
    /// Largest yaw acceleration magnitude.
    pub max_abs_yaw_accel: f32,
    /// Largest longitudinal jerk magnitude.
    pub max_abs_lon_jerk: f32,
}

impl Default for ComfortBounds {
    /// nuPlan's bounds ([`super::nuplan::ComfortLimits`]' defaults).
    fn default() -> Self {
        let l = super::nuplan::ComfortLimits::default();
        Self {
            max_lon_accel: l.lon_accel[1] as f32,
            min_lon_accel: l.lon_accel[0] as f32,
            max_abs_lat_accel: l.lat_accel as f32,
            max_abs_yaw_rate: l.yaw_rate as f32,
            max_abs_yaw_accel: l.yaw_accel as f32,
            max_abs_lon_jerk: l.lon_jerk as f32,
        }
    }
}

/// Motion of one agent at one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Speed (m/s).
    pub speed: f32,
    /// Longitudinal acceleration (m/s^2); valid with two previous states.
    pub lon_accel: f32,
    /// Lateral acceleration `speed * yaw_rate` (m/s^2).
    pub lat_accel: f32,
    /// Yaw rate (rad/s).
    pub yaw_rate: f32,
    /// Longitudinal jerk (m/s^3); valid with three previous states.
    pub lon_jerk: f32,
    /// Yaw acceleration (rad/s^2).
    pub yaw_accel: f32,
    /// How many previous valid states went into the differences (0..=3).
    pub depth: u8,
}

fn speed(s: &TrackState) -> f32 {
    crate::dynamics::signed_speed(s)
}

/// Motion at the last of `states` (oldest first, up to 4 consecutive steps;
/// the run of valid states ending at the last one is used).
pub fn motion(states: &[TrackState]) -> Motion {
    let n = states.len();
    let run = states.iter().rev().take_while(|s| s.valid).count().min(4);
    if run == 0 {
        return Motion::default();
    }
    let s = &states[n - run..];
    let last = s[run - 1];
    // Each state's speed once (it takes a sin_cos), newest first.
    let v = |k: usize| if k < run { speed(&s[run - 1 - k]) } else { 0.0 };
    let (v0, v1, v2) = (v(0), v(1), v(2));
    let mut m = Motion {
        speed: v0,
        depth: (run - 1) as u8,
        ..Default::default()
    };
    let yaw = |a: &TrackState, b: &TrackState| wrap_angle(b.heading - a.heading) / DT;
    if run >= 2 {
        m.lon_accel = (v0 - v1) / DT;
        m.yaw_rate = yaw(&s[run - 2], &last);
        m.lat_accel = m.speed * m.yaw_rate;
    }
    if run >= 3 {
        m.lon_jerk = (m.lon_accel - (v1 - v2) / DT) / DT;
        m.yaw_accel = (m.yaw_rate - yaw(&s[run - 3], &s[run - 2])) / DT;
    }
    m
}

impl Motion {
    /// Whether the step is within the comfort bounds; `None` without the
    /// three states that jerk and yaw acceleration need.
    pub fn comfortable(&self, b: &ComfortBounds) -> Option<bool> {
        (self.depth >= 2).then(|| {
            (b.min_lon_accel..=b.max_lon_accel).contains(&self.lon_accel)
                && self.lat_accel.abs() <= b.max_abs_lat_accel
                && self.yaw_rate.abs() <= b.max_abs_yaw_rate
                && self.yaw_accel.abs() <= b.max_abs_yaw_accel
                && self.lon_jerk.abs() <= b.max_abs_lon_jerk
        })
    }

    /// Whether the last transition is outside what the default unicycle
    /// model can do (acceleration or yaw rate beyond its bounds, as in
    /// Waymax's kinematic infeasibility); `None` without a previous state.
    pub fn infeasible(&self) -> Option<bool> {
        let c = UnicycleConfig::default();
        (self.depth >= 1).then(|| {
            self.lon_accel > c.max_accel + 1e-3
                || self.lon_accel < -c.max_decel - 1e-3
                || self.yaw_rate.abs() > c.max_yaw_rate + 1e-3
        })
    }
}
