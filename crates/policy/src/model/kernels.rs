//! Fused CPU kernels with hand-written gradients, for the operations that
//! dominate a training step when composed from candle's elementwise ops:
//!
//! - [`layer_norm`]: normalisation over the last dimension with a learned
//!   scale and shift (candle's `layer_norm_slow` is ten ops, each with its
//!   own buffer and backward pass, and its scale / shift gradients are slow
//!   strided reductions);
//! - [`softmax_last`]: softmax over the last dimension;
//! - [`gelu_erf`]: GELU with the exact (erf) form, its erf a rational
//!   approximation accurate to 1.5e-7 (`libm`'s `erff` took an eighth of a
//!   training step);
//! - [`add_bias`]: `x + b` over rows, its bias gradient a row sum.
//!
//! Each runs over rows in parallel on rayon's pool. Reductions across rows
//! (the gradients of scales, shifts and biases) sum fixed chunks of rows
//! and then the chunks in order, so results do not depend on the number of
//! threads. Inputs are f32 (made contiguous first); the backward passes are
//! themselves kernels without gradients (no second derivatives).

use candle_core::{
    CpuStorage, CustomOp1, CustomOp2, CustomOp3, InplaceOp1, InplaceOp2, Layout, Shape, Tensor,
};
use rayon::prelude::*;

use crate::error::Result;

/// Rows per chunk of the row reductions (fixed: it sets the summation order).
const CHUNK_ROWS: usize = 256;

/// Rows per parallel task of the row-wise kernels.
const TASK_ROWS: usize = 64;

fn slice<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(v) = s else {
        candle_core::bail!("{op}: f32 input expected")
    };
    let Some((a, b)) = l.contiguous_offsets() else {
        candle_core::bail!("{op}: contiguous input expected")
    };
    Ok(&v[a..b])
}

fn last_dim(l: &Layout, op: &str) -> candle_core::Result<usize> {
    match l.dims().last() {
        Some(&d) if d > 0 => Ok(d),
        _ => {
            candle_core::bail!("{op}: input of rank >= 1 with a non-empty last dimension expected")
        }
    }
}

/// Sums `rows x d` values per column: `f(row, col)` summed over rows, in
/// chunks of [`CHUNK_ROWS`] rows, the chunks added in order.
fn column_sums(rows: usize, d: usize, f: impl Fn(usize, usize) -> f32 + Sync) -> Vec<f32> {
    let chunks: Vec<Vec<f32>> = (0..rows.div_ceil(CHUNK_ROWS))
        .into_par_iter()
        .map(|c| {
            let mut acc = vec![0f32; d];
            for r in c * CHUNK_ROWS..((c + 1) * CHUNK_ROWS).min(rows) {
                for (j, a) in acc.iter_mut().enumerate() {
                    *a += f(r, j);
                }
            }
            acc
        })
        .collect();
    let mut total = vec![0f32; d];
    for c in chunks {
        for (t, v) in total.iter_mut().zip(c) {
            *t += v;
        }
    }
    total
}

/// A new buffer of `x`'s length: `f(out_row, x_row)` for every row of
/// `d` values (the last may be shorter), rows in parallel tasks of
/// [`TASK_ROWS`].
fn map_rows(x: &[f32], d: usize, f: impl Fn(&mut [f32], &[f32]) + Sync) -> Vec<f32> {
    let mut out = vec![0f32; x.len()];
    out.par_chunks_mut(d * TASK_ROWS)
        .zip(x.par_chunks(d * TASK_ROWS))
        .for_each(|(o, x)| {
            for (o, x) in o.chunks_mut(d).zip(x.chunks(d)) {
                f(o, x);
            }
        });
    out
}

