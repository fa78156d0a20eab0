//! Angles.

use std::f32::consts::{PI, TAU};

/// Euclidean norm of `(dx, dy)`: `sqrt(dx^2 + dy^2)`, without the overflow
/// guards of `f32::hypot` (several times faster; our magnitudes are metres).
#[inline]
pub fn norm(dx: f32, dy: f32) -> f32 {
    (dx * dx + dy * dy).sqrt()
}

/// Wraps an angle (rad) into `[-pi, pi)`.
#[inline]
pub fn wrap_angle(a: f32) -> f32 {
    let x = a + PI;
    // `x.rem_euclid(TAU)` is `x` itself, exactly, for `x` in `[0, TAU)`
    // (the remainder is exact): skip the software `fmod` for the angles
    // that are already in range, which are nearly all of them.
    let w = if (0.0..TAU).contains(&x) {
        x - PI
    } else {
        x.rem_euclid(TAU) - PI
    };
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

    /// The in-range shortcut against `rem_euclid` for every input,
    /// bit for bit: near the range's ends, in it, beyond it, and odd values.
    #[test]
    fn shortcut_matches_rem_euclid_bit_for_bit() {
        let reference = |a: f32| {
            let w = (a + PI).rem_euclid(TAU) - PI;
            if w >= PI { w - TAU } else { w }
        };
        let mut inputs = vec![
            0.0,
            -0.0,
            PI,
            -PI,
            TAU,
            -TAU,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1e-30,
            -1e-30,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for base in [-PI, PI, -3.0 * PI, 3.0 * PI, 0.0] {
            let mut a = base;
            let mut b = base;
            for _ in 0..64 {
                inputs.extend([a, b]);
                a = a.next_up();
                b = b.next_down();
            }
        }
        let mut x = 0x1234_5678u32;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            inputs.push((x as f32 / u32::MAX as f32 - 0.5) * 40.0);
        }
        for a in inputs {
            assert_eq!(wrap_angle(a).to_bits(), reference(a).to_bits(), "{a:e}");
        }
        assert!(wrap_angle(f32::NAN).is_nan());
    }
}
