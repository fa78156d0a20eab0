//! Keeping guided agents' boxes apart from their neighbours': after an
//! objective has moved the guided rows' states, each guided agent is held
//! back along its own moved path wherever its box would overlap another
//! agent's at the same step (it yields by slowing, keeping its path), so
//! that goal and route guidance do not drive agents into each other.
//!
//! The other agents are every present row of the same scene: unguided rows
//! at their current estimate, guided rows already processed at their kept
//! states (the first guided rows have the right of way), the rest at their
//! moved states. Pairs that already overlap at the start are left alone
//! (holding back cannot part them; pairs within the clearance margin are
//! kept apart without it), and neighbours behind do not hold an
//! agent back. An agent advances from where it was held while its box
//! stays clear, so it never passes through another; it then slows early
//! enough to stay behind every held position braking at no more than
//! [`BRAKE_MPS2`] (a car held at a standing queue starts braking where it
//! can still stop, not at the queue's tail).

use mdgsim_env::dynamics::DT;
use mdgsim_env::geometry::boxes_overlap;

use crate::sampling::guidance::Rollouts;

/// Clearance added to every box's length and width (m).
pub const MARGIN_M: f32 = 0.4;
/// Resolution of the search for a clear position along the path (m).
const STEP_M: f32 = 0.25;
/// The hardest braking a held agent is planned with (m/s^2): under the
/// simulator's 10 m/s^2 bound, so that tracking the plan with actions held
/// `chunk` steps still stops in time.
pub const BRAKE_MPS2: f32 = 6.0;
/// The hardest acceleration of a held agent catching up with its plan
/// once the way is clear (m/s^2).
pub const CATCH_UP_MPS2: f32 = 3.0;

/// Box width of a row (m): carried by the rollouts, at least 0.3.
fn width(rollouts: &Rollouts<'_>, row: usize) -> f32 {
    rollouts.widths.get(row).copied().unwrap_or(2.0).max(0.3)
}

fn length(rollouts: &Rollouts<'_>, row: usize) -> f32 {
    rollouts.lengths.get(row).copied().unwrap_or(4.5).max(0.3)
}

/// The point and heading at arc length `s` of the polyline `pts` with
/// cumulative lengths `cum` (`cum[0] = 0`), headings from the segments
/// (`fallback` where the path does not move).
fn point_at(pts: &[[f32; 2]], cum: &[f32], s: f32, fallback: f32) -> ([f32; 2], f32) {
    let k = cum.partition_point(|&c| c < s).clamp(1, pts.len() - 1);
    let (a, b) = (pts[k - 1], pts[k]);
    let seg = cum[k] - cum[k - 1];
    if seg < 1e-4 {
        return (b, fallback);
    }
    let f = ((s - cum[k - 1]) / seg).clamp(0.0, 1.0);
    let h = (b[1] - a[1]).atan2(b[0] - a[0]);
    ([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])], h)
}

/// States after every simulator step, `[T][x, y, heading, speed]`.
type Trajectory = Vec<[f32; 4]>;

/// A neighbour of a guided agent: its row, its trajectory and the guided
/// agent's box (length, width) checked against it.
type Neighbour<'a> = (usize, &'a [[f32; 4]], (f32, f32));

/// Holds each guided row (`rows[k]`, states `states[k]`, `[T][x, y,
/// heading, speed]`, after every simulator step) back along its path where
/// its box would overlap a neighbour's (see the module docs). Headings and
/// speeds are left for the caller to recompute from the positions.
///
/// A row's neighbours are its own scene's rows, so where `rows` come scene
/// after scene (as the closed-loop controller gives them) the scenes are
/// kept apart on rayon's threads, each in row order: the same result.
pub fn keep_apart(rows: &[usize], states: &mut [Vec<[f32; 4]>], rollouts: &Rollouts<'_>) {
    use rayon::prelude::*;
    let n = rollouts.rows_per_scene.max(1);
    if !rows.windows(2).all(|w| w[0] / n <= w[1] / n) {
        keep_apart_in_order(rows, states, rollouts);
        return;
    }
    // Runs of rows of one scene, with their states.
    let mut runs: Vec<(&[usize], &mut [Trajectory])> = Vec::new();
    let (mut rows_left, mut states_left) = (rows, states);
    while let Some(&first) = rows_left.first() {
        let len = rows_left
            .iter()
            .take_while(|&&r| r / n == first / n)
            .count();
        let (r, rest_r) = rows_left.split_at(len);
        let (st, rest_s) = std::mem::take(&mut states_left).split_at_mut(len);
        runs.push((r, st));
        (rows_left, states_left) = (rest_r, rest_s);
    }
    runs.into_par_iter()
        .for_each(|(r, st)| keep_apart_in_order(r, st, rollouts));
}

