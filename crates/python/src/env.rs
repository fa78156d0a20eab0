//! `Env` (one scene) and `VecEnv` (a batch with automatic resets): the
//! Rust side of `mdgsim.parallel_env`, `mdgsim/Ego-v0` and
//! `mdgsim.VectorEnv`. Every call that simulates, observes or renders runs
//! with the GIL released.

use std::sync::Arc;

use mdgsim_env::render::{RenderConfig, View, render};
use mdgsim_env::rl::{
    INFO_IS_FLAG, INFO_NAMES, MapChunks, MultiAgentEnv, STATE_FEATURES, SceneSnapshot,
    VecEnv as CoreVecEnv,
};
use mdgsim_env::sim::MapIndex;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3,
    PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyFloat, PyList, PyString};

use crate::config::parse_env_config;
use crate::errors::{raise, to_py};
use crate::scenario::Scenario;
use crate::traffic::MdgTraffic;

/// Parses a render view: "sdc" (with a radius) or "scene".
pub fn parse_view(view: &str, radius_m: f32) -> PyResult<View> {
    match view {
        "sdc" => Ok(View::Sdc { radius_m }),
        "scene" => Ok(View::Scene),
        other => Err(raise(
            "ConfigError",
            format!("unknown render view {other:?}: expected \"sdc\" or \"scene\""),
            &[],
        )),
    }
}

type StepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyList>,
);

/// `mdgsim.infos.NOT_APPLICABLE`: the NaN that infos hold for measures
/// that do not apply, equal to itself so that the infos of two equal runs
/// compare equal.
static NOT_APPLICABLE: PyOnceLock<Py<PyFloat>> = PyOnceLock::new();

/// One scene with controlled agents (see `mdgsim_env::rl::MultiAgentEnv`).
#[pyclass(module = "mdgsim._core")]
pub struct Env {
    inner: MultiAgentEnv,
    /// Agent names for [`Env::step_named`], `[num_agents]`, and their rows.
    names: Vec<Py<PyString>>,
    rows: std::collections::HashMap<String, usize>,
    /// Scratch for the actions of [`Env::step_named`].
    batch: Vec<f32>,
    /// What infos hold for measures that do not apply (flags: false), or
    /// `None` for `None` in both; NaN is [`NOT_APPLICABLE`].
    info_fill: Option<Py<PyAny>>,
}

/// The per-step outputs of [`Env::step_named`]: dicts keyed by agent name
/// and the names still acting.
type NamedOutputs<'py> = (
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyDict>,
    Bound<'py, PyList>,
);

/// Copies `value` into `row` clipped to [-1, 1] when it is a contiguous 1-D
/// array of `T` with `row.len()` finite values; false otherwise.
fn read_row<T: numpy::Element + Copy + Into<f64>>(
    value: &Bound<'_, PyAny>,
    row: &mut [f32],
) -> bool {
    let Ok(a) = value.cast::<numpy::PyArray1<T>>() else {
        return false;
    };
    let a = a.readonly();
    let Ok(s) = a.as_slice() else {
        return false;
    };
    if s.len() != row.len() || !s.iter().all(|&v| v.into().is_finite()) {
        return false;
    }
    for (r, &v) in row.iter_mut().zip(s) {
        *r = v.into().clamp(-1.0, 1.0) as f32;
    }
    true
}

fn action_error(message: String, agent: &Bound<'_, PyAny>) -> PyErr {
    raise("ActionError", message, &[("agent", agent.clone().unbind())])
}

