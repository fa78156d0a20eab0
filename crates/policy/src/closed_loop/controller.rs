//! [`MdgController`]: MDG driving agents in closed loop, as the simulator's
//! [`Policy`]. The simulator gives it the agents that the config's
//! selectors (or the background mode) hand to the policy; every other
//! agent keeps its own controller.
//!
//! Every `replan_every` steps (default 10: 1 Hz, as the paper's WOSAC
//! runs; 1 for 10 Hz planning) it builds the scene of the current step
//! from the [`SceneView`], samples a joint future along its schedule and
//! returns the driven agents' actions, each action step held for `chunk`
//! simulator steps; the simulator steps them through its dynamics.
//!
//! - More driven agents than the model's rows: they are split into groups
//!   of `N / 2`, nearest the SDC first; each group's scene holds the group
//!   and its nearest other agents as context, and all groups are sampled
//!   as one batch.
//! - Known futures (`known_log`): agents that replay the log and whose log
//!   covers the horizon are given as clean rows (conditional behaviour
//!   prediction), so the driven agents react to what they will do.
//! - Reuse (`reuse`): the previous plan, shifted by the steps executed
//!   since, starts the new one, re-noised at `reuse_level` where it is
//!   kept and fresh noise for the new tail. [`ClosedLoopStats`] measures
//!   plan consistency: the mean displacement between consecutive plans
//!   over their overlap.
//! - Route guidance (`route_guidance`, on by default): each driven agent's
//!   plan is guided onto its route's centreline, the model keeping its
//!   speed (the off-road rates with and without it: docs/mdg.md).
//! - Keeping apart (`keep_apart`, on by default): guidance holds each
//!   guided agent back where its box would overlap a neighbour's in its
//!   scene; then, over the whole scene (every group, guided or not), each
//!   driven plan is held back behind the other agents' plans and
//!   predictions, braking in time, and a plan that still runs into
//!   another agent within 2 s brakes from the start.

use std::collections::HashMap;
use std::sync::Arc;

use candle_core::Device;
use mdgsim_env::dynamics::DynamicsModel;
use mdgsim_env::error::Error as EnvError;
use mdgsim_env::geometry::Path;
use mdgsim_env::lanes::Route;
use mdgsim_env::scenario::{ObjectType, Scenario};
use mdgsim_env::sim::{Controller, Plan, Policy, SceneView};

use crate::closed_loop::scene_apart::{DrivenPlan, keep_plans_apart};
use crate::config::MdgConfig;
use crate::data::scene::SceneBuilder;
use crate::model::mdg::Mdg;
use crate::sampling::guidance::{self, Guidance, RouteKeeping};
use crate::sampling::sampler::{InitialPlan, KnownRows, SampleOptions, named_schedule};
use crate::sampling::schedule::{Schedule, ScheduleKind};

/// Steps over which route guidance fades a driven agent's starting
/// offset from its route's centreline (2 s).
pub const ROUTE_SETTLE_STEPS: usize = 20;

/// Settings of [`MdgController`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerOptions {
    /// Simulator steps between replans, at least 1 and at most the model's
    /// horizon (10: 1 Hz).
    pub replan_every: usize,
    /// Mask schedule: one step, along time or along agents
    /// ([`ScheduleKind::CLOSED_LOOP`]).
    pub schedule: ScheduleKind,
    /// Denoising steps of the `time` and `agents` schedules.
    pub steps: usize,
    /// Start each plan from the previous one.
    pub reuse: bool,
    /// The level the kept part of a reused plan is re-noised at (1 to K).
    pub reuse_level: u8,
    /// Give log-replayed agents whose log covers the horizon as clean rows.
    pub known_log: bool,
    /// Seed of the sampling noise (with the step, so reruns are bitwise equal).
    pub seed: u64,
    /// Guide each driven agent along its route (its IDM route, else its
    /// log matched to the lanes, as IDM drives it): the lateral part of
    /// every plan is moved onto the route's centreline
    /// ([`crate::sampling::guidance::RouteKeeping`]); the model keeps the speed.
    pub route_guidance: bool,
    /// Guidance alpha of route guidance, in `(0, 1]`.
    pub guidance_alpha: f32,
    /// Where route guidance's routes come from: the log (reads the logged
    /// future) or the lane graph (reads only the current scene).
    #[serde(default)]
    pub route_from: RouteFrom,
    /// Route guidance also holds each driven agent back along its route
    /// where its box would overlap a neighbour's
    /// ([`crate::sampling::separation`]), and every driven plan is then
    /// held back behind the other agents across the scene's groups (see
    /// the module docs); checkpoints' options written before this setting
    /// leave it off.
    #[serde(default)]
    pub keep_apart: bool,
}

