//! Guidance imposition (the paper's controllable generation): at each
//! denoising step the target agents' clean estimate `x_hat` is replaced by
//! `J(x_hat)` and re-noised at `max(m_(l-1), g)`, a fixed low noise level
//! `g` (signal fraction `alpha`), while the other agents follow the
//! schedule; no gradient passes through the denoiser. The guided rows'
//! output is `J` of the last clean estimate (see [`crate::Mdg::sample_with`]).
//!
//! `J` works on states: the target rows' actions are rolled out with the
//! simulator's model of the config's actions ([`DynamicsModel`]), an [`Objective`] moves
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

/// Every agent row's current estimate, rolled out: what an objective may
/// read of the agents it does not move.
#[derive(Clone, Copy, Debug)]
pub struct Rollouts<'a> {
    /// `[B * N][T][x, y, heading, speed]`; padding rows are empty.
    pub all: &'a [Vec<[f32; 4]>],
    /// Every row's current state `[B * N][x, y, heading, speed]`.
    pub starts: &'a [[f32; 4]],
    /// Every row's box length `[B * N]` (m).
    pub lengths: &'a [f32],
    /// Every row's box width `[B * N]` (m).
    pub widths: &'a [f32],
    /// Agent rows per scene `N` (row `r` is in scene `r / N`).
    pub rows_per_scene: usize,
}

/// What guidance does to the target agents' futures.
pub trait Objective {
    /// Moves `states`, `[targets][T][x, y, heading, speed]` (scenario
    /// frame, m, rad, m/s; after every 0.1 s simulator step), in place:
    /// target `k` is the guided agent row `rows[k]`. Only x and y are read
    /// back (headings and speeds follow from the positions). `rollouts`
    /// holds every row's estimate before the move.
    fn apply(
        &mut self,
        rows: &[usize],
        states: &mut [Vec<[f32; 4]>],
        rollouts: &Rollouts<'_>,
    ) -> Result<()>;
}

/// An objective's `what` (goals, routes) must number one per target.
fn one_per_target(what: &str, have: usize, rows: &[usize]) -> Result<()> {
    if have == rows.len() {
        return Ok(());
    }
    Err(Error::Shape {
        what: what.into(),
        expected: format!("{} (one per target)", rows.len()),
        got: have.to_string(),
    })
}

/// Reach a goal position at the end of the horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalReaching {
    /// One goal per target, `[targets][x, y]` (scenario frame, m).
    pub goals: Vec<[f32; 2]>,
}