impl Env {
    /// Runs `f` and then observes every agent, all in one release of the
    /// GIL (each release and re-acquisition costs a thread hand-off when
    /// several Python threads step envs).
    fn run_and_observe<'py>(
        &mut self,
        py: Python<'py>,
        f: impl FnOnce(&mut MultiAgentEnv) -> mdgsim_env::Result<()> + Send,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (n, d) = (self.inner.agents().len(), self.inner.layout().dim);
        let inner = &mut self.inner;
        let buf = py
            .detach(|| {
                f(inner)?;
                let mut buf = vec![0.0f32; n * d];
                inner.observe(&mut buf);
                Ok(buf)
            })
            .map_err(to_py)?;
        Ok(Array2::from_shape_vec((n, d), buf)
            .expect("n x d values")
            .into_pyarray(py))
    }

    /// One fresh dict per agent: `track_id`, booleans for the flag
    /// metrics, floats for the others; a metric that does not apply (e.g.
    /// off-road for a pedestrian) holds `info_fill` (`NOT_APPLICABLE` by default;
    /// flags false), for clients that build tensors from infos, or `None`
    /// without a fill.
    fn infos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let keys: Vec<Bound<'py, PyString>> =
            INFO_NAMES.iter().map(|k| PyString::new(py, k)).collect();
        let out = PyList::empty(py);
        let tracks = &self.inner.sim().scenario().tracks;
        for (k, &i) in self.inner.agents().iter().enumerate() {
            let d = PyDict::new(py);
            d.set_item("track_id", tracks[i].id)?;
            for ((key, v), is_flag) in keys.iter().zip(self.inner.info(k)).zip(INFO_IS_FLAG) {
                match (v.is_nan(), &self.info_fill, is_flag) {
                    (true, None, _) => d.set_item(key, py.None())?,
                    (true, Some(_), true) => d.set_item(key, false)?,
                    (true, Some(fill), false) => d.set_item(key, fill.bind(py))?,
                    (false, _, true) => d.set_item(key, v != 0.0)?,
                    (false, _, false) => d.set_item(key, v)?,
                }
            }
            out.append(d)?;
        }
        Ok(out)
    }
}

impl Env {
    /// The simulator of the current episode.
    pub fn sim(&self) -> &mdgsim_env::sim::Simulator {
        self.inner.sim()
    }

    /// The environment.
    pub fn core(&self) -> &MultiAgentEnv {
        &self.inner
    }
}

/// The object infos hold for `fill`: [`NOT_APPLICABLE`] for NaN, else a float.
fn info_fill_object(py: Python<'_>, fill: f64) -> PyResult<Py<PyAny>> {
    if fill.is_nan() {
        Ok(NOT_APPLICABLE
            .import(py, "mdgsim.infos", "NOT_APPLICABLE")?
            .clone()
            .into_any()
            .unbind())
    } else {
        Ok(PyFloat::new(py, fill).into_any().unbind())
    }
}

/// The background policy of a config dict's `background_policy` (an
/// `MdgTraffic`), if any.
fn background_policy(
    config: &Bound<'_, PyDict>,
) -> PyResult<Option<Box<dyn mdgsim_env::sim::Policy>>> {
    match config.get_item("background_policy")? {
        Some(v) if !v.is_none() => {
            let t = v.cast::<MdgTraffic>().map_err(|_| {
                raise(
                    "ConfigError",
                    "background_policy must be an MDGTraffic".into(),
                    &[],
                )
            })?;
            Ok(Some(Box::new(t.get().controller())))
        }
        _ => Ok(None),
    }
}

#[pymethods]
impl Env {
    /// An env over `scenario` with the flat `config` dict of `mdgsim.env.EnvConfig`.
    #[new]
    fn new(py: Python<'_>, scenario: &Scenario, config: &Bound<'_, PyDict>) -> PyResult<Self> {
        let info_fill = match config.get_item("info_fill")? {
            Some(v) if !v.is_none() => Some(info_fill_object(
                py,
                v.extract::<f64>().map_err(|_| {
                    raise(
                        "ConfigError",
                        "info_fill must be a number or None".into(),
                        &[],
                    )
                })?,
            )?),
            _ => None,
        };
        let background = background_policy(config)?;
        let config = parse_env_config(config)?;
        // Sizes are checked before the map pieces of that size are cut.
        config.validate().map_err(to_py)?;
        let s = scenario.inner.clone();
        let inner = py
            .detach(|| {
                let map = Arc::new(MapIndex::new(&s));
                let chunks = Arc::new(MapChunks::new(&s.map, &config.obs));
                let mut env = MultiAgentEnv::new(s, map, chunks, config)?;
                if let Some(p) = background {
                    env.set_background(p)?;
                }
                Ok(env)
            })
            .map_err(to_py)?;
        Ok(Self {
            inner,
            names: Vec::new(),
            rows: Default::default(),
            batch: Vec::new(),
            info_fill,
        })
    }