/// The routes of route guidance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RouteFrom {
    /// Each driven agent's IDM route, else its logged path matched to the
    /// lanes: knows where the agent turns, so it reads the logged future.
    #[default]
    Log,
    /// At every replan, from the agent's current pose along the lane graph
    /// toward the endpoint of the model's own predictor's most likely mode,
    /// or held in place when that endpoint is within 2 m (scene of the
    /// current step only): valid for sim agents.
    LaneGraph,
}

impl RouteFrom {
    /// Names: `log`, `lane_graph`.
    pub const NAMES: [&'static str; 2] = ["log", "lane_graph"];

    /// Parses [`RouteFrom::NAMES`].
    pub fn from_name(name: &str) -> crate::Result<Self> {
        match name {
            "log" => Ok(RouteFrom::Log),
            "lane_graph" => Ok(RouteFrom::LaneGraph),
            other => Err(crate::Error::Config(format!(
                "unknown route source {other:?}: expected one of {}",
                Self::NAMES.join(", ")
            ))),
        }
    }

    /// Whether routes from this source read the logged future.
    pub fn reads_logged_future(self) -> bool {
        self == RouteFrom::Log
    }
}

impl ControllerOptions {
    /// Checks the settings against a model of `c`: the interval within its
    /// horizon, the reuse level within `1..=K`, alpha in `(0, 1]`, the
    /// schedule's name and steps (now, not at the first replan). Returns
    /// the schedule.
    pub fn validate(&self, c: &MdgConfig) -> crate::Result<Schedule> {
        if self.replan_every == 0 || self.replan_every > c.horizon {
            return Err(crate::Error::Config(format!(
                "replan_every must be between 1 and the model's horizon of {} steps, got {}",
                c.horizon, self.replan_every
            )));
        }
        if self.reuse && (self.reuse_level == 0 || self.reuse_level as usize > c.levels) {
            return Err(crate::Error::Config(format!(
                "reuse_level must be between 1 and K = {}, got {}",
                c.levels, self.reuse_level
            )));
        }
        if !(self.guidance_alpha > 0.0 && self.guidance_alpha <= 1.0) {
            return Err(crate::Error::Config(format!(
                "guidance_alpha must be in (0, 1], got {}",
                self.guidance_alpha
            )));
        }
        if !ScheduleKind::CLOSED_LOOP.contains(&self.schedule) {
            return Err(crate::Error::Config(format!(
                "a closed-loop schedule is one of {}, got {}",
                ScheduleKind::CLOSED_LOOP.map(ScheduleKind::name).join(", "),
                self.schedule.name()
            )));
        }
        named_schedule(c, self.schedule.name(), self.steps, None, None)
    }

