//! MDG from Python: `MdgPolicy` (load a checkpoint, sample joint futures
//! of a scenario or a running env), `train` and `eval_openloop` (the
//! Rust training run and open-loop evaluation, with a progress callback).
//! The model runs with the GIL released; callbacks re-attach briefly.

use std::path::PathBuf;
use std::sync::Arc;

use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use mdgsim_env::builtin::Family;
use mdgsim_env::sim::{SimConfig, Simulator};
use mdgsim_policy::checkpoint::{self, Metadata};
use mdgsim_policy::data::{BuiltinScenes, FileScenes, SceneSource};
use mdgsim_policy::eval::{self, EvalOptions, Method};
use mdgsim_policy::run::{self, TrainOptions};
use mdgsim_policy::scene::SceneBuilder;
use mdgsim_policy::{Error, Mask, Mdg, MdgConfig, Schedule};
use numpy::ndarray::{Array1, Array4};
use numpy::{IntoPyArray, PyArray1, PyArray4, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::env::Env;
use crate::errors::{raise, to_py};
use crate::scenario::Scenario;

/// Maps a policy-crate error onto `mdgsim.errors`.
pub fn policy_err(err: Error) -> PyErr {
    // candle appends a backtrace to its errors where RUST_BACKTRACE is set:
    // the message keeps only what precedes it.
    let full = err.to_string();
    let message = match full
        .find("\nstack backtrace:")
        .or_else(|| full.find("\n   0: "))
    {
        Some(k) => full[..k].to_string(),
        None => full,
    };
    match err {
        Error::Env(e) => to_py(e),
        Error::Config(_) | Error::Shape { .. } | Error::Schedule(_) => {
            raise("ConfigError", message, &[])
        }
        Error::Checkpoint { file, .. } => Python::attach(|py| {
            let f = file.into_pyobject(py).expect("str").into_any().unbind();
            raise("CheckpointError", message, &[("file", f)])
        }),
        Error::Io { path, .. } => Python::attach(|py| {
            let p = path.into_pyobject(py).expect("str").into_any().unbind();
            raise("MdgsimIOError", message, &[("filename", p)])
        }),
        Error::Candle(_) => raise("PolicyError", message, &[]),
    }
}

fn config_error(message: String) -> PyErr {
    raise("ConfigError", message, &[])
}

/// A preset by name: "cpu-small" or "paper".
fn preset(name: &str) -> PyResult<MdgConfig> {
    match name {
        "cpu-small" | "cpu_small" => Ok(MdgConfig::cpu_small()),
        "paper" => Ok(MdgConfig::paper()),
        other => Err(config_error(format!(
            "unknown preset {other:?}: expected \"cpu-small\" or \"paper\""
        ))),
    }
}

/// A scene source from `("builtin", families, first_seed)` or `("files", paths)`.
fn source(
    kind: &str,
    families: Vec<String>,
    first_seed: u64,
    paths: Vec<PathBuf>,
    densities: Vec<f32>,
) -> PyResult<SceneSource> {
    match kind {
        "builtin" => {
            let families = if families.is_empty() {
                Family::ALL.to_vec()
            } else {
                families
                    .iter()
                    .map(|f| Family::from_name(f).map_err(to_py))
                    .collect::<PyResult<_>>()?
            };
            Ok(SceneSource::Builtin(BuiltinScenes {
                families,
                first_seed,
                densities: if densities.is_empty() {
                    vec![1.0]
                } else {
                    densities
                },
            }))
        }
        "files" => Ok(SceneSource::Files(
            FileScenes::new(paths).map_err(policy_err)?,
        )),
        other => Err(config_error(format!(
            "unknown data kind {other:?}: expected \"builtin\" or \"files\""
        ))),
    }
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

/// Loads a checkpoint and its metadata.
fn load_model(path: &std::path::Path) -> mdgsim_policy::Result<(Mdg, Metadata)> {
    let meta = checkpoint::read_metadata(path)?;
    let vars = VarMap::new();
    let model = Mdg::new(
        &meta.config,
        VarBuilder::from_varmap(&vars, DType::F32, &Device::Cpu),
    )?;
    checkpoint::load(&vars, path)?;
    Ok((model, meta))
}

/// A schedule by name for `model`: "one_step", "time" or "agents" with
/// `steps` denoising steps (agents fixed in row order, or in `order`), or
/// the user's masks `[L + 1, N, T_a]`.
fn schedule(
    c: &MdgConfig,
    name: &str,
    steps: usize,
    order: Option<Vec<usize>>,
    masks: Option<Vec<Vec<u8>>>,
) -> mdgsim_policy::Result<Schedule> {
    let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
    match name {
        "one_step" => Ok(Schedule::one_step(n, ta, k)),
        "time" => Schedule::along_time(n, ta, k, steps),
        "agents" => {
            let order = order.unwrap_or_else(|| (0..n).collect());
            Schedule::along_agents(&order, ta, k, steps)
        }
        "custom" => {
            let masks = masks.ok_or_else(|| {
                Error::Config("schedule \"custom\" needs masks [L + 1, N, T_a]".into())
            })?;
            Schedule::custom(
                masks
                    .into_iter()
                    .map(|levels| Mask {
                        agents: n,
                        steps: ta,
                        levels,
                    })
                    .collect(),
                k,
            )
        }
        other => Err(Error::Config(format!(
            "unknown schedule {other:?}: expected \"one_step\", \"time\", \"agents\" or \"custom\""
        ))),
    }
}

/// MDG loaded from a checkpoint.
#[pyclass(module = "mdgsim._core", frozen)]
pub struct MdgPolicy {
    model: Arc<Mdg>,
    meta: Metadata,
    path: PathBuf,
}

#[pymethods]
impl MdgPolicy {
    /// Loads `path` (safetensors) with its `<path>.json` metadata.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let p = path.clone();
        let (model, meta) = py.detach(move || load_model(&p)).map_err(policy_err)?;
        Ok(Self {
            model: Arc::new(model),
            meta,
            path,
        })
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

    /// Joint futures of the agents nearest the SDC in `source` (a
    /// `Scenario` at its current step, or an `Env` at its current state):
    /// `(trajectories [S, N, T, 3] float32 (x, y, heading after each 0.1 s
    /// step, scenario frame), track ids [N] int64)`.
    #[pyo3(signature = (source, schedule="one_step", steps=1, num_samples=1, seed=0, order=None, masks=None))]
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
    ) -> PyResult<(Bound<'py, PyArray4<f32>>, Bound<'py, PyArray1<i64>>)> {
        let max = mdgsim_policy::config::limits::SAMPLES;
        if num_samples == 0 || num_samples > max {
            return Err(config_error(format!(
                "num_samples must be between 1 and {max}, got {num_samples}"
            )));
        }
        let c = self.model.config.clone();
        // The scene tensors, from a scenario's current step or an env's state.
        let tensors = if let Ok(s) = source.cast::<Scenario>() {
            let scenario = s.get().inner.clone();
            let c = c.clone();
            py.detach(move || -> mdgsim_policy::Result<_> {
                let sim = Simulator::new(scenario.clone(), SimConfig::replay())?;
                Ok((SceneBuilder::new(&scenario, &c).build(&sim), scenario))
            })
            .map_err(policy_err)?
        } else if let Ok(e) = source.cast::<Env>() {
            let env = e.borrow();
            let sim = env.sim();
            let scenario = sim.scenario().clone();
            (SceneBuilder::new(&scenario, &c).build(sim), scenario)
        } else {
            return Err(config_error(format!(
                "sample() takes an mdgsim Scenario or env, got {}",
                source.get_type().name()?
            )));
        };
        let (tensors, scenario) = tensors;
        let rows: Vec<usize> = tensors.agents.iter().flatten().copied().collect();
        let ids: Vec<i64> = rows.iter().map(|&i| scenario.tracks[i].id).collect();
        let order = match order {
            None => None,
            Some(want) => {
                let mut o = Vec::with_capacity(c.agents);
                for id in &want {
                    let row = ids.iter().position(|x| x == id).ok_or_else(|| {
                        config_error(format!(
                            "order names track {id}, which is not among the scene's agent rows {ids:?}"
                        ))
                    })?;
                    if o.contains(&row) {
                        return Err(config_error(format!("order names track {id} twice")));
                    }
                    o.push(row);
                }
                // Rows not named (and padding) follow in row order.
                let rest: Vec<usize> = (0..c.agents).filter(|r| !o.contains(r)).collect();
                o.extend(rest);
                Some(o)
            }
        };
        let masks = masks.map(|m| {
            let a = m.as_array();
            a.outer_iter()
                .map(|x| x.iter().copied().collect::<Vec<u8>>())
                .collect::<Vec<_>>()
        });
        if let Some(m) = &masks
            && m.iter().any(|x| x.len() != c.agents * c.action_steps())
        {
            return Err(config_error(format!(
                "masks must have shape [L + 1, {}, {}]",
                c.agents,
                c.action_steps()
            )));
        }
        let model = self.model.clone();
        let schedule_name = schedule.to_string();
        let n = rows.len();
        let (flat, t) = py
            .detach(move || -> mdgsim_policy::Result<(Vec<f32>, usize)> {
                let c = &model.config;
                let sched = self::schedule(c, &schedule_name, steps, order, masks)?;
                let p = model.prepare(std::slice::from_ref(&tensors), &Device::Cpu)?;
                let seeds: Vec<u64> = (0..num_samples as u64)
                    .map(|s| seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ s)
                    .collect();
                let t = c.horizon;
                let mut flat = Vec::with_capacity(num_samples * n * t * 3);
                for actions in model.sample_many(&p, &sched, &seeds)? {
                    let states = model.rollout(&p, &actions)?.squeeze(0)?.to_vec3::<f32>()?;
                    for row in states.into_iter().take(n) {
                        for s in row {
                            flat.extend_from_slice(&s[..3]);
                        }
                    }
                }
                Ok((flat, t))
            })
            .map_err(policy_err)?;
        let traj =
            Array4::from_shape_vec((num_samples, n, t, 3), flat).expect("S x N x T x 3 values");
        Ok((
            traj.into_pyarray(py),
            Array1::from_vec(ids).into_pyarray(py),
        ))
    }
}

/// Runs `mdgsim_policy::run::train`; `on_step(dict)` is called after every
/// step and stops the run (with a checkpoint) by returning False or raising.
#[pyfunction]
#[pyo3(signature = (out_dir, on_step, preset_name="cpu-small", steps=1000, batch_size=4, seed=0,
    checkpoint_every=200, resume=None, max_seconds=None, notes=String::new(),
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
    let mut config = preset(preset_name)?;
    if let Some(json) = overrides_json {
        // Settings over the preset, e.g. {"learning_rate": 1e-3}.
        let mut value = serde_json::to_value(&config).map_err(|e| config_error(e.to_string()))?;
        let over: serde_json::Value = serde_json::from_str(&json)
            .map_err(|e| config_error(format!("config overrides: {e}")))?;
        let obj = value
            .as_object_mut()
            .expect("a struct serialises to an object");
        for (k, v) in over
            .as_object()
            .ok_or_else(|| config_error("config overrides must be a JSON object".into()))?
        {
            if !obj.contains_key(k) {
                return Err(config_error(format!("unknown config setting {k:?}")));
            }
            obj.insert(k.clone(), v.clone());
        }
        config = serde_json::from_value(value)
            .map_err(|e| config_error(format!("config overrides: {e}")))?;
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
        run::train(&opts, &mut src, |p| {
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
    let (model, _) = py.detach(|| load_model(&checkpoint)).map_err(policy_err)?;
    let mut methods = Vec::new();
    for (label, name, steps) in schedules {
        let s = schedule(&model.config, &name, steps, None, None).map_err(policy_err)?;
        methods.push(Method::Mdg {
            name: label,
            schedule: s,
        });
    }
    if baselines {
        methods.extend([Method::ConstantVelocity, Method::Idm, Method::Log]);
    }
    let mut src = source(data, families, first_seed, paths, densities)?;
    let opts = EvalOptions {
        scenes,
        first,
        samples,
        seed,
    };
    let callback = on_scene.unbind();
    let mut raised: Option<PyErr> = None;
    let scores = py
        .detach(|| {
            eval::open_loop(&model, &methods, &mut src, &opts, |k| {
                // Only an error stops an evaluation; the result is not read.
                call_back(&callback, k, &mut raised) || raised.is_none()
            })
        })
        .map_err(policy_err)?;
    if let Some(e) = raised {
        return Err(e);
    }
    serde_json::to_string(&scores).map_err(|e| config_error(e.to_string()))
}
