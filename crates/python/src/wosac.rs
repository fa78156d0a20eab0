//! The Sim Agents metrics (`mdgsim_env::wosac`) and rollouts
//! (`mdgsim_policy::wosac`) for Python: scoring a submission file, or
//! simulating and scoring a chunk of scenarios with the GIL released;
//! rows come back as dicts with the official field names.

use std::path::PathBuf;
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::wosac::{self, LogScene, MetricsConfig, SimAgentMetrics};
use mdgsim_policy::wosac::{SimAgentPolicy, WosacJob, WosacOptions, joint_scene_of, score_jobs};
use prost::Message;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::env::Env;
use crate::errors::{config_error, policy_err, to_py};
use crate::policy::MdgPolicy;
use crate::scenario::Scenario;

fn config_of(name: &str) -> PyResult<MetricsConfig> {
    MetricsConfig::from_name(name).ok_or_else(|| {
        config_error(format!(
            "unknown WOSAC config {name:?}: expected one of {}",
            MetricsConfig::NAMES.join(", ")
        ))
    })
}

/// `{"scenario_id", "metrics", "bucketed"}` of one scenario's metrics.
fn row<'py>(
    py: Python<'py>,
    m: &SimAgentMetrics,
    c: &MetricsConfig,
) -> PyResult<Bound<'py, PyAny>> {
    let d = pyo3::types::PyDict::new(py);
    let conv = |e: pythonize::PythonizeError| config_error(format!("WOSAC metrics: {e}"));
    d.set_item("scenario_id", &m.scenario_id)?;
    d.set_item("metrics", pythonize::pythonize(py, m).map_err(conv)?)?;
    d.set_item(
        "bucketed",
        pythonize::pythonize(py, &wosac::bucketed(m, c)).map_err(conv)?,
    )?;
    Ok(d.into_any())
}

/// Scores the submission file `submission` against the scenarios of
/// `scenario_files` under `config` (`2024`, `2025` or `testdata`):
/// one row per submitted scenario.
#[pyfunction]
pub fn wosac_score<'py>(
    py: Python<'py>,
    scenario_files: Vec<PathBuf>,
    submission: PathBuf,
    config: String,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let c = config_of(&config)?;
    let metrics = py
        .detach(|| -> mdgsim_env::Result<Vec<SimAgentMetrics>> {
            let scenes: Vec<LogScene> = scenario_files
                .iter()
                .map(|f| wosac::read_log_scenes(f, None))
                .collect::<mdgsim_env::Result<Vec<_>>>()?
                .into_iter()
                .flatten()
                .map(|(_, s)| s)
                .collect();
            let sub = wosac::read_submission(&submission)?;
            wosac::score_submission(&scenes, &sub, &c, &submission.display().to_string())
        })
        .map_err(to_py)?;
    metrics.iter().map(|m| row(py, m, &c)).collect()
}

/// Rows (dicts) and `ScenarioRollouts` proto bytes.
type RowsAndProtos<'py> = (Vec<Bound<'py, PyAny>>, Vec<Bound<'py, PyBytes>>);

/// Simulates `rollouts` rollouts of every scenario (a `Scenario`, a
/// built-in `("builtin", family, seed)` or a file record `("file", path,
/// record)`; positions in the whole set `indices`) under `policy` (with
/// its MDG `model` where it needs one) and scores them under `config` on
/// `threads` threads. Returns the rows and, with `keep`, each scenario's
/// `ScenarioRollouts` proto bytes.
#[pyfunction]
#[pyo3(signature = (scenarios, indices, policy, model, rollouts, seed, config, threads, keep))]
#[allow(clippy::too_many_arguments)]
pub fn wosac_simulate<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyAny>>,
    indices: Vec<u64>,
    policy: String,
    model: Option<PyRef<'py, MdgPolicy>>,
    rollouts: usize,
    seed: u64,
    config: String,
    threads: usize,
    keep: bool,
) -> PyResult<RowsAndProtos<'py>> {
    if scenarios.len() != indices.len() {
        return Err(config_error(format!(
            "{} scenarios but {} indices",
            scenarios.len(),
            indices.len()
        )));
    }
    let c = config_of(&config)?;
    let policy =
        SimAgentPolicy::from_name(&policy, model.map(|m| m.model.clone())).map_err(policy_err)?;
    // Converted while attached; file records are read after detaching,
    // each file once, decoding only the records the chunk names.
    enum Spec {
        Ready(Arc<mdgsim_env::scenario::Scenario>, LogScene),
        File(PathBuf, usize),
    }
    let mut specs = Vec::with_capacity(scenarios.len());
    for (s, &index) in scenarios.iter().zip(&indices) {
        specs.push(if let Ok(s) = s.cast::<Scenario>() {
            let scenario = s.get().inner.clone();
            let scene = LogScene::from_scenario(&scenario).map_err(to_py)?;
            Spec::Ready(scenario, scene)
        } else if let Ok((kind, family, seed)) = s.extract::<(String, String, u64)>()
            && kind == "builtin"
        {
            let scenario = Arc::new(generate(Family::from_name(&family).map_err(to_py)?, seed));
            let scene = LogScene::from_scenario(&scenario).map_err(to_py)?;
            Spec::Ready(scenario, scene)
        } else if let Ok((kind, path, record)) = s.extract::<(String, PathBuf, usize)>()
            && kind == "file"
        {
            Spec::File(path, record)
        } else {
            return Err(config_error(format!(
                "scenario {index}: expected a Scenario, (\"builtin\", family, seed) or (\"file\", path, record)"
            )));
        });
    }
    let read = |specs: Vec<Spec>| -> mdgsim_env::Result<Vec<WosacJob>> {
        let mut wanted: std::collections::BTreeMap<PathBuf, Vec<usize>> = Default::default();
        for s in &specs {
            if let Spec::File(p, r) = s {
                wanted.entry(p.clone()).or_default().push(*r);
            }
        }
        let mut loaded = std::collections::HashMap::new();
        for (path, mut records) in wanted {
            records.sort_unstable();
            records.dedup();
            let got = wosac::read_log_scenes_at(&path, None, &records)?;
            for (r, pair) in records.into_iter().zip(got) {
                loaded.insert((path.clone(), r), pair);
            }
        }
        Ok(specs
            .into_iter()
            .zip(&indices)
            .map(|(s, &index)| {
                let (scenario, scene) = match s {
                    Spec::Ready(a, b) => (a, b),
                    Spec::File(p, r) => {
                        let (a, b) = loaded[&(p, r)].clone();
                        (Arc::new(a), b)
                    }
                };
                WosacJob {
                    index,
                    scenario,
                    scene: Arc::new(scene),
                }
            })
            .collect())
    };
    let options = WosacOptions { rollouts, seed };
    let jobs = py.detach(|| read(specs)).map_err(to_py)?;
    let out = py
        .detach(|| score_jobs(&jobs, &policy, &c, &options, threads, keep))
        .map_err(policy_err)?;
    let rows = out
        .iter()
        .map(|(m, _)| row(py, m, &c))
        .collect::<PyResult<Vec<_>>>()?;
    let protos = out
        .iter()
        .filter_map(|(_, r)| r.as_ref())
        .map(|r| PyBytes::new(py, &r.encode_to_vec()))
        .collect();
    Ok((rows, protos))
}

