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
    /// CRC-32C of the weights file's bytes, as 8 hex digits (written by
    /// [`save`], checked by [`load`]; older checkpoints have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checksum: Option<String>,
}

/// The checksum [`Metadata::checksum`] holds for `bytes`.
pub fn checksum(bytes: &[u8]) -> String {
    format!("{:08x}", crc32c::crc32c(bytes))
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
    let bytes = std::fs::read(file).map_err(|e| err(file, e.to_string()))?;
    let meta = Metadata {
        checksum: Some(checksum(&bytes)),
        ..meta.clone()
    };
    let json = serde_json::to_string_pretty(&meta).map_err(|e| err(file, e.to_string()))?;
    std::fs::write(metadata_path(file), json).map_err(|e| err(file, e.to_string()))?;
    Ok(())
}

/// Reads `<file>.json`; its config must be valid (within
/// [`crate::config::limits`]).
pub fn read_metadata(file: &Path) -> Result<Metadata> {
    let m = metadata_path(file);
    let text = std::fs::read_to_string(&m).map_err(|e| err(&m, e.to_string()))?;
    let meta: Metadata = serde_json::from_str(&text).map_err(|e| err(&m, e.to_string()))?;
    meta.config
        .validate()
        .map_err(|e| err(&m, format!("the config it holds is not valid: {e}")))?;
    Ok(meta)
}

/// Loads `file` into the variables of `vars` (every one must be present
/// with its shape; extra tensors in the file are an error too).
pub fn load(vars: &VarMap, file: &Path) -> Result<()> {
    let bytes = std::fs::read(file).map_err(|e| err(file, e.to_string()))?;
    load_buffer(vars, &bytes, read_metadata(file).ok().as_ref(), file)
}

/// Loads the safetensors `bytes` into the variables of `vars`, as [`load`]
/// does; `meta`'s checksum, when given, must match; `file` names the
/// source in errors.
pub fn load_buffer(
    vars: &VarMap,
    bytes: &[u8],
    meta: Option<&Metadata>,
    file: &Path,
) -> Result<()> {
    if let Some(meta) = meta
        && let Some(want) = &meta.checksum
    {
        let got = checksum(bytes);
        if &got != want {
            return Err(err(
                file,
                format!(
                    "checksum {got} of the weights does not match {want} in its metadata: the file is damaged"
                ),
            ));
        }
    }
    let tensors: HashMap<String, Tensor> =
        candle_core::safetensors::load_buffer(bytes, &Device::Cpu)
            .map_err(|e| err(file, e.to_string()))?;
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
            Some(t) => {
                let values = t
                    .to_dtype(candle_core::DType::F32)
                    .and_then(|t| t.flatten_all())
                    .and_then(|t| t.to_vec1::<f32>())
                    .map_err(|e| err(file, format!("tensor {name}: {e}")))?;
                if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                    return Err(err(
                        file,
                        format!("tensor {name} holds a non-finite value ({v})"),
                    ));
                }
            }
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

/// A model built from `file`'s metadata, with its weights loaded, and the
/// metadata.
pub fn load_model(file: &Path) -> Result<(crate::Mdg, Metadata)> {
    let meta = read_metadata(file)?;
    let bytes = std::fs::read(file).map_err(|e| err(file, e.to_string()))?;
    let model = model_from_buffer(&bytes, &meta, file)?;
    Ok((model, meta))
}

/// A model of `meta`'s config with the safetensors `bytes` loaded (a
/// checkpoint held in memory, e.g. an unpickled policy); `file` names the
/// source in errors. The config must be valid and the checksum match.
///
/// The model is for inference: its weights are constants, not variables,
/// so that no operation of a forward pass records a backward graph (which
/// would keep every intermediate tensor alive until the outputs are
/// dropped); the values are the same. Training loads a checkpoint into its
/// own variables ([`load`]).
pub fn model_from_buffer(bytes: &[u8], meta: &Metadata, file: &Path) -> Result<crate::Mdg> {
    meta.config
        .validate()
        .map_err(|e| err(file, format!("the config it holds is not valid: {e}")))?;
    let vars = VarMap::new();
    crate::Mdg::new(
        &meta.config,
        candle_nn::VarBuilder::from_varmap(&vars, candle_core::DType::F32, &Device::Cpu),
    )?;
    load_buffer(&vars, bytes, Some(meta), file)?;
    let constants: HashMap<String, Tensor> = vars
        .data()
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .map(|(name, var)| (name.clone(), var.as_tensor().detach()))
        .collect();
    crate::Mdg::new(
        &meta.config,
        candle_nn::VarBuilder::from_tensors(constants, candle_core::DType::F32, &Device::Cpu),
    )
}
