//! The differentiable unicycle layer: normalised actions to states, the
//! same model as the simulator's (`mdgsim_env::dynamics`, unicycle), step
//! for step: `v' = clamp(v + a dt)`, `heading' = heading + w dt`, then the
//! position moves `v' dt` along `heading'`; the speed is read back from the
//! velocity vector at each step, as the simulator does. Each action is held for `chunk`
//! simulator steps of [`DT`]. Headings are wrapped into `[-pi, pi)` with the
//! simulator's arithmetic (the wrap's offset is piecewise constant, so the
//! gradient passes through unchanged).

use candle_core::{D, Tensor};
use mdgsim_env::dynamics::{DT, UnicycleConfig};

use crate::config::MdgConfig;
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

/// Actions to states for a batch of agents.
#[derive(Clone, Debug, PartialEq)]
pub struct UnicycleLayer {
    bounds: UnicycleConfig,
    chunk: usize,
    mean: [f32; 2],
    std: [f32; 2],
}

impl UnicycleLayer {
    /// The layer for `config` (chunk, action normalisation) with the
    /// simulator's default unicycle bounds.
    pub fn new(config: &MdgConfig) -> Self {
        Self {
            bounds: UnicycleConfig::default(),
            chunk: config.chunk,
            mean: config.action_mean,
            std: config.action_std,
        }
    }

    /// Physical actions `[..., 2]` (m/s^2, rad/s) of normalised ones.
    pub fn denormalise(&self, actions: &Tensor) -> Result<Tensor> {
        let dev = actions.device();
        let std = Tensor::new(&self.std, dev)?.to_dtype(actions.dtype())?;
        let mean = Tensor::new(&self.mean, dev)?.to_dtype(actions.dtype())?;
        Ok(actions.broadcast_mul(&std)?.broadcast_add(&mean)?)
    }

    /// Rolls normalised `actions` `[N, T_a, 2]` out from `state` `[N, 4]`
    /// (x, y, heading, signed speed); returns the states after each action
    /// step, `[N, T_a, 4]`. Differentiable in both inputs (inside the bounds).
    pub fn rollout(&self, state: &Tensor, actions: &Tensor) -> Result<Tensor> {
        self.roll(state, actions, false)
    }

    /// Like [`UnicycleLayer::rollout`], with the state after every
    /// simulator step: `[N, T_a * chunk, 4]`.
    pub fn rollout_every_step(&self, state: &Tensor, actions: &Tensor) -> Result<Tensor> {
        self.roll(state, actions, true)
    }

    fn roll(&self, state: &Tensor, actions: &Tensor, every_step: bool) -> Result<Tensor> {
        let (n, t_a, c) = actions.dims3()?;
        if c != 2 || state.dims() != [n, 4] {
            return Err(Error::Shape {
                what: "unicycle rollout (state, actions)".into(),
                expected: format!("[{n}, 4] and [N, T_a, 2]"),
                got: format!("{:?} and {:?}", state.dims(), actions.dims()),
            });
        }
        let b = &self.bounds;
        let phys = self.denormalise(actions)?;
        let accel = phys
            .narrow(D::Minus1, 0, 1)?
            .squeeze(D::Minus1)?
            .clamp(-b.max_decel, b.max_accel)?;
        let yaw = phys
            .narrow(D::Minus1, 1, 1)?
            .squeeze(D::Minus1)?
            .clamp(-b.max_yaw_rate, b.max_yaw_rate)?;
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
            let w = yaw.narrow(1, k, 1)?.squeeze(1)?;
            for _ in 0..self.chunk {
                let speed = ((&vx * h.cos()?)? + (&vy * h.sin()?)?)?;
                v = (speed + (&a * dt)?)?.clamp(-b.max_reverse_speed, b.max_speed)?;
                h = wrap_angle(&(h + (&w * dt)?)?)?;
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