    /// These settings replanning every `replan_every` steps when it is
    /// given (the interval of a name's `:R` suffix, [`replan_suffix`]),
    /// checked against a model of `c`; an error starts with `what` (the
    /// name that asked for it).
    pub fn with_replan_every(
        self,
        replan_every: Option<usize>,
        c: &MdgConfig,
        what: &str,
    ) -> crate::Result<Self> {
        let Some(replan_every) = replan_every else {
            return Ok(self);
        };
        let options = Self {
            replan_every,
            ..self
        };
        options.validate(c).map_err(|e| match e {
            crate::Error::Config(why) => crate::Error::Config(format!("{what}: {why}")),
            other => other,
        })?;
        Ok(options)
    }
}

/// The replan interval a policy name asks for: `"mdg:40"` is `Some(("mdg",
/// 40))`, MDG replanning every 40 simulator steps (0.25 Hz) instead of its
/// default 10 (1 Hz). Only names whose part before the last `:` is one of
/// `bases` carry a suffix (others, e.g. checkpoint names, are `None`); a
/// suffix that is not a positive integer is an error naming it. The interval
/// is checked against the model's horizon by [`ControllerOptions::validate`].
pub fn replan_suffix<'a>(name: &'a str, bases: &[&str]) -> crate::Result<Option<(&'a str, usize)>> {
    let Some((base, steps)) = name.rsplit_once(':') else {
        return Ok(None);
    };
    if !bases.contains(&base) {
        return Ok(None);
    }
    match steps.parse::<usize>() {
        Ok(r) if r >= 1 => Ok(Some((base, r))),
        _ => Err(crate::Error::Config(format!(
            "{name:?}: the part after ':' is the number of simulator steps between MDG's \
             replans, a positive integer (e.g. {base}:40, 0.25 Hz), got {steps:?}"
        ))),
    }
}

impl Default for ControllerOptions {
    fn default() -> Self {
        Self {
            replan_every: 10,
            schedule: ScheduleKind::OneStep,
            steps: 1,
            reuse: true,
            reuse_level: 1,
            known_log: true,
            seed: 0,
            route_guidance: true,
            guidance_alpha: 0.8,
            route_from: RouteFrom::Log,
            keep_apart: true,
        }
    }
}

/// What a controller measured since its last reset.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClosedLoopStats {
    /// Plans made (each for every driven agent).
    pub replans: usize,
    /// Scenes sampled (groups over all replans).
    pub scenes: usize,
    /// Sum over consecutive plan pairs and overlapping steps of the
    /// displacement between them (m).
    pub consistency_sum: f64,
    /// Overlapping (agent, step) pairs in that sum.
    pub consistency_count: usize,
    /// Agent rows sampled from a reused plan.
    pub reused_rows: usize,
}

impl ClosedLoopStats {
    /// Mean displacement between consecutive plans over their overlap (m);
    /// NaN before a second plan.
    pub fn consistency_m(&self) -> f64 {
        if self.consistency_count == 0 {
            f64::NAN
        } else {
            self.consistency_sum / self.consistency_count as f64
        }
    }
}

/// One agent's last plan.
#[derive(Clone, Debug)]
struct LastPlan {
    /// Step it was made at.
    t0: usize,
    /// Normalised actions `[T_a][2]`.
    actions: Vec<[f32; 2]>,
    /// Positions after each step `[T][x, y]`.
    positions: Vec<[f32; 2]>,
}

/// MDG as a closed-loop [`Policy`] (see the module docs). Cloning copies
/// its state (last plans, statistics); the model is shared.
#[derive(Clone)]
pub struct MdgController {
    model: Arc<Mdg>,
    options: ControllerOptions,
    /// The options' mask schedule.
    schedule: Schedule,
    /// The scene builder of the scenario it last planned in.
    builder: Option<(String, Arc<SceneBuilder>)>,
    last: HashMap<usize, LastPlan>,
    /// Per driven agent, where its last plan started from: the normalised
    /// actions `[T_a][2]` and levels `[T_a]` of the reused plan.
    started: HashMap<usize, (Vec<[f32; 2]>, Vec<u8>)>,
    stats: ClosedLoopStats,
    /// The simulator's model of the model's actions, which the plans'
    /// actions are stepped through whatever the simulation's own dynamics.
    dynamics: DynamicsModel,
}

impl MdgController {
    /// A controller of `model`; checks the options against it.
    pub fn new(model: Arc<Mdg>, options: ControllerOptions) -> crate::Result<Self> {
        let schedule = options.validate(&model.config)?;
        Ok(Self {
            dynamics: model.config.actions.dynamics(),
            model,
            options,
            schedule,
            builder: None,
            last: HashMap::new(),
            started: HashMap::new(),
            stats: ClosedLoopStats::default(),
        })
    }

    /// The options.
    pub fn options(&self) -> &ControllerOptions {
        &self.options
    }

