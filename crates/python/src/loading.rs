//! Loading and saving scenario files from Python.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use mdgsim_env::io::{DatasetConfig, IndexLocation, write_scenarios};
use mdgsim_env::{Format, ScenarioDataset as CoreDataset, ScenarioReader as CoreReader};
use pyo3::prelude::*;

use crate::errors::{raise, to_py};
use crate::scenario::Scenario;

fn parse_format(format: Option<&str>) -> PyResult<Option<Format>> {
    match format {
        None => Ok(None),
        Some(name) => Format::from_name(name).map(Some).ok_or_else(|| {
            raise(
                "ConfigError",
                format!("unknown format {name:?}: expected \"womd\", \"gpudrive\" or \"nocturne\""),
                &[],
            )
        }),
    }
}

/// Streams the scenarios of one file, one record at a time.
///
/// `format` is "womd" (TFRecord, plain or gzip), "gpudrive" or "nocturne"
/// (JSON); None infers it from the file name (Nocturne is never inferred).
#[pyclass(module = "mdgsim._core")]
pub struct ScenarioReader {
    inner: Mutex<Option<CoreReader>>,
}

#[pymethods]
impl ScenarioReader {
    #[new]
    #[pyo3(signature = (path, format=None))]
    fn new(py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<Self> {
        let format = parse_format(format)?;
        let reader = py
            .detach(|| CoreReader::open(&path, format))
            .map_err(to_py)?;
        Ok(Self {
            inner: Mutex::new(Some(reader)),
        })
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&self, py: Python<'_>) -> PyResult<Option<Scenario>> {
        let next = py.detach(|| {
            let mut guard = self.inner.lock().unwrap_or_else(|p| p.into_inner());
            let out = guard.as_mut().and_then(|r| r.next());
            if matches!(out, None | Some(Err(_))) {
                // The framing cannot be trusted past an error: end the stream.
                *guard = None;
            }
            out
        });
        match next {
            None => Ok(None),
            Some(Ok(s)) => Ok(Some(Scenario::new(s))),
            Some(Err(e)) => Err(to_py(e)),
        }
    }
}

/// Scenarios of many shards decoded on demand (see
/// `mdgsim_env::ScenarioDataset`): a lazy record index per shard, a bounded
/// cache and a prefetch thread.
#[pyclass(module = "mdgsim._core", frozen)]
pub struct ScenarioDataset {
    /// Shared with the batched envs that draw from it.
    pub inner: Arc<CoreDataset>,
}

#[pymethods]
impl ScenarioDataset {
    #[new]
    #[pyo3(signature = (paths, format=None, cache_dir=None, cache_scenarios=32, prefetch=2))]
    fn new(
        py: Python<'_>,
        paths: Vec<PathBuf>,
        format: Option<&str>,
        cache_dir: Option<PathBuf>,
        cache_scenarios: usize,
        prefetch: usize,
    ) -> PyResult<Self> {
        let config = DatasetConfig {
            format: parse_format(format)?,
            index: IndexLocation { cache_dir },
            cache_scenarios,
            prefetch,
        };
        let inner = py
            .detach(|| CoreDataset::open(&paths, &config))
            .map_err(to_py)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Scenario `index` (0 <= index < len), decoded now unless cached.
    fn get(&self, py: Python<'_>, index: usize) -> PyResult<Scenario> {
        py.detach(|| self.inner.get(index))
            .map(|inner| Scenario { inner })
            .map_err(to_py)
    }

    /// `(file, record)` of scenario `index`.
    fn locate(&self, index: usize) -> PyResult<(PathBuf, usize)> {
        self.inner
            .locate(index)
            .map(|(p, r)| (p.to_path_buf(), r))
            .map_err(to_py)
    }

    /// Decoded scenarios held in the cache now.
    fn cached(&self) -> usize {
        self.inner.cached()
    }

    /// The shards, in order.
    fn files(&self) -> Vec<PathBuf> {
        self.inner.files().map(|p| p.to_path_buf()).collect()
    }
}

/// Loads the scenario at `index` of a file, skipping earlier records
/// without decoding them.
#[pyfunction]
#[pyo3(signature = (path, format=None, index=0))]
pub fn load_scenario(
    py: Python<'_>,
    path: PathBuf,
    format: Option<&str>,
    index: usize,
) -> PyResult<Scenario> {
    let format = parse_format(format)?;
    py.detach(|| mdgsim_env::load_scenario(&path, format, index))
        .map(Scenario::new)
        .map_err(to_py)
}

/// Writes scenarios to a WOMD TFRecord file (global coordinates restored),
/// gzip-compressed when `gzip`.
#[pyfunction]
#[pyo3(signature = (path, scenarios, gzip=false))]
pub fn save_scenarios(
    py: Python<'_>,
    path: PathBuf,
    scenarios: Vec<PyRef<'_, Scenario>>,
    gzip: bool,
) -> PyResult<usize> {
    let items: Vec<_> = scenarios.iter().map(|s| s.inner.clone()).collect();
    py.detach(|| write_scenarios(&path, items.iter().map(|s| &**s), gzip))
        .map_err(to_py)
}

/// Generates the built-in scenario of `family` ("intersection", "t_junction",
/// "highway") for `seed`, with every arrival rate times `density`;
/// deterministic per (family, seed, density).
#[pyfunction]
#[pyo3(signature = (family, seed, density=1.0))]
pub fn embedded(py: Python<'_>, family: &str, seed: u64, density: f32) -> PyResult<Scenario> {
    let family = mdgsim_env::builtin::Family::from_name(family).map_err(to_py)?;
    let density = mdgsim_env::builtin::check_density(density).map_err(to_py)?;
    Ok(Scenario::new(py.detach(|| {
        mdgsim_env::builtin::generate_with_density(family, seed, density)
    })))
}
