//! Finding what an IDM agent must follow: the nearest object whose footprint
//! overlaps the corridor the agent will sweep along its route, or a stop line.
//!
//! The corridor is the route ahead, sampled every [`CORRIDOR_STEP_M`], as
//! wide as the agent. An object counts when its centre lies ahead of the
//! agent's centre along the route and any part of its box falls within the
//! corridor's width; the gap runs from the agent's front bumper to the
//! object's nearest corner along the route. Any kind of object counts:
//! controlled, log-replayed and IDM agents, and crossing traffic inside an
//! intersection (whose speed along the route is near zero, so the agent
//! yields).

use crate::geometry::{Path, box_corners, ceil_f32, ceil_i64, floor_i64, norm, round_index};

/// Smallest spacing of corridor samples (m); long corridors use about 30 samples.
pub const CORRIDOR_STEP_M: f32 = 2.0;
/// Extra half-width around the agent's own width (m).
pub const CORRIDOR_MARGIN_M: f32 = 0.2;
/// How far (m) a straight corridor's samples may stray from the line of its
/// first sample in the tests that use that line instead of the nearest
/// sample: the 1e-3 m its straightness allows, its direction's 1e-5 over
/// the few tens of metres tested, and rounding, with room to spare.
const STRAIGHT_SLACK_M: f32 = 0.01;

/// What an obstacle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObstacleKind {
    /// Another agent (track index).
    Agent(usize),
    /// A red or yellow signal's stop point.
    Signal,
    /// A stop sign the agent has not yet stopped at, or where it waits its turn.
    StopSign,
    /// A crosswalk with a pedestrian on or entering it.
    Crosswalk,
    /// The end of the route.
    RouteEnd,
}

/// The nearest thing ahead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Bumper-to-bumper gap along the route (m).
    pub gap: f32,
    /// The obstacle's speed along the route (m/s, >= 0).
    pub speed: f32,
    /// What it is.
    pub kind: ObstacleKind,
}

/// One corridor sample: arc length and a frame on the path.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    s: f32,
    x: f32,
    y: f32,
    cos: f32,
    sin: f32,
}

/// The route ahead of an agent, sampled at arc lengths that are whole
/// multiples of the spacing, so that consecutive steps share their samples:
/// a step drops the samples left behind and adds the few new ones ahead.
#[derive(Clone, Debug, Default)]
pub struct Corridor {
    samples: Vec<Sample>,
    /// Sample `k` lies at arc length `(first + k) * step`.
    first: i64,
    /// Which path the samples belong to: length and number of points.
    path_key: Option<(f32, usize)>,
    half_width: f32,
    /// Arc length of the agent's centre.
    s_center: f32,
    /// Arc length of the agent's front bumper.
    s_front: f32,
    /// Bounding disc of the samples: centre and radius.
    bound: (f32, f32, f32),
    /// Spacing of the samples (m).
    step: f32,
    /// Bounding box of the samples.
    bbox: [f32; 4],
    /// Whether the samples lie on one straight line, in one direction.
    straight: bool,
    /// Path segment of the last sample taken.
    seg_hint: usize,
}

