//! Guidance imposition (the paper's controllable generation): at each
//! denoising step the target agents' clean estimate `x_hat` is replaced by
//! `J(x_hat)` and re-noised at `max(m_(l-1), g)`, a fixed low noise level
//! `g` (signal fraction `alpha`), while the other agents follow the
//! schedule; no gradient passes through the denoiser. The guided rows'
//! output is `J` of the last clean estimate (see [`crate::Mdg::sample_with`]).
//!
//! `J` works on states: the target rows' actions are rolled out with the
//! simulator's unicycle model ([`DynamicsModel`]), an [`Objective`] moves
//! the states, and the moved states are tracked back into actions with the
//! expert inverse, step by step from the real start state, so that the
//! result is what the dynamics can drive ([`actions_tracking`]).
//!
//! [`GoalReaching`] is the goal objective: it bends each target trajectory
//! so that its last position is the goal, the offset growing with the
//! square of time (no jump in speed at the start).

use mdgsim_env::dynamics::{Action, DT, DynamicsModel, signed_speed};
use mdgsim_env::geometry::Path;
use mdgsim_env::scenario::TrackState;

use crate::error::{Error, Result};

/// What guidance does to the target agents' futures.
pub trait Objective {
    /// Moves `states`, `[targets][T][x, y, heading, speed]` (scenario
    /// frame, m, rad, m/s; after every 0.1 s simulator step), in place:
    /// target `k` is the guided agent row `rows[k]`. Only x and y are read
    /// back (headings and speeds follow from the positions).
    fn apply(&mut self, rows: &[usize], states: &mut [Vec<[f32; 4]>]) -> Result<()>;
}

/// Reach a goal position at the end of the horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalReaching {
    /// One goal per target, `[targets][x, y]` (scenario frame, m).
    pub goals: Vec<[f32; 2]>,
}

impl Objective for GoalReaching {
    fn apply(&mut self, rows: &[usize], states: &mut [Vec<[f32; 4]>]) -> Result<()> {
        if self.goals.len() != rows.len() {
            return Err(Error::Shape {
                what: "goals".into(),
                expected: format!("{} (one per target)", rows.len()),
                got: self.goals.len().to_string(),
            });
        }
        for (traj, goal) in states.iter_mut().zip(&self.goals) {
            let Some(last) = traj.last().copied() else {
                continue;
            };
            let (dx, dy) = (goal[0] - last[0], goal[1] - last[1]);
            let t = traj.len() as f32;
            for (k, s) in traj.iter_mut().enumerate() {
                let w = ((k + 1) as f32 / t).powi(2);
                s[0] += w * dx;
                s[1] += w * dy;
            }
        }
        Ok(())
    }
}

/// Keep to a route: each target's positions are moved onto its route's
/// centreline at the arc length they project to, the lateral offset it
/// starts with fading out over `settle_steps` steps; positions that
/// project past the route's end are left alone.
#[derive(Clone, Debug)]
pub struct RouteKeeping<'a> {
    /// Per target, its route and a segment index near its start (a hint).
    pub routes: Vec<(&'a Path, usize)>,
    /// Steps over which the starting lateral offset fades to 0.
    pub settle_steps: usize,
}

impl Objective for RouteKeeping<'_> {
    fn apply(&mut self, rows: &[usize], states: &mut [Vec<[f32; 4]>]) -> Result<()> {
        if self.routes.len() != rows.len() {
            return Err(Error::Shape {
                what: "routes".into(),
                expected: format!("{} (one per target)", rows.len()),
                got: self.routes.len().to_string(),
            });
        }
        for (traj, &(path, hint)) in states.iter_mut().zip(&self.routes) {
            let n = path.points().len();
            if n < 2 {
                continue;
            }
            let mut seg = hint.min(n - 2);
            let mut start_lateral = None;
            for (k, st) in traj.iter_mut().enumerate() {
                let window = (seg.saturating_sub(4), seg + 40);
                let pr = path.project(st[0], st[1], Some(window));
                seg = pr.segment;
                let lat0 = *start_lateral.get_or_insert(pr.lateral);
                if pr.s >= path.length() - 1e-3 || pr.s <= 0.0 {
                    continue;
                }
                let fade = 1.0 - ((k + 1) as f32 / self.settle_steps.max(1) as f32).min(1.0);
                let foot = path.at(pr.s, false);
                let (sin, cos) = foot.heading.sin_cos();
                let lateral = lat0 * fade;
                st[0] = foot.x - lateral * sin;
                st[1] = foot.y + lateral * cos;
            }
        }
        Ok(())
    }
}

/// Guidance of a sampling call.
pub struct Guidance<'o> {
    /// Guided rows, indices into the batch's `B * N` agent rows (scene `b`,
    /// row `r`: `b * N + r`), each once.
    pub rows: Vec<usize>,
    /// Signal fraction kept by the guided rows' re-noising, in `(0, 1]`
    /// (the paper's 0.8); their level input is the highest level `g`
    /// with `a(g) >= alpha` (level 1 for 0.8: `a(1..5) = 0.99 .. 0.01`).
    pub alpha: f32,
    /// `J`.
    pub objective: &'o mut dyn Objective,
}

impl Guidance<'_> {
    /// Checks the rows against `rows_total` (`B * N`) and alpha.
    pub fn validate(&self, rows_total: usize) -> Result<()> {
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(Error::Config(format!(
                "guidance_alpha must be in (0, 1], got {}",
                self.alpha
            )));
        }
        if self.rows.is_empty() {
            return Err(Error::Config("guidance needs at least one target".into()));
        }
        for (k, &r) in self.rows.iter().enumerate() {
            if r >= rows_total || self.rows[..k].contains(&r) {
                return Err(Error::Config(format!(
                    "guided row {r} is out of range 0..{rows_total} or repeated"
                )));
            }
        }
        Ok(())
    }
}

