//! The differentiable dynamics layer: normalised actions to states, the
//! same model as the simulator's (`mdgsim_env::dynamics`, unicycle or
//! curvature as the config's [`ActionSpace`] says), step for step:
//! `v' = clamp(v + a dt)`, `heading' = heading + w dt` with `w` the yaw-rate
//! action (unicycle) or `clamp(v' clamp(k, +-k_max(length)), +-w_max)`
//! (curvature), then the position moves `v' dt` along `heading'`; the speed
//! is read back from the velocity vector at each step, as the simulator
//! does. Each action is held for `chunk` simulator steps of [`DT`].
//! Headings are wrapped into `[-pi, pi)` with the simulator's arithmetic
//! (the wrap's offset is piecewise constant, so the gradient passes through
//! unchanged).

use candle_core::{D, Tensor};
use mdgsim_env::dynamics::{CurvatureConfig, DT, UnicycleConfig};

use crate::config::{ActionSpace, MdgConfig};
use crate::error::{Error, Result};

/// `mdgsim_env::geometry::wrap_angle` elementwise, bit for bit for
/// `|a| < 3 pi`: `(a + pi) mod 2 pi - pi`, where the subtraction of the
/// multiple of 2 pi is exact in that range (as `rem_euclid`'s remainder is).
fn wrap_angle(a: &Tensor) -> Result<Tensor> {
    use std::f64::consts::{PI, TAU};
    let y = (a + PI)?;
    let r = (&y - (y.affine(1.0 / TAU, 0.0)?.floor()? * TAU)?)?;
    let w = (r - PI)?;
    // rem_euclid can round up to 2 pi for tiny negative inputs.
    let over = w.ge(PI as f32 as f64)?;
    Ok(over.where_cond(&(&w - TAU)?, &w)?)
}

/// `mdgsim_env::dynamics::wrap_outside` elementwise: [`wrap_angle`] only
/// where `a` lies outside `[-pi, pi)`.
fn wrap_outside(a: &Tensor) -> Result<Tensor> {
    use std::f32::consts::PI;
    let inside = a.ge(-PI as f64)?.mul(&a.lt(PI as f64)?)?;
    Ok(inside.where_cond(a, &wrap_angle(a)?)?)
}

/// The bounds of the layer's model: the simulator's defaults.
#[derive(Clone, Debug, PartialEq)]
enum Bounds {
    Unicycle(UnicycleConfig),
    Curvature(CurvatureConfig),
}

/// Actions to states for a batch of agents.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicsLayer {
    bounds: Bounds,
    chunk: usize,
    mean: [f32; 2],
    std: [f32; 2],
}

impl DynamicsLayer {
    /// The layer for `config` (action space, chunk, action normalisation)
    /// with the simulator's default bounds of that model.
    pub fn new(config: &MdgConfig) -> Self {
        Self {
            bounds: match config.actions {
                ActionSpace::Unicycle => Bounds::Unicycle(UnicycleConfig::default()),
                ActionSpace::Curvature => Bounds::Curvature(CurvatureConfig::default()),
            },
            chunk: config.chunk,
            mean: config.action_mean,
            std: config.action_std,
        }
    }

    /// Physical actions `[..., 2]` (m/s^2 and rad/s or 1/m) of normalised ones.
    pub fn denormalise(&self, actions: &Tensor) -> Result<Tensor> {
        let dev = actions.device();
        let std = Tensor::new(&self.std, dev)?.to_dtype(actions.dtype())?;
        let mean = Tensor::new(&self.mean, dev)?.to_dtype(actions.dtype())?;
        Ok(actions.broadcast_mul(&std)?.broadcast_add(&mean)?)
    }

    /// Rolls normalised `actions` `[N, T_a, 2]` out from `state` `[N, 4]`
    /// (x, y, heading, signed speed) of agents `lengths` `[N]` metres long
    /// (the curvature bound's class; unused by the unicycle); returns the
    /// states after each action step, `[N, T_a, 4]`. Differentiable in the
    /// state and the actions (inside the bounds).
    pub fn rollout(&self, state: &Tensor, lengths: &Tensor, actions: &Tensor) -> Result<Tensor> {
        self.roll(state, lengths, actions, false)
    }

