//! Red-light violations (`traffic_light_features.py`), in `f32` as the
//! official code.
//!
//! Per step, an object is on the surface-street lane with the nearest
//! segment, measured (as the official code does) as
//! `|(p - a) + (b - a) clamp(t, 0, 1)|`, where a segment counts when its
//! start is a real point of the lane (the padding after a lane's last point
//! is `(0, 0)`). It violates a signal at step `t` when it is valid, its lane
//! is the signal's, the signal says stop (arrow stop or stop), and it
//! crossed the signal's stop point between `t - 1` and `t`: along the
//! signal lane's segment nearest the stop point, its projection was behind
//! the stop point's at `t - 1` and ahead at `t`, each with that step's
//! signal.

/// WOMD `LANE_STATE_ARROW_STOP` and `LANE_STATE_STOP`.
const STOP_STATES: [i32; 2] = [1, 4];

use super::scene::Signal;

/// The surface-street lanes of a scene, padded as the official tensor.
#[derive(Clone, Debug, Default)]
pub struct Lanes {
    ids: Vec<i64>,
    /// Points of each lane padded with `(0, 0)` to the longest.
    points: Vec<Vec<[f32; 2]>>,
    /// Real points per lane.
    lens: Vec<usize>,
}

fn nearest_metric(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let sp = [p[0] - a[0], p[1] - a[1]];
    let se = [b[0] - a[0], b[1] - a[1]];
    let num = sp[0] * se[0] + sp[1] * se[1];
    let den = se[0] * se[0] + se[1] * se[1];
    let t = if den == 0.0 { 0.0 } else { num / den };
    let c = t.clamp(0.0, 1.0);
    let q = [sp[0] + se[0] * c, sp[1] + se[1] * c];
    (q[0] * q[0] + q[1] * q[1]).sqrt()
}

fn projection(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let se = [b[0] - a[0], b[1] - a[1]];
    let sp = [p[0] - a[0], p[1] - a[1]];
    let den = se[0] * se[0] + se[1] * se[1];
    let num = sp[0] * se[0] + sp[1] * se[1];
    if den == 0.0 { 0.0 } else { num / den }
}

impl Lanes {
    /// Prepares `(id, polyline)` lanes (at least two points each).
    pub fn new(lanes: &[(i64, Vec<[f32; 3]>)]) -> Self {
        let longest = lanes.iter().map(|l| l.1.len()).max().unwrap_or(0);
        let mut out = Self::default();
        for (id, pts) in lanes {
            let mut p: Vec<[f32; 2]> = pts.iter().map(|q| [q[0], q[1]]).collect();
            out.lens.push(p.len());
            p.resize(longest, [0.0, 0.0]);
            out.ids.push(*id);
            out.points.push(p);
        }
        out
    }