    /// What it measured since the last reset.
    pub fn stats(&self) -> &ClosedLoopStats {
        &self.stats
    }

    /// The normalised actions `[T_a][2]` of the last plan made for track
    /// index `i`, and the step it was made at.
    pub fn last_plan(&self, i: usize) -> Option<(usize, &[[f32; 2]])> {
        self.last.get(&i).map(|p| (p.t0, p.actions.as_slice()))
    }

    /// Where the last plan of track index `i` started from when it reused
    /// the previous one: actions `[T_a][2]` (normalised) and levels `[T_a]`.
    pub fn reused_start(&self, i: usize) -> Option<(&[[f32; 2]], &[u8])> {
        self.started
            .get(&i)
            .map(|(a, l)| (a.as_slice(), l.as_slice()))
    }

    fn builder(&mut self, scenario: &Scenario) -> Arc<SceneBuilder> {
        match &self.builder {
            Some((id, b)) if *id == scenario.scenario_id => b.clone(),
            _ => {
                let b = Arc::new(SceneBuilder::new(scenario, &self.model.config));
                self.builder = Some((scenario.scenario_id.clone(), b.clone()));
                b
            }
        }
    }

    /// The groups of driven agents, one scene each.
    fn groups(&self, view: &SceneView<'_>) -> Vec<Vec<usize>> {
        let n = self.model.config.agents;
        let mut agents = view.agents.to_vec();
        if agents.len() <= n {
            return vec![agents];
        }
        let s = view.scenario;
        let centre = s
            .sdc_track_index
            .map(|i| view.states[i])
            .filter(|st| st.valid)
            .map_or((0.0, 0.0), |st| (st.x, st.y));
        let d2 = |i: usize| {
            let st = &view.states[i];
            (st.x - centre.0).powi(2) + (st.y - centre.1).powi(2)
        };
        agents.sort_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)));
        agents
            .chunks((n / 2).max(1))
            .map(<[usize]>::to_vec)
            .collect()
    }

    fn plan_inner(&mut self, view: &SceneView<'_>) -> crate::Result<Plan> {
        let model = self.model.clone();
        let c = &model.config;
        let model_dynamics = self.dynamics.clone();
        let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
        let builder = self.builder(view.scenario);
        let groups = self.groups(view);
        let scenes: Vec<_> = {
            use rayon::prelude::*;
            groups
                .par_iter()
                .map(|g| builder.build_with(view, g))
                .collect()
        };
        let rows = scenes.len() * n;
        // Known rows: log-replayed agents whose log covers every action step.
        let mut known = KnownRows {
            rows: Vec::new(),
            actions: Vec::new(),
        };
        // Initial plan: each driven row's last plan, shifted.
        let mut init = InitialPlan {
            actions: vec![0.0; rows * ta * 2],
            levels: vec![k; rows * ta],
        };
        let mut reused = 0;
        self.started.clear();
        let shift = |t0: usize| (view.t - t0) / c.chunk;
        for (b, scene) in scenes.iter().enumerate() {
            for (r, agent) in scene.agents.iter().enumerate() {
                let Some(i) = *agent else { continue };
                let row = b * n + r;
                if self.options.known_log
                    && view.controllers[i] == Controller::Log
                    && scene.target_valid[r * ta..(r + 1) * ta].iter().all(|&v| v)
                {
                    known.rows.push(row);
                    known
                        .actions
                        .extend_from_slice(&scene.target_actions[r * ta * 2..(r + 1) * ta * 2]);
                    continue;
                }
                if !self.options.reuse || r >= groups[b].len() {
                    continue;
                }
                if let Some(last) = self.last.get(&i) {
                    let s = shift(last.t0);
                    if s >= ta {
                        continue;
                    }
                    // Kept steps from the old plan, the tail fresh (K).
                    let start: Vec<[f32; 2]> = (0..ta)
                        .map(|j| last.actions.get(j + s).copied().unwrap_or([0.0; 2]))
                        .collect();
                    let levels: Vec<u8> = (0..ta)
                        .map(|j| {
                            if j + s < ta {
                                self.options.reuse_level
                            } else {
                                k
                            }
                        })
                        .collect();
                    init.actions[row * ta * 2..(row + 1) * ta * 2]
                        .copy_from_slice(start.as_flattened());
                    init.levels[row * ta..(row + 1) * ta].copy_from_slice(&levels);
                    self.started.insert(i, (start, levels));
                    reused += 1;
                }
            }
        }
        let seed = self.options.seed ^ (view.t as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let mut opts = SampleOptions::new(self.schedule.clone(), 1, seed)?;
        if !known.rows.is_empty() {
            opts.known = Some(known);
        }
        if reused > 0 {
            opts.init = Some(init);
        }
        let p = model.prepare(&scenes, &Device::Cpu)?;
        // Route guidance: every driven row with a route.
        let mut guided = Vec::new();
        let mut routes = Vec::new();
        let lane_routes = match (self.options.route_guidance, self.options.route_from) {
            (true, RouteFrom::LaneGraph) => lane_graph_routes(&model, &p, &scenes, &groups, view)?,
            _ => Vec::new(),
        };
        if self.options.route_guidance {
            for (b, group) in groups.iter().enumerate() {
                for (r, &i) in group.iter().enumerate() {
                    if scenes[b].agents.get(r).copied().flatten() != Some(i) {
                        continue;
                    }
                    let row = b * n + r;
                    let route = match self.options.route_from {
                        RouteFrom::Log => view.route_of(i).map(|(path, _, seg)| (path, seg)),
                        RouteFrom::LaneGraph => lane_routes
                            .iter()
                            .find(|(q, _)| *q == row)
                            .map(|(_, path)| (path, 0)),
                    };
                    if let Some(route) = route {
                        guided.push(row);
                        routes.push(route);
                    }
                }
            }
        }
        let mut keeping = RouteKeeping {
            routes,
            settle_steps: ROUTE_SETTLE_STEPS,
        };
        let mut guidance = Guidance {
            rows: guided,
            alpha: self.options.guidance_alpha,
            objective: &mut keeping,
            keep_apart: self.options.keep_apart,
        };
        let use_guidance = !guidance.rows.is_empty();
        let sample = model
            .sample_with(&p, &opts, use_guidance.then_some(&mut guidance))?
            .remove(0)
            .flatten_all()?
            .to_vec1::<f32>()?;
        // The driven agents' plans (physical actions), in group order.
        let row_norm = |row: usize| -> Vec<[f32; 2]> {
            (0..ta)
                .map(|j| {
                    let e = (row * ta + j) * 2;
                    [sample[e], sample[e + 1]]
                })
                .collect()
        };
        let row_actions = |row: usize| -> Vec<[f32; 2]> {
            row_norm(row)
                .into_iter()
                .map(|a| c.physical_action(a))
                .collect()
        };
        let mut plans: Vec<DrivenPlan> = Vec::new();
        for (b, (scene, group)) in scenes.iter().zip(&groups).enumerate() {
            for (r, &i) in group.iter().enumerate() {
                let Some(col) = view.agents.iter().position(|&a| a == i) else {
                    continue;
                };
                if scene.agents.get(r).copied().flatten() != Some(i) {
                    continue; // not valid now: it keeps the zero action
                }
                let (start, length) = (scene.agent_state[r], scene.agent_length[r]);
                let actions = row_actions(b * n + r);
                plans.push(DrivenPlan {
                    track: i,
                    col,
                    start,
                    length,
                    width: scene.agent_width[r],
                    normalised: row_norm(b * n + r),
                    states: guidance::rollout(&model_dynamics, start, length, &actions, c.chunk),
                    actions,
                });
            }
        }
        if self.options.keep_apart {
            keep_plans_apart(c, &model_dynamics, &mut plans, &scenes, &row_actions);
        }
        // The driven agents' actions, each held `chunk` steps.
        let t = ta * c.chunk;
        let mut actions = vec![vec![[0.0f32; 4]; view.agents.len()]; t];
        for plan in plans {
            let (i, col, phys, norm) = (plan.track, plan.col, plan.actions, plan.normalised);
            for (j, a) in phys.iter().enumerate() {
                for q in 0..c.chunk {
                    actions[j * c.chunk + q][col] = [a[0], a[1], 0.0, 0.0];
                }
            }
            let positions: Vec<[f32; 2]> = plan.states.iter().map(|s| [s[0], s[1]]).collect();
            if let Some(prev) = self.last.get(&i) {
                let off = view.t - prev.t0;
                for (j, p) in positions.iter().enumerate() {
                    if let Some(q) = prev.positions.get(j + off) {
                        self.stats.consistency_sum += f64::from((p[0] - q[0]).hypot(p[1] - q[1]));
                        self.stats.consistency_count += 1;
                    }
                }
            }
            self.last.insert(
                i,
                LastPlan {
                    t0: view.t,
                    actions: norm,
                    positions,
                },
            );
        }
        self.stats.replans += 1;
        self.stats.scenes += scenes.len();
        self.stats.reused_rows += reused;
        Ok(Plan { actions })
    }
}

