//! The noise schedule: level `m` in `0..=K` keeps a fraction `a(m)` of the
//! signal, `z = sqrt(a(m)) x + sqrt(1 - a(m)) eps`, with `a(0) = 1` (clean)
//! and `a(1..=K)` spaced linearly from 0.99 down to 0.01.

use candle_core::{DType, Tensor};

use crate::error::{Error, Result};

/// `a(m)` for every level.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSchedule {
    alphas: Vec<f32>,
}

impl NoiseSchedule {
    /// The schedule with `levels` (K) noisy levels.
    pub fn new(levels: usize) -> Result<Self> {
        if levels == 0 {
            return Err(Error::Config("the noise schedule needs K >= 1".into()));
        }
        let mut alphas = vec![1.0f32];
        for k in 1..=levels {
            let t = if levels == 1 {
                0.0
            } else {
                (k - 1) as f32 / (levels - 1) as f32
            };
            alphas.push(0.99 + t * (0.01 - 0.99));
        }
        Ok(Self { alphas })
    }

    /// Highest level K.
    pub fn levels(&self) -> usize {
        self.alphas.len() - 1
    }

    /// `a(m)`.
    pub fn alpha(&self, level: usize) -> f32 {
        self.alphas[level.min(self.levels())]
    }

    /// `z = sqrt(a(m)) x + sqrt(1 - a(m)) eps` per agent and step: `x` and
    /// `eps` are `[N, T_a, C]`, `levels` holds `N * T_a` levels row-major.
    pub fn corrupt(&self, x: &Tensor, levels: &[u8], eps: &Tensor) -> Result<Tensor> {
        let dims = x.dims();
        if dims.len() != 3 || eps.dims() != dims || levels.len() != dims[0] * dims[1] {
            return Err(Error::Shape {
                what: "corrupt(x, levels, eps)".into(),
                expected: format!(
                    "x and eps [N, T_a, C], {} levels",
                    dims.iter().take(2).product::<usize>()
                ),
                got: format!(
                    "x {:?}, eps {:?}, {} levels",
                    dims,
                    eps.dims(),
                    levels.len()
                ),
            });
        }
        if let Some(&l) = levels.iter().find(|&&l| l as usize > self.levels()) {
            return Err(Error::Config(format!(
                "level {l} exceeds K = {}",
                self.levels()
            )));
        }
        let alphas: Vec<f32> = levels.iter().map(|&l| self.alpha(l as usize)).collect();
        self.corrupt_alphas(x, &alphas, eps)
    }

    /// `z = sqrt(a) x + sqrt(1 - a) eps` with a signal fraction `a` in
    /// `[0, 1]` per agent and step (`alphas`, `N * T_a` row-major) instead
    /// of a level's: guidance's re-noising at its own alpha, and the fresh
    /// noise (`a = 0`) of a reused plan's new tail.
    pub fn corrupt_alphas(&self, x: &Tensor, alphas: &[f32], eps: &Tensor) -> Result<Tensor> {
        let dims = x.dims();
        if dims.len() != 3 || eps.dims() != dims || alphas.len() != dims[0] * dims[1] {
            return Err(Error::Shape {
                what: "corrupt_alphas(x, alphas, eps)".into(),
                expected: "x and eps [N, T_a, C], N * T_a alphas".into(),
                got: format!(
                    "x {:?}, eps {:?}, {} alphas",
                    dims,
                    eps.dims(),
                    alphas.len()
                ),
            });
        }
        let (n, t) = (dims[0], dims[1]);
        let signal: Vec<f32> = alphas.iter().map(|&a| a.clamp(0.0, 1.0).sqrt()).collect();
        let noise: Vec<f32> = alphas
            .iter()
            .map(|&a| (1.0 - a.clamp(0.0, 1.0)).sqrt())
            .collect();
        let dev = x.device();
        let signal = Tensor::from_vec(signal, (n, t, 1), dev)?.to_dtype(x.dtype())?;
        let noise = Tensor::from_vec(noise, (n, t, 1), dev)?.to_dtype(x.dtype())?;
        Ok((x.broadcast_mul(&signal)? + eps.broadcast_mul(&noise)?)?)
    }

    /// The highest level whose `a(m)` is at least `alpha` (0 for `alpha`
    /// above `a(1)`): the level of entries kept at signal fraction `alpha`.
    pub fn level_at_least(&self, alpha: f32) -> usize {
        (0..=self.levels())
            .rev()
            .find(|&m| self.alpha(m) >= alpha)
            .unwrap_or(0)
    }

    /// Inference's re-noising of a clean prediction to the next mask of a
    /// schedule: the same formula as [`NoiseSchedule::corrupt`].
    pub fn renoise(&self, x_hat: &Tensor, next_levels: &[u8], eps: &Tensor) -> Result<Tensor> {
        self.corrupt(x_hat, next_levels, eps)
    }

    /// The per-entry `a(m)` as a `[N, T_a]` f32 tensor (what the denoiser's
    /// noise-level embedding reads).
    pub fn alpha_tensor(
        &self,
        levels: &[u8],
        n: usize,
        t: usize,
        dev: &candle_core::Device,
    ) -> Result<Tensor> {
        let a: Vec<f32> = levels.iter().map(|&l| self.alpha(l as usize)).collect();
        Ok(Tensor::from_vec(a, (n, t), dev)?.to_dtype(DType::F32)?)
    }
}
