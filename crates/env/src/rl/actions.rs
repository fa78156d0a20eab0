//! Normalised actions: each component in `[-1, 1]`, scaled piecewise
//! linearly so that 0 is the physical 0, +1 the model's upper bound and -1
//! its lower bound. Finite values outside `[-1, 1]` are clipped (Gaussian
//! policies produce them routinely); non-finite values are errors.

use crate::dynamics::{Action, DynamicsModel};
use crate::error::{Error, Result};

/// The scaling of one dynamics model's actions.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionScale {
    lo: Vec<f32>,
    hi: Vec<f32>,
}

impl ActionScale {
    /// The scaling for `model`; the `state` model has unbounded actions and is rejected.
    pub fn new(model: &DynamicsModel) -> Result<Self> {
        let (lo, hi) = model.bounds();
        if lo.iter().chain(&hi).any(|v| !v.is_finite()) {
            return Err(Error::Config(format!(
                "the {} dynamics model has unbounded actions, which cannot be normalised: use {}",
                model.name(),
                DynamicsModel::NORMALISABLE.join(", ")
            )));
        }
        Ok(Self { lo, hi })
    }

    /// Number of action components.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// Physical lower and upper bounds, `[dim]` each.
    pub fn physical_bounds(&self) -> (&[f32], &[f32]) {
        (&self.lo, &self.hi)
    }

    /// The physical action of normalised `a` (`[dim]`, finite).
    pub fn to_physical(&self, a: &[f32]) -> Action {
        let mut out: Action = [0.0; 4];
        for (k, &v) in a.iter().enumerate().take(self.dim()) {
            let v = v.clamp(-1.0, 1.0);
            out[k] = if v >= 0.0 {
                v * self.hi[k]
            } else {
                -v * self.lo[k]
            };
        }
        out
    }

    /// The normalised action of physical `a` (inverse of [`ActionScale::to_physical`] within bounds).
    pub fn to_normalised(&self, a: &Action) -> Vec<f32> {
        (0..self.dim())
            .map(|k| {
                let v = a[k];
                let r = if v >= 0.0 {
                    v / self.hi[k]
                } else {
                    -v / self.lo[k]
                };
                if r.is_finite() {
                    r.clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// The normalised action that brakes as hard as the model allows with
    /// no turning (what finished agents do): -1 on the first component for
    /// unicycle, bicycle and curvature, all zero for delta.
    pub fn brake(&self, model: &DynamicsModel) -> Vec<f32> {
        let mut a = vec![0.0; self.dim()];
        if matches!(
            model,
            DynamicsModel::Unicycle(_) | DynamicsModel::Bicycle(_) | DynamicsModel::Curvature(_)
        ) {
            a[0] = -1.0;
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_is_zero_and_ends_are_bounds() {
        let m = DynamicsModel::default();
        let sc = ActionScale::new(&m).unwrap();
        let (lo, hi) = m.bounds();
        assert_eq!(sc.to_physical(&[0.0, 0.0])[..2], [0.0, 0.0]);
        assert_eq!(sc.to_physical(&[1.0, -1.0])[..2], [hi[0], lo[1]]);
        assert_eq!(sc.to_physical(&[7.0, -9.0])[..2], [hi[0], lo[1]], "clipped");
        let back = sc.to_normalised(&sc.to_physical(&[0.25, -0.5]));
        assert!((back[0] - 0.25).abs() < 1e-6 && (back[1] + 0.5).abs() < 1e-6);
        assert!(ActionScale::new(&DynamicsModel::State).is_err());
    }
}
