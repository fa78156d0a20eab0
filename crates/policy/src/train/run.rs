//! A whole training run: scenes from a [`SceneSource`], one optimiser step
//! per batch, a CSV of losses and a PNG loss curve, and checkpoints in an
//! output directory:
//!
//! - `model.safetensors` with `model.safetensors.json` (config, step, seed,
//!   notes) and `model.safetensors.optim` (AdamW moments);
//! - `losses.csv`: `step,total,denoise,predict,grad_norm,lr,samples_per_s,elapsed_s`
//!   (`predict` is `L_p` before the weight lambda);
//! - `loss.png`: the curve of `losses.csv` ([`crate::train::plot`]);
//! - `model.ema.safetensors` (with `ema_decay > 0`, the default): the
//!   moving average of the weights ([`crate::train::ema`]), a checkpoint of its
//!   own: the one to evaluate and ship;
//! - `eval.csv` (with `eval_every > 0`): the learning curve,
//!   `step,collision_rate,offroad_rate,sade,min_sade,seconds`, the
//!   one-step open-loop scores ([`crate::eval`]) of the model at that step
//!   (its averaged weights when the average is on) on a fixed set of
//!   held-out built-in scenes, and its plot `eval.png`.
//!
//! Batch `k` holds scenes `k * batch_size ..`, so a run resumed from a
//! checkpoint sees the scenes, masks and noise an uninterrupted run would.

use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};

use crate::config::MdgConfig;
use crate::data::sources::{BuiltinScenes, SceneSource};
use crate::error::{Error, Result};
use crate::eval::{EvalOptions, Method, open_loop};
use crate::model::mdg::Mdg;
use crate::sampling::schedule::Schedule;
use crate::train::plot::{EvalPoint, LossPoint, write_learning_curve, write_loss_curve};
use crate::train::records::{EvalRow, LossRow, RowWriter, read_rows};
use crate::train::trainer::{Trainer, learning_rate};

/// Settings of [`train`].
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Model and optimiser settings.
    pub config: MdgConfig,
    /// Optimiser steps of the whole run (a resumed run counts the steps
    /// already taken).
    pub steps: usize,
    /// Scenes per batch.
    pub batch_size: usize,
    /// Seed of the initial weights, masks and noise.
    pub seed: u64,
    /// Where checkpoints, the CSV and the PNG go (created if missing).
    pub out_dir: PathBuf,
    /// Write a checkpoint every this many steps (and at the end).
    pub checkpoint_every: usize,
    /// Continue from this checkpoint (written by an earlier run with the
    /// same config) instead of starting afresh.
    pub resume: Option<PathBuf>,
    /// Start a fresh run (step 0, new optimiser) from this checkpoint's
    /// weights instead of random ones: a warm start. Its tensors must have
    /// this run's shapes; its action space and normalisation may differ
    /// (this run's config says what the weights are trained toward).
    pub init: Option<PathBuf>,
    /// Stop (with a checkpoint) after this many seconds of this process.
    pub max_seconds: Option<f64>,
    /// Recorded in the checkpoint's metadata (the data used, the command).
    pub notes: String,
    /// Score the model every this many steps (and at the end) into
    /// `eval.csv`; 0 never.
    pub eval_every: usize,
    /// Held-out built-in scenes of each evaluation (the same every time:
    /// scene `k` is family `k mod 3`, seed `eval_first_seed + k / 3`).
    pub eval_scenes: usize,
    /// Samples per scene of each evaluation.
    pub eval_samples: usize,
    /// Seed of the first held-out scene (far from the training seeds).
    pub eval_first_seed: u64,
    /// Decay of the exponential moving average of the weights kept beside
    /// every checkpoint ([`crate::train::ema`]) and scored by the learning curve;
    /// 0 keeps none.
    pub ema_decay: f64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            config: MdgConfig::cpu_small(),
            steps: 1000,
            batch_size: 4,
            seed: 0,
            out_dir: PathBuf::from("runs/mdg"),
            checkpoint_every: 200,
            resume: None,
            init: None,
            max_seconds: None,
            notes: String::new(),
            eval_every: 0,
            eval_scenes: 24,
            eval_samples: 2,
            eval_first_seed: 1_000_000,
            ema_decay: 0.999,
        }
    }
}