/// [`map_rows`] over the rows of two inputs of one length: `f(out, a, b)`.
fn map_rows2(
    a: &[f32],
    b: &[f32],
    d: usize,
    f: impl Fn(&mut [f32], &[f32], &[f32]) + Sync,
) -> Vec<f32> {
    let mut out = vec![0f32; a.len()];
    out.par_chunks_mut(d * TASK_ROWS)
        .zip(a.par_chunks(d * TASK_ROWS).zip(b.par_chunks(d * TASK_ROWS)))
        .for_each(|(o, (a, b))| {
            for (o, (a, b)) in o.chunks_mut(d).zip(a.chunks(d).zip(b.chunks(d))) {
                f(o, a, b);
            }
        });
    out
}

/// Row length of the elementwise kernels' tasks (any split gives the same values).
const ELEMENTWISE_ROW: usize = 64;

/// Mean and reciprocal standard deviation of one row.
fn moments(row: &[f32], eps: f32) -> (f32, f32) {
    let d = row.len() as f32;
    let mean = row.iter().sum::<f32>() / d;
    let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d;
    (mean, 1.0 / (var + eps).sqrt())
}

struct LayerNorm {
    eps: f32,
}

impl CustomOp3 for LayerNorm {
    fn name(&self) -> &'static str {
        "mdg-layer-norm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, scale, shift) = (slice(s1, l1, op)?, slice(s2, l2, op)?, slice(s3, l3, op)?);
        let d = last_dim(l1, op)?;
        if scale.len() != d || shift.len() != d {
            candle_core::bail!("{op}: scale and shift of {d} values expected");
        }
        let out = map_rows(x, d, |o, x| {
            let (mean, rstd) = moments(x, self.eps);
            for j in 0..d {
                o[j] = (x[j] - mean) * rstd * scale[j] + shift[j];
            }
        });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        scale: &Tensor,
        _shift: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let g = grad.contiguous()?;
        let dx = x.apply_op3_no_bwd(scale, &g, &LayerNormGradInput { eps: self.eps })?;
        let ds = x.apply_op2_no_bwd(&g, &LayerNormGradParams { eps: self.eps })?;
        Ok((Some(dx), Some(ds.get(0)?), Some(ds.get(1)?)))
    }
}

/// `dx = rstd (g s - mean(g s) - xhat mean(g s xhat))` per row.
struct LayerNormGradInput {
    eps: f32,
}

impl CustomOp3 for LayerNormGradInput {
    fn name(&self) -> &'static str {
        "mdg-layer-norm-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, scale, g) = (slice(s1, l1, op)?, slice(s2, l2, op)?, slice(s3, l3, op)?);
        let d = last_dim(l1, op)?;
        let out = map_rows2(x, g, d, |o, x, g| {
            let (mean, rstd) = moments(x, self.eps);
            let (mut a, mut b) = (0f32, 0f32);
            for j in 0..d {
                let gs = g[j] * scale[j];
                a += gs;
                b += gs * (x[j] - mean) * rstd;
            }
            let (a, b) = (a / d as f32, b / d as f32);
            for j in 0..d {
                let xhat = (x[j] - mean) * rstd;
                o[j] = rstd * (g[j] * scale[j] - a - xhat * b);
            }
        });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// `[2, D]`: the scale gradient `sum g xhat` and the shift gradient `sum g`.
struct LayerNormGradParams {
    eps: f32,
}

impl CustomOp2 for LayerNormGradParams {
    fn name(&self) -> &'static str {
        "mdg-layer-norm-grad-params"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, g) = (slice(s1, l1, op)?, slice(s2, l2, op)?);
        let d = last_dim(l1, op)?;
        let rows = x.len() / d;
        let stats: Vec<(f32, f32)> = x.par_chunks(d).map(|r| moments(r, self.eps)).collect();
        let ds = column_sums(rows, d, |r, j| {
            let (mean, rstd) = stats[r];
            g[r * d + j] * (x[r * d + j] - mean) * rstd
        });
        let db = column_sums(rows, d, |r, j| g[r * d + j]);
        Ok((CpuStorage::F32([ds, db].concat()), Shape::from((2, d))))
    }
}