impl Corridor {
    /// Samples `path` from the last sample point at or behind `s_center` to
    /// `length` metres ahead of it, for an agent of the given `agent_length`
    /// and `width`. Keeps the samples of the previous call on the same path
    /// that still lie in range.
    pub fn rebuild(
        &mut self,
        path: &Path,
        s_center: f32,
        agent_length: f32,
        width: f32,
        length: f32,
    ) {
        self.half_width = 0.5 * width + CORRIDOR_MARGIN_M;
        self.s_center = s_center;
        self.s_front = s_center + 0.5 * agent_length;
        // About 30 samples, never closer than CORRIDOR_STEP_M, spacing in
        // whole metres (so that it rarely changes).
        let step = ceil_f32((length / 30.0).max(CORRIDOR_STEP_M));
        let first = floor_i64(s_center / step);
        let last = ceil_i64((s_center + length) / step);
        let key = Some((path.length(), path.points().len()));
        let kept_from = self.first;
        // Whether the samples kept are the last call's from its first one
        // on: then its bounding box and straightness carry over, and only
        // the samples added ahead are folded in (in the same order as a
        // fold over all of them, so with the same result).
        let mut carried = !self.samples.is_empty();
        if self.path_key != key || self.step != step || first < kept_from {
            self.samples.clear();
            carried = false;
        }
        // Drop what is behind, and what is beyond the new end.
        let behind = ((first - kept_from).max(0) as usize).min(self.samples.len());
        self.samples.drain(..behind);
        carried &= behind == 0;
        if self.samples.is_empty() {
            self.first = first;
        } else {
            self.first = kept_from + behind as i64;
        }
        let wanted = (last - self.first + 1).max(1) as usize;
        carried &= wanted >= self.samples.len();
        self.samples.truncate(wanted);
        let added_from = self.samples.len();
        for k in self.samples.len()..wanted {
            let s0 = (self.first + k as i64) as f32 * step;
            let samples = &mut self.samples;
            path.sample(s0, step, 1, &mut self.seg_hint, |s, x, y, cos, sin| {
                samples.push(Sample { s, x, y, cos, sin });
            });
        }
        self.path_key = key;
        self.step = step;
        let from = if carried { added_from } else { 0 };
        let [mut x0, mut y0, mut x1, mut y1] = if carried {
            self.bbox
        } else {
            [f32::MAX, f32::MAX, f32::MIN, f32::MIN]
        };
        // One pass folds the box and tests straightness against the first
        // sample (without stopping early: the same answer as stopping at the
        // first bent sample, in a loop without branches).
        let o = self.samples[0];
        let mut straight = !carried || self.straight;
        // The box by comparisons rather than `f32::min` / `max`: both pass
        // over NaN and agree on every value but the sign of a zero bound
        // (either may keep -0 or +0), which nothing downstream can tell: the
        // box is only offset by margins, and the disc's centre and radius
        // come from sums and differences of the bounds that are +-0 alike.
        for p in &self.samples[from..] {
            x0 = if p.x < x0 { p.x } else { x0 };
            y0 = if p.y < y0 { p.y } else { y0 };
            x1 = if p.x > x1 { p.x } else { x1 };
            y1 = if p.y > y1 { p.y } else { y1 };
            straight &= ((p.cos - o.cos).abs() < 1e-5)
                & ((p.sin - o.sin).abs() < 1e-5)
                & (((p.y - o.y) * o.cos - (p.x - o.x) * o.sin).abs() < 1e-3);
        }
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        self.bound = (cx, cy, 0.5 * norm(x1 - x0, y1 - y0) + self.half_width);
        self.bbox = [x0, y0, x1, y1];
        self.straight = straight;
    }

    /// Axis-aligned box `[x0, y0, x1, y1]` holding the corridor's sample points (m).
    pub fn bounding_box(&self) -> [f32; 4] {
        self.bbox
    }

    /// Half width of the corridor (m).
    pub fn half_width(&self) -> f32 {
        self.half_width
    }

    /// Spacing of its samples (m).
    pub fn step(&self) -> f32 {
        self.step
    }

    /// Centre and radius (m) of a disc holding the corridor.
    pub fn bounding_disc(&self) -> (f32, f32, f32) {
        self.bound
    }

    /// Whether an object centred at `(x, y)` whose half diagonal is at
    /// most `radius` (m) can lie in the corridor ahead: `false` only where
    /// [`Corridor::gap_to`] is `None` for every such object, tested
    /// without its box.
    pub fn may_hold(&self, x: f32, y: f32, radius: f32) -> bool {
        let reach = self.half_width + radius;
        let (bx, by, br) = self.bound;
        norm(x - bx, y - by) <= br + reach && !self.straight_rules_out(x, y, reach)
    }

