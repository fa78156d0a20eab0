//! Long runs from Python: training (`train`) and the three evaluations
//! (`eval_openloop`, `eval_guidance`, `eval_closedloop`), each with the GIL
//! released and a progress callback that re-attaches briefly (a Python
//! error from it stops the run and is raised). Conversion only: the runs
//! are `mdgsim_policy::train::train` and `mdgsim_policy::eval`.

use std::path::PathBuf;
use std::sync::Arc;

use mdgsim_policy::data::SceneSource;
use mdgsim_policy::eval::{
    self, EvalOptions, GuidanceOptions, guidance_table, methods_for, table_methods,
};
use mdgsim_policy::model::checkpoint;
use mdgsim_policy::train::TrainOptions;
use mdgsim_policy::{Mdg, MdgConfig};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{config_error, policy_err};

/// A scene source from `("builtin", families, first_seed, densities)` or `("files", paths)`.
fn source(
    kind: &str,
    families: Vec<String>,
    first_seed: u64,
    paths: Vec<PathBuf>,
    densities: Vec<f32>,
) -> PyResult<SceneSource> {
    SceneSource::from_spec(kind, &families, first_seed, paths, densities).map_err(policy_err)
}

/// Calls `callback(arg)` with the GIL; on a Python error keeps it in
/// `raised` and answers false (stop), else whether the result is not False.
fn call_back<A>(callback: &Py<PyAny>, arg: A, raised: &mut Option<PyErr>) -> bool
where
    A: for<'py> IntoPyObject<'py>,
{
    Python::attach(|py| {
        let result = callback
            .bind(py)
            .call1((arg,))
            .and_then(|r| Ok(r.is_none() || r.is_truthy()?));
        result.unwrap_or_else(|e| {
            *raised = Some(e);
            false
        })
    })
}

/// Loads the checkpoint at `path` with the GIL released.
fn load(py: Python<'_>, path: &std::path::Path) -> PyResult<Mdg> {
    py.detach(|| checkpoint::load_model(path))
        .map(|(m, _)| m)
        .map_err(policy_err)
}

/// Runs an evaluation with the GIL released, `on_scene(done)` called after
/// each scene (a Python error stops it and is raised), and returns its
/// result as JSON.
fn eval_json<T: serde::Serialize + Send>(
    py: Python<'_>,
    on_scene: Bound<'_, PyAny>,
    run: impl FnOnce(&mut dyn FnMut(usize) -> bool) -> mdgsim_policy::Result<T> + Send,
) -> PyResult<String> {
    let callback = on_scene.unbind();
    let mut raised: Option<PyErr> = None;
    let out = py
        .detach(|| {
            // Only an error stops an evaluation; the callback's result is not read.
            run(&mut |k| call_back(&callback, k, &mut raised) || raised.is_none())
        })
        .map_err(policy_err)?;
    if let Some(e) = raised {
        return Err(e);
    }
    serde_json::to_string(&out).map_err(|e| config_error(e.to_string()))
}

/// Runs `mdgsim_policy::train::run::train`; `on_step(dict)` is called after every
/// step and stops the run (with a checkpoint) by returning False or raising.
#[pyfunction]
#[pyo3(signature = (out_dir, on_step, preset_name="cpu-small", steps=1000, batch_size=4, seed=0,
    checkpoint_every=200, resume=None, init=None, max_seconds=None, notes=String::new(),
    data="builtin", families=Vec::new(), first_seed=0, paths=Vec::new(), overrides_json=None,
    eval_every=0, eval_scenes=24, eval_samples=2, densities=Vec::new(), ema_decay=0.999))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    on_step: Bound<'py, PyAny>,
    preset_name: &str,
    steps: usize,
    batch_size: usize,
    seed: u64,
    checkpoint_every: usize,
    resume: Option<PathBuf>,
    init: Option<PathBuf>,
    max_seconds: Option<f64>,
    notes: String,
    data: &str,
    families: Vec<String>,
    first_seed: u64,
    paths: Vec<PathBuf>,
    overrides_json: Option<String>,
    eval_every: usize,
    eval_scenes: usize,
    eval_samples: usize,
    densities: Vec<f32>,
    ema_decay: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let mut config = MdgConfig::preset(preset_name).map_err(policy_err)?;
    if let Some(json) = overrides_json {
        config = config.with_overrides(&json).map_err(policy_err)?;
    }
    let mut src = source(data, families, first_seed, paths, densities)?;
    let opts = TrainOptions {
        config,
        steps,
        batch_size,
        seed,
        out_dir,
        checkpoint_every,
        resume,
        init,
        max_seconds,
        notes,
        eval_every,
        eval_scenes,
        eval_samples,
        ema_decay,
        ..TrainOptions::default()
    };
    let callback = on_step.unbind();
    let mut raised: Option<PyErr> = None;
    let summary = py.detach(|| {
        mdgsim_policy::train::train(&opts, &mut src, |p| {
            let d = Python::attach(|py| -> PyResult<Py<PyDict>> {
                let d = PyDict::new(py);
                d.set_item("step", p.step)?;
                d.set_item("steps", p.steps)?;
                d.set_item("total", p.total)?;
                d.set_item("denoise", p.denoise)?;
                d.set_item("predict", p.predict)?;
                d.set_item("grad_norm", p.grad_norm)?;
                d.set_item("lr", p.lr)?;
                d.set_item("samples_per_s", p.samples_per_s)?;
                d.set_item("elapsed_s", p.elapsed_s)?;
                Ok(d.unbind())
            });
            match d {
                Ok(d) => call_back(&callback, d, &mut raised),
                Err(e) => {
                    raised = Some(e);
                    false
                }
            }
        })
    });
    let summary = summary.map_err(policy_err)?;
    if let Some(e) = raised {
        return Err(e);
    }
    let d = PyDict::new(py);
    d.set_item("step", summary.step)?;
    d.set_item("checkpoint", summary.checkpoint)?;
    d.set_item("stopped_early", summary.stopped_early)?;
    d.set_item("final_loss", summary.final_loss)?;
    Ok(d)
}

