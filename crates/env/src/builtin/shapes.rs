//! Geometry helpers for building maps: lines, curves, offsets, rotations.

use crate::scenario::MapPoint;

/// Points from `a` to `b`, about `step` metres apart.
pub fn line(a: [f32; 2], b: [f32; 2], step: f32) -> Vec<[f32; 2]> {
    let n = ((b[0] - a[0]).hypot(b[1] - a[1]) / step).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let t = k as f32 / n as f32;
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        })
        .collect()
}

pub use crate::geometry::cubic_bezier as bezier;

/// A quarter ellipse around `center` from `a` to `b` (both on the ellipse
/// with semi-axes along x and y), `n + 1` points.
pub fn quarter(center: [f32; 2], a: [f32; 2], b: [f32; 2], n: usize) -> Vec<[f32; 2]> {
    let (ax, ay) = (a[0] - center[0], a[1] - center[1]);
    let (bx, by) = (b[0] - center[0], b[1] - center[1]);
    // One of a / b lies on the x axis of the ellipse, the other on the y axis.
    let (rx, ry) = if ax.abs() > ay.abs() {
        (ax, by)
    } else {
        (bx, ay)
    };
    let start_on_x = ax.abs() > ay.abs();
    (0..=n)
        .map(|k| {
            let t = k as f32 / n as f32 * std::f32::consts::FRAC_PI_2;
            let (c, s) = if start_on_x {
                (t.cos(), t.sin())
            } else {
                (t.sin(), t.cos())
            };
            [center[0] + rx * c, center[1] + ry * s]
        })
        .collect()
}

/// Rotates a point by `k` quarter turns counter-clockwise about the origin.
pub fn rot(p: [f32; 2], k: usize) -> [f32; 2] {
    (0..k % 4).fold(p, |q, _| [-q[1], q[0]])
}

/// Rotates every point.
pub fn rot_all(pts: &[[f32; 2]], k: usize) -> Vec<[f32; 2]> {
    pts.iter().map(|&p| rot(p, k)).collect()
}

/// The polyline offset by `d` metres to its left.
pub fn offset(pts: &[[f32; 2]], d: f32) -> Vec<[f32; 2]> {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let (a, b) = if i + 1 < n {
                (pts[i], pts[i + 1])
            } else {
                (pts[i - 1], pts[i])
            };
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l = dx.hypot(dy).max(1e-6);
            [pts[i][0] - d * dy / l, pts[i][1] + d * dx / l]
        })
        .collect()
}

/// Concatenates polylines, dropping joints closer than 5 cm (which float
/// noise would otherwise turn into tiny backward segments).
pub fn join(parts: &[Vec<[f32; 2]>]) -> Vec<[f32; 2]> {
    let mut out: Vec<[f32; 2]> = Vec::new();
    for p in parts {
        for &q in p {
            if out
                .last()
                .is_none_or(|l| (l[0] - q[0]).hypot(l[1] - q[1]) > 0.05)
            {
                out.push(q);
            }
        }
    }
    out
}

/// Map points at z = 0.
pub fn map_points(pts: &[[f32; 2]]) -> Vec<MapPoint> {
    pts.iter().map(|p| MapPoint::new(p[0], p[1], 0.0)).collect()
}
