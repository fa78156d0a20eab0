//! A polyline parameterised by arc length, for routes and lane centrelines.

use super::angle::wrap_angle;

/// A point on a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// Direction of travel (rad).
    pub heading: f32,
}

/// Where a point projects onto a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Arc length of the foot point (m), clamped to `[0, length]`.
    pub s: f32,
    /// Signed lateral offset (m), positive to the left of the direction of travel.
    pub lateral: f32,
    /// Index of the segment the foot point lies on.
    pub segment: usize,
}

/// A polyline with cumulative arc lengths. Consecutive duplicate points are
/// dropped at construction; a path has at least one point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Path {
    xy: Vec<[f32; 2]>,
    /// Arc length at each point, `[num_points]`, starting at 0.
    s: Vec<f32>,
    /// Unit direction of each segment, `[num_points - 1][cos, sin]`.
    dir: Vec<[f32; 2]>,
    /// Heading of each segment (rad), `[num_points - 1]`.
    heading: Vec<f32>,
    /// Total length (m), the last arc length.
    length: f32,
}

impl Path {
    /// Builds a path from points (m); `None` when `points` is empty.
    pub fn new(points: impl IntoIterator<Item = [f32; 2]>) -> Option<Self> {
        let mut xy: Vec<[f32; 2]> = Vec::new();
        for p in points {
            if xy
                .last()
                .is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-3)
            {
                xy.push(p);
            }
        }
        if xy.is_empty() {
            return None;
        }
        let mut s = Vec::with_capacity(xy.len());
        let mut dir = Vec::with_capacity(xy.len());
        let mut heading = Vec::with_capacity(xy.len());
        let mut acc = 0.0f32;
        s.push(0.0);
        for w in xy.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len = dx.hypot(dy);
            acc += len;
            s.push(acc);
            dir.push([dx / len, dy / len]);
            heading.push(dy.atan2(dx));
        }
        Some(Self {
            xy,
            length: acc,
            s,
            dir,
            heading,
        })
    }

    /// Total length (m).
    pub fn length(&self) -> f32 {
        self.length
    }

    /// The points, `[num_points][x, y]`.
    pub fn points(&self) -> &[[f32; 2]] {
        &self.xy
    }

    /// Arc length at each point, `[num_points]`.
    pub fn arc_lengths(&self) -> &[f32] {
        &self.s
    }

    fn segment_heading(&self, i: usize) -> f32 {
        if self.heading.is_empty() {
            return 0.0;
        }
        self.heading[i.min(self.heading.len() - 1)]
    }

    /// Unit direction `[cos, sin]` of segment `i` (clamped to the last).
    pub fn segment_direction(&self, i: usize) -> [f32; 2] {
        if self.dir.is_empty() {
            return [1.0, 0.0];
        }
        self.dir[i.min(self.dir.len() - 1)]
    }

    /// Samples the path every `step` metres from arc length `from`, `n`
    /// samples, extrapolating straight past the end: calls
    /// `f(s, x, y, cos, sin)` with the direction of the segment sampled.
    /// Walks the segments once (no search per sample), starting from the
    /// segment `hint` (see [`Path::segment_near`]), which is left at the
    /// last sample's segment.
    pub fn sample(
        &self,
        from: f32,
        step: f32,
        n: usize,
        hint: &mut usize,
        mut f: impl FnMut(f32, f32, f32, f32, f32),
    ) {
        if self.dir.is_empty() {
            let p = self.xy[0];
            for k in 0..n {
                f(from + k as f32 * step, p[0], p[1], 1.0, 0.0);
            }
            return;
        }
        let last = self.dir.len() - 1;
        let mut i = self.segment_near(from, *hint);
        for k in 0..n {
            let s = from + k as f32 * step;
            while i < last && self.s[i + 1] < s {
                i += 1;
            }
            let [c, sn] = self.dir[i];
            let t = s - self.s[i];
            let a = self.xy[i];
            f(s, a[0] + t * c, a[1] + t * sn, c, sn);
        }
        *hint = i;
    }

    /// The point at arc length `s`, clamped to the path; past either end the
    /// path is extended straight along its end segment when `extrapolate`.
    pub fn at(&self, s: f32, extrapolate: bool) -> PathPoint {
        self.at_segment(s, self.segment_at(s), extrapolate)
    }

    /// [`Path::at`], searching for the segment from `hint` (a segment index
    /// near `s`, such as the last answer for a nearby arc length), which is
    /// updated to the segment of `s`: a step along the path touches a few
    /// points instead of a binary search over all of them.
    pub fn at_near(&self, s: f32, hint: &mut usize, extrapolate: bool) -> PathPoint {
        *hint = self.segment_near(s, *hint);
        self.at_segment(s, *hint, extrapolate)
    }

    /// [`Path::at_near`]'s position alone, without the heading's blend:
    /// the same `x` and `y` for the same `extrapolate`.
    pub fn position_near(&self, s: f32, hint: &mut usize, extrapolate: bool) -> [f32; 2] {
        *hint = self.segment_near(s, *hint);
        let i = *hint;
        if self.xy.len() == 1 {
            return self.xy[0];
        }
        let (a, b) = (self.xy[i], self.xy[i + 1]);
        let seg = self.s[i + 1] - self.s[i];
        let mut t = (s - self.s[i]) / seg;
        if !extrapolate {
            t = t.clamp(0.0, 1.0);
        }
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The point at `s` on segment `i`, which must be [`Path::segment_at`]`(s)`.
    fn at_segment(&self, s: f32, i: usize, extrapolate: bool) -> PathPoint {
        let n = self.xy.len();
        if n == 1 {
            return PathPoint {
                x: self.xy[0][0],
                y: self.xy[0][1],
                heading: 0.0,
            };
        }
        let (a, b) = (self.xy[i], self.xy[i + 1]);
        let seg = self.s[i + 1] - self.s[i];
        let mut t = (s - self.s[i]) / seg;
        if !extrapolate {
            t = t.clamp(0.0, 1.0);
        }
        PathPoint {
            x: a[0] + t * (b[0] - a[0]),
            y: a[1] + t * (b[1] - a[1]),
            heading: self.heading_on(s, i),
        }
    }

    /// Heading (rad) at arc length `s`, blended across vertices over 1 m so
    /// that followers turn smoothly.
    pub fn heading_at(&self, s: f32) -> f32 {
        self.heading_on(s, self.segment_at(s))
    }

    /// [`Path::heading_at`] on segment `i`, which must hold `s` (at a
    /// vertex, either of the segments meeting there gives the same blend).
    pub fn heading_on(&self, s: f32, i: usize) -> f32 {
        let n = self.xy.len();
        if n < 2 {
            return 0.0;
        }
        let h = self.segment_heading(i);
        const BLEND: f32 = 0.5;
        let to_end = self.s[i + 1] - s;
        let from_start = s - self.s[i];
        if to_end < BLEND && i + 2 < n {
            let next = self.segment_heading(i + 1);
            let w = 0.5 * (1.0 - to_end / BLEND);
            return wrap_angle(h + w * wrap_angle(next - h));
        }
        if from_start < BLEND && i > 0 {
            let prev = self.segment_heading(i - 1);
            let w = 0.5 * (1.0 - from_start / BLEND);
            return wrap_angle(h + w * wrap_angle(prev - h));
        }
        h
    }

    /// Projects `(x, y)` onto the segments `first..last` (point indices,
    /// clamped); the whole path when `range` is `None`.
    pub fn project(&self, x: f32, y: f32, range: Option<(usize, usize)>) -> Projection {
        let n = self.xy.len();
        if n == 1 {
            let p = self.xy[0];
            return Projection {
                s: 0.0,
                lateral: (x - p[0]).hypot(y - p[1]),
                segment: 0,
            };
        }
        let (lo, hi) = range.map_or((0, n - 2), |(a, b)| (a.min(n - 2), b.min(n - 2)));
        let mut best = (f32::INFINITY, 0.0f32, 0.0f32, lo);
        for i in lo..=hi {
            let (a, b) = (self.xy[i], self.xy[i + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0);
            let (fx, fy) = (a[0] + t * dx, a[1] + t * dy);
            let d2 = (x - fx).powi(2) + (y - fy).powi(2);
            if d2 < best.0 {
                let cross = dx * (y - a[1]) - dy * (x - a[0]);
                best = (
                    d2,
                    self.s[i] + t * len2.sqrt(),
                    d2.sqrt().copysign(cross),
                    i,
                );
            }
        }
        Projection {
            s: best.1,
            lateral: best.2,
            segment: best.3,
        }
    }

    /// [`Path::segment_at`] found by walking from segment `hint` (any
    /// index; the nearer `s`, the fewer points read).
    pub fn segment_near(&self, s: f32, hint: usize) -> usize {
        let n = self.xy.len();
        if n < 2 {
            return 0;
        }
        let mut i = hint.min(n - 2);
        while i < n - 2 && s >= self.s[i + 1] {
            i += 1;
        }
        while i > 0 && s < self.s[i] {
            i -= 1;
        }
        i
    }

    /// Index of the segment containing arc length `s`.
    pub fn segment_at(&self, s: f32) -> usize {
        let n = self.xy.len();
        if n < 2 {
            return 0;
        }
        match self.s.binary_search_by(|v| v.total_cmp(&s)) {
            Ok(i) => i.min(n - 2),
            Err(i) => i.saturating_sub(1).min(n - 2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hinted_lookups_agree_with_searches() {
        let p = Path::new((0..50).map(|k| {
            let x = k as f32 * 1.3;
            [x, (x * 0.2).sin() * 4.0]
        }))
        .unwrap();
        for k in -20..900 {
            let s = k as f32 * 0.077;
            let i = p.segment_at(s);
            for hint in (0..52).chain([200]) {
                assert_eq!(p.segment_near(s, hint), i, "s {s} hint {hint}");
                let mut h = hint;
                assert_eq!(p.at_near(s, &mut h, true), p.at(s, true));
                assert_eq!(h, i);
                for extrapolate in [false, true] {
                    let mut h = hint;
                    let q = p.at(s, extrapolate);
                    assert_eq!(
                        p.position_near(s, &mut h, extrapolate),
                        [q.x, q.y],
                        "s {s} hint {hint} extrapolate {extrapolate}"
                    );
                    assert_eq!(h, i);
                }
            }
        }
        for &s in p.arc_lengths() {
            assert_eq!(p.segment_near(s, 0), p.segment_at(s));
            assert_eq!(p.segment_near(s, 49), p.segment_at(s));
        }
    }

    #[test]
    fn arc_length_sampling_and_projection() {
        let p = Path::new([[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 10.0]]).unwrap();
        assert_eq!(p.points().len(), 3, "duplicate dropped");
        assert_eq!(p.length(), 20.0);
        let q = p.at(15.0, false);
        assert!((q.x - 10.0).abs() < 1e-6 && (q.y - 5.0).abs() < 1e-6);
        assert!((q.heading - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        let pr = p.project(4.0, 1.5, None);
        assert!((pr.s - 4.0).abs() < 1e-6 && (pr.lateral - 1.5).abs() < 1e-6);
        let pr = p.project(11.0, 3.0, None);
        assert!(
            (pr.s - 13.0).abs() < 1e-6 && (pr.lateral + 1.0).abs() < 1e-6,
            "right is negative"
        );
        let e = p.at(25.0, true);
        assert!((e.y - 15.0).abs() < 1e-5, "extrapolated straight");
    }
}
