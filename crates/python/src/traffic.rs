//! MDG in the loop from Python: `MdgTraffic` (the settings of MDG driving
//! an env's background, read by `Env`, `VecEnv` and `render_rollout`) and
//! `MdgActor` (MDG acting for an env's own agents). Conversion only: the
//! controller and the actor live in `mdgsim_policy`.

use std::sync::Arc;

use mdgsim_policy::Mdg;
use mdgsim_policy::actor;
use mdgsim_policy::closed_loop::{ControllerOptions, MdgController};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::env::Env;
use crate::policy::policy_err;

/// A model with closed-loop settings: what drives background traffic.
#[pyclass(module = "mdgsim._core", frozen)]
pub struct MdgTraffic {
    pub(crate) model: Arc<Mdg>,
    pub(crate) options: ControllerOptions,
}

impl MdgTraffic {
    /// A checked settings object (errors name the bad setting).
    pub fn new(model: Arc<Mdg>, options: ControllerOptions) -> PyResult<Self> {
        options.validate(&model.config).map_err(policy_err)?;
        Ok(Self { model, options })
    }

    /// A fresh controller of these settings.
    pub fn controller(&self) -> MdgController {
        MdgController::new(self.model.clone(), self.options.clone()).expect("checked in new")
    }
}

#[pymethods]
impl MdgTraffic {
    /// The settings (`ControllerOptions`) as JSON.
    fn options_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.options)
            .map_err(|e| crate::errors::raise("ConfigError", e.to_string(), &[]))
    }
}

/// MDG acting for an env's controlled agents, keeping its plan between calls.
#[pyclass(module = "mdgsim._core")]
pub struct MdgActor {
    inner: actor::MdgActor,
}

#[pymethods]
impl MdgActor {
    /// An actor with `traffic`'s model and settings.
    #[new]
    fn new(traffic: &MdgTraffic) -> Self {
        Self {
            inner: actor::MdgActor::new(traffic.controller()),
        }
    }

    /// Normalised actions `[num_agents, action_dim]` float32 of `env`'s
    /// controlled agents (core row order) for its current step.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        env: &Bound<'py, Env>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let env = env.borrow();
        let inner = &mut self.inner;
        let core = env.core();
        let (n, dim) = (core.agents().len(), core.action_scale().dim());
        let values = py.detach(|| inner.act(core)).map_err(policy_err)?;
        Ok(Array2::from_shape_vec((n, dim), values)
            .expect("n x dim values")
            .into_pyarray(py))
    }

    /// `(replans, scenes sampled, plan consistency in m)` since the last reset.
    fn stats(&self) -> (usize, usize, f64) {
        let s = self.inner.controller().stats();
        (s.replans, s.scenes, s.consistency_m())
    }
}