/// The levels the denoiser reads under guidance: the schedule's `levels`
/// (`[rows * T_a]`) with the guided `rows` held at no less than `g`; every
/// other entry exactly as given.
pub fn held_levels(levels: &[u8], rows: &[usize], ta: usize, g: u8) -> Vec<u8> {
    let mut out = levels.to_vec();
    for &r in rows {
        for l in &mut out[r * ta..(r + 1) * ta] {
            *l = (*l).max(g);
        }
    }
    out
}

/// `states` with heading and signed speed recomputed from the positions
/// (each step's displacement from the one before, the first from `start`),
/// reversing where the displacement points against the given heading.
pub fn with_motion_from_positions(start: [f32; 4], states: &[[f32; 4]]) -> Vec<[f32; 4]> {
    let mut out = Vec::with_capacity(states.len());
    let (mut x, mut y, mut h) = (start[0], start[1], start[2]);
    for s in states {
        let (dx, dy) = (s[0] - x, s[1] - y);
        let d = dx.hypot(dy);
        let (heading, speed) = if d < 1e-4 {
            (h, 0.0)
        } else {
            let dir = dy.atan2(dx);
            if mdgsim_env::geometry::wrap_angle(s[2] - dir).abs() > std::f32::consts::FRAC_PI_2 {
                (
                    mdgsim_env::geometry::wrap_angle(dir + std::f32::consts::PI),
                    -d / DT,
                )
            } else {
                (dir, d / DT)
            }
        };
        out.push([s[0], s[1], heading, speed]);
        (x, y, h) = (s[0], s[1], heading);
    }
    out
}

fn track_state(s: [f32; 4]) -> TrackState {
    let (sin, cos) = s[2].sin_cos();
    TrackState {
        x: s[0],
        y: s[1],
        heading: s[2],
        vx: s[3] * cos,
        vy: s[3] * sin,
        length: 4.5,
        width: 2.0,
        valid: true,
        ..Default::default()
    }
}

/// Rolls physical actions `[T_a][accel, yaw rate]`, each held `chunk`
/// steps, out from `start` `[x, y, heading, speed]`: the states after every
/// step, `[T_a * chunk][x, y, heading, speed]` (the simulator's unicycle).
pub fn rollout(start: [f32; 4], actions: &[[f32; 2]], chunk: usize) -> Vec<[f32; 4]> {
    let model = DynamicsModel::default();
    let mut s = track_state(start);
    let mut out = Vec::with_capacity(actions.len() * chunk);
    for a in actions {
        let act: Action = [a[0], a[1], 0.0, 0.0];
        for _ in 0..chunk {
            s = model.step(&s, &act);
            out.push([s.x, s.y, s.heading, signed_speed(&s)]);
        }
    }
    out
}

/// Physical actions `[T_a][accel, yaw rate]` that drive from `start`
/// along `target` (`[T_a * chunk][x, y, heading, speed]`): per action step
/// the mean of the expert actions toward the next `chunk` target states,
/// the first from the state actually reached, then that action stepped
/// through the dynamics (so clipping and holding are accounted for).
pub fn actions_tracking(start: [f32; 4], target: &[[f32; 4]], chunk: usize) -> Vec<[f32; 2]> {
    let target = with_motion_from_positions(start, target);
    let model = DynamicsModel::default();
    let mut s = track_state(start);
    let steps = target.len() / chunk.max(1);
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let mut sum = [0.0f32; 2];
        let mut from = s;
        for q in 0..chunk {
            let next = track_state(target[k * chunk + q]);
            let e = model.expert_action(&from, &next);
            sum[0] += e[0];
            sum[1] += e[1];
            from = next;
        }
        let a = model.clip(&[sum[0] / chunk as f32, sum[1] / chunk as f32, 0.0, 0.0]);
        for _ in 0..chunk {
            s = model.step(&s, &a);
        }
        out.push([a[0], a[1]]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_reaching_tracked_back_into_actions_ends_at_the_goal() {
        let start = [0.0, 0.0, 0.0, 10.0];
        let bounds = DynamicsModel::default().bounds();
        for (goal, within) in [
            ([80.0, 6.0], 1.0),
            ([60.0, -3.0], 1.0),
            ([95.0, 0.0], 1.0),
            ([70.0, 15.0], 1.0),
            // Too sharp for the yaw-rate bound: nearer, not there.
            ([30.0, 20.0], 10.0),
        ] {
            let mut states = vec![rollout(start, &[[0.0, 0.0]; 40], 2)];
            GoalReaching { goals: vec![goal] }
                .apply(&[0], &mut states)
                .unwrap();
            let end = states[0][79];
            assert!((end[0] - goal[0]).hypot(end[1] - goal[1]) < 1e-3);
            let actions = actions_tracking(start, &states[0], 2);
            let driven = rollout(start, &actions, 2);
            let e = driven[79];
            let miss = (e[0] - goal[0]).hypot(e[1] - goal[1]);
            assert!(miss < within, "{goal:?}: missed by {miss} m");
            for a in &actions {
                for d in 0..2 {
                    assert!(bounds.0[d] <= a[d] && a[d] <= bounds.1[d], "{a:?}");
                }
            }
        }
    }
}