    /// Like [`DynamicsLayer::rollout`], with the state after every
    /// simulator step: `[N, T_a * chunk, 4]`.
    pub fn rollout_every_step(
        &self,
        state: &Tensor,
        lengths: &Tensor,
        actions: &Tensor,
    ) -> Result<Tensor> {
        self.roll(state, lengths, actions, true)
    }

    fn roll(
        &self,
        state: &Tensor,
        lengths: &Tensor,
        actions: &Tensor,
        every_step: bool,
    ) -> Result<Tensor> {
        let (n, t_a, c) = actions.dims3()?;
        if c != 2 || state.dims() != [n, 4] || lengths.dims() != [n] {
            return Err(Error::Shape {
                what: "dynamics rollout (state, lengths, actions)".into(),
                expected: format!("[{n}, 4], [{n}] and [N, T_a, 2]"),
                got: format!(
                    "{:?}, {:?} and {:?}",
                    state.dims(),
                    lengths.dims(),
                    actions.dims()
                ),
            });
        }
        let phys = self.denormalise(actions)?;
        let (max_decel, max_accel, max_speed, max_reverse_speed, max_yaw_rate) = match &self.bounds
        {
            Bounds::Unicycle(b) => (
                b.max_decel,
                b.max_accel,
                b.max_speed,
                b.max_reverse_speed,
                b.max_yaw_rate,
            ),
            Bounds::Curvature(b) => (
                b.max_decel,
                b.max_accel,
                b.max_speed,
                b.max_reverse_speed,
                b.max_yaw_rate,
            ),
        };
        let accel = phys
            .narrow(D::Minus1, 0, 1)?
            .squeeze(D::Minus1)?
            .clamp(-max_decel, max_accel)?;
        let second = phys.narrow(D::Minus1, 1, 1)?.squeeze(D::Minus1)?;
        // Unicycle: the yaw rate, clipped. Curvature: the curvature clipped
        // to each agent's bound, `1 / max(min_radius, radius_per_length L)`.
        let turn = match &self.bounds {
            Bounds::Unicycle(_) => second.clamp(-max_yaw_rate, max_yaw_rate)?,
            Bounds::Curvature(b) => {
                let k_max = lengths
                    .affine(b.radius_per_length as f64, 0.0)?
                    .maximum(b.min_radius as f64)?
                    .recip()?
                    .unsqueeze(1)?
                    .broadcast_as(second.shape())?
                    .contiguous()?;
                second.minimum(&k_max)?.maximum(&k_max.neg()?)?
            }
        };
        let curvature = matches!(self.bounds, Bounds::Curvature(_));
        let col = |k: usize| state.narrow(1, k, 1).and_then(|x| x.squeeze(1));
        let (mut x, mut y, mut h, v0) = (col(0)?, col(1)?, col(2)?, col(3)?);
        // Like the simulator, carry the velocity vector and read the signed
        // speed back from it at each step (so that rounding agrees too).
        let (mut vx, mut vy) = ((&v0 * h.cos()?)?, (&v0 * h.sin()?)?);
        let mut v = v0;
        let dt = DT as f64;
        let mut out = Vec::with_capacity(t_a);
        for k in 0..t_a {
            let a = accel.narrow(1, k, 1)?.squeeze(1)?;
            let turn_k = turn.narrow(1, k, 1)?.squeeze(1)?;
            for _ in 0..self.chunk {
                let speed = ((&vx * h.cos()?)? + (&vy * h.sin()?)?)?;
                v = (speed + (&a * dt)?)?.clamp(-max_reverse_speed, max_speed)?;
                h = if curvature {
                    let w = (&v * &turn_k)?.clamp(-max_yaw_rate, max_yaw_rate)?;
                    wrap_outside(&(h + (w * dt)?)?)?
                } else {
                    wrap_angle(&(h + (&turn_k * dt)?)?)?
                };
                let (cos, sin) = (h.cos()?, h.sin()?);
                x = (x + ((&v * &cos)? * dt)?)?;
                y = (y + ((&v * &sin)? * dt)?)?;
                vx = (&v * cos)?;
                vy = (&v * sin)?;
                if every_step {
                    out.push(Tensor::stack(&[&x, &y, &h, &v], 1)?);
                }
            }
            if !every_step {
                out.push(Tensor::stack(&[&x, &y, &h, &v], 1)?);
            }
        }
        Ok(Tensor::stack(&out, 1)?)
    }
}
