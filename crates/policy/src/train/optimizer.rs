//! AdamW (Adam with decoupled weight decay), written out so that its
//! moments can be checkpointed and a resumed run continues exactly where
//! it stopped (candle's `AdamW` keeps its moments private).
//!
//! Per variable `w` with gradient `g` at step `t` (from 1):
//! `w <- w (1 - lr wd)`, `m <- b1 m + (1 - b1) g`, `v <- b2 v + (1 - b2) g^2`,
//! `w <- w - lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)`,
//! the same update as candle's `AdamW`.

use std::collections::HashMap;
use std::path::Path;

use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor, Var};
use candle_nn::VarMap;

use crate::error::{Error, Result};

/// AdamW over every variable of a [`VarMap`], in name order.
pub struct AdamW {
    vars: Vec<(String, Var)>,
    first: Vec<Tensor>,
    second: Vec<Tensor>,
    steps: usize,
    /// Decoupled weight decay.
    pub weight_decay: f64,
    /// First-moment decay (0.9).
    pub beta1: f64,
    /// Second-moment decay (0.999).
    pub beta2: f64,
    /// Denominator guard (1e-8).
    pub eps: f64,
}

impl AdamW {
    /// An optimiser of `vars` with zero moments.
    pub fn new(vars: &VarMap, weight_decay: f64) -> Result<Self> {
        let data = vars.data().lock().unwrap_or_else(|p| p.into_inner());
        let mut named: Vec<(String, Var)> =
            data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |v: &Var| v.as_tensor().zeros_like();
        Ok(Self {
            first: named
                .iter()
                .map(|(_, v)| zeros(v))
                .collect::<candle_core::Result<_>>()?,
            second: named
                .iter()
                .map(|(_, v)| zeros(v))
                .collect::<candle_core::Result<_>>()?,
            vars: named,
            steps: 0,
            weight_decay,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        })
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// One update with learning rate `lr`; variables without a gradient in
    /// `grads` are left alone.
    pub fn step(&mut self, grads: &GradStore, lr: f64) -> Result<()> {
        self.steps += 1;
        let t = self.steps as i32;
        let (c1, c2) = (1.0 - self.beta1.powi(t), 1.0 - self.beta2.powi(t));
        for (k, (_, var)) in self.vars.iter().enumerate() {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let m = ((&self.first[k] * self.beta1)? + (g * (1.0 - self.beta1))?)?;
            let v = ((&self.second[k] * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?;
            let decayed = (var.as_tensor() * (1.0 - lr * self.weight_decay))?;
            let update = ((&m / c1)? / ((&v / c2)?.sqrt()? + self.eps)?)?;
            var.set(&(decayed - (update * lr)?)?)?;
            self.first[k] = m;
            self.second[k] = v;
        }
        Ok(())
    }

    /// Writes the moments and the step count to `file` (safetensors:
    /// `m.<name>`, `v.<name>`, `steps`).
    pub fn save(&self, file: &Path) -> Result<()> {
        let mut out: HashMap<String, Tensor> = HashMap::new();
        for (k, (name, _)) in self.vars.iter().enumerate() {
            out.insert(format!("m.{name}"), self.first[k].clone());
            out.insert(format!("v.{name}"), self.second[k].clone());
        }
        out.insert(
            "steps".into(),
            Tensor::new(&[self.steps as u32], &Device::Cpu)?,
        );
        candle_core::safetensors::save(&out, file)?;
        Ok(())
    }

    /// Reads the moments and step count written by [`AdamW::save`]; every
    /// variable's moments must be there with its shape, or nothing changes.
    pub fn load(&mut self, file: &Path) -> Result<()> {
        let err = |detail: String| Error::Checkpoint {
            file: file.display().to_string(),
            detail,
        };
        let t =
            candle_core::safetensors::load(file, &Device::Cpu).map_err(|e| err(e.to_string()))?;
        let mut first = Vec::with_capacity(self.vars.len());
        let mut second = Vec::with_capacity(self.vars.len());
        for (name, var) in &self.vars {
            for (prefix, out) in [("m", &mut first), ("v", &mut second)] {
                let key = format!("{prefix}.{name}");
                match t.get(&key) {
                    None => return Err(err(format!("optimiser tensor {key} is missing"))),
                    Some(x) if x.dims() != var.as_tensor().dims() => {
                        return Err(err(format!(
                            "optimiser tensor {key} has shape {:?}, the model needs {:?}",
                            x.dims(),
                            var.as_tensor().dims()
                        )));
                    }
                    Some(x) => out.push(x.clone()),
                }
            }
        }
        let steps = t
            .get("steps")
            .ok_or_else(|| err("optimiser tensor steps is missing".into()))?
            .to_vec1::<u32>()
            .map_err(|e| err(format!("optimiser tensor steps: {e}")))?;
        let &[steps] = steps.as_slice() else {
            return Err(err("optimiser tensor steps must hold one value".into()));
        };
        self.first = first;
        self.second = second;
        self.steps = steps as usize;
        Ok(())
    }
}
