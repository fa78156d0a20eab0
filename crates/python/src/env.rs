//! `Env` (one scene with controlled agents): the Rust side of
//! `mdgsim.parallel_env` and `mdgsim/Ego-v0`. Every call that simulates,
//! observes or renders runs with the GIL released.

use std::sync::Arc;

use mdgsim_env::render::{RenderConfig, View, render};
use mdgsim_env::rl::{INFO_IS_FLAG, INFO_NAMES, MapChunks, MultiAgentEnv, STATE_FEATURES};
use mdgsim_env::sim::MapIndex;
use numpy::ndarray::{Array1, Array2, Array3, ArrayView2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3,
    ToPyArray,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyFloat, PyList, PyString};

use crate::arrays::read_row;
use crate::config::{background_policy, env_config};
use crate::errors::{raise, to_py};
use crate::scenario::Scenario;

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
    /// The keys of an info dict, `track_id` then [`INFO_NAMES`], and a
    /// dict of them all (values `None`) that each info dict starts as a
    /// copy of: a copy takes the keys' table whole, where inserting them
    /// one by one grows it twice.
    info_keys: Vec<Py<PyString>>,
    info_template: Py<PyDict>,
    /// The names of the agents live at the start of the last step, in row
    /// order (values `None`), and which rows they were: the step's output
    /// dicts start as copies of it.
    live_template: Option<(Vec<bool>, Py<PyDict>)>,
    /// Scratch for the observations, `[num_agents * obs_dim]`.
    obs_rows: Vec<f32>,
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

fn action_error(message: String, agent: &Bound<'_, PyAny>) -> PyErr {
    raise("ActionError", message, &[("agent", agent.clone().unbind())])
}

impl Env {
    /// Runs `f` and then observes every agent into `obs_rows`
    /// (`[num_agents * obs_dim]`), all in one release of the GIL (each
    /// release and re-acquisition costs a thread hand-off when several
    /// Python threads step envs).
    fn run_and_observe_rows(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut MultiAgentEnv) -> mdgsim_env::Result<()> + Send,
    ) -> PyResult<()> {
        let len = self.inner.agents().len() * self.inner.layout().dim;
        self.obs_rows.resize(len, 0.0);
        let (inner, rows) = (&mut self.inner, &mut self.obs_rows);
        py.detach(|| {
            f(inner)?;
            inner.observe(rows);
            Ok(())
        })
        .map_err(to_py)
    }

    /// [`Env::run_and_observe_rows`], the observations then copied into a
    /// fresh array `[num_agents, obs_dim]`.
    fn run_and_observe<'py>(
        &mut self,
        py: Python<'py>,
        f: impl FnOnce(&mut MultiAgentEnv) -> mdgsim_env::Result<()> + Send,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.run_and_observe_rows(py, f)?;
        let (n, d) = (self.inner.agents().len(), self.inner.layout().dim);
        Ok(ArrayView2::from_shape((n, d), &self.obs_rows)
            .expect("n x d values")
            .to_pyarray(py))
    }

    /// One fresh dict per agent: `track_id`, booleans for the flag
    /// metrics, floats for the others; a metric that does not apply (e.g.
    /// off-road for a pedestrian) holds `info_fill` (`NOT_APPLICABLE` by default;
    /// flags false), for clients that build tensors from infos, or `None`
    /// without a fill.
    fn infos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for k in 0..self.inner.agents().len() {
            out.append(self.info(py, k)?)?;
        }
        Ok(out)
    }

    /// The info dict of agent `k` (see [`Env::infos`]).
    fn info<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyDict>> {
        let (track, keys) = (self.inner.agents()[k], &self.info_keys);
        let d = self.info_template.bind(py).copy()?;
        d.set_item(
            keys[0].bind(py),
            self.inner.sim().scenario().tracks[track].id,
        )?;
        for ((key, v), is_flag) in keys[1..].iter().zip(self.inner.info(k)).zip(INFO_IS_FLAG) {
            let key = key.bind(py);
            match (v.is_nan(), &self.info_fill, is_flag) {
                (true, None, _) => d.set_item(key, py.None())?,
                (true, Some(_), true) => d.set_item(key, false)?,
                (true, Some(fill), false) => d.set_item(key, fill.bind(py))?,
                (false, _, true) => d.set_item(key, v != 0.0)?,
                (false, _, false) => d.set_item(key, v)?,
            }
        }
        Ok(d)
    }

    /// The names of the agents with `running` rows, in row order, as a dict
    /// (values `None`) to copy: kept while the same agents are live.
    fn live_template<'py>(
        &mut self,
        py: Python<'py>,
        running: &[bool],
    ) -> PyResult<Bound<'py, PyDict>> {
        if let Some((rows, d)) = &self.live_template
            && rows.as_slice() == running
        {
            return Ok(d.bind(py).clone());
        }
        let d = PyDict::new(py);
        for (name, _) in self.names.iter().zip(running).filter(|(_, r)| **r) {
            d.set_item(name.bind(py), py.None())?;
        }
        self.live_template = Some((running.to_vec(), d.clone().unbind()));
        Ok(d)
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
        let config = env_config(config)?;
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
        let info_keys: Vec<Py<PyString>> = std::iter::once("track_id")
            .chain(INFO_NAMES)
            .map(|k| PyString::new(py, k).unbind())
            .collect();
        let info_template = PyDict::new(py);
        for key in &info_keys {
            info_template.set_item(key.bind(py), py.None())?;
        }
        Ok(Self {
            inner,
            names: Vec::new(),
            rows: Default::default(),
            batch: Vec::new(),
            info_fill,
            info_keys,
            info_template: info_template.unbind(),
            live_template: None,
            obs_rows: Vec::new(),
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
        self.live_template = None;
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
        // Each live agent's row is then copied into an array of its own:
        // no `[n, dim]` array and no view per row.
        let batch = std::mem::take(&mut self.batch);
        let stepped = self.run_and_observe_rows(py, |e| e.step(&batch));
        self.batch = batch;
        stepped?;
        let d = self.inner.layout().dim;
        let template = self.live_template(py, &running)?;
        let (o, r, te, tr, inf, still) = (
            template.copy()?,
            template.copy()?,
            template.copy()?,
            template.copy()?,
            template.copy()?,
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
            o.set_item(
                name,
                PyArray1::from_slice(py, &self.obs_rows[k * d..(k + 1) * d]),
            )?;
            r.set_item(name, rew[k] as f64)?;
            te.set_item(name, term[k])?;
            tr.set_item(name, trunc[k])?;
            inf.set_item(name, self.info(py, k)?)?;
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
            // Templates are only ever copied, never changed: shared.
            info_keys: self.info_keys.iter().map(|k| k.clone_ref(py)).collect(),
            info_template: self.info_template.clone_ref(py),
            live_template: None,
            obs_rows: Vec::new(),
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
            view: View::from_name(view, radius_m).map_err(to_py)?,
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

/// How many agents `config` (the flat dict of `EnvConfig.to_core`)
/// controls in `scenario` at its current step.
#[pyfunction]
pub fn controlled_count(scenario: &Scenario, config: &Bound<'_, PyDict>) -> PyResult<usize> {
    let config = env_config(config)?;
    MultiAgentEnv::controlled(&scenario.inner, &config)
        .map(|a| a.len())
        .map_err(to_py)
}
