//! The IDM acceleration law (Treiber, Hennecke, Helbing 2000).

/// Per-agent IDM parameters. Defaults are nuPlan's agents' values; Waymax's
/// are [`IdmParams::waymax`].
#[derive(Clone, Debug, PartialEq)]
pub struct IdmParams {
    /// Desired speed (m/s); `None` takes the current lane's speed limit, or
    /// [`IdmParams::fallback_speed`] where the map gives none.
    pub desired_speed: Option<f32>,
    /// Desired speed where neither the agent nor the map gives one (m/s).
    pub fallback_speed: f32,
    /// Minimum gap `s0` (m).
    pub min_gap: f32,
    /// Time headway `T` (s).
    pub time_headway: f32,
    /// Maximum acceleration `a` (m/s^2).
    pub max_accel: f32,
    /// Comfortable deceleration `b`, positive (m/s^2).
    pub comfort_decel: f32,
    /// Acceleration exponent `delta`.
    pub exponent: f32,
    /// Hardest braking the agent applies, positive (m/s^2).
    pub max_decel: f32,
}

impl Default for IdmParams {
    fn default() -> Self {
        Self {
            desired_speed: None,
            fallback_speed: 13.4,
            min_gap: 1.0,
            time_headway: 1.5,
            max_accel: 1.0,
            comfort_decel: 2.0,
            exponent: 4.0,
            max_decel: 8.0,
        }
    }
}

impl IdmParams {
    /// Waymax's IDM defaults (s0 2 m, T 2 s, a 2, b 4, delta 4, v0 30 m/s).
    pub fn waymax() -> Self {
        Self {
            desired_speed: Some(30.0),
            fallback_speed: 30.0,
            min_gap: 2.0,
            time_headway: 2.0,
            max_accel: 2.0,
            comfort_decel: 4.0,
            exponent: 4.0,
            max_decel: 8.0,
        }
    }

    /// Equilibrium gap (m) when following a leader at speed `v` (m/s)
    /// with desired speed `v0`: `(s0 + v T) / sqrt(1 - (v / v0)^delta)`.
    pub fn equilibrium_gap(&self, v: f32, v0: f32) -> f32 {
        (self.min_gap + v * self.time_headway) / (1.0 - (v / v0).powf(self.exponent)).sqrt()
    }
}

/// IDM acceleration (m/s^2) at speed `v` with desired speed `v0`, given the
/// bumper-to-bumper `gap` (m) to a leader moving at `v_lead` (m/s), or no
/// leader; clamped to `[-max_decel, max_accel]`.
pub fn idm_acceleration(p: &IdmParams, v: f32, v0: f32, leader: Option<(f32, f32)>) -> f32 {
    let v0 = v0.max(0.1);
    let free = 1.0 - (v.max(0.0) / v0).powf(p.exponent);
    let interaction = match leader {
        Some((gap, v_lead)) => {
            let dv = v - v_lead;
            let s_star = p.min_gap
                + (v * p.time_headway + v * dv / (2.0 * (p.max_accel * p.comfort_decel).sqrt()))
                    .max(0.0);
            (s_star / gap.max(0.01)).powi(2)
        }
        None => 0.0,
    };
    (p.max_accel * (free - interaction)).clamp(-p.max_decel, p.max_accel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_road_accelerates_to_desired_speed_and_no_further() {
        let p = IdmParams::default();
        assert!((idm_acceleration(&p, 0.0, 10.0, None) - p.max_accel).abs() < 1e-6);
        assert!(idm_acceleration(&p, 10.0, 10.0, None).abs() < 1e-6);
        assert!(idm_acceleration(&p, 12.0, 10.0, None) < 0.0);
    }

    #[test]
    fn equilibrium_gap_gives_zero_acceleration() {
        let p = IdmParams::default();
        let gap = p.equilibrium_gap(8.0, 15.0);
        assert!(idm_acceleration(&p, 8.0, 15.0, Some((gap, 8.0))).abs() < 1e-4);
    }
}
