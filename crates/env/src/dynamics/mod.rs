//! Dynamics models for controlled agents: `(state, action) -> next state`,
//! each with bounds, and an expert action that reaches a logged next state.
//!
//! Every model steps [`TrackState`]s (scenario frame, metres, radians, m/s)
//! with the simulator's time step [`DT`]. The signed speed of a state is its
//! velocity projected on its heading ([`signed_speed`]).

mod bicycle;
mod curvature;
mod delta;
mod state;
mod unicycle;

pub use bicycle::BicycleConfig;
pub use curvature::CurvatureConfig;
pub use delta::DeltaConfig;
pub use unicycle::UnicycleConfig;

use crate::scenario::TrackState;

/// Simulator time step (s).
pub const DT: f32 = 0.1;

/// An action: the first [`DynamicsModel::action_dim`] entries are used.
pub type Action = [f32; 4];

/// Speed along the heading (m/s); negative when reversing.
pub fn signed_speed(s: &TrackState) -> f32 {
    let (sin, cos) = s.heading.sin_cos();
    s.vx * cos + s.vy * sin
}

/// A dynamics model with its bounds.
#[derive(Clone, Debug, PartialEq)]
pub enum DynamicsModel {
    /// Action `(acceleration m/s^2, yaw rate rad/s)`; the model MDG uses.
    Unicycle(UnicycleConfig),
    /// Action `(acceleration m/s^2, steering angle rad)`, kinematic bicycle.
    Bicycle(BicycleConfig),
    /// Action `(acceleration m/s^2, curvature 1/m)`: yaw rate = speed x
    /// curvature, the curvature bounded by the agent's class (box length);
    /// an agent at rest cannot turn.
    Curvature(CurvatureConfig),
    /// Action `(dx m, dy m, dheading rad)` per step, scenario frame.
    Delta(DeltaConfig),
    /// Action `(x m, y m, heading rad, speed m/s)`: the next state itself.
    State,
}

