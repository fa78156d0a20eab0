//! The Savitzky-Golay filter as SciPy's `savgol_filter` computes it in its
//! default `interp` mode, which nuPlan's comfort metrics call: each
//! interior sample is the value (or derivative) of a least-squares
//! polynomial over a window of `window` samples, evaluated at the window's
//! centre (for an even window half a sample after the output index, as
//! SciPy's convolution places it); the first and last `window / 2` samples
//! come from one polynomial fitted to the first / last `window` samples.

/// Smooths `y` (or takes its `deriv`-th derivative, spacing `delta`) with a
/// polynomial of `order` over `window` samples; the window is cut to
/// `y.len()` as nuPlan does. `None` when `order >= window` after the cut
/// (too few samples to fit) or `y` is empty.
pub fn savgol(
    y: &[f64],
    window: usize,
    order: usize,
    deriv: usize,
    delta: f64,
) -> Option<Vec<f64>> {
    let n = y.len();
    let w = window.min(n);
    if n == 0 || order >= w {
        return None;
    }
    let half = w / 2;
    // Position of the evaluation point inside a window (SciPy's `pos`).
    let pos = if w.is_multiple_of(2) {
        half as f64 - 0.5
    } else {
        half as f64
    };
    let scale = delta.powi(deriv as i32);
    let mut out = vec![0.0; n];
    // Interior: the same weights at every output index.
    let weights = fit_weights(w, order, deriv, pos);
    for (i, o) in out.iter_mut().enumerate().take(n - half).skip(half) {
        let start = i + half + 1 - w;
        *o = weights
            .iter()
            .zip(&y[start..start + w])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / scale;
    }
    // Edges: one fit over the first and one over the last `w` samples.
    for i in 0..half {
        let wts = fit_weights(w, order, deriv, i as f64);
        out[i] = dot(&wts, &y[..w]) / scale;
        let k = n - half + i;
        let wts = fit_weights(w, order, deriv, (k + w - n) as f64);
        out[k] = dot(&wts, &y[n - w..]) / scale;
    }
    Some(out)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Weights `c` such that `sum c_k y_k` is the `deriv`-th derivative at `at`
/// of the least-squares polynomial of `order` through `(k, y_k)`,
/// `k = 0..w`: the row of the fit's pseudo-inverse for that derivative.
fn fit_weights(w: usize, order: usize, deriv: usize, at: f64) -> Vec<f64> {
    let m = order + 1;
    // Centre the abscissae on `at` for conditioning: the derivative at 0 of
    // the fit in `t = k - at` is `deriv! * a_deriv`.
    let t: Vec<f64> = (0..w).map(|k| k as f64 - at).collect();
    // Normal matrix G = V^T V, V[k][j] = t_k^j.
    let mut g = vec![vec![0.0; m]; m];
    for tk in &t {
        for (r, row) in g.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v += tk.powi((r + c) as i32);
            }
        }
    }
    // Solve G z = e_deriv; the weights are V z (times deriv!).
    let mut rhs = vec![0.0; m];
    if deriv < m {
        rhs[deriv] = 1.0;
    } else {
        return vec![0.0; w];
    }
    let z = solve(g, rhs);
    let fact: f64 = (1..=deriv).map(|k| k as f64).product();
    t.iter()
        .map(|tk| {
            fact * z
                .iter()
                .enumerate()
                .map(|(j, zj)| zj * tk.powi(j as i32))
                .sum::<f64>()
        })
        .collect()
}

/// Gaussian elimination with partial pivoting of a small dense system.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let m = b.len();
    for col in 0..m {
        let piv = (col..m)
            .max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))
            .unwrap_or(col);
        a.swap(col, piv);
        b.swap(col, piv);
        let d = a[col][col];
        if d == 0.0 {
            continue;
        }
        let pivot_row = a[col].clone();
        for r in col + 1..m {
            let f = a[r][col] / d;
            for (x, p) in a[r].iter_mut().zip(&pivot_row).skip(col) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; m];
    for r in (0..m).rev() {
        let s: f64 = (r + 1..m).map(|c| a[r][c] * x[c]).sum();
        x[r] = if a[r][r] == 0.0 {
            0.0
        } else {
            (b[r] - s) / a[r][r]
        };
    }
    x
}