/// The dataset aggregate of metrics dicts (as the rows' `metrics`) under
/// `config`: `{"metrics", "bucketed"}`.
#[pyfunction]
pub fn wosac_aggregate<'py>(
    py: Python<'py>,
    metrics: Vec<Bound<'py, PyAny>>,
    config: String,
) -> PyResult<Bound<'py, PyAny>> {
    let c = config_of(&config)?;
    let all = metrics
        .iter()
        .map(|m| pythonize::depythonize::<SimAgentMetrics>(m))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| config_error(format!("WOSAC metrics: {e}")))?;
    let mut agg = wosac::aggregate(&all);
    agg.metametric = wosac::metrics::metametric(&agg, &c);
    row(py, &agg, &c)
}

/// Writes a submission file of `parts` (`ScenarioRollouts` proto bytes)
/// named `method`; `closed_loop` says whether it acknowledges the closed-loop
/// requirement (false for policies that read the logged future).
#[pyfunction]
pub fn wosac_write_submission(
    path: PathBuf,
    parts: Vec<Vec<u8>>,
    method: String,
    closed_loop: bool,
) -> PyResult<()> {
    let scenario_rollouts = parts
        .iter()
        .map(|b| {
            wosac::proto::ScenarioRollouts::decode(&b[..])
                .map_err(|e| config_error(format!("ScenarioRollouts bytes: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let sub = wosac::Submission {
        scenario_rollouts,
        submission_type: 1,
        unique_method_name: method,
        acknowledge_complies_with_closed_loop_requirement: closed_loop,
        ..Default::default()
    };
    wosac::write_submission(&path, &sub).map_err(to_py)
}

/// The joint scene (`JointScene` proto bytes) of an env's finished
/// 80-step episode: every sim agent of its scenario, as a rollout.
#[pyfunction]
pub fn wosac_joint_scene<'py>(
    py: Python<'py>,
    env: PyRef<'py, Env>,
) -> PyResult<Bound<'py, PyBytes>> {
    let core = env.core();
    let sim = core.sim();
    let scene = LogScene::from_scenario(sim.scenario()).map_err(to_py)?;
    let joint = joint_scene_of(sim, &scene).map_err(policy_err)?;
    Ok(PyBytes::new(py, &joint.encode_to_vec()))
}

/// Scores joint scenes (`JointScene` proto bytes, 32 of them) of the
/// scenario `scenario` under `config`: the row and the `ScenarioRollouts`
/// proto bytes.
#[pyfunction]
pub fn wosac_score_joint_scenes<'py>(
    py: Python<'py>,
    scenario: PyRef<'py, Scenario>,
    scenes: Vec<Vec<u8>>,
    config: String,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyBytes>)> {
    let c = config_of(&config)?;
    let scene = LogScene::from_scenario(&scenario.inner).map_err(to_py)?;
    let joint_scenes = scenes
        .iter()
        .map(|b| {
            wosac::proto::JointScene::decode(&b[..])
                .map_err(|e| config_error(format!("JointScene bytes: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let rollouts = wosac::proto::ScenarioRollouts {
        scenario_id: scene.scenario_id.clone(),
        joint_scenes,
    };
    let m = py
        .detach(|| {
            wosac::validate_rollouts(&rollouts, &scene, "<python policy>", 0)?;
            wosac::scenario_metrics(&scene, &rollouts, &c)
        })
        .map_err(to_py)?;
    Ok((
        row(py, &m, &c)?,
        PyBytes::new(py, &rollouts.encode_to_vec()),
    ))
}
