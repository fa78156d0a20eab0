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
    fn radius(&self) -> f32 {
        self.length.min(self.width) * 0.7 / 2.0
    }

    /// Corners of the core rectangle, counter-clockwise.
    fn core(&self) -> [[f32; 2]; 4] {
        let s = self.radius();
        let (hl, hw) = ((self.length - 2.0 * s) / 2.0, (self.width - 2.0 * s) / 2.0);
        let (sin, cos) = self.heading.sin_cos();
        let (ux, uy) = (cos * hl, sin * hl);
        let (vx, vy) = (-sin * hw, cos * hw);
        [
            [self.x + ux - vx, self.y + uy - vy],
            [self.x + ux + vx, self.y + uy + vy],
            [self.x - ux + vx, self.y - uy + vy],
            [self.x - ux - vx, self.y - uy - vy],
        ]
    }
}

fn point_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
    (qx * qx + qy * qy).sqrt()
}

/// Signed distance between two convex quadrilaterals: the distance apart,
/// or minus the smallest translation that separates them.
fn signed_distance(a: &[[f32; 2]; 4], b: &[[f32; 2]; 4]) -> f32 {
    // Separating-axis overlaps over both boxes' edge normals.
    let mut depth = f32::INFINITY;
    for poly in [a, b] {
        for k in 0..4 {
            let (p, q) = (poly[k], poly[(k + 1) % 4]);
            let (nx, ny) = (q[1] - p[1], p[0] - q[0]);
            let len = (nx * nx + ny * ny).sqrt();
            if len == 0.0 {
                continue;
            }
            let (nx, ny) = (nx / len, ny / len);
            let proj = |c: &[f32; 2]| c[0] * nx + c[1] * ny;
            let (amax, bmin) = (
                a.iter().map(proj).fold(f32::NEG_INFINITY, f32::max),
                b.iter().map(proj).fold(f32::INFINITY, f32::min),
            );
            let (amin, bmax) = (
                a.iter().map(proj).fold(f32::INFINITY, f32::min),
                b.iter().map(proj).fold(f32::NEG_INFINITY, f32::max),
            );
            depth = depth.min(amax - bmin).min(bmax - amin);
        }
    }
    if depth > 0.0 {
        return -depth;
    }
    let mut d = f32::INFINITY;
    for k in 0..4 {
        for (p, poly) in [(a[k], b), (b[k], a)] {
            for e in 0..4 {
                d = d.min(point_segment(p, poly[e], poly[(e + 1) % 4]));
            }
        }
    }
    d
}

/// The distance of two rounded boxes (negative when they overlap).
pub fn box_distance(a: &RoundedBox, b: &RoundedBox) -> f32 {
    // In a frame at a's centre: global coordinates are thousands of metres,
    // where f32 keeps only millimetres.
    let a0 = RoundedBox {
        x: 0.0,
        y: 0.0,
        ..*a
    };
    let b0 = RoundedBox {
        x: b.x - a.x,
        y: b.y - a.y,
        ..*b
    };
    signed_distance(&a0.core(), &b0.core()) - a.radius() - b.radius()
}

/// The smallest distance from box `i` to any other valid box of `boxes`
/// (`valid` per box); [`INVALID_DISTANCE`] when `i` or all others are invalid.
pub fn nearest_object_distance(i: usize, boxes: &[RoundedBox], valid: &[bool]) -> f32 {
    if !valid[i] {
        return INVALID_DISTANCE;
    }
    let mut best = INVALID_DISTANCE;
    for (j, b) in boxes.iter().enumerate() {
        if j != i && valid[j] {
            best = best.min(box_distance(&boxes[i], b));
        }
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
