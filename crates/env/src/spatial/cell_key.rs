//! Grid cell coordinates of a position.

/// `floor(v / cell)` as an integer (saturating far outside the `i32`
/// range), without a call to libm's `floorf` (which x86-64 baseline code
/// makes for every `f32::floor`).
#[inline]
pub(crate) fn cell_coord(v: f32, cell: f32) -> i32 {
    let q = v / cell;
    let i = q as i32;
    i - ((i as f32) > q) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_floor() {
        for k in -2000..2000 {
            let v = k as f32 * 0.37 + 0.001 * (k % 7) as f32;
            for cell in [0.5f32, 4.0, 12.0] {
                assert_eq!(
                    cell_coord(v, cell),
                    (v / cell).floor() as i32,
                    "{v} / {cell}"
                );
            }
        }
        assert_eq!(cell_coord(-8.0, 4.0), -2);
        assert_eq!(cell_coord(-7.9, 4.0), -2);
        assert_eq!(cell_coord(1.0e12, 4.0), i32::MAX);
    }
}