    /// On a straight corridor, whether a centre at `(x, y)` lies beside
    /// the corridor by more than `reach` or behind the agent's centre, by
    /// the line of the first sample (with [`STRAIGHT_SLACK_M`] to spare):
    /// then the nearest sample's own tests in [`Corridor::gap_to`] rule it
    /// out too.
    fn straight_rules_out(&self, x: f32, y: f32, reach: f32) -> bool {
        if !self.straight {
            return false;
        }
        let o = &self.samples[0];
        let (dx, dy) = (x - o.x, y - o.y);
        let lateral = -dx * o.sin + dy * o.cos;
        let along = dx * o.cos + dy * o.sin;
        lateral.abs() > reach + STRAIGHT_SLACK_M || o.s + along < self.s_center - STRAIGHT_SLACK_M
    }

    /// A lower bound (m) of [`Corridor::gap_to`]'s gap for any object
    /// centred at `(x, y)` whose half diagonal is at most `radius`: on a
    /// straight corridor, the centre's arc length by the line of the first
    /// sample less `radius`, less a slack for the corridor's allowed stray
    /// and the rounding of coordinates of this magnitude;
    /// `f32::NEG_INFINITY` on a bent one.
    pub fn gap_lower_bound(&self, x: f32, y: f32, radius: f32) -> f32 {
        if !self.straight {
            return f32::NEG_INFINITY;
        }
        let o = &self.samples[0];
        let along = (x - o.x) * o.cos + (y - o.y) * o.sin;
        let slack =
            STRAIGHT_SLACK_M + 1e-4 * along.abs() + 1e-6 * (o.x.abs() + o.y.abs() + o.s.abs());
        o.s + along - radius - self.s_front - slack
    }

    /// The gap to an object box `(x, y, heading, length, width)` moving at
    /// `(vx, vy)`, when it lies in the corridor ahead: `(gap, speed along route)`.
    pub fn gap_to(&self, b: [f32; 5], vx: f32, vy: f32) -> Option<(f32, f32)> {
        let reach = self.half_width + 0.5 * norm(b[3], b[4]);
        let (bx, by, br) = self.bound;
        if norm(b[0] - bx, b[1] - by) > br + reach {
            return None;
        }
        if self.straight_rules_out(b[0], b[1], reach) {
            return None;
        }
        let d2 = |k: usize| {
            let smp = &self.samples[k];
            (b[0] - smp.x) * (b[0] - smp.x) + (b[1] - smp.y) * (b[1] - smp.y)
        };
        let n = self.samples.len();
        let k = if self.straight {
            // Evenly spaced on a line: the nearest sample is the one whose
            // arc length is nearest the object's.
            let o = &self.samples[0];
            let along = (b[0] - o.x) * o.cos + (b[1] - o.y) * o.sin;
            round_index(along / self.step).min(n - 1)
        } else {
            // Coarse scan every 4th sample, then refine around the best.
            let mut best = (f32::INFINITY, 0usize);
            for k in (0..n).step_by(4).chain(std::iter::once(n - 1)) {
                let d = d2(k);
                if d < best.0 {
                    best = (d, k);
                }
            }
            let (lo, hi) = (best.1.saturating_sub(4), (best.1 + 4).min(n - 1));
            for k in lo..=hi {
                let d = d2(k);
                if d < best.0 {
                    best = (d, k);
                }
            }
            best.1
        };
        if d2(k).sqrt() > reach + self.step {
            return None;
        }
        let smp = self.samples[k];
        let (dx, dy) = (b[0] - smp.x, b[1] - smp.y);
        let along_c = dx * smp.cos + dy * smp.sin;
        if smp.s + along_c <= self.s_center {
            return None;
        }
        // Wholly beside the corridor: no corner can reach into it.
        if (-dx * smp.sin + dy * smp.cos).abs() > reach {
            return None;
        }
        let (mut lat_min, mut lat_max, mut along_min) = (f32::MAX, f32::MIN, f32::MAX);
        for c in box_corners(b[0], b[1], b[2], b[3], b[4]) {
            let (dx, dy) = (c[0] - smp.x, c[1] - smp.y);
            let along = dx * smp.cos + dy * smp.sin;
            let lat = -dx * smp.sin + dy * smp.cos;
            lat_min = lat_min.min(lat);
            lat_max = lat_max.max(lat);
            along_min = along_min.min(along);
        }
        if lat_min > self.half_width || lat_max < -self.half_width {
            return None;
        }
        let gap = smp.s + along_min - self.s_front;
        let speed = (vx * smp.cos + vy * smp.sin).max(0.0);
        Some((gap, speed))
    }

