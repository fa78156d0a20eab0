//! The interaction features (`interaction_features.py`), in `f32`:
//! distance to the nearest object and collisions, between rounded boxes.
//!
//! Each box is a core rectangle shrunk by `s = min(L, W) * 0.7 / 2` on
//! every side, with corners rounded by radius `s`; the distance of two
//! boxes is the signed distance of their cores (negative: the depth of
//! their overlap) minus both radii. An object's feature is the smallest
//! distance to any other valid sim agent (1e10 where it or every other is
//! invalid); a collision is a negative distance.

/// The value of a pair where either box is invalid.
pub const INVALID_DISTANCE: f32 = 1e10;

/// A box: centre, heading, length, width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundedBox {
    /// Centre x (m).
    pub x: f32,
    /// Centre y (m).
    pub y: f32,
    /// Heading (rad).
    pub heading: f32,
    /// Length (m).
    pub length: f32,
    /// Width (m).
    pub width: f32,
}

impl RoundedBox {
    /// The rounding radius `min(L, W) * 0.7 / 2` (m).
    pub fn radius(&self) -> f32 {
        self.length.min(self.width) * CORNER_ROUNDING / 2.0
    }

    /// Corners of the core rectangle (the box shrunk by the radius on
    /// every side), counter-clockwise from front-left, in global `f32`.
    fn core(&self) -> [[f32; 2]; 4] {
        let s = self.radius();
        corners(
            self.x,
            self.y,
            self.heading,
            self.length - 2.0 * s,
            self.width - 2.0 * s,
        )
    }
}

/// The corner rounding factor of the official boxes.
const CORNER_ROUNDING: f32 = 0.7;

/// The corners of a box as `get_upright_3d_box_corners` computes them,
/// `R(heading) (±l/2, ±w/2) + centre` in `f32`, counter-clockwise from
/// front-left (the Minkowski sum below needs that winding; with the other
/// one its distances are wrong by up to half a metre, and the official
/// scores are matched exactly with this one).
pub(crate) fn corners(x: f32, y: f32, heading: f32, length: f32, width: f32) -> [[f32; 2]; 4] {
    let (sin, cos) = heading.sin_cos();
    let (l2, w2) = (length * 0.5, width * 0.5);
    [(l2, w2), (-l2, w2), (-l2, -w2), (l2, -w2)]
        .map(|(a, b)| [(cos * a + (-sin) * b) + x, (sin * a + cos * b) + y])
}

fn norm(v: [f32; 2]) -> f32 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// The index of the lowest corner (first of equals) and the unit vector of
/// the edge leaving it (`geometry_utils._get_downmost_edge_in_box`).
fn downmost_edge(b: &[[f32; 2]; 4]) -> (usize, [f32; 2]) {
    let mut k = 0;
    for i in 1..4 {
        if b[i][1] < b[k][1] {
            k = i;
        }
    }
    let (s, e) = (b[k], b[(k + 1) % 4]);
    let d = [e[0] - s[0], e[1] - s[1]];
    let n = norm(d);
    (k, [d[0] / n, d[1] / n])
}

/// The Minkowski sum of two boxes' corners, 8 points, as
/// `geometry_utils.minkowski_sum_of_box_and_box_points` orders them.
fn minkowski_sum(a: &[[f32; 2]; 4], b: &[[f32; 2]; 4]) -> [[f32; 2]; 8] {
    const ORDER_1: [usize; 8] = [0, 0, 1, 1, 2, 2, 3, 3];
    const ORDER_2: [usize; 8] = [0, 1, 1, 2, 2, 3, 3, 0];
    let (ka, da) = downmost_edge(a);
    let (kb, db) = downmost_edge(b);
    let swap = da[0] * db[1] - da[1] * db[0] >= 0.0;
    let (oa, ob) = if swap {
        (ORDER_2, ORDER_1)
    } else {
        (ORDER_1, ORDER_2)
    };
    std::array::from_fn(|i| {
        let (p, q) = (a[(oa[i] + ka) % 4], b[(ob[i] + kb) % 4]);
        [p[0] + q[0], p[1] + q[1]]
    })
}

