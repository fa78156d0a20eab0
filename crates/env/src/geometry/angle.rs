//! Angles.

use std::f32::consts::{PI, TAU};

/// Euclidean norm of `(dx, dy)`: `sqrt(dx^2 + dy^2)`, without the overflow
/// guards of `f32::hypot` (several times faster; our magnitudes are metres).
#[inline]
pub fn norm(dx: f32, dy: f32) -> f32 {
    (dx * dx + dy * dy).sqrt()
}

/// Wraps an angle (rad) into `[-pi, pi)`.
pub fn wrap_angle(a: f32) -> f32 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    // rem_euclid can round up to TAU for tiny negative inputs.
    if w >= PI { w - TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_half_open_range() {
        for (a, w) in [
            (0.0, 0.0),
            (PI, -PI),
            (-PI, -PI),
            (3.0 * PI, -PI),
            (TAU + 0.5, 0.5),
            (-TAU - 0.5, -0.5),
        ] {
            assert!(
                (wrap_angle(a) - w).abs() < 1e-5,
                "{a} -> {} (want {w})",
                wrap_angle(a)
            );
        }
    }
}