    /// Sets the agent names that [`Env::step_named`] reads and writes.
    fn set_names(&mut self, py: Python<'_>, names: Vec<String>) -> PyResult<()> {
        if names.len() != self.inner.agents().len() {
            return Err(raise(
                "ConfigError",
                format!(
                    "{} names for {} agents",
                    names.len(),
                    self.inner.agents().len()
                ),
                &[],
            ));
        }
        self.names = names
            .iter()
            .map(|n| PyString::new(py, n).unbind())
            .collect();
        self.rows = names.into_iter().enumerate().map(|(k, n)| (n, k)).collect();
        Ok(())
    }

    /// The PettingZoo step: `actions` maps the name of every live agent to
    /// its action (float32 / float64 arrays of shape `(action_dim,)` are read
    /// directly; anything else goes through `check`, which converts it or
    /// raises). Returns dicts keyed by the names of the agents that were
    /// live (observations, rewards, terminations, truncations, infos) and
    /// the names still live. Errors name the agent; nothing changes on error.
    fn step_named<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyDict>,
        check: &Bound<'py, PyAny>,
    ) -> PyResult<NamedOutputs<'py>> {
        let n = self.inner.agents().len();
        let dim = self.inner.action_scale().dim();
        if self.names.len() != n {
            return Err(raise("StateError", "agent names are not set".into(), &[]));
        }
        let running = self.inner.running().to_vec();
        let live = running.iter().filter(|r| **r).count();
        let rows = &self.rows;
        let index = |key: &Bound<'py, PyAny>| -> Option<usize> {
            let k = key.cast::<PyString>().ok()?;
            rows.get(k.to_str().ok()?).copied()
        };
        self.batch.clear();
        self.batch.resize(n * dim, 0.0);
        let mut given = vec![false; n];
        for (key, value) in actions.iter() {
            let Some(k) = index(&key).filter(|&k| running[k]) else {
                let why = if index(&key).is_some() {
                    "finished at an earlier step"
                } else {
                    "not an agent of this episode"
                };
                return Err(action_error(
                    format!(
                        "action for agent {}, which is {why}; live agents: {live}",
                        key.repr()?
                    ),
                    &key,
                ));
            };
            given[k] = true;
            let row = &mut self.batch[k * dim..(k + 1) * dim];
            let fast = read_row::<f32>(&value, row) || read_row::<f64>(&value, row);
            if !fast {
                // Converts array-likes, or raises the error that names the problem.
                let checked = check.call1((key.clone(), value, dim))?;
                let a = checked.cast::<numpy::PyArray1<f32>>()?.readonly();
                row.copy_from_slice(a.as_slice()?);
            }
        }
        if let Some(k) = (0..n).find(|&k| running[k] && !given[k]) {
            let missing = (0..n).filter(|&k| running[k] && !given[k]).count();
            let name = self.names[k].bind(py).clone().into_any();
            return Err(action_error(
                format!(
                    "no action for live agent {} ({missing} missing): every live agent acts each step",
                    name.repr()?
                ),
                &name,
            ));
        }
        let batch = std::mem::take(&mut self.batch);
        let obs = self.run_and_observe(py, |e| e.step(&batch));
        self.batch = batch;
        let obs = obs?;
        let infos = self.infos(py)?;
        let (o, r, te, tr, inf, still) = (
            PyDict::new(py),
            PyDict::new(py),
            PyDict::new(py),
            PyDict::new(py),
            PyDict::new(py),
            PyList::empty(py),
        );
        let (rew, term, trunc) = (
            self.inner.rewards(),
            self.inner.terminated(),
            self.inner.truncated(),
        );
        let now = self.inner.running();
        for k in (0..n).filter(|&k| running[k]) {
            let name = self.names[k].bind(py);
            o.set_item(name, obs.get_item(k)?)?;
            r.set_item(name, rew[k] as f64)?;
            te.set_item(name, term[k])?;
            tr.set_item(name, trunc[k])?;
            inf.set_item(name, infos.get_item(k)?)?;
            if now[k] {
                still.append(name)?;
            }
        }
        Ok((o, r, te, tr, inf, still))
    }

    /// Names of the columns of the info arrays.
    #[staticmethod]
    fn info_names() -> Vec<&'static str> {
        INFO_NAMES.to_vec()
    }

    /// Track ids of the controlled agents, nearest the SDC first.
    fn agent_ids(&self) -> Vec<i64> {
        let tracks = &self.inner.sim().scenario().tracks;
        self.inner.agents().iter().map(|&i| tracks[i].id).collect()
    }

    /// Object types of the controlled agents ("vehicle", "pedestrian", "cyclist", "other").
    fn agent_types(&self) -> Vec<&'static str> {
        let tracks = &self.inner.sim().scenario().tracks;
        self.inner
            .agents()
            .iter()
            .map(|&i| tracks[i].object_type.as_str())
            .collect()
    }

    /// Length of an observation vector.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.layout().dim
    }

    /// Components of an action.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_scale().dim()
    }

    /// `(low, high)` of every observation feature, `[obs_dim]` each.
    fn obs_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>) {
        let (lo, hi) = self.inner.bounds();
        (
            Array1::from_vec(lo.to_vec()).into_pyarray(py),
            Array1::from_vec(hi.to_vec()).into_pyarray(py),
        )
    }

    /// `(name, offset, length)` of the observation blocks.
    fn obs_blocks(&self) -> Vec<(&'static str, usize, usize)> {
        self.inner.layout().blocks().to_vec()
    }

    /// Physical `(low, high)` of each action component (what -1 and +1 mean).
    fn action_physical_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let (lo, hi) = self.inner.action_scale().physical_bounds();
        (lo.to_vec(), hi.to_vec())
    }

    /// Current step index in the scenario.
    #[getter]
    fn t(&self) -> usize {
        self.inner.sim().t()
    }

    /// Whether the episode is over.
    #[getter]
    fn episode_over(&self) -> bool {
        self.inner.episode_over()
    }

    /// Whether each controlled agent still acts, `[num_agents]`.
    fn running<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        Array1::from_vec(self.inner.running().to_vec()).into_pyarray(py)
    }

    /// Resets to the scenario's current time index; returns the
    /// observations `[num_agents, obs_dim]` and one info dict per agent.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyList>)> {
        let obs = self.run_and_observe(py, |e| e.reset())?;
        Ok((obs, self.infos(py)?))
    }

    /// Steps with normalised actions `[num_agents, action_dim]` (rows of
    /// finished agents ignored); returns fresh arrays `(obs, rewards,
    /// terminated, truncated, infos)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<StepArrays<'py>> {
        let a = actions.as_slice().map_err(|_| {
            raise(
                "ActionError",
                "actions must be a C-contiguous float32 array".into(),
                &[],
            )
        })?;
        let obs = self.run_and_observe(py, |e| e.step(a))?;
        Ok((
            obs,
            Array1::from_vec(self.inner.rewards().to_vec()).into_pyarray(py),
            Array1::from_vec(self.inner.terminated().to_vec()).into_pyarray(py),
            Array1::from_vec(self.inner.truncated().to_vec()).into_pyarray(py),
            self.infos(py)?,
        ))
    }

    /// The global state, `[rows, STATE_FEATURES]` (see
    /// `mdgsim_env::rl::MultiAgentEnv::state`).
    fn state<'py>(
        &self,
        py: Python<'py>,
        slots: usize,
        rows: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        if rows > mdgsim_env::rl::limits::STATE_ROWS {
            return Err(raise(
                "ConfigError",
                format!(
                    "state_tracks = {rows} is over the limit of {}",
                    mdgsim_env::rl::limits::STATE_ROWS
                ),
                &[],
            ));
        }
        let mut flat = vec![0.0f32; rows * STATE_FEATURES];
        self.inner.state(slots, &mut flat);
        Ok(Array2::from_shape_vec((rows, STATE_FEATURES), flat)
            .expect("rows x features")
            .into_pyarray(py))
    }

    /// Features per row of `state`.
    #[staticmethod]
    fn state_features() -> usize {
        STATE_FEATURES
    }

    /// The normalised actions of the episode so far, `[steps, num_agents, action_dim]` float32.
    fn episode_actions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f32>> {
        let (n, d) = (self.inner.agents().len(), self.inner.action_scale().dim());
        let log = self.inner.episode_actions().to_vec();
        let steps = log.len() / (n * d);
        Array3::from_shape_vec((steps, n, d), log)
            .expect("whole steps")
            .into_pyarray(py)
    }

    /// Resets, then steps through `actions` (what `episode_actions`
    /// returned): the env ends exactly where it was then.
    fn replay(&mut self, py: Python<'_>, actions: PyReadonlyArray3<'_, f32>) -> PyResult<()> {
        let a = actions.as_array().iter().copied().collect::<Vec<f32>>();
        let inner = &mut self.inner;
        py.detach(|| inner.replay(&a)).map_err(to_py)
    }

    /// An independent copy of this env in its current state (it continues
    /// bitwise like the original).
    fn copy(&self, py: Python<'_>) -> Self {
        Self {
            inner: self.inner.clone(),
            names: self.names.iter().map(|n| n.clone_ref(py)).collect(),
            rows: self.rows.clone(),
            batch: Vec::new(),
            info_fill: self.info_fill.as_ref().map(|f| f.clone_ref(py)),
        }
    }

    /// Top-down frame `[height, width, 3]` uint8 of the current step.
    #[pyo3(signature = (width=400, height=400, view="sdc", radius_m=50.0))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
        view: &str,
        radius_m: f32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let config = RenderConfig {
            width,
            height,
            view: parse_view(view, radius_m)?,
        };
        let sim = self.inner.sim();
        let rgb = py
            .detach(|| render(sim, &config).map(|c| c.to_rgb()))
            .map_err(to_py)?;
        Ok(Array3::from_shape_vec((height, width, 3), rgb)
            .expect("h x w x 3")
            .into_pyarray(py))
    }
}

