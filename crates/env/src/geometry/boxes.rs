//! Oriented boxes: corners and exact overlap tests (parry2d's cuboid kernel).

use parry2d::math::{Pose, Vector};
use parry2d::query::details::intersection_test_cuboid_cuboid;
use parry2d::shape::Cuboid;

/// Corners of a box centred at `(x, y)` with yaw `heading` (rad), `length`
/// along the heading and `width` across (m), counter-clockwise from front-left.
pub fn box_corners(x: f32, y: f32, heading: f32, length: f32, width: f32) -> [[f32; 2]; 4] {
    let (s, c) = heading.sin_cos();
    let (hl, hw) = (0.5 * length, 0.5 * width);
    let corner = |a: f32, b: f32| [x + a * c - b * s, y + a * s + b * c];
    [
        corner(hl, hw),
        corner(-hl, hw),
        corner(-hl, -hw),
        corner(hl, -hw),
    ]
}

/// Whether two oriented boxes `(x, y, heading, length, width)` overlap
/// (touching counts as overlapping).
pub fn boxes_overlap(a: [f32; 5], b: [f32; 5]) -> bool {
    let pa = Pose::new(Vector::new(a[0], a[1]), a[2]);
    let pb = Pose::new(Vector::new(b[0], b[1]), b[2]);
    let ca = Cuboid::new(Vector::new(0.5 * a[3], 0.5 * a[4]));
    let cb = Cuboid::new(Vector::new(0.5 * b[3], 0.5 * b[4]));
    intersection_test_cuboid_cuboid(&pa.inv_mul(&pb), &ca, &cb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn touching_boxes_overlap_and_separated_boxes_do_not() {
        // Two 4 x 2 boxes side by side along x: touching at x = 2.
        assert!(boxes_overlap(
            [0.0, 0.0, 0.0, 4.0, 2.0],
            [4.0, 0.0, 0.0, 4.0, 2.0]
        ));
        assert!(!boxes_overlap(
            [0.0, 0.0, 0.0, 4.0, 2.0],
            [4.01, 0.0, 0.0, 4.0, 2.0]
        ));
        // Rotated 45 degrees: the corner reaches sqrt(2) * 1 = 1.414 along x.
        let r = std::f32::consts::FRAC_PI_4;
        assert!(boxes_overlap(
            [0.0, 0.0, r, 2.0, 2.0],
            [2.4, 0.0, 0.0, 2.0, 2.0]
        ));
        assert!(!boxes_overlap(
            [0.0, 0.0, r, 2.0, 2.0],
            [2.45, 0.0, 0.0, 2.0, 2.0]
        ));
    }

    #[test]
    fn corners_are_where_expected() {
        let c = box_corners(1.0, 2.0, std::f32::consts::FRAC_PI_2, 4.0, 2.0);
        let want = [[0.0, 4.0], [0.0, 0.0], [2.0, 0.0], [2.0, 4.0]];
        for (c, w) in c.iter().zip(want) {
            assert!(
                (c[0] - w[0]).abs() < 1e-5 && (c[1] - w[1]).abs() < 1e-5,
                "{c:?} vs {w:?}"
            );
        }
    }
}
