//! What drives the sim agents of a rollout.

use std::sync::Arc;

use crate::closed_loop::controller::{ControllerOptions, RouteFrom, replan_suffix};
use crate::error::{Error, Result};
use crate::model::mdg::Mdg;

/// The policy names [`SimAgentPolicy::from_name`] takes besides a checkpoint.
pub const SIM_AGENT_POLICY_NAMES: [&str; 7] = [
    "log",
    "constant_velocity",
    "idm",
    "mdg",
    "mdg_unguided",
    "mdg_no_reuse",
    "mdg_traffic",
];

/// What drives every sim agent (the tracks valid at the current step).
#[derive(Clone, Debug)]
pub enum SimAgentPolicy {
    /// The logged future copied as-is (`converters.scenario_to_joint_scene`):
    /// reads the future, not a valid sim agent.
    Log,
    /// `p_k = p_10 + k 0.1 v_10` for k = 1..80, z and heading held.
    ConstantVelocity,
    /// The simulator's IDM for vehicles, routed to each vehicle's last
    /// logged position (reads the future); other agents at constant velocity.
    Idm,
    /// MDG for vehicles in closed loop, 1 Hz (`NAME:R`: every R steps), no logged rows; other agents
    /// at constant velocity. `mdg`: with reuse and route guidance along
    /// lane-graph routes to its own predicted endpoints (reads only the
    /// history); `mdg_unguided` and `mdg_no_reuse`: no route guidance, with
    /// or without reuse; `mdg_traffic`: `MDGTraffic`'s defaults, the
    /// benchmark's MDG background (its routes and logged rows read the log).
    Mdg {
        /// Name in tables.
        name: String,
        /// The model.
        model: Arc<Mdg>,
        /// Closed-loop settings (the seed is replaced per rollout).
        options: ControllerOptions,
    },
}

/// MDG's settings for sim agents: the closed-loop defaults (1 Hz, one
/// denoising step) without logged rows, with or without reuse, with route
/// guidance along lane-graph routes or none (never routes from the log).
pub fn sim_agent_options(reuse: bool, lane_graph_routes: bool) -> ControllerOptions {
    ControllerOptions {
        reuse,
        route_guidance: lane_graph_routes,
        route_from: RouteFrom::LaneGraph,
        known_log: false,
        ..ControllerOptions::default()
    }
}

impl SimAgentPolicy {
    /// The policy called `name`: one of [`SIM_AGENT_POLICY_NAMES`], one of
    /// the MDG ones with `:R` (replanning every R simulator steps instead
    /// of 10, e.g. `mdg:40` at 0.25 Hz), or (with a model) a checkpoint's
    /// name, driven as `mdg`; the MDG ones need `model`.
    pub fn from_name(name: &str, model: Option<Arc<Mdg>>) -> Result<Self> {
        const BUILTIN: [&str; 3] = ["log", "constant_velocity", "idm"];
        const MDG: [&str; 4] = ["mdg", "mdg_unguided", "mdg_no_reuse", "mdg_traffic"];
        let (base, replan_every) = match replan_suffix(name, &MDG)? {
            Some((base, r)) => (base, Some(r)),
            None => (name, None),
        };
        let (options, model) = match (base, model) {
            ("log", None) => return Ok(Self::Log),
            ("constant_velocity", None) => return Ok(Self::ConstantVelocity),
            ("idm", None) => return Ok(Self::Idm),
            (n, None) if MDG.contains(&n) => {
                return Err(Error::Config(format!("the {name} policy needs a model")));
            }
            ("mdg_traffic", Some(model)) => (ControllerOptions::default(), model),
            (n, Some(model)) if !n.is_empty() && !BUILTIN.contains(&n) => (
                sim_agent_options(
                    n != "mdg_no_reuse",
                    n != "mdg_no_reuse" && n != "mdg_unguided",
                ),
                model,
            ),
            _ => {
                return Err(Error::Config(format!(
                    "unknown sim-agent policy {name:?}: expected one of {} (the MDG ones also \
                     as NAME:R, R steps between replans) or a checkpoint file",
                    SIM_AGENT_POLICY_NAMES.join(", ")
                )));
            }
        };
        let options = options.with_replan_every(
            replan_every,
            &model.config,
            &format!("sim-agent policy {name:?}"),
        )?;
        Ok(Self::Mdg {
            name: name.to_string(),
            model,
            options,
        })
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

    /// Whether the policy reads the logged future (then it is not a valid
    /// sim agent: the challenge allows only the history up to the current
    /// step): log replay, IDM's routes to the logged end, and MDG with
    /// route guidance from the log or logged rows.
    pub fn reads_logged_future(&self) -> bool {
        match self {
            Self::Log | Self::Idm => true,
            Self::ConstantVelocity => false,
            Self::Mdg { options, .. } => {
                options.route_guidance && options.route_from.reads_logged_future()
                    || options.known_log
            }
        }
    }
}