/// Many scenes stepped together into caller-owned NumPy buffers (see
/// `mdgsim_env::rl::VecEnv`).
#[pyclass(module = "mdgsim._core")]
pub struct VecEnv {
    inner: CoreVecEnv,
}

/// Borrows `value` for writing as the `name` buffer: a writeable,
/// C-contiguous NumPy array of `T` that overlaps no other buffer of the
/// call; anything else is a `ConfigError` naming the buffer.
fn writable<'py, T: numpy::Element, D: numpy::ndarray::Dimension>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<numpy::PyReadwriteArray<'py, T, D>> {
    let bad = |why: String| raise("ConfigError", format!("the {name} buffer {why}"), &[]);
    let Ok(a) = value.cast::<numpy::PyArray<T, D>>() else {
        let got = match value.cast::<numpy::PyUntypedArray>() {
            Ok(u) => format!(
                "an array of dtype {} and {} dimensions",
                u.dtype(),
                u.ndim()
            ),
            Err(_) => format!("a {}", value.get_type().name()?),
        };
        return Err(bad(format!(
            "must be a {}-D {} NumPy array, got {got}",
            D::NDIM.unwrap_or(0),
            numpy::dtype::<T>(value.py())
        )));
    };
    if !a.is_c_contiguous() {
        return Err(bad(
            "must be C-contiguous (a Fortran-ordered or strided view was given)".into(),
        ));
    }
    a.try_readwrite().map_err(|e| {
        bad(format!(
            "cannot be written ({e}): it is read-only, or it overlaps another buffer of this call"
        ))
    })
}

fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> &'a mut [T] {
    a.as_slice_mut().expect("checked C-contiguous")
}

#[pymethods]
impl VecEnv {
    /// `num_envs` scenes drawn from `scenarios`, `slots` rows each.
    #[new]
    fn new(
        py: Python<'_>,
        scenarios: Vec<PyRef<'_, Scenario>>,
        config: &Bound<'_, PyDict>,
        num_envs: usize,
        slots: usize,
        seed: u64,
        threads: usize,
    ) -> PyResult<Self> {
        let background = background_policy(config)?;
        let config = parse_env_config(config)?;
        let list: Vec<_> = scenarios.iter().map(|s| s.inner.clone()).collect();
        let inner = py
            .detach(|| {
                let mut v = CoreVecEnv::new(list, config, num_envs, slots, seed, threads)?;
                if let Some(p) = background {
                    v.set_background(p)?;
                }
                Ok(v)
            })
            .map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Length of an observation row.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.layout().dim
    }

    /// Components of an action row.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// Number of scenes.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Rows per scene.
    #[getter]
    fn slots(&self) -> usize {
        self.inner.slots()
    }

    /// Index of the scenario each scene is playing, `[num_envs]`.
    fn scenario_indices(&self) -> Vec<usize> {
        self.inner.scenario_indices().to_vec()
    }