#[cfg(test)]
mod tests {
    use super::savgol;

    #[test]
    fn a_polynomial_of_the_order_is_reproduced_with_its_derivatives() {
        let y: Vec<f64> = (0..30)
            .map(|k| {
                let x = k as f64 * 0.1;
                1.0 - 2.0 * x + 0.5 * x * x
            })
            .collect();
        for w in [5, 8, 15] {
            let s = savgol(&y, w, 2, 0, 0.1).unwrap();
            let d = savgol(&y, w, 2, 1, 0.1).unwrap();
            let dd = savgol(&y, w, 2, 2, 0.1).unwrap();
            for k in 0..30 {
                // Interior values of an even window sit half a sample later.
                let half = w / 2;
                let x = if w % 2 == 0 && k >= half && k < 30 - half {
                    (k as f64 + 0.5) * 0.1
                } else {
                    k as f64 * 0.1
                };
                assert!(
                    (s[k] - (1.0 - 2.0 * x + 0.5 * x * x)).abs() < 1e-9,
                    "w {w} k {k}"
                );
                assert!((d[k] - (-2.0 + x)).abs() < 1e-7, "w {w} k {k}: {}", d[k]);
                assert!((dd[k] - 1.0).abs() < 1e-5, "w {w} k {k}: {}", dd[k]);
            }
        }
    }

    #[test]
    fn too_short_a_series_has_no_fit() {
        assert!(savgol(&[1.0, 2.0], 5, 2, 0, 0.1).is_none());
        assert!(savgol(&[], 5, 2, 0, 0.1).is_none());
        assert_eq!(savgol(&[1.0, 2.0, 3.0], 8, 2, 0, 0.1).unwrap().len(), 3);
    }
    /// Values from SciPy 1.17's `savgol_filter` (mode `interp`) on the
    /// same series, at samples 0, 3, 9, 16 and 19.
    #[test]
    fn matches_scipy() {
        let y: Vec<f64> = (0..20)
            .map(|k| (k as f64 * 0.37).sin() + 0.1 * (k as f64).powf(1.5))
            .collect();
        let cases: [((usize, usize, usize), [f64; 5]); 4] = [
            (
                (8, 2, 0),
                [
                    -4.80417423481165e-02,
                    1.41669637741050e+00,
                    2.56805956987969e+00,
                    6.02000696987255e+00,
                    9.03409364909764e+00,
                ],
            ),
            (
                (15, 2, 1),
                [
                    3.15359179815753e+00,
                    2.87758242784288e+00,
                    2.89561667293155e+00,
                    8.57277331703067e+00,
                    1.14569101137339e+01,
                ],
            ),
            (
                (5, 2, 1),
                [
                    5.11525709662080e+00,
                    4.07413773995534e+00,
                    1.13220400713397e+00,
                    9.19394121225358e+00,
                    9.94834232780750e+00,
                ],
            ),
            (
                (5, 3, 2),
                [
                    8.30263018558685e+00,
                    -7.16842967373591e+00,
                    4.94559047757076e+00,
                    6.49929390287408e+00,
                    -8.16361291751534e+00,
                ],
            ),
        ];
        for ((w, p, d), want) in cases {
            let got = savgol(&y, w, p, d, 0.1).unwrap();
            for (k, v) in [0, 3, 9, 16, 19].into_iter().zip(want) {
                assert!(
                    (got[k] - v).abs() < 1e-9 * v.abs().max(1.0),
                    "({w}, {p}, {d}) at {k}: {} vs {v}",
                    got[k]
                );
            }
        }
    }
}
