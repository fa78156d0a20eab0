//! An exponential moving average (EMA) of the weights over training
//! steps, `w_ema <- d w_ema + (1 - d) w` after every optimiser step, the
//! weights that diffusion-style generators are evaluated and shipped with:
//! at small batches the raw weights move far between steps, their average
//! does not (the measured swing of the learning curve: docs/mdg.md).
//!
//! The average starts at the weights it is created from (a new run's
//! initial weights, or a resumed checkpoint's when that has no average
//! beside it) and is written beside each checkpoint as a checkpoint of its
//! own, `<name>.ema.safetensors` with its `.json`, loadable like any other.

use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Var};
use candle_nn::{VarBuilder, VarMap};

use crate::error::{Error, Result};
use crate::model::checkpoint::{self, Metadata};
use crate::model::mdg::Mdg;

/// The average of a model's weights and a model that reads it.
pub struct Ema {
    decay: f64,
    vars: VarMap,
    /// A model on the averaged weights (shares them: always current).
    pub model: Mdg,
}

/// `<stem>.ema.safetensors` beside a checkpoint `<stem>.safetensors`.
pub fn ema_path(checkpoint: &Path) -> PathBuf {
    let stem = checkpoint
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    checkpoint.with_file_name(format!("{stem}.ema.safetensors"))
}

/// The variables of `vars` in name order.
fn sorted(vars: &VarMap) -> Vec<(String, Var)> {
    let data = vars.data().lock().unwrap_or_else(|p| p.into_inner());
    let mut v: Vec<(String, Var)> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

impl Ema {
    /// An average with `decay` in `(0, 1)` starting at the weights of
    /// `model` (whose variables are `vars`).
    pub fn new(model: &Mdg, vars: &VarMap, decay: f64) -> Result<Self> {
        if !(decay > 0.0 && decay < 1.0) {
            return Err(Error::Config(format!(
                "the EMA decay must be in (0, 1), got {decay}"
            )));
        }
        let shadow = VarMap::new();
        {
            let mut data = shadow.data().lock().unwrap_or_else(|p| p.into_inner());
            for (name, var) in sorted(vars) {
                data.insert(name, Var::from_tensor(&var.as_tensor().copy()?)?);
            }
        }
        let ema_model = Mdg::new(
            &model.config,
            VarBuilder::from_varmap(&shadow, DType::F32, &Device::Cpu),
        )?;
        Ok(Self {
            decay,
            vars: shadow,
            model: ema_model,
        })
    }

    /// The decay per step.
    pub fn decay(&self) -> f64 {
        self.decay
    }

    /// One step of the average towards the current weights `vars`.
    pub fn update(&self, vars: &VarMap) -> Result<()> {
        let shadow = self.vars.data().lock().unwrap_or_else(|p| p.into_inner());
        for (name, var) in sorted(vars) {
            let Some(s) = shadow.get(&name) else {
                return Err(Error::Config(format!(
                    "the EMA has no variable {name:?} (built for another model)"
                )));
            };
            let next =
                ((s.as_tensor() * self.decay)? + (var.as_tensor() * (1.0 - self.decay))?)?.detach();
            s.set(&next)?;
        }
        Ok(())
    }

    /// Writes the average as a checkpoint at [`ema_path`]`(checkpoint)`
    /// with `meta` (its notes say that it is the average).
    pub fn save(&self, checkpoint: &Path, meta: &Metadata) -> Result<()> {
        let mut meta = meta.clone();
        meta.notes = format!(
            "{}{}EMA of the weights (decay {})",
            meta.notes,
            if meta.notes.is_empty() { "" } else { "; " },
            self.decay
        );
        checkpoint::save(&self.vars, &meta, &ema_path(checkpoint))
    }

    /// Loads the average written beside `checkpoint`, if there is one;
    /// returns whether there was.
    pub fn load_beside(&self, checkpoint: &Path) -> Result<bool> {
        let path = ema_path(checkpoint);
        if !path.exists() {
            return Ok(false);
        }
        checkpoint::load(&self.vars, &path)?;
        Ok(true)
    }
}