    /// `(low, high)` of every observation feature.
    fn obs_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>) {
        let (lo, hi) = self.inner.envs()[0].bounds();
        (
            Array1::from_vec(lo.to_vec()).into_pyarray(py),
            Array1::from_vec(hi.to_vec()).into_pyarray(py),
        )
    }

    /// Restarts every scene for `seed`, writing into `obs` `[rows, obs_dim]` and `mask` `[rows]`.
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        obs: &Bound<'_, PyAny>,
        mask: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mut obs: PyReadwriteArray2<'_, f32> = writable(obs, "observation")?;
        let mut mask: PyReadwriteArray1<'_, bool> = writable(mask, "mask")?;
        let (o, m) = (slice_mut(&mut obs), slice_mut(&mut mask));
        let inner = &mut self.inner;
        py.detach(|| inner.reset(seed, o, m)).map_err(to_py)
    }

    /// Where every scene stands: `(scenario index, episodes finished,
    /// actions of the current episode [steps * rows * action_dim] float32)`
    /// per scene.
    fn snapshot<'py>(&self, py: Python<'py>) -> Vec<(usize, u64, Bound<'py, PyArray1<f32>>)> {
        self.inner
            .snapshot()
            .into_iter()
            .map(|s| (s.scenario, s.episode, s.actions.into_pyarray(py)))
            .collect()
    }

    /// Rebuilds every scene from `snapshot`'s output, with `seed`.
    fn restore(
        &mut self,
        py: Python<'_>,
        seed: u64,
        scenes: Vec<(usize, u64, numpy::PyReadonlyArray1<'_, f32>)>,
    ) -> PyResult<()> {
        let snaps: Vec<SceneSnapshot> = scenes
            .iter()
            .map(|(scenario, episode, a)| SceneSnapshot {
                scenario: *scenario,
                episode: *episode,
                actions: a.as_array().to_vec(),
            })
            .collect();
        let inner = &mut self.inner;
        py.detach(|| inner.restore(seed, &snaps)).map_err(to_py)
    }

    /// An independent copy in the current state (continues bitwise like this batch).
    fn copy(&self, py: Python<'_>) -> PyResult<Self> {
        let inner = &self.inner;
        let inner = py.detach(|| inner.try_clone()).map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Steps every scene with `actions` `[rows, action_dim]`, writing the
    /// outputs into the given buffers.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        obs: &Bound<'_, PyAny>,
        rewards: &Bound<'_, PyAny>,
        terminated: &Bound<'_, PyAny>,
        truncated: &Bound<'_, PyAny>,
        mask: &Bound<'_, PyAny>,
        episode_done: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let actions = actions
            .cast::<numpy::PyArray2<f32>>()
            .ok()
            .filter(|a| a.is_c_contiguous())
            .ok_or_else(|| {
                raise(
                    "ActionError",
                    "actions must be a C-contiguous 2-D float32 array".into(),
                    &[],
                )
            })?
            .try_readonly()
            .map_err(|e| {
                raise(
                    "ConfigError",
                    format!("the actions buffer overlaps an output buffer ({e})"),
                    &[],
                )
            })?;
        let a = actions.as_slice().expect("checked C-contiguous");
        let mut obs: PyReadwriteArray2<'_, f32> = writable(obs, "observation")?;
        let mut rewards: PyReadwriteArray1<'_, f32> = writable(rewards, "reward")?;
        let mut terminated: PyReadwriteArray1<'_, bool> = writable(terminated, "terminated")?;
        let mut truncated: PyReadwriteArray1<'_, bool> = writable(truncated, "truncated")?;
        let mut mask: PyReadwriteArray1<'_, bool> = writable(mask, "mask")?;
        let mut episode_done: PyReadwriteArray1<'_, bool> = writable(episode_done, "episode_done")?;
        let out = mdgsim_env::rl::vector::VecOutputs {
            obs: slice_mut(&mut obs),
            rewards: slice_mut(&mut rewards),
            terminated: slice_mut(&mut terminated),
            truncated: slice_mut(&mut truncated),
            mask: slice_mut(&mut mask),
            episode_done: slice_mut(&mut episode_done),
        };
        let inner = &mut self.inner;
        py.detach(|| inner.step(a, out)).map_err(to_py)
    }
}