impl DynamicsModel {
    /// Names of the models (each with its default bounds).
    pub const NAMES: [&'static str; 5] = ["unicycle", "bicycle", "curvature", "delta", "state"];
    /// The models with bounded actions, which an RL env can normalise to
    /// `[-1, 1]` (`state` sets the next state itself, unbounded).
    pub const NORMALISABLE: [&'static str; 4] = ["unicycle", "bicycle", "curvature", "delta"];
}

impl std::str::FromStr for DynamicsModel {
    type Err = crate::Error;
    /// `unicycle`, `bicycle`, `delta` or `state`, with default bounds.
    fn from_str(name: &str) -> crate::Result<Self> {
        Ok(match name {
            "unicycle" => DynamicsModel::Unicycle(Default::default()),
            "bicycle" => DynamicsModel::Bicycle(Default::default()),
            "curvature" => DynamicsModel::Curvature(Default::default()),
            "delta" => DynamicsModel::Delta(Default::default()),
            "state" => DynamicsModel::State,
            other => return Err(crate::names::unknown("dynamics", other, &Self::NAMES)),
        })
    }
}

impl Default for DynamicsModel {
    fn default() -> Self {
        DynamicsModel::Unicycle(UnicycleConfig::default())
    }
}

impl DynamicsModel {
    /// Number of action components.
    pub fn action_dim(&self) -> usize {
        match self {
            DynamicsModel::Unicycle(_)
            | DynamicsModel::Bicycle(_)
            | DynamicsModel::Curvature(_) => 2,
            DynamicsModel::Delta(_) => 3,
            DynamicsModel::State => 4,
        }
    }

    /// Name used in configs: `unicycle`, `bicycle`, `curvature`, `delta`, `state`.
    pub fn name(&self) -> &'static str {
        match self {
            DynamicsModel::Unicycle(_) => "unicycle",
            DynamicsModel::Bicycle(_) => "bicycle",
            DynamicsModel::Curvature(_) => "curvature",
            DynamicsModel::Delta(_) => "delta",
            DynamicsModel::State => "state",
        }
    }

    /// Lower and upper bounds of each action component, `[action_dim]` each
    /// (infinite for the state model's pose; for curvature the bound of the
    /// smallest agents, [`CurvatureConfig::max_curvature`] clips per agent).
    pub fn bounds(&self) -> (Vec<f32>, Vec<f32>) {
        match self {
            DynamicsModel::Unicycle(c) => (
                vec![-c.max_decel, -c.max_yaw_rate],
                vec![c.max_accel, c.max_yaw_rate],
            ),
            DynamicsModel::Bicycle(c) => (
                vec![-c.max_decel, -c.max_steer],
                vec![c.max_accel, c.max_steer],
            ),
            DynamicsModel::Curvature(c) => (
                vec![-c.max_decel, -1.0 / c.min_radius],
                vec![c.max_accel, 1.0 / c.min_radius],
            ),
            DynamicsModel::Delta(c) => (
                vec![-c.max_step, -c.max_step, -c.max_dheading],
                vec![c.max_step, c.max_step, c.max_dheading],
            ),
            DynamicsModel::State => (vec![f32::NEG_INFINITY; 4], vec![f32::INFINITY; 4]),
        }
    }

    /// Clips an action to the bounds.
    pub fn clip(&self, a: &Action) -> Action {
        let (lo, hi) = self.bounds();
        let mut out = *a;
        for i in 0..self.action_dim() {
            out[i] = a[i].clamp(lo[i], hi[i]);
        }
        out
    }

    /// One step of [`DT`] from `s` under `a` (clipped to the bounds first).
    /// Size and validity carry over.
    pub fn step(&self, s: &TrackState, a: &Action) -> TrackState {
        let a = self.clip(a);
        match self {
            DynamicsModel::Unicycle(c) => unicycle::step(c, s, &a),
            DynamicsModel::Bicycle(c) => bicycle::step(c, s, &a),
            DynamicsModel::Curvature(c) => curvature::step(c, s, &a),
            DynamicsModel::Delta(_) => delta::step(s, &a),
            DynamicsModel::State => state::step(s, &a),
        }
    }

    /// The action that takes `s` to `next` in one step, clipped to the bounds.
    pub fn expert_action(&self, s: &TrackState, next: &TrackState) -> Action {
        let a = match self {
            DynamicsModel::Unicycle(_) => unicycle::expert(s, next),
            DynamicsModel::Bicycle(c) => bicycle::expert(c, s, next),
            DynamicsModel::Curvature(c) => curvature::expert(c, s, next),
            DynamicsModel::Delta(_) => delta::expert(s, next),
            DynamicsModel::State => state::expert(next),
        };
        self.clip(&a)
    }
}

/// Speed and heading that move `s` to `next` in one step along a straight
/// line, reversing when the logged heading points against the motion.
/// Returns `None` when the displacement is negligible.
pub(crate) fn displacement_motion(s: &TrackState, next: &TrackState) -> Option<(f32, f32)> {
    use crate::geometry::wrap_angle;
    let (dx, dy) = (next.x - s.x, next.y - s.y);
    let d = dx.hypot(dy);
    if d < 1e-4 {
        return None;
    }
    let dir = dy.atan2(dx);
    if wrap_angle(next.heading - dir).abs() > std::f32::consts::FRAC_PI_2 {
        Some((-d / DT, wrap_angle(dir + std::f32::consts::PI)))
    } else {
        Some((d / DT, dir))
    }
}

/// Fills pose, velocity from a new position, heading and signed speed.
pub(crate) fn with_motion(s: &TrackState, x: f32, y: f32, heading: f32, speed: f32) -> TrackState {
    let (sin, cos) = heading.sin_cos();
    TrackState {
        x,
        y,
        heading,
        vx: speed * cos,
        vy: speed * sin,
        ..*s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::wrap_angle;

    fn state(x: f32, y: f32, heading: f32, speed: f32) -> TrackState {
        with_motion(
            &TrackState {
                length: 4.5,
                width: 2.0,
                height: 1.5,
                valid: true,
                ..Default::default()
            },
            x,
            y,
            heading,
            speed,
        )
    }

    /// A logged-like pair of states: moving at `v` and turning gently.
    fn pairs() -> Vec<(TrackState, TrackState)> {
        let mut out = Vec::new();
        for (i, &(v, w)) in [(10.0f32, 0.1f32), (3.0, -0.4), (25.0, 0.02), (0.8, 0.3)]
            .iter()
            .enumerate()
        {
            let h0 = 0.3 * i as f32 - 0.4;
            let s = state(5.0 * i as f32, -3.0, h0, v);
            let h1 = h0 + w * DT;
            let next = state(
                s.x + v * DT * h1.cos(),
                s.y + v * DT * h1.sin(),
                h1,
                v + 0.05,
            );
            out.push((s, next));
        }
        out
    }

    #[test]
    fn expert_actions_reproduce_the_next_logged_state() {
        let models = [
            DynamicsModel::Unicycle(UnicycleConfig::default()),
            DynamicsModel::Bicycle(BicycleConfig::default()),
            DynamicsModel::Curvature(CurvatureConfig::default()),
            DynamicsModel::Delta(DeltaConfig::default()),
            DynamicsModel::State,
        ];
        for m in &models {
            for (s, next) in pairs() {
                let sharp = wrap_angle(next.heading - s.heading) / (signed_speed(&next) * DT);
                if matches!(m, DynamicsModel::Curvature(c) if sharp.abs() > c.max_curvature(s.length))
                {
                    // Tighter than a car can turn: the bound holds instead.
                    continue;
                }
                let a = m.expert_action(&s, &next);
                let got = m.step(&s, &a);
                let err = (got.x - next.x).hypot(got.y - next.y);
                assert!(err < 1e-3, "{}: position error {err} m", m.name());
            }
        }
    }

    #[test]
    fn expert_action_is_clipped_when_a_bound_is_hit() {
        let m = DynamicsModel::Unicycle(UnicycleConfig::default());
        let s = state(0.0, 0.0, 0.0, 0.0);
        // 5 m in one step needs 500 m/s^2.
        let next = state(5.0, 0.0, 0.0, 50.0);
        let a = m.expert_action(&s, &next);
        assert_eq!(a[0], UnicycleConfig::default().max_accel);
    }

    #[test]
    fn an_agent_at_rest_cannot_turn_under_curvature() {
        let m = DynamicsModel::Curvature(CurvatureConfig::default());
        let s = state(1.0, 2.0, 0.4, 0.0);
        for k in [-2.0, -0.2, 0.1, 2.0] {
            let next = m.step(&s, &[0.0, k, 0.0, 0.0]);
            assert_eq!(next.heading, s.heading, "curvature {k}");
            assert_eq!((next.x, next.y), (s.x, s.y));
        }
        // The unicycle turns the same car on the spot.
        let u = DynamicsModel::default().step(&s, &[0.0, 1.0, 0.0, 0.0]);
        assert!((u.heading - s.heading).abs() > 0.09);
        // Moving, the yaw rate is speed x curvature, bounded by the length:
        // a 4.5 m car turns at most 1 / 4.95 m.
        let moving = state(0.0, 0.0, 0.0, 5.0);
        let next = m.step(&moving, &[0.0, 0.1, 0.0, 0.0]);
        assert!((next.heading - 5.0 * 0.1 * DT).abs() < 1e-6);
        let sharp = m.step(&moving, &[0.0, 2.0, 0.0, 0.0]);
        assert!((sharp.heading - 5.0 / 4.95 * DT).abs() < 1e-5);
        let truck = TrackState {
            length: 12.0,
            ..moving
        };
        let t = m.step(&truck, &[0.0, 2.0, 0.0, 0.0]);
        assert!((t.heading - 5.0 / 13.2 * DT).abs() < 1e-5);
    }

    #[test]
    fn reversing_is_reproduced() {
        let m = DynamicsModel::Unicycle(UnicycleConfig::default());
        let s = state(0.0, 0.0, 0.0, -1.0);
        let next = state(-0.1, 0.0, 0.0, -1.0);
        let got = m.step(&s, &m.expert_action(&s, &next));
        assert!((got.x + 0.1).abs() < 1e-5 && got.heading.abs() < 1e-5);
    }
}
