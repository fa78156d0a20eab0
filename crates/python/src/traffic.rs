//! MDG in the loop from Python: `MdgTraffic` (the settings of MDG driving
//! an env's background, read by `Env`, `VecEnv` and `render_rollout`) and
//! `MdgActor` (MDG acting for an env's own agents). Conversion only: the
//! controller and the actor live in `mdgsim_policy`.

use std::sync::Arc;

use mdgsim_policy::Mdg;
use mdgsim_policy::closed_loop::actor;
use mdgsim_policy::closed_loop::controller::{ControllerOptions, MdgController};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::env::Env;
use crate::errors::raise;
use crate::policy::{MdgPolicy, policy_err};

/// What `__reduce__` returns: the constructor and its arguments.
type Reduced<'py> = (Bound<'py, PyAny>, (Py<MdgPolicy>, String));

/// A model with closed-loop settings: what drives background traffic.
/// Immutable: copies share it; it pickles as its policy and settings.
#[pyclass(module = "mdgsim._core", frozen)]
pub struct MdgTraffic {
    policy: Py<MdgPolicy>,
    pub(crate) model: Arc<Mdg>,
    pub(crate) options: ControllerOptions,
}

impl MdgTraffic {
    /// A checked settings object (errors name the bad setting).
    pub fn new(policy: Py<MdgPolicy>, options: ControllerOptions) -> PyResult<Self> {
        let model = policy.get().model.clone();
        options.validate(&model.config).map_err(policy_err)?;
        Ok(Self {
            policy,
            model,
            options,
        })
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
        serde_json::to_string(&self.options).map_err(|e| raise("ConfigError", e.to_string(), &[]))
    }

    /// `policy`'s model with the settings of `options_json` (what
    /// unpickling calls), checked as `MdgPolicy.traffic` checks them.
    #[staticmethod]
    fn from_options(policy: Py<MdgPolicy>, options_json: &str) -> PyResult<Self> {
        let options: ControllerOptions = serde_json::from_str(options_json)
            .map_err(|e| raise("ConfigError", format!("MDG traffic settings: {e}"), &[]))?;
        Self::new(policy, options)
    }

    /// Pickles as `MdgTraffic.from_options(policy, settings)` (the policy
    /// once, however many settings objects share it).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        let me = slf.get();
        Ok((
            slf.get_type().getattr("from_options")?,
            (me.policy.clone_ref(slf.py()), me.options_json()?),
        ))
    }

    /// The settings object itself: it is immutable.
    fn __copy__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    /// The settings object itself: it is immutable.
    fn __deepcopy__(slf: Py<Self>, _memo: &Bound<'_, PyAny>) -> Py<Self> {
        slf
    }
}

/// MDG acting for an env's controlled agents, keeping its plan between
/// calls. A deep copy continues bitwise like the original.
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

    /// An independent copy with the same plan and state.
    fn copy(&self) -> Self {
        Self {
            inner: self.inner.clone(),
        }
    }

    /// `(replans, scenes sampled, plan consistency in m)` since the last reset.
    fn stats(&self) -> (usize, usize, f64) {
        let s = self.inner.controller().stats();
        (s.replans, s.scenes, s.consistency_m())
    }
}
