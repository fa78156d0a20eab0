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

/// Whether boxes `a` and `b` (`(x, y, heading, length, width)`) stay apart
/// while `b` moves relative to `a` at `w` (m/s) for `horizon` seconds,
/// decided along `a`'s own two axes only (`sin_cos` is `a`'s heading's
/// `sin_cos()`). `true` only when along one of them the boxes are
/// separated at both ends of the motion, and so all along it (the offset
/// along a fixed axis is linear in time), by more than a margin far above
/// the rounding of the coordinates: then [`boxes_overlap`], whose
/// separating-axis test includes those axes, finds them apart at every
/// time in between. `false` says nothing.
pub fn boxes_apart_moving(
    a: [f32; 5],
    sin_cos: (f32, f32),
    b: [f32; 5],
    w: [f32; 2],
    horizon: f32,
) -> bool {
    let (sa, ca) = sin_cos;
    let (sb, cb) = b[2].sin_cos();
    // b's axes against a's heading: u_b . u_a and v_b . u_a (v: the left
    // normal); across a's heading the two swap.
    let (c1, c2) = ((cb * ca + sb * sa).abs(), (cb * sa - sb * ca).abs());
    let (hlb, hwb) = (0.5 * b[3], 0.5 * b[4]);
    let (px, py) = (b[0] - a[0], b[1] - a[1]);
    let (qx, qy) = (px + w[0] * horizon, py + w[1] * horizon);
    let margin = 0.01
        + 4e-6
            * (a[0].abs()
                + a[1].abs()
                + b[0].abs()
                + b[1].abs()
                + (w[0].abs() + w[1].abs()) * horizon);
    let apart = |p0: f32, p1: f32, reach: f32| {
        let r = reach + margin;
        (p0 > r && p1 > r) || (p0 < -r && p1 < -r)
    };
    apart(
        px * ca + py * sa,
        qx * ca + qy * sa,
        0.5 * a[3] + hlb * c1 + hwb * c2,
    ) || apart(
        -px * sa + py * ca,
        -qx * sa + qy * ca,
        0.5 * a[4] + hlb * c2 + hwb * c1,
    )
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

    /// Whenever the shortcut says apart, the exact test says apart at every
    /// sampled time of the motion; and it does say apart for many of the
    /// pairs that are apart (side by side, nose to tail, turned), near the
    /// origin and 900 km from it.
    #[test]
    fn apart_while_moving_agrees_with_the_exact_test() {
        let mut s = 0x2545_f491u32;
        let mut unit = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        let (mut said_apart, mut apart_throughout) = (0, 0);
        for shift in [0.0f32, 9.0e5] {
            for _ in 0..20_000 {
                let a = [
                    shift + 50.0 * unit(),
                    shift - 30.0 * unit(),
                    (unit() - 0.5) * 7.0,
                    1.0 + 9.0 * unit(),
                    0.5 + 2.5 * unit(),
                ];
                let (sa, ca) = a[2].sin_cos();
                // Around a's box: beside it, ahead, behind, or turned.
                let (lon, lat) = ((unit() - 0.5) * 24.0, (unit() - 0.5) * 10.0);
                let b = [
                    a[0] + lon * ca - lat * sa,
                    a[1] + lon * sa + lat * ca,
                    if unit() < 0.5 {
                        a[2]
                    } else {
                        (unit() - 0.5) * 7.0
                    },
                    1.0 + 9.0 * unit(),
                    0.5 + 2.5 * unit(),
                ];
                let w = [(unit() - 0.5) * 20.0, (unit() - 0.5) * 20.0];
                let horizon = if unit() < 0.2 { 0.0 } else { 1.0 };
                let all_apart = (0..=10).all(|k| {
                    let t = k as f32 * 0.1 * horizon;
                    !boxes_overlap(a, [b[0] + w[0] * t, b[1] + w[1] * t, b[2], b[3], b[4]])
                });
                apart_throughout += all_apart as usize;
                if boxes_apart_moving(a, (sa, ca), b, w, horizon) {
                    said_apart += 1;
                    assert!(all_apart, "{a:?} {b:?} {w:?} {horizon}");
                }
            }
        }
        // Half the pairs are turned against each other, where a's axes
        // alone often cannot show them apart.
        assert!(
            said_apart * 5 > apart_throughout * 2,
            "said apart {said_apart} of {apart_throughout}"
        );
    }
}