    /// Gap from the front bumper to a stop line at route arc length `s_line`.
    pub fn gap_to_line(&self, s_line: f32) -> f32 {
        s_line - self.s_front
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corridor's shortcuts against its exact test, for objects all
    /// around it: `may_hold` is false only where `gap_to` finds nothing,
    /// and `gap_lower_bound` never exceeds a gap `gap_to` finds. Straight
    /// paths (along an axis and slanted, with several points, at the origin
    /// and 900 km from it) and a bent one; corridors of many lengths and
    /// starts, so that samples are both carried and rebuilt.
    #[test]
    fn shortcuts_never_contradict_the_exact_gap() {
        let mut s = 0x51ed_270bu32;
        let mut unit = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        let straight = |x0: f32, y0: f32, angle: f32| {
            let (sn, cs) = angle.sin_cos();
            Path::new((0..200).map(|k| [x0 + 2.0 * k as f32 * cs, y0 + 2.0 * k as f32 * sn]))
                .unwrap()
        };
        let bent = Path::new((0..200).map(|k| {
            let a = k as f32 * 0.01;
            [300.0 * a.sin(), 300.0 * (1.0 - a.cos())]
        }))
        .unwrap();
        let paths = [
            straight(0.0, 0.0, 0.0),
            straight(-40.0, 12.0, 0.7),
            straight(9.0e5, -3.0e5, -2.1),
            bent,
        ];
        let (mut found, mut bounded) = (0, 0);
        for (p, path) in paths.iter().enumerate() {
            let mut c = Corridor::default();
            let mut s_center = 5.0;
            for _ in 0..300 {
                s_center += 3.0 * unit();
                let length = 30.0 + 90.0 * unit();
                c.rebuild(path, s_center, 4.5, 1.9, length);
                let at = path.at(s_center, true);
                let (sn, cs) = at.heading.sin_cos();
                for _ in 0..40 {
                    let (lon, lat) = (-10.0 + 140.0 * unit(), (unit() - 0.5) * 14.0);
                    let b = [
                        at.x + lon * cs - lat * sn,
                        at.y + lon * sn + lat * cs,
                        at.heading + (unit() - 0.5) * 1.5,
                        1.0 + 9.0 * unit(),
                        0.5 + 2.5 * unit(),
                    ];
                    let radius = 0.5 * norm(b[3], b[4]);
                    let r = radius + 2.0 * unit();
                    let gap = c.gap_to(b, 1.0, 0.0);
                    if !c.may_hold(b[0], b[1], r) {
                        assert!(gap.is_none(), "path {p}: may_hold ruled out {b:?}");
                    }
                    if let Some((g, _)) = gap {
                        found += 1;
                        let lb = c.gap_lower_bound(b[0], b[1], r);
                        bounded += lb.is_finite() as usize;
                        assert!(lb <= g, "path {p}: bound {lb} above gap {g} for {b:?}");
                    }
                }
            }
        }
        assert!(
            found > 1000 && bounded * 2 > found,
            "{found} gaps, {bounded} bounded"
        );
    }
}
