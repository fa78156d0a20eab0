//! MDG from Python: `MdgPolicy` (load a checkpoint, sample joint futures
//! of a scenario or a running env, guided by goals or a Python objective,
//! make its closed-loop traffic). The model runs with the GIL released; an
//! objective re-attaches briefly. Conversion only: the request is
//! `mdgsim_policy::sampling::SampleRequest`.

use std::path::PathBuf;
use std::sync::Arc;

use mdgsim_policy::closed_loop::{ControllerOptions, RouteFrom};
use mdgsim_policy::data::scene::SceneBuilder;
use mdgsim_policy::data::scene_of;
use mdgsim_policy::model::checkpoint::{self, Metadata};
use mdgsim_policy::sampling::{Objective, Rollouts, SampleRequest, SceneSample};
use mdgsim_policy::{Error, Mdg};
use numpy::ndarray::{Array1, Array3, Array4};
use numpy::{IntoPyArray, PyArray1, PyArray4, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};

use crate::env::Env;
use crate::errors::{config_error, policy_err};
use crate::scenario::Scenario;
use crate::traffic::MdgTraffic;

impl MdgPolicy {
    /// The model of `meta` with the safetensors `weights`, built with the
    /// GIL released; `path` names the checkpoint.
    fn build(py: Python<'_>, weights: Vec<u8>, meta: Metadata, path: PathBuf) -> PyResult<Self> {
        let p = path.clone();
        let (model, meta, weights) = py
            .detach(move || -> mdgsim_policy::Result<_> {
                let model = checkpoint::model_from_buffer(&weights, &meta, &p)?;
                Ok((model, meta, weights))
            })
            .map_err(policy_err)?;
        Ok(Self {
            model: Arc::new(model),
            meta,
            path,
            weights: Arc::new(weights),
        })
    }
}

/// MDG loaded from a checkpoint. Immutable: copies share it; it pickles
/// as its checkpoint's bytes and metadata (so an unpickled copy needs no
/// file).
#[pyclass(module = "mdgsim._core", frozen)]
pub struct MdgPolicy {
    pub(crate) model: Arc<Mdg>,
    meta: Metadata,
    path: PathBuf,
    /// The safetensors bytes the weights were loaded from.
    weights: Arc<Vec<u8>>,
}

