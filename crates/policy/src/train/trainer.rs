//! Training: AdamW with linear warm-up and step decay of the learning
//! rate, gradient-norm clipping (candle has none), training masks and
//! noise drawn from a generator seeded by (run seed, step), so that a run
//! resumed from a checkpoint continues exactly as if it had not stopped.

use std::path::Path;

use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor};
use candle_nn::VarMap;
use mdgsim_env::rng::Rng;

use crate::config::MdgConfig;
use crate::data::scene::SceneTensors;
use crate::error::Result;
use crate::model::checkpoint::{self, Metadata};
use crate::model::masks::training_masks;
use crate::model::mdg::{Losses, Mdg, Normalisers, Prepared};
use crate::train::ema::Ema;
use crate::train::optimizer::AdamW;

/// Shards of a training batch (see [`Trainer::step`]): fixed, so that a
/// step does not depend on the machine's number of cores.
pub const SHARDS: usize = 2;

/// Sizes of the shards of a batch of `batch` scenes: [`SHARDS`] nearly
/// equal runs of consecutive scenes (fewer for a smaller batch).
pub fn shard_sizes(batch: usize) -> Vec<usize> {
    let k = SHARDS.min(batch).max(1);
    (0..k)
        .map(|i| batch / k + usize::from(i < batch % k))
        .collect()
}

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
        let mut normal = |sd: f32| rng.normal_with_sd(sd);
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
    /// The average of the weights, when on ([`Trainer::enable_ema`]).
    pub ema: Option<Ema>,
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
            ema: None,
        })
    }

    /// Keeps an exponential moving average of the weights with `decay`
    /// from now on: the one saved beside `resumed_from` when there is one,
    /// else starting at the current weights.
    pub fn enable_ema(&mut self, decay: f64, resumed_from: Option<&Path>) -> Result<()> {
        let ema = Ema::new(&self.model, &self.vars, decay)?;
        if let Some(file) = resumed_from {
            ema.load_beside(file)?;
        }
        self.ema = Some(ema);
        Ok(())
    }

    /// The model to evaluate: on the averaged weights when the average is on.
    pub fn eval_model(&self) -> &Mdg {
        self.ema.as_ref().map_or(&self.model, |e| &e.model)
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
        if let Some(ema) = &self.ema {
            ema.save(file, &meta)?;
        }
        self.opt.save(&optimiser_path(file))
    }

    /// Continues from a checkpoint written by [`Trainer::save`] with this
    /// trainer's config: weights, optimiser moments, step and seed. The
    /// checkpoint's config must describe the same model
    /// ([`MdgConfig::same_model`]); this trainer's optimiser settings
    /// (learning rate and its schedule, weight decay, clipping) apply from
    /// here on, and are what its checkpoints record.
    pub fn resume(&mut self, file: &Path) -> Result<()> {
        let meta = checkpoint::read_metadata(file)?;
        if !meta.config.same_model(&self.model.config) {
            return Err(crate::Error::Checkpoint {
                file: file.display().to_string(),
                detail:
                    "its config differs from this run's (resume with the same preset and model settings)"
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

    /// Replaces the weights with `file`'s (same tensor shapes; the config
    /// may differ in anything that does not change a shape, such as the
    /// action space), keeping the fresh optimiser and step 0.
    pub fn init_weights(&mut self, file: &Path) -> Result<()> {
        checkpoint::load(&self.vars, file)
    }

    /// One optimiser step on `scenes`; returns the losses before the step
    /// and the gradient norm before clipping.
    ///
    /// The batch is cut into [`SHARDS`] shards of consecutive scenes whose
    /// forward and backward passes run on threads of their own (a step is
    /// hundreds of small operations, most on one thread, so two shards keep
    /// both cores of a laptop busy); the shards' losses are normalised by
    /// the whole batch's counts and their gradients added in shard order,
    /// so the step is the same on any number of cores.
    pub fn step(&mut self, scenes: &[SceneTensors], dev: &Device) -> Result<(Losses, f32)> {
        let c = self.model.config.clone();
        let (per_scene, ta) = (c.agents * c.action_steps(), c.action_steps());
        // One mask per scene (rates spread over the batch), rows stacked.
        let mut rng = Rng::new(self.seed, 0x7472_6169_0000_0000 ^ self.step as u64);
        let levels: Vec<u8> = training_masks(scenes.len(), c.agents, ta, c.levels as u8, &mut rng)
            .into_iter()
            .flat_map(|m| m.mask.levels)
            .collect();
        let noise: Vec<f32> = (0..scenes.len() * per_scene * 2)
            .map(|_| rng.normal())
            .collect();
        let sizes = shard_sizes(scenes.len());
        let shards = self.model.prepare_shards(scenes, &sizes, dev)?;
        let mut norm = Normalisers {
            steps: 0.0,
            agents: 0.0,
        };
        for p in &shards {
            norm = norm.plus(p.counts()?);
        }
        let norm = norm.clamped();
        let (model, seed, step) = (&self.model, self.seed, self.step as u64);
        let run = |k: usize, p: &Prepared| -> Result<(Losses, GradStore)> {
            let first: usize = sizes[..k].iter().sum();
            let (a, b) = (first * per_scene, (first + sizes[k]) * per_scene);
            let rows = sizes[k] * c.agents;
            let eps = Tensor::from_vec(noise[a * 2..b * 2].to_vec(), (rows, ta, 2), dev)?;
            // Dropout (where configured) only for this shard's forward pass.
            model.set_training(Some((seed, step ^ ((k as u64) << 56))));
            let losses = model.loss_normalised(p, &levels[a..b], &eps, norm);
            model.set_training(None);
            let losses = losses?;
            let grads = losses.total.backward()?;
            Ok((losses, grads))
        };
        let results: Vec<Result<(Losses, GradStore)>> = std::thread::scope(|scope| {
            let handles: Vec<_> = shards
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, p)| scope.spawn(move || run(k, p)))
                .collect();
            let mut out = vec![run(0, &shards[0])];
            out.extend(handles.into_iter().map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(crate::Error::Config("a training shard panicked".into()))
                })
            }));
            out
        });
        let mut results = results.into_iter().collect::<Result<Vec<_>>>()?.into_iter();
        let (mut losses, mut grads) = results.next().expect("at least one shard");
        let data = self
            .vars
            .data()
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for (l, g) in results {
            losses.total = (&losses.total + &l.total)?;
            losses.denoise += l.denoise;
            losses.predict += l.predict;
            for n in &names {
                let v = data[*n].as_tensor();
                let sum = match (grads.get(v), g.get(v)) {
                    (Some(a), Some(b)) => (a + b)?,
                    (None, Some(b)) => b.clone(),
                    _ => continue,
                };
                grads.insert(v, sum);
            }
        }
        // Clip the global gradient norm (variables in name order).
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
        if let Some(ema) = &self.ema {
            ema.update(&self.vars)?;
        }
        self.step += 1;
        Ok((losses, norm as f32))
    }
}