    /// The nearest `(lane, segment)` of `p` among `lanes` (first of
    /// equals, lane-major).
    fn nearest_in(
        &self,
        p: [f32; 2],
        lanes: impl Iterator<Item = usize>,
    ) -> Option<(usize, usize)> {
        let mut best: Option<(f32, usize, usize)> = None;
        for l in lanes {
            let pts = &self.points[l];
            // Segments whose start is real: the last real point's segment
            // runs to the padding.
            let n = self.lens[l].min(pts.len() - 1);
            for k in 0..n {
                let d = nearest_metric(p, pts[k], pts[k + 1]);
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, l, k));
                }
            }
        }
        best.map(|b| (b.1, b.2))
    }

    /// The lane index of `id` (the first with it).
    fn index_of(&self, id: i64) -> Option<usize> {
        self.ids.iter().position(|&i| i == id)
    }

    /// The stop line of a signal on lane `lane` (an index) with stop
    /// point `stop`: the lane's segment nearest the stop point (its end may
    /// be the padding) and the stop point's projection along it.
    fn fence(&self, lane: usize, stop: [f32; 2]) -> Fence {
        let (_, k) = self
            .nearest_in(stop, std::iter::once(lane))
            .expect("a lane has a segment");
        let pts = &self.points[lane];
        let (a, b) = (pts[k], pts[k + 1]);
        Fence {
            lane,
            stop: false,
            a,
            b,
            stop_rel: projection(stop, a, b),
        }
    }

    /// The stop lines of every signal on a surface-street lane, per step.
    pub fn fences(&self, signals: &[Vec<Signal>]) -> Vec<Vec<(i64, Fence)>> {
        signals
            .iter()
            .map(|step| {
                step.iter()
                    .filter_map(|s| {
                        let lane = self.index_of(s.lane)?;
                        let mut f = self.fence(lane, s.stop_point);
                        f.stop = STOP_STATES.contains(&s.state);
                        Some((s.lane, f))
                    })
                    .collect()
            })
            .collect()
    }

    /// Per step `t` of `x`, `y`, `valid` (`[steps]`), whether the object
    /// ran a red light at `t`; `fences` from [`Lanes::fences`].
    pub fn violations(
        &self,
        x: &[f32],
        y: &[f32],
        valid: &[bool],
        fences: &[Vec<(i64, Fence)>],
    ) -> Vec<bool> {
        let steps = x.len().min(fences.len());
        let mut out = vec![false; x.len()];
        for t in 1..steps {
            if !valid[t] {
                continue;
            }
            let mut lane_now: Option<i64> = None;
            for (id, f) in &fences[t] {
                if !f.stop {
                    continue;
                }
                // The same lane's signal one step earlier, or a missing one
                // (stop point at the origin).
                let missing;
                let before = match fences[t - 1].iter().find(|(i, _)| i == id) {
                    Some((_, b)) => b,
                    None => {
                        missing = self.fence(f.lane, [0.0, 0.0]);
                        &missing
                    }
                };
                let crossed = projection([x[t - 1], y[t - 1]], before.a, before.b)
                    < before.stop_rel
                    && projection([x[t], y[t]], f.a, f.b) > f.stop_rel;
                if !crossed {
                    continue;
                }
                let on = *lane_now.get_or_insert_with(|| {
                    self.nearest_in([x[t], y[t]], 0..self.ids.len())
                        .map_or(i64::MIN, |(l, _)| self.ids[l])
                });
                if on == *id {
                    out[t] = true;
                    break;
                }
            }
        }
        out
    }
}

/// A signal's stop line at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fence {
    /// Index of the signal's lane.
    lane: usize,
    /// Whether the signal says stop.
    stop: bool,
    /// Start of the lane segment nearest the stop point.
    a: [f32; 2],
    /// Its end.
    b: [f32; 2],
    /// The stop point's projection along it.
    stop_rel: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stop(lane: i64, x: f32) -> Signal {
        Signal {
            lane,
            state: 4,
            stop_point: [x, 0.0],
        }
    }

    /// A car driving along lane 7 through its red light at x = 10 runs it
    /// at the step it crosses; on green, or on another lane, it does not.
    #[test]
    fn crossing_a_red_stop_point_is_a_violation() {
        let lanes = Lanes::new(&[
            (7, vec![[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]]),
            (8, vec![[0.0, 10.0, 0.0], [20.0, 10.0, 0.0]]),
        ]);
        let x: Vec<f32> = (0..6).map(|k| 4.0 * k as f32).collect();
        let y = vec![0.0; 6];
        let valid = vec![true; 6];
        let red = vec![vec![stop(7, 10.0)]; 6];
        let v = lanes.violations(&x, &y, &valid, &lanes.fences(&red));
        assert_eq!(v, [false, false, false, true, false, false]);
        let green = vec![
            vec![Signal {
                state: 6,
                ..stop(7, 10.0)
            }];
            6
        ];
        assert!(
            !lanes
                .violations(&x, &y, &valid, &lanes.fences(&green))
                .contains(&true)
        );
        let other = vec![vec![stop(8, 10.0)]; 6];
        assert!(
            !lanes
                .violations(&x, &y, &valid, &lanes.fences(&other))
                .contains(&true)
        );
    }
}
