//! `VecEnv` (a batch of scenes with automatic resets, stepped into
//! caller-owned buffers): the Rust side of `mdgsim.VectorEnv`. Every call
//! that simulates or observes runs with the GIL released.

use std::sync::Arc;

use mdgsim_env::ScenarioSource;
use mdgsim_env::rl::{SceneSnapshot, VecEnv as CoreVecEnv};
use numpy::ndarray::Array1;
use numpy::{
    IntoPyArray, PyArray1, PyArrayMethods, PyReadwriteArray1, PyReadwriteArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{slice_mut, writable};
use crate::config::{background_policy, env_config};
use crate::errors::{raise, to_py};
use crate::loading::ScenarioDataset;
use crate::scenario::Scenario;

/// Many scenes stepped together into caller-owned NumPy buffers (see
/// `mdgsim_env::rl::VecEnv`).
#[pyclass(module = "mdgsim._core")]
pub struct VecEnv {
    inner: CoreVecEnv,
}

#[pymethods]
impl VecEnv {
    /// `num_envs` scenes drawn from `scenarios` (a list of `Scenario` or a
    /// `ScenarioDataset`), `slots` rows each.
    #[new]
    fn new(
        py: Python<'_>,
        scenarios: &Bound<'_, PyAny>,
        config: &Bound<'_, PyDict>,
        num_envs: usize,
        slots: usize,
        seed: u64,
        threads: usize,
    ) -> PyResult<Self> {
        let background = background_policy(config)?;
        let config = env_config(config)?;
        let source: Arc<dyn ScenarioSource> =
            match scenarios.extract::<PyRef<'_, ScenarioDataset>>() {
                Ok(ds) => ds.inner.clone(),
                Err(_) => {
                    let list: Vec<PyRef<'_, Scenario>> = scenarios.extract()?;
                    Arc::new(list.iter().map(|s| s.inner.clone()).collect::<Vec<_>>())
                }
            };
        let inner = py
            .detach(|| {
                let mut v =
                    CoreVecEnv::from_source(source, config, num_envs, slots, seed, threads)?;
                if let Some(p) = background {
                    v.set_background(p)?;
                }
                Ok(v)
            })
            .map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Length of an observation row.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.layout().dim
    }

    /// Components of an action row.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// Number of scenes.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Rows per scene.
    #[getter]
    fn slots(&self) -> usize {
        self.inner.slots()
    }

    /// Index of the scenario each scene is playing, `[num_envs]`.
    fn scenario_indices(&self) -> Vec<usize> {
        self.inner.scenario_indices().to_vec()
    }

    /// `(low, high)` of every observation feature.
    fn obs_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>) {
        let (lo, hi) = self.inner.envs()[0].bounds();
        (
            Array1::from_vec(lo.to_vec()).into_pyarray(py),
            Array1::from_vec(hi.to_vec()).into_pyarray(py),
        )
    }

    /// Restarts every scene for `seed`, writing into `obs` `[rows, obs_dim]` and `mask` `[rows]`.
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        obs: &Bound<'_, PyAny>,
        mask: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mut obs: PyReadwriteArray2<'_, f32> = writable(obs, "observation")?;
        let mut mask: PyReadwriteArray1<'_, bool> = writable(mask, "mask")?;
        let (o, m) = (slice_mut(&mut obs), slice_mut(&mut mask));
        let inner = &mut self.inner;
        py.detach(|| inner.reset(seed, o, m)).map_err(to_py)
    }

    /// Where every scene stands: `(scenario index, episodes finished,
    /// actions of the current episode [steps * rows * action_dim] float32)`
    /// per scene.
    fn snapshot<'py>(&self, py: Python<'py>) -> Vec<(usize, u64, Bound<'py, PyArray1<f32>>)> {
        self.inner
            .snapshot()
            .into_iter()
            .map(|s| (s.scenario, s.episode, s.actions.into_pyarray(py)))
            .collect()
    }

    /// Rebuilds every scene from `snapshot`'s output, with `seed`.
    fn restore(
        &mut self,
        py: Python<'_>,
        seed: u64,
        scenes: Vec<(usize, u64, numpy::PyReadonlyArray1<'_, f32>)>,
    ) -> PyResult<()> {
        let snaps: Vec<SceneSnapshot> = scenes
            .iter()
            .map(|(scenario, episode, a)| SceneSnapshot {
                scenario: *scenario,
                episode: *episode,
                actions: a.as_array().to_vec(),
            })
            .collect();
        let inner = &mut self.inner;
        py.detach(|| inner.restore(seed, &snaps)).map_err(to_py)
    }

    /// An independent copy in the current state (continues bitwise like this batch).
    fn copy(&self, py: Python<'_>) -> PyResult<Self> {
        let inner = &self.inner;
        let inner = py.detach(|| inner.try_clone()).map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Steps every scene with `actions` `[rows, action_dim]`, writing the
    /// outputs into the given buffers.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        obs: &Bound<'_, PyAny>,
        rewards: &Bound<'_, PyAny>,
        terminated: &Bound<'_, PyAny>,
        truncated: &Bound<'_, PyAny>,
        mask: &Bound<'_, PyAny>,
        episode_done: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let actions = actions
            .cast::<numpy::PyArray2<f32>>()
            .ok()
            .filter(|a| a.is_c_contiguous())
            .ok_or_else(|| {
                raise(
                    "ActionError",
                    "actions must be a C-contiguous 2-D float32 array".into(),
                    &[],
                )
            })?
            .try_readonly()
            .map_err(|e| {
                raise(
                    "ConfigError",
                    format!("the actions buffer overlaps an output buffer ({e})"),
                    &[],
                )
            })?;
        let a = actions.as_slice().expect("checked C-contiguous");
        let mut obs: PyReadwriteArray2<'_, f32> = writable(obs, "observation")?;
        let mut rewards: PyReadwriteArray1<'_, f32> = writable(rewards, "reward")?;
        let mut terminated: PyReadwriteArray1<'_, bool> = writable(terminated, "terminated")?;
        let mut truncated: PyReadwriteArray1<'_, bool> = writable(truncated, "truncated")?;
        let mut mask: PyReadwriteArray1<'_, bool> = writable(mask, "mask")?;
        let mut episode_done: PyReadwriteArray1<'_, bool> = writable(episode_done, "episode_done")?;
        let out = mdgsim_env::rl::vector::VecOutputs {
            obs: slice_mut(&mut obs),
            rewards: slice_mut(&mut rewards),
            terminated: slice_mut(&mut terminated),
            truncated: slice_mut(&mut truncated),
            mask: slice_mut(&mut mask),
            episode_done: slice_mut(&mut episode_done),
        };
        let inner = &mut self.inner;
        py.detach(|| inner.step(a, out)).map_err(to_py)
    }
}
