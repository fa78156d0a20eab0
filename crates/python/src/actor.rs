//! `MdgActor`: MDG acting for an env's own agents, keeping its plan
//! between calls. Conversion only: the actor is
//! `mdgsim_policy::closed_loop::MdgActor`.

use mdgsim_policy::closed_loop::actor;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::env::Env;
use crate::errors::policy_err;
use crate::traffic::MdgTraffic;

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
