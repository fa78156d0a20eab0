//! What a benchmark runs: the [`Planner`] driving the ego and the
//! [`Background`] driving everyone else, and the [`SplitPolicy`] that lets
//! two MDG models share one simulation.

use std::sync::Arc;

use mdgsim_env::sim::{BackgroundMode, Controller, Plan, Policy, SceneView};

use crate::closed_loop::controller::{ControllerOptions, MdgController, replan_suffix};
use crate::error::{Error, Result};
use crate::model::mdg::Mdg;

/// What drives the ego.
#[derive(Clone, Debug)]
pub enum Planner {
    /// Replays the ego's log (the expert; reads the logged future).
    Log,
    /// Keeps the ego's velocity from its last state.
    ConstantVelocity,
    /// The simulator's lane-aware IDM along the ego's map-matched route.
    Idm,
    /// MDG in closed loop (1 Hz with reuse by default), guided along the
    /// expert's route to the mission goal, as nuPlan gives its planners
    /// their route.
    Mdg {
        /// Name in tables (`mdg`, or the checkpoint's file stem).
        name: String,
        /// The model.
        model: Arc<Mdg>,
        /// Closed-loop settings (the seed is replaced per scenario).
        options: ControllerOptions,
    },
}

/// The planner names [`Planner::from_name`] takes besides a checkpoint.
pub const PLANNER_NAMES: [&str; 4] = ["log", "constant_velocity", "idm", "mdg"];
/// The background names [`Background::from_name`] takes (besides `mdg:R`,
/// MDG replanning every R simulator steps).
pub const BACKGROUND_NAMES: [&str; 3] = ["log", "idm", "mdg"];

impl Planner {
    /// The planner called `name`: one of [`PLANNER_NAMES`], or (with a
    /// model) a checkpoint's name; `mdg` and checkpoints need `model`.
    pub fn from_name(name: &str, model: Option<Arc<Mdg>>) -> Result<Self> {
        match (name, model) {
            ("log", None) => Ok(Self::Log),
            ("constant_velocity", None) => Ok(Self::ConstantVelocity),
            ("idm", None) => Ok(Self::Idm),
            (n, Some(model))
                if !n.is_empty() && !["log", "constant_velocity", "idm"].contains(&n) =>
            {
                Ok(Self::Mdg {
                    name: n.to_string(),
                    model,
                    options: ControllerOptions::default(),
                })
            }
            ("mdg", None) => Err(Error::Config("the mdg planner needs a model".into())),
            (n, _) => Err(Error::Config(format!(
                "unknown planner {n:?}: expected one of {} or a checkpoint file",
                PLANNER_NAMES.join(", ")
            ))),
        }
    }

    /// Name in tables.
    pub fn name(&self) -> &str {
        match self {
            Self::Log => "log",
            Self::ConstantVelocity => "constant_velocity",
            Self::Idm => "idm",
            Self::Mdg { name, .. } => name,
        }
    }

    /// The simulator controller of the ego.
    pub fn controller(&self) -> Controller {
        match self {
            Self::Log => Controller::Log,
            Self::ConstantVelocity => Controller::ConstantVelocity,
            Self::Idm => Controller::Idm,
            Self::Mdg { .. } => Controller::Policy,
        }
    }

    /// Whether the planner reads the logged future beyond what nuPlan
    /// gives a planner (the route and goal): only log replay does.
    pub fn reads_logged_future(&self) -> bool {
        matches!(self, Self::Log)
    }
}

/// What drives everyone but the ego.
#[derive(Clone, Debug)]
pub enum Background {
    /// Log replay (non-reactive).
    Log,
    /// The simulator's IDM for vehicles (reactive); others replay the log.
    Idm,
    /// MDG traffic for vehicles with [`ControllerOptions`]' defaults
    /// (reactive, learned; its route guidance follows each vehicle's
    /// logged path matched to the lanes), or `mdg:R` the same replanning
    /// every R steps; others replay the log.
    Mdg {
        /// Name in tables: `mdg`, or `mdg:R`.
        name: String,
        /// The model.
        model: Arc<Mdg>,
        /// Closed-loop settings (the seed is replaced per scenario).
        options: ControllerOptions,
    },
}

impl Background {
    /// The background called `name` (one of [`BACKGROUND_NAMES`], or
    /// `mdg:R`: MDG replanning every R simulator steps, 1 up to the model's
    /// horizon); `mdg` needs `model`.
    pub fn from_name(name: &str, model: Option<Arc<Mdg>>) -> Result<Self> {
        let (base, replan_every) = match replan_suffix(name, &["mdg"])? {
            Some((base, r)) => (base, Some(r)),
            None => (name, None),
        };
        match (base, model) {
            ("log", None) => Ok(Self::Log),
            ("idm", None) => Ok(Self::Idm),
            ("mdg", Some(model)) => {
                let options = ControllerOptions::default().with_replan_every(
                    replan_every,
                    &model.config,
                    &format!("background {name:?}"),
                )?;
                Ok(Self::Mdg {
                    name: name.to_string(),
                    model,
                    options,
                })
            }
            ("mdg", None) => Err(Error::Config(format!(
                "the {name} background needs a model"
            ))),
            _ => Err(Error::Config(format!(
                "unknown background {name:?}: expected one of {} or mdg:R (R steps between replans)",
                BACKGROUND_NAMES.join(", ")
            ))),
        }
    }