/// Runs `scenario` closed loop with built-in controllers and writes a GIF:
/// the SDC driven by `sdc` (log, idm, constant_velocity, static), everyone
/// else by `background` (log, idm, or policy: `traffic` drives the
/// vehicles); returns the number of frames.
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
    use mdgsim_env::sim::{BackgroundMode, Controller, Policy, Selector, SimConfig, Simulator};
    let controller = match sdc {
        "log" => Controller::Log,
        "idm" => Controller::Idm,
        "constant_velocity" => Controller::ConstantVelocity,
        "static" => Controller::Static,
        other => {
            return Err(raise(
                "ConfigError",
                format!(
                    "unknown SDC controller {other:?}: expected log, idm, constant_velocity or static"
                ),
                &[],
            ));
        }
    };
    if fps == 0 || fps > 100 {
        return Err(raise(
            "ConfigError",
            format!("fps must be between 1 and 100, got {fps}"),
            &[],
        ));
    }
    let config = SimConfig {
        controlled: if scenario.inner.sdc_track_index.is_some() {
            vec![Selector::Sdc]
        } else {
            vec![]
        },
        controller,
        background: crate::config::parse_background(background)?,
        horizon,
        ..Default::default()
    };
    let render_config = RenderConfig {
        width,
        height,
        view: parse_view(view, radius_m)?,
    };
    let mut controller = match (config.background, traffic) {
        (BackgroundMode::Policy, Some(t)) => Some(t.controller()),
        (BackgroundMode::Policy, None) => {
            return Err(raise(
                "ConfigError",
                "background \"policy\" needs traffic (an MDGTraffic)".into(),
                &[],
            ));
        }
        _ => None,
    };
    let s = scenario.inner.clone();
    py.detach(|| -> mdgsim_env::Result<usize> {
        let mut sim = Simulator::new(s, config)?;
        let mut frames = vec![render(&sim, &render_config)?];
        while !sim.done() {
            let policy = controller.as_mut().map(|c| c as &mut dyn Policy);
            sim.step(&[], &[], policy)?;
            frames.push(render(&sim, &render_config)?);
        }
        mdgsim_env::render::write_gif(&path, &frames, (100 / fps) as u16)?;
        Ok(frames.len())
    })
    .map_err(to_py)
}

/// How many agents `config` (the flat dict of `EnvConfig.to_core`)
/// controls in `scenario` at its current step.
#[pyfunction]
pub fn controlled_count(scenario: &Scenario, config: &Bound<'_, PyDict>) -> PyResult<usize> {
    let config = parse_env_config(config)?;
    MultiAgentEnv::controlled(&scenario.inner, &config)
        .map(|a| a.len())
        .map_err(to_py)
}

/// The size limits of the RL layer (`mdgsim_env::rl::limits`), by name.
#[pyfunction]
pub fn limits() -> Vec<(&'static str, f64)> {
    use mdgsim_env::rl::limits as l;
    vec![
        ("obs_agents", l::OBS_AGENTS as f64),
        ("obs_map_chunks", l::OBS_MAP_CHUNKS as f64),
        ("obs_chunk_points", l::OBS_CHUNK_POINTS as f64),
        ("obs_route_points", l::OBS_ROUTE_POINTS as f64),
        ("distance_m", l::DISTANCE_M as f64),
        ("agents_per_scene", l::AGENTS_PER_SCENE as f64),
        ("horizon", l::HORIZON as f64),
        ("reward_weight", l::REWARD_WEIGHT as f64),
        ("num_envs", l::NUM_ENVS as f64),
        ("batch_rows", l::BATCH_ROWS as f64),
        ("batch_obs_values", l::BATCH_OBS_VALUES as f64),
        ("threads", l::THREADS as f64),
        ("state_rows", l::STATE_ROWS as f64),
    ]
}
