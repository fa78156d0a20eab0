//! Simulator configuration.

use crate::dynamics::DynamicsModel;
use crate::idm::IdmParams;
use crate::metrics::ComfortBounds;
use crate::names::{Named, parse};
use crate::scenario::ObjectType;

/// Which agents a config controls. Several selectors combine by union.
#[derive(Clone, Debug, PartialEq)]
pub enum Selector {
    /// The self-driving car.
    Sdc,
    /// The scenario's tracks to predict.
    TracksToPredict,
    /// The scenario's objects of interest.
    ObjectsOfInterest,
    /// Every track valid at the current time index.
    AllValid,
    /// Every vehicle valid at the current time index.
    Vehicles,
    /// Tracks with these ids.
    TrackIds(Vec<i64>),
    /// Tracks valid at the current time index within this distance (m) of the SDC.
    WithinRadiusOfSdc(f32),
}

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

/// The named [`Selector`]s (the others take a value: `ids`, `within_m`).
const SELECTOR_NAMES: &[(&str, NamedSelector)] = &[
    ("sdc", NamedSelector::Sdc),
    ("tracks_to_predict", NamedSelector::TracksToPredict),
    ("objects_of_interest", NamedSelector::ObjectsOfInterest),
    ("all_valid", NamedSelector::AllValid),
    ("vehicles", NamedSelector::Vehicles),
];

/// The selectors that take no value, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NamedSelector {
    /// [`Selector::Sdc`].
    Sdc,
    /// [`Selector::TracksToPredict`].
    TracksToPredict,
    /// [`Selector::ObjectsOfInterest`].
    ObjectsOfInterest,
    /// [`Selector::AllValid`].
    AllValid,
    /// [`Selector::Vehicles`].
    Vehicles,
}

impl Named for NamedSelector {
    const WHAT: &'static str = "selector";
    const NAMES: &'static [(&'static str, Self)] = SELECTOR_NAMES;
}

impl From<NamedSelector> for Selector {
    fn from(n: NamedSelector) -> Self {
        match n {
            NamedSelector::Sdc => Selector::Sdc,
            NamedSelector::TracksToPredict => Selector::TracksToPredict,
            NamedSelector::ObjectsOfInterest => Selector::ObjectsOfInterest,
            NamedSelector::AllValid => Selector::AllValid,
            NamedSelector::Vehicles => Selector::Vehicles,
        }
    }
}

impl Selector {
    /// The selector as configs spell it: its name, `("ids", [..])` or
    /// `("within_m", r)`.
    pub fn describe(&self) -> String {
        match self {
            Selector::Sdc => "sdc".into(),
            Selector::TracksToPredict => "tracks_to_predict".into(),
            Selector::ObjectsOfInterest => "objects_of_interest".into(),
            Selector::AllValid => "all_valid".into(),
            Selector::Vehicles => "vehicles".into(),
            Selector::TrackIds(ids) => format!("(\"ids\", {ids:?})"),
            Selector::WithinRadiusOfSdc(r) => format!("(\"within_m\", {r})"),
        }
    }

    /// The kinds of selector that take a value: `("ids", [track ids])`
    /// and `("within_m", radius)`.
    pub const VALUE_KINDS: [&'static str; 2] = ["ids", "within_m"];

    /// A selector that takes a value: `ids` with a list of track ids, or
    /// `within_m` with a positive finite radius (m).
    pub fn with_value(kind: &str, value: &serde_json::Value) -> crate::Result<Self> {
        let bad = |what: &str| {
            crate::Error::Config(format!(
                "selector ({kind:?}, ...) takes {what}, got {value}"
            ))
        };
        match kind {
            "ids" => {
                let ids = value
                    .as_array()
                    .filter(|a| !a.is_empty())
                    .and_then(|a| {
                        a.iter()
                            .map(serde_json::Value::as_i64)
                            .collect::<Option<Vec<_>>>()
                    })
                    .ok_or_else(|| bad("a non-empty list of integer track ids"))?;
                Ok(Selector::TrackIds(ids))
            }
            "within_m" => {
                let r = value
                    .as_f64()
                    .filter(|r| r.is_finite() && *r > 0.0 && *r <= f64::from(f32::MAX))
                    .ok_or_else(|| bad("a positive finite radius in metres"))?;
                Ok(Selector::WithinRadiusOfSdc(r as f32))
            }
            other => Err(crate::names::unknown(
                "selector kind",
                other,
                &Self::VALUE_KINDS,
            )),
        }
    }
}

impl std::str::FromStr for Selector {
    type Err = crate::Error;
    fn from_str(name: &str) -> crate::Result<Self> {
        parse::<NamedSelector>(name).map(Selector::from).map_err(|_| {
            crate::Error::Config(format!(
                "unknown selector {name:?}: expected one of {}, (\"ids\", [track ids]) or (\"within_m\", radius)",
                NamedSelector::names().iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
            ))
        })
    }
}

/// A selector as configs spell it: a name, or `[kind, value]`.
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum SelectorSpec {
    Name(String),
    Pair(String, serde_json::Value),
}

impl<'de> serde::Deserialize<'de> for Selector {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let spec = SelectorSpec::deserialize(d).map_err(|_| {
            serde::de::Error::custom("a selector is a name or a (kind, value) pair")
        })?;
        match spec {
            SelectorSpec::Name(n) => n.parse(),
            SelectorSpec::Pair(kind, value) => Selector::with_value(&kind, &value),
        }
        .map_err(serde::de::Error::custom)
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
        }
    }
}
