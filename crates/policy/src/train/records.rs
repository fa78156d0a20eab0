//! The CSV records of a training run, typed and read and written with the
//! `csv` crate: `losses.csv` ([`LossRow`], one per optimiser step) and
//! `eval.csv` ([`EvalRow`], the learning curve). A row that does not parse
//! is an error naming the file and line.

use std::fs::File;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Result};
use crate::train::plot::{EvalPoint, LossPoint};

/// One optimiser step of `losses.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct LossRow {
    /// Steps taken (after this one).
    pub step: usize,
    /// `L_d + lambda L_p` of the step's batch.
    pub total: f32,
    /// `L_d`.
    pub denoise: f32,
    /// `L_p`.
    pub predict: f32,
    /// Gradient norm before clipping.
    pub grad_norm: f32,
    /// Learning rate of the step.
    pub lr: f64,
    /// Training scenes per second of the process that took the step.
    pub samples_per_s: f64,
    /// Seconds since that process started training.
    pub elapsed_s: f64,
}

impl LossRow {
    /// The row as a point of the loss curve.
    pub fn point(&self) -> LossPoint {
        LossPoint {
            step: self.step,
            total: self.total,
            denoise: self.denoise,
            predict: self.predict,
        }
    }
}

/// One evaluation of `eval.csv`: one-step open-loop scores on held-out scenes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct EvalRow {
    /// Optimiser steps taken when evaluated.
    pub step: usize,
    /// Collision rate (0..1).
    pub collision_rate: f64,
    /// Off-road rate (0..1).
    pub offroad_rate: f64,
    /// SADE (m).
    pub sade: f64,
    /// minSADE (m).
    pub min_sade: f64,
    /// Seconds the evaluation took.
    pub seconds: f64,
}

impl EvalRow {
    /// The row as a point of the learning curve.
    pub fn point(&self) -> EvalPoint {
        EvalPoint {
            step: self.step,
            collision_rate: self.collision_rate,
            offroad_rate: self.offroad_rate,
            sade: self.sade,
            min_sade: self.min_sade,
        }
    }
}

/// Every row of the CSV file at `path` (with its header line).
pub fn read_rows<T: Record>(path: &Path) -> Result<Vec<T>> {
    let mut r = csv::Reader::from_path(path).map_err(|e| csv_error(path, e))?;
    r.deserialize()
        .map(|row| row.map_err(|e| csv_error(path, e)))
        .collect()
}

/// A CSV file being written row by row, each row flushed (a stopped run
/// keeps every row it wrote).
pub struct RowWriter {
    writer: csv::Writer<File>,
    path: PathBuf,
}

impl RowWriter {
    /// Creates `path` (replacing it) with the header of `T` and `rows`.
    pub fn create<T: Record>(path: &Path, rows: &[T]) -> Result<Self> {
        // The header is written here, always: serde's own is only written
        // with the first row.
        let writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_path(path)
            .map_err(|e| csv_error(path, e))?;
        let mut w = Self {
            writer,
            path: path.to_path_buf(),
        };
        w.writer
            .write_record(T::HEADER)
            .map_err(|e| csv_error(path, e))?;
        w.writer.flush().map_err(|e| Error::io(path, e))?;
        for row in rows {
            w.push(row)?;
        }
        Ok(w)
    }

    /// Appends `row` and flushes.
    pub fn push<T: Record>(&mut self, row: &T) -> Result<()> {
        self.writer
            .serialize(row)
            .map_err(|e| csv_error(&self.path, e))?;
        self.writer.flush().map_err(|e| Error::io(&self.path, e))
    }
}

/// A row type of a record file.
pub trait Record: Serialize + DeserializeOwned {
    /// The column names (the header of a file with no row yet).
    const HEADER: &'static [&'static str];
}

impl Record for LossRow {
    const HEADER: &'static [&'static str] = &[
        "step",
        "total",
        "denoise",
        "predict",
        "grad_norm",
        "lr",
        "samples_per_s",
        "elapsed_s",
    ];
}

impl Record for EvalRow {
    const HEADER: &'static [&'static str] = &[
        "step",
        "collision_rate",
        "offroad_rate",
        "sade",
        "min_sade",
        "seconds",
    ];
}

fn csv_error(path: &Path, e: csv::Error) -> Error {
    let line = e
        .position()
        .map(|p| format!("line {}: ", p.line()))
        .unwrap_or_default();
    Error::io(path, format!("{line}{e}"))
}