/// One row of `eval.csv`: the one-step open-loop scores of `model` on the
/// run's held-out scenes.
fn learning_curve_row(model: &Mdg, step: usize, opts: &TrainOptions) -> Result<EvalRow> {
    let c = &model.config;
    let start = Instant::now();
    let method = Method::Mdg {
        name: "MDG 1-step".into(),
        schedule: Schedule::one_step(c.agents, c.action_steps(), c.levels as u8),
    };
    let mut held_out = SceneSource::Builtin(BuiltinScenes {
        first_seed: opts.eval_first_seed,
        ..BuiltinScenes::default()
    });
    let eval = EvalOptions {
        scenes: opts.eval_scenes,
        first: 0,
        samples: opts.eval_samples,
        seed: 0,
    };
    let s = &open_loop(model, &[method], &mut held_out, &eval, |_| true)?[0];
    // Rounded as the first runs' files were written.
    let round = |v: f64, places: i32| (v * 10f64.powi(places)).round() / 10f64.powi(places);
    Ok(EvalRow {
        step,
        collision_rate: round(s.collision_rate, 5),
        offroad_rate: round(s.offroad_rate, 5),
        sade: round(s.sade, 4),
        min_sade: round(s.min_sade, 4),
        seconds: round(start.elapsed().as_secs_f64(), 1),
    })
}

/// Batches built ahead of the training step.
const PREFETCH_BATCHES: usize = 2;

/// Reads the rows of an `eval.csv` written by [`train`].
pub fn read_learning_curve(path: &Path) -> Result<Vec<EvalRow>> {
    read_rows(path)
}

/// What a step reports to the caller's progress callback.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Steps taken (after this one).
    pub step: usize,
    /// Steps of the whole run.
    pub steps: usize,
    /// `L_d + lambda L_p` of this step's batch.
    pub total: f32,
    /// `L_d`.
    pub denoise: f32,
    /// `L_p`.
    pub predict: f32,
    /// Gradient norm before clipping.
    pub grad_norm: f32,
    /// Learning rate of this step.
    pub lr: f64,
    /// Training scenes per second over this process's steps.
    pub samples_per_s: f64,
    /// Seconds since this process started training.
    pub elapsed_s: f64,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainSummary {
    /// Steps taken in all (including resumed ones).
    pub step: usize,
    /// The last checkpoint written.
    pub checkpoint: PathBuf,
    /// Whether the run stopped before `steps` (callback or time limit).
    pub stopped_early: bool,
    /// Mean total loss of the last 50 steps.
    pub final_loss: f32,
}

/// The checkpoint of a run in `out_dir`.
pub fn checkpoint_file(out_dir: &Path) -> PathBuf {
    out_dir.join("model.safetensors")
}

/// Reads the rows of a `losses.csv` written by [`train`].
pub fn read_losses(path: &Path) -> Result<Vec<LossRow>> {
    read_rows(path)
}

