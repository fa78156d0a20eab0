//! The benchmark runner (`mdgsim_policy::bench`) for Python: one call runs
//! a chunk of scenarios with the GIL released and returns its rows as
//! dicts; summaries, plots and the nuPlan score of a finished env.

use std::path::PathBuf;
use std::sync::Arc;

use mdgsim_env::builtin::Family;
use mdgsim_env::metrics::nuplan::ComfortLimits;
use mdgsim_env::sim::Selector;
use mdgsim_policy::bench::{
    self, Background, BenchOptions, Planner, ScenarioJob, ScenarioRow, ScenarioSpec,
};
use pyo3::prelude::*;

use crate::env::Env;
use crate::errors::{config_error, policy_err, to_py};
use crate::policy::MdgPolicy;
use crate::scenario::Scenario;

fn rows_from(rows: &Bound<'_, PyAny>) -> PyResult<Vec<ScenarioRow>> {
    pythonize::depythonize(rows).map_err(|e| config_error(format!("benchmark rows: {e}")))
}

/// Runs every planner against every background on `scenarios` (each a
/// `Scenario` or a built-in `(family, seed)`, generated in parallel; their
/// positions in the whole set are `indices`) on `threads` threads:
/// planners and backgrounds are `(name, policy or None)`, `ego` selector
/// names, `horizon` steps or `None`.
#[pyfunction]
#[pyo3(signature = (scenarios, indices, planners, backgrounds, ego, horizon, seed, threads))]
#[allow(clippy::too_many_arguments)]
pub fn bench_run<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyAny>>,
    indices: Vec<u64>,
    planners: Vec<(String, Option<PyRef<'py, MdgPolicy>>)>,
    backgrounds: Vec<(String, Option<PyRef<'py, MdgPolicy>>)>,
    ego: Vec<String>,
    horizon: Option<usize>,
    seed: u64,
    threads: usize,
) -> PyResult<Bound<'py, PyAny>> {
    if scenarios.len() != indices.len() {
        return Err(config_error(format!(
            "{} scenarios but {} indices",
            scenarios.len(),
            indices.len()
        )));
    }
    let mut specs = Vec::with_capacity(scenarios.len());
    for (s, &index) in scenarios.iter().zip(&indices) {
        let spec = if let Ok(s) = s.cast::<Scenario>() {
            ScenarioSpec::Loaded(s.get().inner.clone())
        } else {
            let (family, seed): (String, u64) = s.extract().map_err(|_| {
                config_error(format!(
                    "scenario {index}: expected a Scenario or a built-in (family, seed)"
                ))
            })?;
            ScenarioSpec::Builtin(Family::from_name(&family).map_err(to_py)?, seed)
        };
        specs.push((index, spec));
    }
    let planners = planners
        .into_iter()
        .map(|(n, m)| Planner::from_name(&n, m.map(|m| m.model.clone())))
        .collect::<Result<Vec<_>, _>>()
        .map_err(policy_err)?;
    let backgrounds = backgrounds
        .into_iter()
        .map(|(n, m)| Background::from_name(&n, m.map(|m| m.model.clone())))
        .collect::<Result<Vec<_>, _>>()
        .map_err(policy_err)?;
    let ego = ego
        .iter()
        .map(|s| s.parse::<Selector>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(to_py)?;
    let options = BenchOptions {
        ego,
        horizon,
        seed,
        ..Default::default()
    };
    let rows = py
        .detach(|| bench::run_specs(specs, &planners, &backgrounds, &options, threads))
        .map_err(policy_err)?;
    pythonize::pythonize(py, &rows).map_err(|e| config_error(format!("benchmark rows: {e}")))
}

/// The summaries of rows (dicts as `bench_run` returns) per (planner, background).
#[pyfunction]
pub fn bench_summarise<'py>(
    py: Python<'py>,
    rows: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let rows = rows_from(rows)?;
    pythonize::pythonize(py, &bench::summarise(&rows))
        .map_err(|e| config_error(format!("benchmark summary: {e}")))
}

/// Writes the plots of rows into `dir`.
#[pyfunction]
pub fn bench_plots(py: Python<'_>, dir: PathBuf, rows: &Bound<'_, PyAny>) -> PyResult<()> {
    let rows = rows_from(rows)?;
    py.detach(|| bench::plot::write_plots(&dir, &bench::summarise(&rows), &rows))
        .map_err(policy_err)
}

/// The benchmark row of an env's agent `k` over its episode so far, as
/// `bench_run` gives it, for a planner run from Python.
#[pyfunction]
#[pyo3(signature = (env, k, index, planner, background))]
pub fn bench_row<'py>(
    py: Python<'py>,
    env: PyRef<'py, Env>,
    k: usize,
    index: u64,
    planner: String,
    background: String,
) -> PyResult<Bound<'py, PyAny>> {
    let core = env.core();
    let Some(&ego) = core.agents().get(k) else {
        return Err(config_error(format!("the env has no agent {k}")));
    };
    let job = ScenarioJob {
        index,
        scenario: Arc::clone(core.sim().scenario()),
    };
    let row = ScenarioRow::of_simulation(
        &job,
        core.sim(),
        ego,
        core.agents(),
        &planner,
        &background,
        &ComfortLimits::default(),
    );
    pythonize::pythonize(py, &row).map_err(|e| config_error(format!("benchmark row: {e}")))
}

/// `(base, R)` when `name` is one of `bases` with a replan suffix (`"mdg:40"`:
/// MDG replanning every 40 simulator steps), else `None`; a suffix that is not
/// a positive integer raises `ConfigError`
/// (`mdgsim_policy::closed_loop::controller::replan_suffix`).
#[pyfunction]
pub fn replan_suffix(name: &str, bases: Vec<String>) -> PyResult<Option<(String, usize)>> {
    let bases: Vec<&str> = bases.iter().map(String::as_str).collect();
    Ok(
        mdgsim_policy::closed_loop::controller::replan_suffix(name, &bases)
            .map_err(policy_err)?
            .map(|(base, r)| (base.to_string(), r)),
    )
}
