//! Simulator configuration.

use super::selector::Selector;
use crate::dynamics::DynamicsModel;
use crate::idm::IdmParams;
use crate::metrics::ComfortBounds;
use crate::names::{Named, parse};
use crate::scenario::ObjectType;

/// How agents that are not selected move.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BackgroundMode {
    /// Replay the log (non-reactive).
    #[default]
    Log,
    /// IDM along map-matched routes (reactive) for the types in
    /// [`SimConfig::idm_types`]; other types replay their logs.
    Idm,
    /// A [`super::Policy`] (learned traffic such as MDG) for the agents of
    /// [`SimConfig::policy_agents`] (default: the types in
    /// [`SimConfig::idm_types`]); other agents replay their logs.
    Policy,
}

/// What drives one agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Controller {
    /// Replays the log exactly (invalid where the log is).
    Log,
    /// Lane-aware IDM along its route.
    Idm,
    /// Keeps its velocity and heading from its last state.
    ConstantVelocity,
    /// Stays where it is.
    Static,
    /// Actions supplied by the caller each step.
    External,
    /// Actions from a [`super::Policy`].
    Policy,
}

impl Controller {
    /// Name used in configs and Python: `log`, `idm`, `constant_velocity`, `static`, `external`, `policy`.
    pub fn name(self) -> &'static str {
        crate::names::name_of(self)
    }

    /// Whether the controller needs no input from outside the simulator
    /// (log, IDM, constant velocity, static).
    pub fn is_builtin(self) -> bool {
        !matches!(self, Controller::External | Controller::Policy)
    }
}

impl Named for Controller {
    const WHAT: &'static str = "controller";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("log", Controller::Log),
        ("idm", Controller::Idm),
        ("constant_velocity", Controller::ConstantVelocity),
        ("static", Controller::Static),
        ("external", Controller::External),
        ("policy", Controller::Policy),
    ];
}

impl std::str::FromStr for Controller {
    type Err = crate::Error;
    fn from_str(name: &str) -> crate::Result<Self> {
        parse(name)
    }
}

impl Named for BackgroundMode {
    const WHAT: &'static str = "background";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("log", BackgroundMode::Log),
        ("idm", BackgroundMode::Idm),
        ("policy", BackgroundMode::Policy),
    ];
}

impl std::str::FromStr for BackgroundMode {
    type Err = crate::Error;
    fn from_str(name: &str) -> crate::Result<Self> {
        parse(name)
    }
}

/// Which per-step metrics the simulator computes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MetricSet {
    /// Every metric of [`crate::metrics::StepMetrics`].
    #[default]
    Full,
    /// What rewards and terminations need: collisions (with fault), off-road,
    /// log displacement, progress and goal distance; comfort, kinematic
    /// feasibility, TTC, speed limit and driving direction stay `None` /
    /// infinite. For training loops that read no other metric.
    Essential,
}

/// Simulator configuration; build with `..Default::default()`.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Which agents are controlled (union of selectors); empty: none.
    pub controlled: Vec<Selector>,
    /// At most this many controlled agents, nearest to the SDC first.
    pub max_controlled: Option<usize>,
    /// What drives the controlled agents.
    pub controller: Controller,
    /// What drives everyone else.
    pub background: BackgroundMode,
    /// Types that IDM drives in [`BackgroundMode::Idm`] (vehicles by default).
    pub idm_types: Vec<ObjectType>,
    /// With [`BackgroundMode::Policy`], the agents (valid at the current
    /// step) the background policy drives; empty: every agent of the types
    /// in [`SimConfig::idm_types`]. A selector matching nothing is an error.
    pub policy_agents: Vec<Selector>,
    /// Per-track overrides `(track id, controller)`, applied last.
    pub overrides: Vec<(i64, Controller)>,
    /// Dynamics of [`Controller::External`] and [`Controller::Policy`] agents.
    pub dynamics: DynamicsModel,
    /// IDM parameters of every IDM agent ...
    pub idm: IdmParams,
    /// ... except these `(track id, parameters)`.
    pub idm_overrides: Vec<(i64, IdmParams)>,
    /// Steps to simulate after the current time index; `None` runs to the
    /// end of the log. IDM and policies can run past the log's end.
    pub horizon: Option<usize>,
    /// Per-track goals `(track id, [x, y])` (scenario frame, m): IDM agents
    /// route to them; the goal metric measures against them (default: the
    /// agent's last logged position).
    pub goals: Vec<(i64, [f32; 2])>,
    /// Distance within which a goal counts as reached (m).
    pub goal_radius_m: f32,
    /// Comfort bounds of the comfort metric.
    pub comfort: ComfortBounds,
    /// Which metrics to compute each step.
    pub metrics: MetricSet,
    /// Keep every step's metrics (what [`super::Simulator::metrics_history`]
    /// and [`super::Simulator::summary`] read); without, only the last step's.
    pub keep_metrics_history: bool,
    /// Agents the log shows only after the current step join the scene when
    /// they appear (the default). Off, the scene is the agents valid at the
    /// current step, as a sim agent knows it (the Sim Agents challenge's
    /// protocol): the others never appear, whatever their controller.
    pub later_agents: bool,
}

impl SimConfig {
    /// Nobody controlled, everyone replaying the log (non-reactive).
    pub fn replay() -> Self {
        Self {
            controlled: Vec::new(),
            ..Default::default()
        }
    }

    /// Nobody controlled, every vehicle on IDM (reactive), other types on their logs.
    pub fn reactive() -> Self {
        Self {
            background: BackgroundMode::Idm,
            ..Self::replay()
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            controlled: vec![Selector::Sdc],
            max_controlled: None,
            controller: Controller::External,
            background: BackgroundMode::Log,
            idm_types: vec![ObjectType::Vehicle],
            policy_agents: Vec::new(),
            overrides: Vec::new(),
            dynamics: DynamicsModel::default(),
            idm: IdmParams::default(),
            idm_overrides: Vec::new(),
            horizon: None,
            goals: Vec::new(),
            goal_radius_m: 2.0,
            comfort: ComfortBounds::default(),
            metrics: MetricSet::Full,
            keep_metrics_history: true,
            later_agents: true,
        }
    }
}