/// Trains a model on `source` as `opts` say, calling `on_step` after every
/// step (`false` from it stops the run, with a checkpoint).
pub fn train(
    opts: &TrainOptions,
    source: &mut SceneSource,
    mut on_step: impl FnMut(&Progress) -> bool,
) -> Result<TrainSummary> {
    let c = &opts.config;
    c.validate()?;
    if opts.batch_size == 0 || opts.checkpoint_every == 0 {
        return Err(Error::Config(
            "batch_size and checkpoint_every must be positive".into(),
        ));
    }
    if opts.eval_every > 0 && (opts.eval_scenes == 0 || opts.eval_samples == 0) {
        return Err(Error::Config(
            "eval_scenes and eval_samples must be positive when eval_every is".into(),
        ));
    }
    if opts.resume.is_some() && opts.init.is_some() {
        return Err(Error::Config(
            "resume and init exclude each other: a resumed run keeps the weights it was trained to"
                .into(),
        ));
    }
    if !(0.0..1.0).contains(&opts.ema_decay) {
        return Err(Error::Config(format!(
            "ema_decay must be in [0, 1) (0: no average), got {}",
            opts.ema_decay
        )));
    }
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| Error::io(&opts.out_dir, e))?;
    let dev = Device::Cpu;
    let vars = VarMap::new();
    let model = Mdg::new(c, VarBuilder::from_varmap(&vars, DType::F32, &dev))?;
    let mut trainer = Trainer::new(model, vars, opts.seed)?;
    let csv_path = opts.out_dir.join("losses.csv");
    let png_path = opts.out_dir.join("loss.png");
    let ckpt = checkpoint_file(&opts.out_dir);
    // Loss rows of the steps before this process's first.
    let mut rows: Vec<LossRow> = Vec::new();
    if let Some(from) = &opts.resume {
        trainer.resume(from)?;
    }
    if let Some(from) = &opts.init {
        trainer.init_weights(from)?;
    }
    if opts.ema_decay > 0.0 {
        trainer.enable_ema(opts.ema_decay, opts.resume.as_deref())?;
    }
    if opts.resume.is_some() && csv_path.exists() {
        rows = read_losses(&csv_path)?;
        rows.retain(|r| r.step <= trainer.step);
    }
    let mut csv = RowWriter::create(&csv_path, &rows)?;
    let mut points: Vec<LossPoint> = rows.iter().map(LossRow::point).collect();
    // The learning curve: rows of the steps before this process's first kept.
    let eval_path = opts.out_dir.join("eval.csv");
    let mut eval_rows: Vec<EvalRow> = Vec::new();
    let mut eval_csv = if opts.eval_every > 0 {
        if opts.resume.is_some() && eval_path.exists() {
            eval_rows = read_learning_curve(&eval_path)?;
            eval_rows.retain(|r| r.step <= trainer.step);
        }
        Some(RowWriter::create(&eval_path, &eval_rows)?)
    } else {
        None
    };
    let mut last_eval = None;
    let mut evaluate = |trainer: &Trainer, last: &mut Option<usize>| -> Result<()> {
        if let Some(f) = eval_csv.as_mut()
            && *last != Some(trainer.step)
        {
            let row = learning_curve_row(trainer.eval_model(), trainer.step, opts)?;
            f.push(&row)?;
            eval_rows.push(row);
            let points: Vec<EvalPoint> = eval_rows.iter().map(EvalRow::point).collect();
            write_learning_curve(&opts.out_dir.join("eval.png"), &points)?;
            *last = Some(trainer.step);
        }
        Ok(())
    };
    let start = Instant::now();
    let first_step = trainer.step;
    let mut stopped_early = false;
    let save = |trainer: &Trainer, points: &[LossPoint]| -> Result<()> {
        trainer.save(&ckpt, &opts.notes)?;
        if points.len() >= 2 {
            write_loss_curve(&png_path, points)?;
        }
        Ok(())
    };
    let (first, last, batch_size) = (trainer.step, opts.steps, opts.batch_size);
    std::thread::scope(|scope| -> Result<()> {
        // The next batches are built on a thread of their own while the
        // model trains on this one (in order: a pure function of the step).
        let (tx, batches) = std::sync::mpsc::sync_channel(PREFETCH_BATCHES);
        scope.spawn(move || {
            for step in first..last {
                let batch = source.batch(step as u64 * batch_size as u64, batch_size, c);
                let failed = batch.is_err();
                if tx.send(batch).is_err() || failed {
                    return;
                }
            }
        });
        while trainer.step < opts.steps {
            let scenes = batches
                .recv()
                .map_err(|_| Error::Config("the batch builder stopped".into()))??;
            let lr = learning_rate(c, trainer.step);
            let (losses, grad_norm) = trainer.step(&scenes, &dev)?;
            let elapsed = start.elapsed().as_secs_f64();
            let progress = Progress {
                step: trainer.step,
                steps: opts.steps,
                total: losses.denoise + c.prediction_weight * losses.predict,
                denoise: losses.denoise,
                predict: losses.predict,
                grad_norm,
                lr,
                samples_per_s: ((trainer.step - first_step) * opts.batch_size) as f64
                    / elapsed.max(1e-9),
                elapsed_s: elapsed,
            };
            if !progress.total.is_finite() {
                return Err(Error::Config(format!(
                    "the loss became {} at step {} (lower the learning rate); the last checkpoint is {}",
                    progress.total,
                    trainer.step,
                    ckpt.display()
                )));
            }
            csv.push(&LossRow {
                step: progress.step,
                total: progress.total,
                denoise: progress.denoise,
                predict: progress.predict,
                grad_norm: progress.grad_norm,
                lr: progress.lr,
                // Rounded as the first runs' files were written.
                samples_per_s: (progress.samples_per_s * 1e3).round() / 1e3,
                elapsed_s: (progress.elapsed_s * 10.0).round() / 10.0,
            })?;
            points.push(LossPoint {
                step: progress.step,
                total: progress.total,
                denoise: progress.denoise,
                predict: progress.predict,
            });
            let go_on = on_step(&progress);
            let out_of_time = opts.max_seconds.is_some_and(|m| elapsed >= m);
            if !go_on || out_of_time {
                stopped_early = trainer.step < opts.steps;
                break;
            }
            if trainer.step.is_multiple_of(opts.checkpoint_every) {
                save(&trainer, &points)?;
            }
            if opts.eval_every > 0 && trainer.step.is_multiple_of(opts.eval_every) {
                evaluate(&trainer, &mut last_eval)?;
            }
        }
        Ok(())
    })?;
    save(&trainer, &points)?;
    if opts.eval_every > 0 {
        evaluate(&trainer, &mut last_eval)?;
    }
    let tail = &points[points.len().saturating_sub(50)..];
    let final_loss = if tail.is_empty() {
        f32::NAN
    } else {
        tail.iter().map(|p| p.total).sum::<f32>() / tail.len() as f32
    };
    Ok(TrainSummary {
        step: trainer.step,
        checkpoint: ckpt,
        stopped_early,
        final_loss,
    })
}
