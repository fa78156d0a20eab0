//! `MdgTraffic`: a model with the settings of MDG driving an env's
//! background (read by `Env`, `VecEnv` and `render_rollout`). Conversion
//! only: the controller lives in `mdgsim_policy`. Made by
//! `MdgPolicy.traffic`, it keeps that policy object only to pickle by it.

use std::sync::Arc;

use mdgsim_policy::Mdg;
use mdgsim_policy::closed_loop::{ControllerOptions, MdgController};
use pyo3::prelude::*;

use crate::errors::{policy_err, raise};

/// What `__reduce__` returns: the constructor and its arguments.
type Reduced<'py> = (Bound<'py, PyAny>, (String,));

/// A model with closed-loop settings: what drives background traffic.
/// Immutable: copies share it; it pickles as its policy and settings.
#[pyclass(module = "mdgsim._core", frozen)]
pub struct MdgTraffic {
    /// The `MdgPolicy` whose model this is (it rebuilds the settings when
    /// unpickled: `policy.traffic_from_json(settings)`).
    policy: Py<PyAny>,
    pub(crate) model: Arc<Mdg>,
    pub(crate) options: ControllerOptions,
}

impl MdgTraffic {
    /// A checked settings object of `policy`'s `model` (errors name the
    /// bad setting).
    pub fn new(policy: Py<PyAny>, model: Arc<Mdg>, options: ControllerOptions) -> PyResult<Self> {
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

    /// Pickles as `policy.traffic_from_json(settings)` (the policy once,
    /// however many settings objects share it).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        let me = slf.get();
        Ok((
            me.policy.bind(slf.py()).getattr("traffic_from_json")?,
            (me.options_json()?,),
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