/// The signed distance from the origin to a polygon
/// (`geometry_utils.signed_distance_from_point_to_convex_polygon`):
/// the smallest distance to a vertex or (where the projection falls on
/// it) an edge, negative when every edge has the origin on its inner
/// side. A zero-length edge has NaN normals, so it never counts as inner.
fn origin_signed_distance(poly: &[[f32; 2]; 8]) -> f32 {
    let mut inside = true;
    let mut best = f32::INFINITY;
    for k in 0..8 {
        let (p, q) = (poly[k], poly[(k + 1) % 8]);
        let e = [q[0] - p[0], q[1] - p[1]];
        let len = norm(e);
        let t = [e[0] / len, e[1] / len];
        let n = [-t[1], t[0]];
        let v = [0.0 - p[0], 0.0 - p[1]];
        let vertex = norm(v);
        let perp = (-n[0]) * v[0] + (-n[1]) * v[1];
        inside &= perp <= 0.0;
        let along = (t[0] * v[0] + t[1] * v[1]) / len;
        let edge = if (0.0..=1.0).contains(&along) {
            perp.abs()
        } else {
            f32::INFINITY
        };
        best = best.min(edge).min(vertex);
    }
    if inside { -best } else { best }
}

/// The distance of two rounded boxes (negative when they overlap), in
/// global `f32` as the official code computes it: the signed distance of
/// the origin to the Minkowski difference of the cores, minus both radii.
pub fn box_distance(a: &RoundedBox, b: &RoundedBox) -> f32 {
    let neg_b = b.core().map(|p| [-p[0], -p[1]]);
    let d = origin_signed_distance(&minkowski_sum(&a.core(), &neg_b));
    d - a.radius() - b.radius()
}

/// The smallest distance from box `i` to any other valid box of `boxes`
/// (`valid` per box); [`INVALID_DISTANCE`] when `i` or all others are
/// invalid. Pairs whose centres are farther apart than both half
/// diagonals (and a centimetre) cannot be the nearest and are skipped.
pub fn nearest_object_distance(i: usize, boxes: &[RoundedBox], valid: &[bool]) -> f32 {
    if !valid[i] {
        return INVALID_DISTANCE;
    }
    let a = &boxes[i];
    let reach = |b: &RoundedBox| 0.5 * (b.length * b.length + b.width * b.width).sqrt();
    let ra = reach(a);
    let mut best = INVALID_DISTANCE;
    for (j, b) in boxes.iter().enumerate() {
        if j == i || !valid[j] {
            continue;
        }
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let r = best + 0.01 + ra + reach(b);
        if dx * dx + dy * dy > r * r {
            continue;
        }
        best = best.min(box_distance(a, b));
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bx(x: f32, y: f32, heading: f32) -> RoundedBox {
        RoundedBox {
            x,
            y,
            heading,
            length: 4.0,
            width: 2.0,
        }
    }

    #[test]
    fn distances_of_aligned_and_overlapping_boxes() {
        // End to end, 1 m apart: the rounded boxes' distance is 1 m.
        assert!((box_distance(&bx(0.0, 0.0, 0.0), &bx(5.0, 0.0, 0.0)) - 1.0).abs() < 1e-5);
        // Side by side touching: 0.
        assert!(box_distance(&bx(0.0, 0.0, 0.0), &bx(0.0, 2.0, 0.0)).abs() < 1e-5);
        // Overlapping by 0.5 m end to end: -0.5.
        assert!((box_distance(&bx(0.0, 0.0, 0.0), &bx(3.5, 0.0, 0.0)) + 0.5).abs() < 1e-5);
        let boxes = [bx(0.0, 0.0, 0.0), bx(10.0, 0.0, 0.0), bx(0.0, 7.0, 0.0)];
        assert!((nearest_object_distance(0, &boxes, &[true, true, true]) - 5.0).abs() < 1e-5);
        assert_eq!(
            nearest_object_distance(0, &boxes, &[true, false, false]),
            INVALID_DISTANCE
        );
    }
}