impl Objective for GoalReaching {
    fn apply(
        &mut self,
        rows: &[usize],
        states: &mut [Vec<[f32; 4]>],
        _rollouts: &Rollouts<'_>,
    ) -> Result<()> {
        one_per_target("goals", self.goals.len(), rows)?;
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

/// Keep to a route, and behind whoever is ahead on it: each target's
/// positions are moved onto its route's centreline at the arc length they
/// project to (past the route's end, onto the straight continuation of its
/// last segment), the lateral offset it starts with fading out over
/// `settle_steps` steps; a target whose route is shorter than
/// [`WAITING_ROUTE_M`] stays where it is. At every step the arc length is capped
/// [`FOLLOW_GAP_M`] behind any other agent of the scene whose estimate is
/// on the route then (within [`ON_ROUTE_M`] of the centreline, ahead of
/// the target, heading along it within [`LEADER_HEADING_RAD`]), and never
/// falls: a follower slows for its predicted leader.
#[derive(Clone, Debug)]
pub struct RouteKeeping<'a> {
    /// Per target, its route and a segment index near its start (a hint).
    pub routes: Vec<(&'a Path, usize)>,
    /// Steps over which the starting lateral offset fades to 0.
    pub settle_steps: usize,
}

/// A route shorter than this (m) is that of a vehicle its log keeps in
/// place (a map-matched route ends where the log stops): guidance holds it.
pub const WAITING_ROUTE_M: f32 = 2.0;

/// Centre-to-centre distance a follower keeps behind a leader on its route (m).
pub const FOLLOW_GAP_M: f32 = 7.0;
/// Distance from a route's centreline within which another agent is on it (m).
pub const ON_ROUTE_M: f32 = 1.5;
/// Largest angle between another agent's heading and the route's for it to
/// lead on the route (rad): crossing traffic does not hold a target back.
pub const LEADER_HEADING_RAD: f32 = 1.0;

/// A point of `path` at arc length `s`, continued straight past its end.
fn along(path: &Path, s: f32) -> ([f32; 2], f32) {
    let len = path.length();
    if s <= len {
        let p = path.at(s.max(0.0), false);
        return ([p.x, p.y], p.heading);
    }
    let end = path.at(len, false);
    let (sin, cos) = end.heading.sin_cos();
    (
        [end.x + (s - len) * cos, end.y + (s - len) * sin],
        end.heading,
    )
}

/// Arc length and lateral offset of `(x, y)` on `path` near segment `seg`,
/// continued straight past its end; the segment it fell on.
fn locate(path: &Path, x: f32, y: f32, seg: usize) -> (f32, f32, usize) {
    let pr = path.project(x, y, Some((seg.saturating_sub(4), seg + 40)));
    let len = path.length();
    if pr.s < len - 1e-3 {
        return (pr.s, pr.lateral, pr.segment);
    }
    let end = path.at(len, false);
    let (sin, cos) = end.heading.sin_cos();
    let (dx, dy) = (x - end.x, y - end.y);
    let ahead = dx * cos + dy * sin;
    (len + ahead.max(0.0), -dx * sin + dy * cos, pr.segment)
}

impl Objective for RouteKeeping<'_> {
    fn apply(
        &mut self,
        rows: &[usize],
        states: &mut [Vec<[f32; 4]>],
        rollouts: &Rollouts<'_>,
    ) -> Result<()> {
        use rayon::prelude::*;
        one_per_target("routes", self.routes.len(), rows)?;
        let n = rollouts.rows_per_scene.max(1);
        // Each target reads only the unguided rollouts: targets in parallel.
        let targets = states.par_iter_mut().zip(&self.routes).zip(rows);
        targets.for_each(|((traj, &(path, hint)), &row)| {
            if path.length() < WAITING_ROUTE_M {
                // The log keeps it where it is: so does guidance.
                let [x, y, ..] = rollouts.starts[row];
                for st in traj.iter_mut() {
                    (st[0], st[1]) = (x, y);
                }
                return;
            }
            let mut seg = hint.min(path.points().len() - 2);
            let mut lat0 = None;
            let mut last_s: Option<f32> = None;
            let scene = row / n;
            for (k, st) in traj.iter_mut().enumerate() {
                let (s_k, lat, sg) = locate(path, st[0], st[1], seg);
                seg = sg;
                let lat0 = *lat0.get_or_insert(lat);
                // Behind whoever is on the route ahead at this step.
                let mut cap = f32::INFINITY;
                // Where the target is held so far: leaders are looked for near it.
                let (here, _) = along(path, last_s.unwrap_or(s_k));
                for (o, other) in rollouts.all.iter().enumerate() {
                    if o == row || o / n != scene {
                        continue;
                    }
                    let Some(q) = other.get(k) else { continue };
                    if (q[0] - here[0]).hypot(q[1] - here[1]) > 3.0 * FOLLOW_GAP_M + 20.0 {
                        continue;
                    }
                    let (s_o, lat_o, _) = locate(path, q[0], q[1], seg);
                    let aligned = mdgsim_env::geometry::wrap_angle(q[2] - along(path, s_o).1).abs()
                        < LEADER_HEADING_RAD;
                    if aligned && lat_o.abs() <= ON_ROUTE_M && s_o > last_s.unwrap_or(s_k) {
                        cap = cap.min(s_o - FOLLOW_GAP_M);
                    }
                }
                let mut s_new = s_k.min(cap);
                if let Some(prev) = last_s {
                    s_new = s_new.max(prev);
                }
                last_s = Some(s_new);
                let fade = 1.0 - ((k + 1) as f32 / self.settle_steps.max(1) as f32).min(1.0);
                let (foot, heading) = along(path, s_new);
                let (sin, cos) = heading.sin_cos();
                let lateral = lat0 * fade;
                st[0] = foot[0] - lateral * sin;
                st[1] = foot[1] + lateral * cos;
            }
        });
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
    /// After the objective, hold the guided rows back along their paths
    /// where their boxes would overlap a neighbour's
    /// ([`crate::sampling::separation`]).
    pub keep_apart: bool,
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

fn track_state(s: [f32; 4], length: f32) -> TrackState {
    let (sin, cos) = s[2].sin_cos();
    TrackState {
        x: s[0],
        y: s[1],
        heading: s[2],
        vx: s[3] * cos,
        vy: s[3] * sin,
        length,
        width: 2.0,
        valid: true,
        ..Default::default()
    }
}

/// Rolls physical actions `[T_a][accel, yaw rate or curvature]`, each
/// held `chunk` steps, out from `start` `[x, y, heading, speed]` of an agent
/// `length` metres long: the states after every step, `[T_a * chunk][x, y,
/// heading, speed]`, under the simulator's `model`.
pub fn rollout(
    model: &DynamicsModel,
    start: [f32; 4],
    length: f32,
    actions: &[[f32; 2]],
    chunk: usize,
) -> Vec<[f32; 4]> {
    let mut s = track_state(start, length);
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

/// Physical actions `[T_a][accel, yaw rate or curvature]` of `model` that
/// drive an agent `length` metres long from `start`
/// along `target` (`[T_a * chunk][x, y, heading, speed]`): per action step
/// the mean of the expert actions toward the next `chunk` target states,
/// the first from the state actually reached, then that action stepped
/// through the dynamics (so clipping and holding are accounted for).
pub fn actions_tracking(
    model: &DynamicsModel,
    start: [f32; 4],
    length: f32,
    target: &[[f32; 4]],
    chunk: usize,
) -> Vec<[f32; 2]> {
    let target = with_motion_from_positions(start, target);
    let mut s = track_state(start, length);
    let steps = target.len() / chunk.max(1);
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let mut sum = [0.0f32; 2];
        let mut from = s;
        for q in 0..chunk {
            let next = track_state(target[k * chunk + q], length);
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
        let u = DynamicsModel::default();
        let bounds = u.bounds();
        for (goal, within) in [
            ([80.0, 6.0], 1.0),
            ([60.0, -3.0], 1.0),
            ([95.0, 0.0], 1.0),
            ([70.0, 15.0], 1.0),
            // Too sharp for the yaw-rate bound: nearer, not there.
            ([30.0, 20.0], 10.0),
        ] {
            let mut states = vec![rollout(&u, start, 4.5, &[[0.0, 0.0]; 40], 2)];
            let all = states.clone();
            let ctx = Rollouts {
                all: &all,
                starts: &[start],
                lengths: &[4.5],
                widths: &[2.0],
                rows_per_scene: 1,
            };
            GoalReaching { goals: vec![goal] }
                .apply(&[0], &mut states, &ctx)
                .unwrap();
            let end = states[0][79];
            assert!((end[0] - goal[0]).hypot(end[1] - goal[1]) < 1e-3);
            let actions = actions_tracking(&u, start, 4.5, &states[0], 2);
            let driven = rollout(&u, start, 4.5, &actions, 2);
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

    #[test]
    fn route_keeping_snaps_to_the_route_and_stops_behind_a_leader() {
        let path = Path::new([[0.0, 0.0], [200.0, 0.0]]).unwrap();
        // The target drives at 10 m/s 1.2 m left of the centreline.
        let start = [0.0, 1.2, 0.0, 10.0];
        let u = DynamicsModel::default();
        let target = rollout(&u, start, 4.5, &[[0.0, 0.0]; 40], 2);
        let leader = vec![[30.0, 0.2, 0.0, 0.0]; 80];
        let crossing = vec![[15.0, 0.0, 1.57, 5.0]; 80];
        for (other, stops) in [(leader, true), (crossing, false)] {
            let all = vec![target.clone(), other];
            let starts = [start, [30.0, 0.2, 0.0, 0.0]];
            let ctx = Rollouts {
                all: &all,
                starts: &starts,
                lengths: &[4.5, 4.5],
                widths: &[2.0, 2.0],
                rows_per_scene: 2,
            };
            let mut states = vec![target.clone()];
            let mut keep = RouteKeeping {
                routes: vec![(&path, 0)],
                settle_steps: 20,
            };
            keep.apply(&[0], &mut states, &ctx).unwrap();
            let xs: Vec<f32> = states[0].iter().map(|s| s[0]).collect();
            assert!(xs.windows(2).all(|w| w[1] >= w[0]), "never backwards");
            assert!(
                states[0][19..].iter().all(|s| s[1].abs() < 1e-4),
                "on the centreline after 2 s"
            );
            let end = xs[79];
            if stops {
                assert!(
                    (end - (30.0 - FOLLOW_GAP_M)).abs() < 1e-3,
                    "held behind the leader: {end}"
                );
            } else {
                assert!(
                    (end - 80.0).abs() < 1e-2,
                    "crossing traffic does not hold it: {end}"
                );
            }
        }
    }
}