/// Open-loop scores of a checkpoint's schedules and the baselines, as a
/// JSON list of `mdgsim_policy::eval::Scores`; `on_scene(done)` after each scene.
#[pyfunction]
#[pyo3(signature = (checkpoint, on_scene, schedules, scenes=100, first=0, samples=6, seed=0,
    baselines=true, data="builtin", families=Vec::new(), first_seed=0, paths=Vec::new(),
    densities=Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn eval_openloop(
    py: Python<'_>,
    checkpoint: PathBuf,
    on_scene: Bound<'_, PyAny>,
    schedules: Vec<(String, String, usize)>,
    scenes: usize,
    first: u64,
    samples: usize,
    seed: u64,
    baselines: bool,
    data: &str,
    families: Vec<String>,
    first_seed: u64,
    paths: Vec<PathBuf>,
    densities: Vec<f32>,
) -> PyResult<String> {
    let model = load(py, &checkpoint)?;
    let methods = table_methods(&model.config, &schedules, baselines).map_err(policy_err)?;
    let mut src = source(data, families, first_seed, paths, densities)?;
    let opts = EvalOptions {
        scenes,
        first,
        samples,
        seed,
    };
    eval_json(py, on_scene, |progress| {
        eval::open_loop(&model, &methods, &mut src, &opts, progress)
    })
}

/// JSON list of `mdgsim_policy::eval::guidance::GuidanceRow`: goal guidance
/// with `steps` (e.g. `[1, 5, 10]`) against unguided MDG, the predictor's
/// goal mode and constant velocity; `on_scene(done)` after each scene.
#[pyfunction]
#[pyo3(signature = (checkpoint, on_scene, steps, scenes=100, first=0, seeds=3, seed=0,
    alpha=0.8, data="builtin", families=Vec::new(), first_seed=0, paths=Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn eval_guidance(
    py: Python<'_>,
    checkpoint: PathBuf,
    on_scene: Bound<'_, PyAny>,
    steps: Vec<usize>,
    scenes: usize,
    first: u64,
    seeds: usize,
    seed: u64,
    alpha: f32,
    data: &str,
    families: Vec<String>,
    first_seed: u64,
    paths: Vec<PathBuf>,
) -> PyResult<String> {
    let model = load(py, &checkpoint)?;
    let builtin = data == "builtin";
    let mut src = source(data, families, first_seed, paths, Vec::new())?;
    let opts = GuidanceOptions {
        scenes,
        first,
        seeds,
        seed,
        alpha,
        builtin,
    };
    let methods = methods_for(&steps);
    eval_json(py, on_scene, |progress| {
        guidance_table(&model, &methods, &mut src, &opts, progress)
    })
}

/// JSON list of `mdgsim_policy::eval::closed_loop::ClosedLoopRow`: every
/// vehicle driven by MDG (`replan_every` steps between plans, with and
/// without reuse), by IDM and by the log; `on_scene(done)` after each scene.
#[pyfunction]
#[pyo3(signature = (checkpoint, on_scene, scenes=50, first=0, replan_every=10, horizon=None,
    data="builtin", families=Vec::new(), first_seed=0, paths=Vec::new(), densities=Vec::new(),
    schedule="one_step", steps=1))]
#[allow(clippy::too_many_arguments)]
pub fn eval_closedloop(
    py: Python<'_>,
    checkpoint: PathBuf,
    on_scene: Bound<'_, PyAny>,
    scenes: usize,
    first: u64,
    replan_every: usize,
    horizon: Option<usize>,
    data: &str,
    families: Vec<String>,
    first_seed: u64,
    paths: Vec<PathBuf>,
    densities: Vec<f32>,
    schedule: &str,
    steps: usize,
) -> PyResult<String> {
    let model = Arc::new(load(py, &checkpoint)?);
    let mut src = source(data, families, first_seed, paths, densities)?;
    let drivers = eval::drivers_for(replan_every, schedule.parse().map_err(policy_err)?, steps);
    eval_json(py, on_scene, |progress| {
        eval::closed_loop_table(&model, &drivers, &mut src, scenes, first, horizon, progress)
    })
}