/// Below this speed (m/s) an agent whose pose matches no lane is taken for
/// parked and held where it is by lane-graph routes.
pub const PARKED_SPEED_MPS: f32 = 1.0;

/// The lane-graph routes of the driven rows, from each row's most likely
/// predicted mode: an endpoint within route guidance's waiting distance
/// holds the agent where it is (a route shorter than that distance); any
/// other is reached along the lane graph from the row's current pose
/// ([`Route::toward`]); a row whose pose matches no lane is held if it is
/// slower than [`PARKED_SPEED_MPS`] and gets no route otherwise. Reads the
/// scene tensors of the current step and the map only.
fn lane_graph_routes(
    model: &Mdg,
    p: &crate::model::mdg::Prepared,
    scenes: &[crate::data::scene::SceneTensors],
    groups: &[Vec<usize>],
    view: &SceneView<'_>,
) -> crate::Result<Vec<(usize, Path)>> {
    let n = model.config.agents;
    let (traj, logits) = model.predict(p)?;
    let ta = traj.dim(2)?;
    let best = logits.argmax(1)?.to_vec1::<u32>()?;
    let ends = traj.narrow(2, ta - 1, 1)?.squeeze(2)?.to_vec3::<f32>()?; // [B*N, M, 3]
    let mut out = Vec::new();
    for (b, group) in groups.iter().enumerate() {
        for (r, &i) in group.iter().enumerate() {
            if scenes[b].agents.get(r).copied().flatten() != Some(i) {
                continue;
            }
            if view.scenario.tracks[i].object_type != ObjectType::Vehicle {
                continue; // lanes are for vehicles
            }
            let row = b * n + r;
            let [x, y, h, v] = scenes[b].agent_state[r];
            let e = &ends[row][best[row] as usize];
            let (sin, cos) = h.sin_cos();
            let goal = [x + e[0] * cos - e[1] * sin, y + e[0] * sin + e[1] * cos];
            let reach = (goal[0] - x).hypot(goal[1] - y);
            let stay = || Path::new([[x, y], [x + 0.1 * cos, y + 0.1 * sin]]);
            let path = if reach < guidance::WAITING_ROUTE_M {
                // Stays: a route shorter than the waiting distance.
                stay()
            } else {
                match Route::toward(&view.map.lanes, [x, y, h], goal, 1.5 * reach + 30.0) {
                    Some(route) => Some(route.path),
                    // Off every lane and (nearly) at rest: a parked car.
                    None if v.abs() < PARKED_SPEED_MPS => stay(),
                    None => None,
                }
            };
            if let Some(path) = path {
                out.push((row, path));
            }
        }
    }
    Ok(out)
}

impl Policy for MdgController {
    fn plan(&mut self, view: &SceneView<'_>) -> mdgsim_env::Result<Plan> {
        self.plan_inner(view)
            .map_err(|e| EnvError::Policy(format!("MDG: {e}")))
    }

    fn dynamics(&self) -> Option<&DynamicsModel> {
        Some(&self.dynamics)
    }

    fn replan_interval(&self) -> usize {
        self.options.replan_every
    }

    fn reset(&mut self) {
        self.last.clear();
        self.started.clear();
        self.stats = ClosedLoopStats::default();
    }
}
