//! nuPlan's `ego_is_comfortable`: six motion series of the ego, each
//! filtered with Savitzky-Golay as nuPlan does, all within their bounds at
//! every sample.
//!
//! The accelerations are the ego's velocity differentiated (central
//! differences, one-sided at the ends) and turned into its body frame
//! (longitudinal `x`, lateral `y`, and the magnitude), smoothed over 8
//! samples with order 2; jerks are their derivatives over 15 samples with
//! order 2; the yaw rate and acceleration are the first and second
//! derivatives of the unwrapped heading over 5 samples with orders 2 and 3.

use super::savgol::savgol;
use crate::dynamics::DT;
use crate::geometry::wrap_angle;
use crate::scenario::TrackState;

/// nuPlan's comfort bounds (m/s^2, m/s^3, rad/s, rad/s^2).
#[derive(Clone, Debug, PartialEq)]
pub struct ComfortLimits {
    /// Longitudinal acceleration range `[min, max]`.
    pub lon_accel: [f64; 2],
    /// Largest lateral acceleration magnitude.
    pub lat_accel: f64,
    /// Largest longitudinal jerk magnitude.
    pub lon_jerk: f64,
    /// Largest jerk magnitude (of the acceleration's magnitude).
    pub jerk: f64,
    /// Largest yaw acceleration magnitude.
    pub yaw_accel: f64,
    /// Largest yaw rate magnitude.
    pub yaw_rate: f64,
}

impl Default for ComfortLimits {
    fn default() -> Self {
        Self {
            lon_accel: [-4.05, 2.40],
            lat_accel: 4.89,
            lon_jerk: 4.13,
            jerk: 8.37,
            yaw_accel: 1.93,
            yaw_rate: 0.95,
        }
    }
}

/// The ego's filtered motion series, `[samples]` each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ComfortSeries {
    /// Longitudinal acceleration (m/s^2).
    pub lon_accel: Vec<f64>,
    /// Lateral acceleration (m/s^2).
    pub lat_accel: Vec<f64>,
    /// Longitudinal jerk (m/s^3).
    pub lon_jerk: Vec<f64>,
    /// Jerk of the acceleration magnitude (m/s^3).
    pub jerk: Vec<f64>,
    /// Yaw rate (rad/s).
    pub yaw_rate: Vec<f64>,
    /// Yaw acceleration (rad/s^2).
    pub yaw_accel: Vec<f64>,
}

impl ComfortSeries {
    /// The series of `ego` (consecutive samples 0.1 s apart); `None` with
    /// fewer than 4 samples (yaw acceleration's order-3 fit needs 4).
    pub fn of(ego: &[TrackState]) -> Option<Self> {
        let n = ego.len();
        if n < 4 {
            return None;
        }
        let dt = f64::from(DT);
        let vx: Vec<f64> = ego.iter().map(|s| f64::from(s.vx)).collect();
        let vy: Vec<f64> = ego.iter().map(|s| f64::from(s.vy)).collect();
        let grad = |v: &[f64], k: usize| match k {
            0 => (v[1] - v[0]) / dt,
            k if k == n - 1 => (v[k] - v[k - 1]) / dt,
            k => (v[k + 1] - v[k - 1]) / (2.0 * dt),
        };
        let (mut lon, mut lat, mut mag) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for (k, s) in ego.iter().enumerate() {
            let (ax, ay) = (grad(&vx, k), grad(&vy, k));
            let (sin, cos) = f64::from(s.heading).sin_cos();
            lon.push(ax * cos + ay * sin);
            lat.push(-ax * sin + ay * cos);
            mag.push(ax.hypot(ay));
        }
        let mut heading = Vec::with_capacity(n);
        let mut h = f64::from(ego[0].heading);
        heading.push(h);
        for w in ego.windows(2) {
            h += f64::from(wrap_angle(w[1].heading - w[0].heading));
            heading.push(h);
        }
        let smooth = |y: &[f64]| savgol(y, 8, 2, 0, dt);
        let lon_accel = smooth(&lon)?;
        let lat_accel = smooth(&lat)?;
        let mag = smooth(&mag)?;
        Some(Self {
            lon_jerk: savgol(&lon_accel, 15, 2, 1, dt)?,
            jerk: savgol(&mag, 15, 2, 1, dt)?,
            lon_accel,
            lat_accel,
            yaw_rate: savgol(&heading, 5, 2, 1, dt)?,
            yaw_accel: savgol(&heading, 5, 3, 2, dt)?,
        })
    }

    /// Whether every sample of every series is within `limits`.
    pub fn comfortable(&self, limits: &ComfortLimits) -> bool {
        let within = |v: &[f64], lo: f64, hi: f64| v.iter().all(|x| (lo..=hi).contains(x));
        within(&self.lon_accel, limits.lon_accel[0], limits.lon_accel[1])
            && within(&self.lat_accel, -limits.lat_accel, limits.lat_accel)
            && within(&self.lon_jerk, -limits.lon_jerk, limits.lon_jerk)
            && within(&self.jerk, -limits.jerk, limits.jerk)
            && within(&self.yaw_accel, -limits.yaw_accel, limits.yaw_accel)
            && within(&self.yaw_rate, -limits.yaw_rate, limits.yaw_rate)
    }
}