#[pymethods]
impl MdgPolicy {
    /// Loads `path` (safetensors) with its `<path>.json` metadata.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let p = path.clone();
        let (weights, meta) = py
            .detach(move || -> mdgsim_policy::Result<_> {
                let meta = checkpoint::read_metadata(&p)?;
                let bytes = std::fs::read(&p).map_err(|e| Error::Checkpoint {
                    file: p.display().to_string(),
                    detail: e.to_string(),
                })?;
                Ok((bytes, meta))
            })
            .map_err(policy_err)?;
        Self::build(py, weights, meta, path)
    }

    /// A policy from a checkpoint's `weights` (safetensors bytes) and
    /// `metadata_json`, checked as [`MdgPolicy::load`] checks a file
    /// (what unpickling calls); `path` is where it was loaded from.
    #[staticmethod]
    fn from_bytes(
        py: Python<'_>,
        weights: Vec<u8>,
        metadata_json: &str,
        path: PathBuf,
    ) -> PyResult<Self> {
        let meta: Metadata = serde_json::from_str(metadata_json).map_err(|e| {
            policy_err(Error::Checkpoint {
                file: path.display().to_string(),
                detail: format!("metadata: {e}"),
            })
        })?;
        Self::build(py, weights, meta, path)
    }

    /// Pickles as `MdgPolicy.from_bytes(weights, metadata, path)`.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let me = slf.get();
        let meta = serde_json::to_string(&me.meta).map_err(|e| config_error(e.to_string()))?;
        let args = (PyBytes::new(py, &me.weights), meta, me.path.clone()).into_pyobject(py)?;
        Ok((slf.get_type().getattr("from_bytes")?, args))
    }

    /// The policy itself: it is immutable.
    fn __copy__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    /// The policy itself: it is immutable.
    fn __deepcopy__(slf: Py<Self>, _memo: &Bound<'_, PyAny>) -> Py<Self> {
        slf
    }

    /// The checkpoint's metadata (config, step, seed, notes) as JSON.
    #[getter]
    fn metadata_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.meta).map_err(|e| config_error(e.to_string()))
    }

    /// The checkpoint's path.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Closed-loop settings of this model (`mdgsim_policy::closed_loop::controller::ControllerOptions`).
    #[pyo3(signature = (replan_every=10, reuse=true, schedule="one_step", steps=1, reuse_level=1, known_log=true, seed=0, route_guidance=true, guidance_alpha=0.8, route_from="log", keep_apart=true))]
    #[allow(clippy::too_many_arguments)]
    fn traffic(
        slf: &Bound<'_, Self>,
        replan_every: usize,
        reuse: bool,
        schedule: &str,
        steps: usize,
        reuse_level: u8,
        known_log: bool,
        seed: u64,
        route_guidance: bool,
        guidance_alpha: f32,
        route_from: &str,
        keep_apart: bool,
    ) -> PyResult<MdgTraffic> {
        let options = ControllerOptions {
            replan_every,
            schedule: schedule.parse().map_err(policy_err)?,
            steps,
            reuse,
            reuse_level,
            known_log,
            seed,
            route_guidance,
            guidance_alpha,
            route_from: RouteFrom::from_name(route_from).map_err(policy_err)?,
            keep_apart,
        };
        MdgTraffic::new(
            slf.clone().into_any().unbind(),
            slf.get().model.clone(),
            options,
        )
    }

    /// This model with the closed-loop settings of `options_json` (what an
    /// unpickled `MdgTraffic` is rebuilt with), checked as `traffic` checks them.
    fn traffic_from_json(slf: &Bound<'_, Self>, options_json: &str) -> PyResult<MdgTraffic> {
        let options: ControllerOptions = serde_json::from_str(options_json)
            .map_err(|e| config_error(format!("MDG traffic settings: {e}")))?;
        MdgTraffic::new(
            slf.clone().into_any().unbind(),
            slf.get().model.clone(),
            options,
        )
    }

    /// Joint futures of the agents nearest the SDC in `source` (a
    /// `Scenario` at its current step, or an `Env` at its current state):
    /// `(trajectories [S, N, T, 3] float32 (x, y, heading after each 0.1 s
    /// step, scenario frame), track ids [N] int64)`. With `targets` (track
    /// ids), guided: toward `goals` (`[targets][x, y]`, m) or by
    /// `objective(states [targets, T, 4] float32, target ids) -> [targets, T, >= 2]`.
    #[pyo3(signature = (source, schedule="one_step", steps=1, num_samples=1, seed=0, order=None, masks=None, targets=None, goals=None, guidance_alpha=0.8, objective=None, keep_apart=true))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        source: &Bound<'py, PyAny>,
        schedule: &str,
        steps: usize,
        num_samples: usize,
        seed: u64,
        order: Option<Vec<i64>>,
        masks: Option<PyReadonlyArray3<'py, u8>>,
        targets: Option<Vec<i64>>,
        goals: Option<Vec<[f32; 2]>>,
        guidance_alpha: f32,
        objective: Option<Py<PyAny>>,
        keep_apart: bool,
    ) -> PyResult<(Bound<'py, PyArray4<f32>>, Bound<'py, PyArray1<i64>>)> {
        let request = SampleRequest {
            schedule: schedule.to_string(),
            steps,
            num_samples,
            seed,
            order,
            masks: masks.map(|m| {
                m.as_array()
                    .outer_iter()
                    .map(|x| x.iter().copied().collect::<Vec<u8>>())
                    .collect()
            }),
            targets,
            goals,
            alpha: guidance_alpha,
            keep_apart,
        };
        let model = self.model.clone();
        // The scene tensors, from a scenario's current step or an env's state.
        let (scenario, tensors) = if let Ok(s) = source.cast::<Scenario>() {
            let scenario = s.get().inner.clone();
            let c = model.config.clone();
            py.detach(|| scene_of(scenario.clone(), &c).map(|(_, t)| (scenario, t)))
                .map_err(policy_err)?
        } else if let Ok(e) = source.cast::<Env>() {
            let env = e.borrow();
            let sim = env.sim();
            let scenario = sim.scenario().clone();
            let tensors = SceneBuilder::new(&scenario, &model.config).build(&sim.view(&[]));
            (scenario, tensors)
        } else {
            return Err(config_error(format!(
                "sample() takes an mdgsim Scenario or env, got {}",
                source.get_type().name()?
            )));
        };
        let target_ids = request.targets.clone().unwrap_or_default();
        let mut raised: Option<PyErr> = None;
        let result = py.detach(|| -> mdgsim_policy::Result<SceneSample> {
            let mut callable = objective.as_ref().map(|f| PyObjective {
                callable: f,
                ids: &target_ids,
                raised: &mut raised,
            });
            let objective = callable.as_mut().map(|c| c as &mut dyn Objective);
            request.run(&model, &scenario, &tensors, objective)
        });
        if let Some(e) = raised {
            return Err(e);
        }
        let SceneSample {
            trajectories: out,
            track_ids,
        } = result.map_err(policy_err)?;
        let traj = Array4::from_shape_vec((out.samples, out.rows, out.steps, 3), out.values)
            .expect("S x N x T x 3 values");
        Ok((
            traj.into_pyarray(py),
            Array1::from_vec(track_ids).into_pyarray(py),
        ))
    }
}