/// [`keep_apart`] of `rows` one after the other.
fn keep_apart_in_order(rows: &[usize], states: &mut [Vec<[f32; 4]>], rollouts: &Rollouts<'_>) {
    let n = rollouts.rows_per_scene.max(1);
    for k in 0..rows.len() {
        let row = rows[k];
        let t_len = states[k].len();
        if t_len == 0 {
            continue;
        }
        let start = rollouts.starts[row];
        let me = (
            length(rollouts, row) + MARGIN_M,
            width(rollouts, row) + MARGIN_M,
        );
        let scene = row / n;
        // Neighbours: (row, trajectory, this agent's box against it).
        let mut others: Vec<Neighbour<'_>> = Vec::new();
        // Where this agent can be: its path's bounding box.
        let (mut lo, mut hi) = ([start[0], start[1]], [start[0], start[1]]);
        for st in &states[k] {
            lo = [lo[0].min(st[0]), lo[1].min(st[1])];
            hi = [hi[0].max(st[0]), hi[1].max(st[1])];
        }
        for o in scene * n..((scene + 1) * n).min(rollouts.all.len()) {
            if o == row || rollouts.all[o].is_empty() {
                continue;
            }
            let traj: &[[f32; 4]] = match rows.iter().position(|&r| r == o) {
                Some(j) => &states[j],
                None => &rollouts.all[o],
            };
            if traj.len() < t_len {
                continue;
            }
            let os = rollouts.starts[o];
            let (ol, ow) = (length(rollouts, o), width(rollouts, o));
            // Never near the path: it cannot hold the agent back.
            let reach = 0.5 * (me.0.hypot(me.1) + ol.hypot(ow));
            let near = traj[..t_len].iter().any(|q| {
                q[0] >= lo[0] - reach
                    && q[0] <= hi[0] + reach
                    && q[1] >= lo[1] - reach
                    && q[1] <= hi[1] + reach
            });
            if !near {
                continue;
            }
            let start_box = |l: f32, w: f32| [start[0], start[1], start[2], l, w];
            let mine = (length(rollouts, row), width(rollouts, row));
            if boxes_overlap(start_box(mine.0, mine.1), [os[0], os[1], os[2], ol, ow]) {
                continue;
            }
            // Within the margin already: kept apart without it.
            let tight = boxes_overlap(start_box(me.0, me.1), [os[0], os[1], os[2], ol, ow]);
            others.push((o, traj, if tight { mine } else { me }));
        }
        if others.is_empty() {
            continue;
        }
        let mut pts = Vec::with_capacity(t_len + 1);
        pts.push([start[0], start[1]]);
        pts.extend(states[k].iter().map(|s| [s[0], s[1]]));
        let mut cum = vec![0.0f32; pts.len()];
        for i in 1..pts.len() {
            cum[i] = cum[i - 1] + (pts[i][0] - pts[i - 1][0]).hypot(pts[i][1] - pts[i - 1][1]);
        }
        // Clear of every neighbour ahead (one behind is not a reason to stop).
        let clear = |t: usize, p: [f32; 2], h: f32| {
            others.iter().all(|(o, traj, me)| {
                let q = traj[t];
                let ahead = (q[0] - p[0]) * h.cos() + (q[1] - p[1]) * h.sin() > 0.0;
                !ahead
                    || !boxes_overlap(
                        [p[0], p[1], h, me.0, me.1],
                        [q[0], q[1], q[2], length(rollouts, *o), width(rollouts, *o)],
                    )
            })
        };
        let mut held = vec![0.0f32; t_len];
        let mut s_prev = 0.0f32;
        let mut heading = start[2];
        for t in 0..t_len {
            let want = cum[t + 1].max(s_prev);
            // Advance from where it was held toward `want` while the box
            // stays clear: it may not pass through a neighbour.
            let mut s = s_prev;
            while s < want {
                let next = (s + STEP_M).min(want);
                let (p, h) = point_at(&pts, &cum, next, heading);
                if !clear(t, p, h) {
                    break;
                }
                s = next;
            }
            heading = point_at(&pts, &cum, s, heading).1;
            held[t] = s;
            s_prev = s;
        }
        if held.iter().zip(&cum[1..]).all(|(h, c)| h >= c) {
            continue; // never held
        }
        if start[3] >= 0.0 {
            held = braking_in_time(&held, start[3]);
        }
        let mut heading = start[2];
        let mut out = states[k].clone();
        for (st, &s) in out.iter_mut().zip(&held) {
            let (p, h) = point_at(&pts, &cum, s, heading);
            heading = h;
            st[0] = p[0];
            st[1] = p[1];
        }
        states[k] = out;
    }
}