/// Layer norm of `x` `[..., D]` over its last dimension with `scale` and
/// `shift` `[D]`: `(x - mean) / sqrt(var + eps) * scale + shift`.
pub fn layer_norm(x: &Tensor, scale: &Tensor, shift: &Tensor, eps: f32) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op3(scale, shift, LayerNorm { eps })?)
}

struct Softmax;

impl CustomOp1 for Softmax {
    fn name(&self) -> &'static str {
        "mdg-softmax"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let x = slice(s, l, op)?;
        let d = last_dim(l, op)?;
        let out = map_rows(x, d, |o, x| {
            let max = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0f32;
            for (o, &v) in o.iter_mut().zip(x) {
                *o = (v - max).exp();
                sum += *o;
            }
            let inv = 1.0 / sum;
            o.iter_mut().for_each(|o| *o *= inv);
        });
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }

    fn bwd(&self, _x: &Tensor, y: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(y.apply_op2_no_bwd(&grad.contiguous()?, &SoftmaxGrad)?))
    }
}

/// `dx = y (g - sum(g y))` per row.
struct SoftmaxGrad;

impl CustomOp2 for SoftmaxGrad {
    fn name(&self) -> &'static str {
        "mdg-softmax-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (y, g) = (slice(s1, l1, op)?, slice(s2, l2, op)?);
        let d = last_dim(l1, op)?;
        let out = map_rows2(y, g, d, |o, y, g| {
            let dot: f32 = y.iter().zip(g).map(|(a, b)| a * b).sum();
            for j in 0..d {
                o[j] = y[j] * (g[j] - dot);
            }
        });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// Softmax of `x` over its last dimension.
pub fn softmax_last(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(Softmax)?)
}

/// erf(x) to 1.5e-7 (Abramowitz and Stegun 7.1.26).
#[inline]
fn erf(x: f32) -> f32 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly = t
        * (0.254_829_6
            + t * (-0.284_496_74 + t * (1.421_413_7 + t * (-1.453_152_1 + t * 1.061_405_4))));
    let y = 1.0 - poly * (-x * x).exp();
    y.copysign(x)
}

const FRAC_1_SQRT_2: f32 = std::f32::consts::FRAC_1_SQRT_2;
/// `1 / sqrt(2 pi)`.
const FRAC_1_SQRT_2PI: f32 = 0.398_942_3;

struct Gelu;

impl CustomOp1 for Gelu {
    fn name(&self) -> &'static str {
        "mdg-gelu-erf"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = slice(s, l, self.name())?;
        let out = map_rows(x, ELEMENTWISE_ROW, |o, x| {
            for (o, &v) in o.iter_mut().zip(x) {
                *o = 0.5 * v * (1.0 + erf(v * FRAC_1_SQRT_2));
            }
        });
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }

    fn bwd(&self, x: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(x.apply_op2_no_bwd(&grad.contiguous()?, &GeluGrad)?))
    }
}

/// `g (Phi(x) + x phi(x))`.
struct GeluGrad;

impl CustomOp2 for GeluGrad {
    fn name(&self) -> &'static str {
        "mdg-gelu-erf-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, g) = (slice(s1, l1, op)?, slice(s2, l2, op)?);
        let out = map_rows2(x, g, ELEMENTWISE_ROW, |o, x, g| {
            for (o, (&v, &g)) in o.iter_mut().zip(x.iter().zip(g)) {
                let cdf = 0.5 * (1.0 + erf(v * FRAC_1_SQRT_2));
                let pdf = FRAC_1_SQRT_2PI * (-0.5 * v * v).exp();
                *o = g * (cdf + v * pdf);
            }
        });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// GELU `x Phi(x)` with the exact normal CDF (erf form).
pub fn gelu_erf(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(Gelu)?)
}

/// The values of `x` as a mutable slice, for the in-place kernels.
fn slice_mut<'a>(
    s: &'a mut CpuStorage,
    l: &Layout,
    op: &str,
) -> candle_core::Result<&'a mut [f32]> {
    let CpuStorage::F32(v) = s else {
        candle_core::bail!("{op}: f32 input expected")
    };
    let Some((a, b)) = l.contiguous_offsets() else {
        candle_core::bail!("{op}: contiguous input expected")
    };
    Ok(&mut v[a..b])
}