/// A Python callable as a guidance objective: called with the target
/// states `[targets, T, 4]` float32 and the target track ids, it returns
/// the moved states `[targets, T, >= 2]` (x, y first). An exception is
/// kept in `raised` and re-raised after sampling.
struct PyObjective<'a> {
    callable: &'a Py<PyAny>,
    ids: &'a [i64],
    raised: &'a mut Option<PyErr>,
}

impl Objective for PyObjective<'_> {
    fn apply(
        &mut self,
        _rows: &[usize],
        states: &mut [Vec<[f32; 4]>],
        _rollouts: &Rollouts<'_>,
    ) -> mdgsim_policy::Result<()> {
        let (k, t) = (states.len(), states.first().map_or(0, Vec::len));
        let out = Python::attach(|py| -> PyResult<Vec<f32>> {
            let flat: Vec<f32> = states.iter().flatten().flatten().copied().collect();
            let arr = Array3::from_shape_vec((k, t, 4), flat)
                .expect("targets x T x 4")
                .into_pyarray(py);
            let r = self.callable.bind(py).call1((arr, self.ids.to_vec()))?;
            let a = py
                .import("numpy")?
                .call_method1("ascontiguousarray", (r, "float32"))?;
            let shape: Vec<usize> = a.getattr("shape")?.extract()?;
            if shape.len() != 3 || shape[0] != k || shape[1] != t || shape[2] < 2 {
                return Err(config_error(format!(
                    "the guidance objective must return states of shape [{k}, {t}, >= 2], got {shape:?}"
                )));
            }
            let a: PyReadonlyArray3<'_, f32> = a.extract()?;
            let v = a.as_array();
            Ok((0..k)
                .flat_map(|i| (0..t).flat_map(move |j| [v[[i, j, 0]], v[[i, j, 1]]]))
                .collect())
        });
        match out {
            Ok(xy) => {
                for (s, q) in states.iter_mut().flatten().zip(xy.chunks(2)) {
                    s[0] = q[0];
                    s[1] = q[1];
                }
                Ok(())
            }
            Err(e) => {
                let message = e.to_string();
                *self.raised = Some(e);
                Err(Error::Config(format!(
                    "the guidance objective failed: {message}"
                )))
            }
        }
    }
}
