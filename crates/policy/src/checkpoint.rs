//! Checkpoints: the model's variables as safetensors, with the config and
//! training metadata as JSON beside them (`<file>.json`).
//!
//! Loading checks every variable of the model against the file: a missing
//! tensor or one of another shape is an error naming it, and nothing is
//! changed.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use candle_nn::VarMap;

use crate::config::MdgConfig;
use crate::error::{Error, Result};

/// What is stored beside the weights.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metadata {
    /// The model's settings.
    pub config: MdgConfig,
    /// Optimiser steps taken.
    pub step: usize,
    /// Seed of the training run.
    pub seed: u64,
    /// Free-form notes (the data used, the command).
    pub notes: String,
}

/// `<file>.json`.
pub fn metadata_path(file: &Path) -> PathBuf {
    let mut p = file.as_os_str().to_owned();
    p.push(".json");
    PathBuf::from(p)
}

fn err(file: &Path, detail: String) -> Error {
    Error::Checkpoint {
        file: file.display().to_string(),
        detail,
    }
}

/// Writes the variables of `vars` to `file` and `meta` to `<file>.json`.
pub fn save(vars: &VarMap, meta: &Metadata, file: &Path) -> Result<()> {
    vars.save(file)?;
    let json = serde_json::to_string_pretty(meta).map_err(|e| err(file, e.to_string()))?;
    std::fs::write(metadata_path(file), json).map_err(|e| err(file, e.to_string()))?;
    Ok(())
}

/// Reads `<file>.json`.
pub fn read_metadata(file: &Path) -> Result<Metadata> {
    let m = metadata_path(file);
    let text = std::fs::read_to_string(&m).map_err(|e| err(&m, e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| err(&m, e.to_string()))
}

/// Loads `file` into the variables of `vars` (every one must be present
/// with its shape; extra tensors in the file are an error too).
pub fn load(vars: &VarMap, file: &Path) -> Result<()> {
    let tensors: HashMap<String, Tensor> =
        candle_core::safetensors::load(file, &Device::Cpu).map_err(|e| err(file, e.to_string()))?;
    let data = vars.data().lock().unwrap_or_else(|p| p.into_inner());
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in &names {
        let want = data[*name].as_tensor().dims().to_vec();
        match tensors.get(*name) {
            None => return Err(err(file, format!("tensor {name} is missing"))),
            Some(t) if t.dims() != want.as_slice() => {
                return Err(err(
                    file,
                    format!(
                        "tensor {name} has shape {:?}, the model needs {want:?}",
                        t.dims()
                    ),
                ));
            }
            Some(_) => {}
        }
    }
    if let Some(extra) = tensors.keys().find(|k| !data.contains_key(*k)) {
        return Err(err(
            file,
            format!("tensor {extra} is not part of the model"),
        ));
    }
    for name in names {
        data[name].set(&tensors[name])?;
    }
    Ok(())
}