/// Whether a kernel may overwrite `x` with its result: no gradient flows
/// through it (inference) and it is contiguous. The callers pass only
/// tensors they just made (a product's fresh result), whose storage no
/// other tensor shares.
fn in_place(x: &Tensor) -> bool {
    !x.track_op() && x.is_contiguous()
}

struct GeluInPlace;

impl InplaceOp1 for GeluInPlace {
    fn name(&self) -> &'static str {
        "mdg-gelu-erf-in-place"
    }

    fn cpu_fwd(&self, s: &mut CpuStorage, l: &Layout) -> candle_core::Result<()> {
        let x = slice_mut(s, l, self.name())?;
        x.par_chunks_mut(ELEMENTWISE_ROW * TASK_ROWS).for_each(|x| {
            for v in x {
                *v = 0.5 * *v * (1.0 + erf(*v * FRAC_1_SQRT_2));
            }
        });
        Ok(())
    }
}

/// [`gelu_erf`] of a tensor the caller just made and hands over: in
/// inference its buffer is overwritten (no new buffer; the same values).
pub fn gelu_erf_owned(x: Tensor) -> Result<Tensor> {
    if !in_place(&x) {
        return gelu_erf(&x);
    }
    x.inplace_op1(&GeluInPlace)?;
    Ok(x)
}

struct AddBias;

impl CustomOp2 for AddBias {
    fn name(&self) -> &'static str {
        "mdg-add-bias"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, b) = (slice(s1, l1, op)?, slice(s2, l2, op)?);
        let d = last_dim(l1, op)?;
        if b.len() != d {
            candle_core::bail!("{op}: a bias of {d} values expected, got {}", b.len());
        }
        let out = map_rows(x, d, |o, x| {
            for ((o, x), b) in o.iter_mut().zip(x).zip(b) {
                *o = x + b;
            }
        });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        _x: &Tensor,
        _b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let g = grad.contiguous()?;
        Ok((Some(g.clone()), Some(g.apply_op1_no_bwd(&RowSum)?)))
    }
}

/// `[..., D]` to `[D]`: the sum over every row.
struct RowSum;

impl CustomOp1 for RowSum {
    fn name(&self) -> &'static str {
        "mdg-row-sum"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let op = self.name();
        let g = slice(s, l, op)?;
        let d = last_dim(l, op)?;
        let sums = column_sums(g.len() / d, d, |r, j| g[r * d + j]);
        Ok((CpuStorage::F32(sums), Shape::from(d)))
    }
}

/// `x` `[..., D]` plus `bias` `[D]` on every row.
pub fn add_bias(x: &Tensor, bias: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op2(bias, AddBias)?)
}

struct AddBiasInPlace;

impl InplaceOp2 for AddBiasInPlace {
    fn name(&self) -> &'static str {
        "mdg-add-bias-in-place"
    }

    fn cpu_fwd(
        &self,
        s1: &mut CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<()> {
        let op = self.name();
        let d = last_dim(l1, op)?;
        let b = slice(s2, l2, op)?;
        if b.len() != d {
            candle_core::bail!("{op}: a bias of {d} values expected, got {}", b.len());
        }
        let x = slice_mut(s1, l1, op)?;
        x.par_chunks_mut(d * TASK_ROWS).for_each(|x| {
            for row in x.chunks_mut(d) {
                for (o, b) in row.iter_mut().zip(b) {
                    *o += b;
                }
            }
        });
        Ok(())
    }
}