    /// Name in tables: `log`, `idm`, `mdg` or `mdg:R`.
    pub fn name(&self) -> &str {
        match self {
            Self::Log => "log",
            Self::Idm => "idm",
            Self::Mdg { name, .. } => name,
        }
    }

    /// The simulator's background mode.
    pub fn mode(&self) -> BackgroundMode {
        match self {
            Self::Log => BackgroundMode::Log,
            Self::Idm => BackgroundMode::Idm,
            Self::Mdg { .. } => BackgroundMode::Policy,
        }
    }

    /// Whether the background is reactive (CLS-R rather than CLS-NR).
    pub fn reactive(&self) -> bool {
        !matches!(self, Self::Log)
    }
}

/// The policy of one simulation: the planner's MDG for the ego, the
/// background's for the rest, one controller when both are the same model
/// with the same settings.
pub fn episode_policy(
    planner: &Planner,
    background: &Background,
    ego: &[usize],
    seed: u64,
) -> Result<Option<Box<dyn Policy>>> {
    let make = |model: &Arc<Mdg>, options: &ControllerOptions| {
        MdgController::new(
            model.clone(),
            ControllerOptions {
                seed,
                ..options.clone()
            },
        )
    };
    Ok(match (planner, background) {
        (
            Planner::Mdg {
                model: a,
                options: oa,
                ..
            },
            Background::Mdg {
                model: b,
                options: ob,
                ..
            },
        ) => {
            if Arc::ptr_eq(a, b) && oa == ob {
                Some(Box::new(make(a, oa)?))
            } else {
                Some(Box::new(SplitPolicy {
                    ego: ego.to_vec(),
                    planner: make(a, oa)?,
                    background: make(b, ob)?,
                    scratch: (Vec::new(), Vec::new()),
                }))
            }
        }
        (Planner::Mdg { model, options, .. }, _) | (_, Background::Mdg { model, options, .. }) => {
            Some(Box::new(make(model, options)?))
        }
        _ => None,
    })
}

/// Two MDG controllers in one simulation: `planner` plans the ego rows,
/// `background` the others; the joint plan is as long as the shorter.
#[derive(Clone)]
pub struct SplitPolicy {
    ego: Vec<usize>,
    planner: MdgController,
    background: MdgController,
    scratch: (Vec<usize>, Vec<usize>),
}

impl Policy for SplitPolicy {
    fn plan(&mut self, view: &SceneView<'_>) -> mdgsim_env::Result<Plan> {
        let (mut mine, mut rest) = std::mem::take(&mut self.scratch);
        mine.clear();
        rest.clear();
        for &a in view.agents {
            if self.ego.contains(&a) {
                mine.push(a);
            } else {
                rest.push(a);
            }
        }
        let part = |c: &mut MdgController, agents: &[usize]| -> mdgsim_env::Result<Option<Plan>> {
            if agents.is_empty() {
                Ok(None)
            } else {
                c.plan(&view.with_agents(agents)).map(Some)
            }
        };
        let a = part(&mut self.planner, &mine)?;
        let mut b = part(&mut self.background, &rest)?;
        // One plan, one dynamics (the planner's): a background of another
        // action space has its plan tracked into the planner's actions.
        let target = self.planner.dynamics().cloned().unwrap_or_default();
        let own = self.background.dynamics().cloned().unwrap_or_default();
        if let Some(plan) = b.as_mut()
            && own != target
        {
            for (j, &agent) in rest.iter().enumerate() {
                let (mut s, mut s_own) = (view.states[agent], view.states[agent]);
                for step in plan.actions.iter_mut() {
                    let next = own.step(&s_own, &step[j]);
                    let tracked = target.expert_action(&s, &next);
                    s = target.step(&s, &tracked);
                    s_own = next;
                    step[j] = tracked;
                }
            }
        }
        let steps = [&a, &b]
            .iter()
            .filter_map(|p| p.as_ref().map(|p| p.actions.len()))
            .min()
            .unwrap_or(1);
        let mut actions = Vec::with_capacity(steps);
        for k in 0..steps {
            let (mut ia, mut ib) = (0, 0);
            let row = view
                .agents
                .iter()
                .map(|ag| {
                    if self.ego.contains(ag) {
                        ia += 1;
                        a.as_ref().map_or([0.0; 4], |p| p.actions[k][ia - 1])
                    } else {
                        ib += 1;
                        b.as_ref().map_or([0.0; 4], |p| p.actions[k][ib - 1])
                    }
                })
                .collect();
            actions.push(row);
        }
        self.scratch = (mine, rest);
        Ok(Plan { actions })
    }

    fn dynamics(&self) -> Option<&mdgsim_env::dynamics::DynamicsModel> {
        self.planner.dynamics()
    }

    fn replan_interval(&self) -> usize {
        self.planner
            .replan_interval()
            .min(self.background.replan_interval())
    }

    fn reset(&mut self) {
        self.planner.reset();
        self.background.reset();
    }
}