/// The largest arc lengths `s[t] <= held[t]` (m along the path after each
/// step, `held` non-decreasing) that an agent moving forward at `v0` (m/s)
/// keeps to while braking at no more than [`BRAKE_MPS2`] and speeding up at
/// no more than [`CATCH_UP_MPS2`]: at each step the
/// fastest speed from which braking stays behind every later held
/// position (where even the hardest braking cannot, it brakes that hard).
fn braking_in_time(held: &[f32], v0: f32) -> Vec<f32> {
    let dv = BRAKE_MPS2 * DT;
    // Braking from `(s, v)` after step `t` stays behind `held` to the end.
    let stays_behind = |t: usize, mut s: f32, mut v: f32| {
        for &h in &held[t + 1..] {
            v = (v - dv).max(0.0);
            s += v * DT;
            if s > h + 1e-4 {
                return false;
            }
            if v == 0.0 {
                return true; // `held` does not decrease
            }
        }
        true
    };
    let mut out = Vec::with_capacity(held.len());
    let (mut s, mut v) = (0.0f32, v0.max(0.0));
    for (t, &h) in held.iter().enumerate() {
        let v_lo = (v - dv).max(0.0);
        let v_hi = ((h - s) / DT).min(v + CATCH_UP_MPS2 * DT).max(v_lo);
        let mut next = v_lo;
        if stays_behind(t, s + v_hi * DT, v_hi) {
            next = v_hi;
        } else {
            // The fastest speed that still stops in time (monotone in v).
            let (mut a, mut b) = (v_lo, v_hi);
            for _ in 0..12 {
                let m = 0.5 * (a + b);
                if stays_behind(t, s + m * DT, m) {
                    a = m;
                } else {
                    b = m;
                }
            }
            next = next.max(a);
        }
        v = next;
        s += v * DT;
        out.push(s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `mover` (starting at `start`) kept apart from one `other` agent
    /// (starting where its trajectory does), both 4.5 x 2 m boxes: the
    /// mover's held states.
    fn held(mover: &[[f32; 4]], start: [f32; 4], other: &[[f32; 4]]) -> Vec<[f32; 4]> {
        let all = vec![mover.to_vec(), other.to_vec()];
        let starts = [start, other[0]];
        let ctx = Rollouts {
            all: &all,
            starts: &starts,
            lengths: &[4.5, 4.5],
            widths: &[2.0, 2.0],
            rows_per_scene: 2,
        };
        let mut states = vec![mover.to_vec()];
        keep_apart(&[0], &mut states, &ctx);
        states.remove(0)
    }

    /// A hand-built conflict: the guided agent drives east at 10 m/s through
    /// a crossing where another agent stands for the whole horizon.
    #[test]
    fn a_guided_agent_stops_short_of_a_box_in_its_path() {
        let guided: Vec<[f32; 4]> = (1..=80).map(|k| [k as f32, 0.0, 0.0, 10.0]).collect();
        let blocker = vec![[40.0, 0.5, 1.57, 0.0]; 80];
        let states = [held(&guided, [0.0, 0.0, 0.0, 10.0], &blocker)];
        let xs: Vec<f32> = states[0].iter().map(|s| s[0]).collect();
        assert!(xs.windows(2).all(|w| w[1] >= w[0]), "never backwards");
        for s in &states[0] {
            assert!(!boxes_overlap(
                [s[0], s[1], 0.0, 4.5, 2.0],
                [40.0, 0.5, 1.57, 4.5, 2.0]
            ));
        }
        // Held just short of the blocker: its front 0.2 m margin from
        // the blocker's side (x = 40 - 1 - 2.25 - 0.2).
        let end = xs[79];
        assert!((36.3..36.8).contains(&end), "held at {end}");
        // Once the blocker has gone, the path is free again.
        let moving: Vec<[f32; 4]> = (0..80)
            .map(|k| [40.0, 0.5 + 0.5 * k as f32, 1.57, 5.0])
            .collect();
        let states = [held(&guided, [0.0, 0.0, 0.0, 10.0], &moving)];
        assert!(states[0][79][0] > 70.0, "it goes on after the crossing");
    }

    /// A car at 15 m/s whose path runs into a car standing 30 m ahead:
    /// held, it starts braking early enough never to brake harder than
    /// [`BRAKE_MPS2`], and stops short of the standing car.
    #[test]
    fn a_held_agent_brakes_in_time_not_at_the_last_moment() {
        let fast: Vec<[f32; 4]> = (1..=80).map(|k| [1.5 * k as f32, 0.0, 0.0, 15.0]).collect();
        let standing = vec![[30.0, 0.0, 0.0, 0.0]; 80];
        let states = [held(&fast, [0.0, 0.0, 0.0, 15.0], &standing)];
        let xs: Vec<f32> = std::iter::once(0.0)
            .chain(states[0].iter().map(|s| s[0]))
            .collect();
        let v: Vec<f32> = xs.windows(2).map(|w| (w[1] - w[0]) / DT).collect();
        let mut prev = 15.0f32;
        for (t, &vt) in v.iter().enumerate() {
            assert!(vt >= -1e-3, "never backwards at step {t}");
            assert!(
                prev - vt <= BRAKE_MPS2 * DT + 1e-2,
                "braked {} m/s in one step at {t}",
                prev - vt
            );
            prev = vt;
        }
        // 15 m/s needs 18.75 m at 6 m/s^2: it was braking well before the
        // queue and stands clear of it at the end.
        let first_brake = v.iter().position(|&vt| vt < 14.9).expect("it brakes");
        assert!(first_brake <= 8, "braking starts at step {first_brake}");
        let end = xs[80];
        assert!(end < 30.0 - 4.5 && end > 20.0, "stands at {end}");
        assert!(v[79].abs() < 1e-3, "at rest at the end");
    }

    #[test]
    fn agents_apart_behind_or_overlapping_from_the_start_are_left_alone() {
        let guided: Vec<[f32; 4]> = (1..=80).map(|k| [k as f32, 0.0, 0.0, 10.0]).collect();
        // Beside the path, never in it.
        let beside = vec![[40.0, 5.0, 0.0, 0.0]; 80];
        // Overlapping the guided agent at the start: holding back cannot help.
        let stuck = vec![[1.0, 0.0, 0.0, 10.0]; 80];
        // Catching up from behind: stopping would only be hit.
        let behind: Vec<[f32; 4]> = (0..80)
            .map(|k| [k as f32 * 1.02 - 6.0, 0.0, 0.0, 10.2])
            .collect();
        for other in [beside, stuck, behind] {
            let states = [held(&guided, [0.0, 0.0, 0.0, 10.0], &other)];
            assert_eq!(states[0], guided);
        }
    }
}