/// [`add_bias`] to a tensor the caller just made and hands over: in
/// inference the bias is added in its buffer (no new buffer; the same values).
pub fn add_bias_owned(x: Tensor, bias: &Tensor) -> Result<Tensor> {
    if !in_place(&x) || bias.track_op() {
        return add_bias(&x, bias);
    }
    x.inplace_op2(&bias.contiguous()?, &AddBiasInPlace)?;
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{D, Device, Var};

    fn randn(shape: &[usize], seed: u64) -> Tensor {
        let mut rng = mdgsim_env::rng::Rng::new(seed, 7);
        let n: usize = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
        (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap()
    }

    /// Values and gradients of `ours` against `reference` (candle's ops)
    /// on the same inputs, through a weighted sum so gradients differ per
    /// element.
    fn check(
        inputs: &[Tensor],
        ours: impl Fn(&[Tensor]) -> Tensor,
        reference: impl Fn(&[Tensor]) -> Tensor,
        tol: f32,
    ) {
        let vars: Vec<Var> = inputs
            .iter()
            .map(|t| Var::from_tensor(t).unwrap())
            .collect();
        let ts: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().clone()).collect();
        let (a, b) = (ours(&ts), reference(&ts));
        assert!(
            max_diff(&a, &b) < tol,
            "values differ by {}",
            max_diff(&a, &b)
        );
        let w = randn(a.dims(), 99);
        let ga = (&a * &w).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = (&b * &w).unwrap().sum_all().unwrap().backward().unwrap();
        for (k, t) in ts.iter().enumerate() {
            let (x, y) = (ga.get(t).unwrap(), gb.get(t).unwrap());
            assert!(
                max_diff(x, y) < tol,
                "gradient {k} differs by {}",
                max_diff(x, y)
            );
        }
    }

    #[test]
    fn layer_norm_matches_candle_with_gradients() {
        check(
            &[randn(&[3, 700, 16], 1), randn(&[16], 2), randn(&[16], 3)],
            |t| layer_norm(&t[0], &t[1], &t[2], 1e-5).unwrap(),
            |t| candle_nn::ops::layer_norm_slow(&t[0], &t[1], &t[2], 1e-5).unwrap(),
            2e-4,
        );
    }

    #[test]
    fn softmax_matches_candle_with_gradients() {
        check(
            &[randn(&[5, 300, 24], 4)],
            |t| softmax_last(&t[0]).unwrap(),
            |t| candle_nn::ops::softmax(&t[0], D::Minus1).unwrap(),
            1e-5,
        );
    }

    #[test]
    fn gelu_matches_candle_with_gradients() {
        check(
            &[(randn(&[4, 5000], 5) * 2.0).unwrap()],
            |t| gelu_erf(&t[0]).unwrap(),
            |t| t[0].gelu_erf().unwrap(),
            2e-6,
        );
    }

    #[test]
    fn bias_matches_candle_with_gradients() {
        check(
            &[randn(&[2, 900, 12], 6), randn(&[12], 7)],
            |t| add_bias(&t[0], &t[1]).unwrap(),
            |t| t[0].broadcast_add(&t[1]).unwrap(),
            1e-4,
        );
    }

    #[test]
    fn kernels_take_non_contiguous_inputs() {
        let x = randn(&[6, 10], 8).t().unwrap();
        let reference = candle_nn::ops::softmax(&x, D::Minus1).unwrap();
        assert!(max_diff(&softmax_last(&x).unwrap(), &reference) < 1e-6);
    }

    #[test]
    fn row_reductions_do_not_depend_on_the_thread_count() {
        // Explicit pools of 1, 2 and 4 threads (the global pool may itself
        // have one thread on a small machine, which would prove nothing).
        let x = randn(&[2000, 8], 9);
        let sums: Vec<Vec<f32>> = [1, 2, 4]
            .iter()
            .map(|&n| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .unwrap();
                assert_eq!(pool.current_num_threads(), n);
                pool.install(|| {
                    x.apply_op1_no_bwd(&RowSum)
                        .unwrap()
                        .to_vec1::<f32>()
                        .unwrap()
                })
            })
            .collect();
        assert_eq!(sums[0], sums[1]);
        assert_eq!(sums[0], sums[2]);
    }
}
