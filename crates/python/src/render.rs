//! `render_rollout`: a closed-loop rollout of a scenario drawn into a GIF
//! (`mdgsim render`), with the GIL released. Conversion only: the rollout
//! is `mdgsim_env::render::render_rollout`.

use mdgsim_env::render::{RenderConfig, RolloutOptions, View};
use mdgsim_env::sim::Policy;
use pyo3::prelude::*;

use crate::errors::to_py;
use crate::scenario::Scenario;
use crate::traffic::MdgTraffic;

/// Runs `scenario` closed loop and writes a GIF: the SDC driven by `sdc`
/// (log, idm, constant_velocity, static), everyone else by `background`
/// (log, idm, or policy: `traffic` drives the vehicles); returns the
/// number of frames.
#[pyfunction]
#[pyo3(signature = (scenario, path, sdc="idm", background="idm", width=400, height=400, view="sdc", radius_m=50.0, horizon=None, fps=10, traffic=None))]
#[allow(clippy::too_many_arguments)]
pub fn render_rollout(
    py: Python<'_>,
    scenario: &Scenario,
    path: std::path::PathBuf,
    sdc: &str,
    background: &str,
    width: usize,
    height: usize,
    view: &str,
    radius_m: f32,
    horizon: Option<usize>,
    fps: u32,
    traffic: Option<PyRef<'_, MdgTraffic>>,
) -> PyResult<usize> {
    let opts = RolloutOptions {
        sdc: sdc.parse().map_err(to_py)?,
        background: background.parse().map_err(to_py)?,
        horizon,
        render: RenderConfig {
            width,
            height,
            view: View::from_name(view, radius_m).map_err(to_py)?,
        },
        fps,
    };
    let mut controller = traffic.map(|t| t.controller());
    let s = scenario.inner.clone();
    py.detach(|| {
        let policy = controller.as_mut().map(|c| c as &mut dyn Policy);
        mdgsim_env::render::render_rollout(s, &opts, policy, &path)
    })
    .map_err(to_py)
}
