//! Training: AdamW with linear warm-up and step decay of the learning
//! rate, gradient-norm clipping (candle has none), training masks and
//! noise drawn from a generator seeded by (run seed, step), so that a run
//! resumed from a checkpoint continues exactly as if it had not stopped.

use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::VarMap;
use mdgsim_env::builtin::rng::Rng;

use crate::checkpoint::{self, Metadata};
use crate::config::MdgConfig;
use crate::error::Result;
use crate::masks::training_masks;
use crate::model::{Losses, Mdg};
use crate::optimizer::AdamW;
use crate::scene::SceneTensors;

/// The learning rate at optimiser step `step`: linear warm-up over
/// `warmup_steps`, then times `lr_decay` every `lr_decay_every` steps.
pub fn learning_rate(c: &MdgConfig, step: usize) -> f64 {
    let warm = ((step + 1) as f64 / c.warmup_steps.max(1) as f64).min(1.0);
    let decays = step / c.lr_decay_every.max(1);
    c.learning_rate * warm * c.lr_decay.powi(decays as i32)
}

/// Re-draws every variable of `vars` from `seed` (candle's CPU generator
/// cannot be seeded), in name order, with candle's own initial
/// distributions: linear weights `[out, in]` Kaiming normal
/// (`sd = sqrt(2 / in)`), linear biases uniform in `+-1 / sqrt(in)`,
/// other random variables (embeddings, Fourier frequencies) standard
/// normal; constant ones (norm scales and shifts) are kept. Initialisation
/// becomes reproducible.
pub fn seed_variables(vars: &VarMap, seed: u64) -> Result<()> {
    let mut rng = Rng::new(seed, 0x696e_6974);
    let data = vars.data().lock().unwrap_or_else(|p| p.into_inner());
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let t = data[name].as_tensor();
        let values: Vec<f32> = t.flatten_all()?.to_vec1::<f32>()?;
        if values.windows(2).all(|w| w[0] == w[1]) {
            continue;
        }
        let dims = t.dims().to_vec();
        let fan_in = |w: &str| {
            data.get(w)
                .map(|v| v.as_tensor().dims())
                .and_then(|d| d.get(1).copied())
        };
        let weight = name.strip_suffix(".bias").map(|p| format!("{p}.weight"));
        let mut normal = |sd: f32| {
            let (u, w) = (rng.unit().max(1e-7), rng.unit());
            sd * (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * w).cos()
        };
        let fresh: Vec<f32> = if name.ends_with(".weight") && dims.len() == 2 {
            let sd = (2.0 / dims[1] as f32).sqrt();
            (0..values.len()).map(|_| normal(sd)).collect()
        } else if let Some(inp) = weight.as_deref().and_then(fan_in) {
            let bound = 1.0 / (inp as f32).sqrt();
            (0..values.len())
                .map(|_| rng.range(-bound, bound))
                .collect()
        } else {
            (0..values.len()).map(|_| normal(1.0)).collect()
        };
        data[name].set(&Tensor::from_vec(fresh, t.shape(), t.device())?)?;
    }
    Ok(())
}

/// A model, its variables and optimiser, and the step count.
pub struct Trainer {
    /// The model.
    pub model: Mdg,
    /// Its variables.
    pub vars: VarMap,
    opt: AdamW,
    /// Optimiser steps taken.
    pub step: usize,
    /// Seed of the run.
    pub seed: u64,
}

/// `<file>.optim` (the optimiser's moments beside a checkpoint).
pub fn optimiser_path(file: &Path) -> std::path::PathBuf {
    let mut p = file.as_os_str().to_owned();
    p.push(".optim");
    std::path::PathBuf::from(p)
}

impl Trainer {
    /// A trainer of `model` (whose variables live in `vars`, re-drawn from
    /// `seed` by [`seed_variables`]), seeded.
    pub fn new(model: Mdg, vars: VarMap, seed: u64) -> Result<Self> {
        seed_variables(&vars, seed)?;
        let opt = AdamW::new(&vars, model.config.weight_decay)?;
        Ok(Self {
            model,
            vars,
            opt,
            step: 0,
            seed,
        })
    }

    /// Writes the weights to `file`, the metadata (config, step, seed,
    /// `notes`) to `<file>.json` and the optimiser's moments to
    /// `<file>.optim`.
    pub fn save(&self, file: &Path, notes: &str) -> Result<()> {
        let meta = Metadata {
            config: self.model.config.clone(),
            step: self.step,
            seed: self.seed,
            notes: notes.to_string(),
            checksum: None,
        };
        checkpoint::save(&self.vars, &meta, file)?;
        self.opt.save(&optimiser_path(file))
    }

    /// Continues from a checkpoint written by [`Trainer::save`] with this
    /// trainer's config: weights, optimiser moments, step and seed. The
    /// checkpoint's config must equal this one.
    pub fn resume(&mut self, file: &Path) -> Result<()> {
        let meta = checkpoint::read_metadata(file)?;
        if meta.config != self.model.config {
            return Err(crate::Error::Checkpoint {
                file: file.display().to_string(),
                detail:
                    "its config differs from this run's (resume with the same preset and settings)"
                        .into(),
            });
        }
        let mut opt = AdamW::new(&self.vars, self.model.config.weight_decay)?;
        opt.load(&optimiser_path(file))?;
        checkpoint::load(&self.vars, file)?;
        self.opt = opt;
        self.step = meta.step;
        self.seed = meta.seed;
        Ok(())
    }

    /// One optimiser step on `scenes`; returns the losses before the step
    /// and the gradient norm before clipping.
    pub fn step(&mut self, scenes: &[SceneTensors], dev: &Device) -> Result<(Losses, f32)> {
        let c = self.model.config.clone();
        let (rows, ta) = (scenes.len() * c.agents, c.action_steps());
        let p = self.model.prepare(scenes, dev)?;
        // One mask per scene (rates spread over the batch), rows stacked.
        let mut rng = Rng::new(self.seed, 0x7472_6169_0000_0000 ^ self.step as u64);
        let levels: Vec<u8> = training_masks(scenes.len(), c.agents, ta, c.levels as u8, &mut rng)
            .into_iter()
            .flat_map(|m| m.mask.levels)
            .collect();
        let noise: Vec<f32> = (0..rows * ta * 2)
            .map(|_| {
                let (u, w) = (rng.unit().max(1e-7), rng.unit());
                (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * w).cos()
            })
            .collect();
        let eps = Tensor::from_vec(noise, (rows, ta, 2), dev)?;
        // Dropout (where configured) only for this step's forward pass.
        self.model.set_training(Some((self.seed, self.step as u64)));
        let losses = self.model.loss(&p, &levels, &eps);
        self.model.set_training(None);
        let losses = losses?;
        let mut grads = losses.total.backward()?;
        // Clip the global gradient norm (variables in name order).
        let data = self
            .vars
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        let mut sq = 0.0f64;
        for n in &names {
            if let Some(g) = grads.get(data[*n].as_tensor()) {
                sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
            }
        }
        let norm = sq.sqrt();
        if norm > c.grad_clip {
            let scale = c.grad_clip / norm;
            for n in &names {
                let v = data[*n].as_tensor();
                if let Some(g) = grads.get(v) {
                    let scaled = (g * scale)?;
                    grads.insert(v, scaled);
                }
            }
        }
        self.opt.step(&grads, learning_rate(&c, self.step))?;
        self.step += 1;
        Ok((losses, norm as f32))
    }
}
