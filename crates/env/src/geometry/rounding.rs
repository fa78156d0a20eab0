//! `floor`, `ceil` and `round` without libm calls.
//!
//! x86-64 baseline code has no rounding instruction (SSE4.1's `roundss`),
//! so every `f32::floor`, `ceil` and `round` is a call into software
//! routines. These give the same results, bit for bit, for every input
//! (NaN, infinities and signed zeros included), from integer conversions,
//! which are single instructions.

/// `x.floor() as i64`.
#[inline]
pub(crate) fn floor_i64(x: f32) -> i64 {
    let i = x as i64;
    // Below 2^23 in magnitude `i` is `x` truncated towards zero; above it
    // `x` is a whole number and `i` is `x` or the saturated bound.
    if (i as f32) > x && i != i64::MIN {
        i - 1
    } else {
        i
    }
}

/// `x.ceil() as i64`.
#[inline]
pub(crate) fn ceil_i64(x: f32) -> i64 {
    let i = x as i64;
    if (i as f32) < x && i != i64::MAX {
        i + 1
    } else {
        i
    }
}

/// `x.ceil()`.
#[inline]
pub(crate) fn ceil_f32(x: f32) -> f32 {
    // From 2^23 on every f32 is whole (and NaN fails the test).
    if x.abs() < 8_388_608.0 {
        let i = x as i32;
        let c = i + ((i as f32) < x) as i32;
        // ceil keeps the sign of zero: ceil(-0.5) is -0.0.
        (c as f32).copysign(x)
    } else {
        x
    }
}

/// `x.round().max(0.0) as usize`: the nearest whole number, halves away
/// from zero, as an index.
#[inline]
pub(crate) fn round_index(x: f32) -> usize {
    if x.is_nan() || x <= 0.0 {
        // Negative, zero or NaN: round gives at most zero, and max(0) then 0.
        0
    } else if x < 8_388_608.0 {
        let t = x as u32;
        // The fractional part of an f32 is exact.
        (t + (x - t as f32 >= 0.5) as u32) as usize
    } else {
        x as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> Vec<f32> {
        let mut v = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999997,
            -0.49999997,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1e-40,
            -1e-40,
            8_388_607.5,
            8_388_608.0,
            -8_388_607.5,
            -8_388_608.0,
            16_777_217.0,
            9.3e18,
            -9.3e18,
            1e30,
            -1e30,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
        ];
        // Around every half and whole number near zero, one ulp either side.
        for k in -40..=40 {
            let h = k as f32 * 0.5;
            v.extend([h, h.next_up(), h.next_down()]);
        }
        let mut s = 0x9e37_79b9u32;
        for _ in 0..200_000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            // Every bit pattern class: random bits are random magnitudes.
            v.push(f32::from_bits(s));
            v.push((s as f32 / u32::MAX as f32 - 0.5) * 300.0);
        }
        v
    }

    #[test]
    fn rounding_matches_std_bit_for_bit() {
        for x in inputs() {
            assert_eq!(floor_i64(x), x.floor() as i64, "floor {x:e}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "ceil {x:e}");
            let (a, b) = (ceil_f32(x), x.ceil());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "ceil_f32 {x:e}: {a:e} against {b:e}"
            );
            assert_eq!(round_index(x), x.round().max(0.0) as usize, "round {x:e}");
        }
    }
}
