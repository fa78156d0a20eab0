//! Closed-loop evaluation: every vehicle valid at the current step is
//! driven (by MDG through [`MdgController`], or by IDM, or replayed from the
//! log as a reference) over the horizon in the simulator; other agents
//! replay their logs. Scored over the driven vehicles' agent-steps (valid
//! at that step):
//!
//! - **collision**: the share of agent-steps in collision (the simulator's
//!   box-overlap metric), with any agent, also one the driven vehicle did
//!   not hit (a log-replayed car that drives into it, a new track that
//!   appears where it stands);
//! - **at-fault collision**: the share of agent-steps in a collision the
//!   driven vehicle is at fault for, by nuPlan's rules (it moves and hits
//!   the other in front or closes on it faster from the side);
//! - **off-road**: the share of agent-steps off the road (the simulator's
//!   road-edge metric, where it applies), over the vehicles on the road at
//!   the start (parked cars beyond the mapped edges are not scored, as in
//!   open loop, so the log scores about 0 on real data too);
//! - **log displacement**: the mean distance to the logged position;
//! - for MDG, plan consistency (the mean displacement between consecutive
//!   plans over their overlap, [`crate::closed_loop::controller::ClosedLoopStats`]);
//! - wall time: agent-steps per second of the whole simulation.

use std::sync::Arc;
use std::time::Instant;

use mdgsim_env::sim::{Controller, Policy, Selector, SimConfig, Simulator};

use crate::closed_loop::controller::{ControllerOptions, MdgController, RouteFrom};
use crate::data::sources::SceneSource;
use crate::error::{Error, Result};
use crate::model::mdg::Mdg;
use crate::sampling::ScheduleKind;

/// What drives the vehicles.
#[derive(Clone, Debug, PartialEq)]
pub enum Driver {
    /// MDG with these settings.
    Mdg(ControllerOptions),
    /// The simulator's IDM.
    Idm,
    /// The log (a reference).
    Log,
}

impl Driver {
    /// The driver's name in tables.
    pub fn name(&self) -> String {
        match self {
            Self::Mdg(o) => format!(
                "MDG {} Hz{}{}{}",
                10.0 / o.replan_every as f64,
                if o.reuse { ", reuse" } else { "" },
                match (o.route_guidance, o.route_from) {
                    (false, _) => "",
                    (true, RouteFrom::Log) => ", log routes",
                    (true, RouteFrom::LaneGraph) => ", lane-graph routes",
                },
                if o.known_log { "" } else { ", no logged rows" }
            ),
            Self::Idm => "IDM".into(),
            Self::Log => "log".into(),
        }
    }
}

/// The table's drivers: MDG replanning every `replan_every` steps along
/// `schedule` with `steps` denoising steps, with and without route
/// guidance from the log and reuse (the default, both on, first); MDG with
/// reuse and lane-graph routes and no logged rows (reads only the
/// history); then IDM and the log.
pub fn drivers_for(replan_every: usize, schedule: ScheduleKind, steps: usize) -> Vec<Driver> {
    let mdg = |reuse, route_guidance, route_from| {
        Driver::Mdg(ControllerOptions {
            replan_every,
            reuse,
            route_guidance,
            route_from,
            known_log: route_from == RouteFrom::Log,
            schedule,
            steps,
            ..Default::default()
        })
    };
    vec![
        mdg(true, true, RouteFrom::Log),
        mdg(false, true, RouteFrom::Log),
        mdg(true, true, RouteFrom::LaneGraph),
        mdg(true, false, RouteFrom::Log),
        mdg(false, false, RouteFrom::Log),
        Driver::Idm,
        Driver::Log,
    ]
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ClosedLoopRow {
    /// Driver name.
    pub method: String,
    /// Share of driven agent-steps in collision (0..1).
    pub collision_rate: f64,
    /// Share of driven agent-steps in a collision they are at fault for
    /// (nuPlan's rules, 0..1).
    pub at_fault_collision_rate: f64,
    /// Share of driven agent-steps off-road (0..1), where the metric applies.
    pub offroad_rate: f64,
    /// Mean distance to the log over driven agent-steps (m).
    pub log_displacement_m: f64,
    /// MDG's plan consistency (m); NaN for other drivers.
    pub plan_consistency_m: f64,
    /// Driven agent-steps.
    pub agent_steps: usize,
    /// Driven agent-steps per second of wall time.
    pub agent_steps_per_s: f64,
    /// Mean driven vehicles per scene.
    pub agents_per_scene: f64,
    /// Scenes run.
    pub scenes: usize,
}

/// Runs every driver on `scenes` scenes of `source` from scene `first`,
/// `horizon` steps each (`None`: to the end of the log); `progress(done)`
/// after each scene, `false` stops early.
pub fn closed_loop_table(
    model: &Arc<Mdg>,
    drivers: &[Driver],
    source: &mut SceneSource,
    scenes: usize,
    first: u64,
    horizon: Option<usize>,
    mut progress: impl FnMut(usize) -> bool,
) -> Result<Vec<ClosedLoopRow>> {
    if scenes == 0 {
        return Err(Error::Config("scenes must be positive".into()));
    }
    for d in drivers {
        if let Driver::Mdg(o) = d {
            o.validate(&model.config)?;
        }
    }
    #[derive(Default, Clone)]
    struct Sums {
        steps: usize,
        collided: usize,
        at_fault: usize,
        offroad: usize,
        offroad_valid: usize,
        displacement: f64,
        displacement_n: usize,
        seconds: f64,
        consistency: f64,
        consistency_n: usize,
        agents: usize,
        scenes: usize,
    }
    let mut sums = vec![Sums::default(); drivers.len()];
    for k in 0..scenes {
        let scenario = source.scenario(first + k as u64)?;
        for (d, sum) in drivers.iter().zip(&mut sums) {
            let controller = match d {
                Driver::Mdg(_) => Controller::Policy,
                Driver::Idm => Controller::Idm,
                Driver::Log => Controller::Log,
            };
            let config = SimConfig {
                controlled: vec![Selector::Vehicles],
                controller,
                horizon,
                keep_metrics_history: false,
                ..Default::default()
            };
            let mut sim = match Simulator::new(scenario.clone(), config) {
                Ok(s) => s,
                // A scene with no vehicle has nothing to drive.
                Err(mdgsim_env::Error::Selection { .. }) => continue,
                Err(e) => return Err(e.into()),
            };
            let driven = sim.selected().to_vec();
            // Off-road counts vehicles on the road at the start (as in open
            // loop: parked cars beyond the mapped edges are not scored).
            let m0 = sim.metrics();
            let on_road: Vec<bool> = (0..sim.states().len())
                .map(|i| m0.offroad_valid[i] && !m0.offroad[i])
                .collect();
            let mut policy = match d {
                Driver::Mdg(o) => Some(MdgController::new(model.clone(), o.clone())?),
                _ => None,
            };
            let start = Instant::now();
            while !sim.done() {
                let p = policy.as_mut().map(|c| c as &mut dyn Policy);
                sim.step(&[], &[], p)?;
                let m = sim.metrics();
                for &i in &driven {
                    if !sim.states()[i].valid {
                        continue;
                    }
                    sum.steps += 1;
                    sum.collided += usize::from(m.collision[i]);
                    sum.at_fault += usize::from(m.at_fault_with[i].is_some());
                    if m.offroad_valid[i] && on_road[i] {
                        sum.offroad_valid += 1;
                        sum.offroad += usize::from(m.offroad[i]);
                    }
                    if m.log_displacement_valid[i] {
                        sum.displacement += f64::from(m.log_displacement[i]);
                        sum.displacement_n += 1;
                    }
                }
            }
            sum.seconds += start.elapsed().as_secs_f64();
            if let Some(c) = &policy {
                sum.consistency += c.stats().consistency_sum;
                sum.consistency_n += c.stats().consistency_count;
            }
            sum.agents += driven.len();
            sum.scenes += 1;
        }
        if !progress(k + 1) {
            break;
        }
    }
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Ok(drivers
        .iter()
        .zip(sums)
        .map(|(d, s)| ClosedLoopRow {
            method: d.name(),
            collision_rate: ratio(s.collided, s.steps),
            at_fault_collision_rate: ratio(s.at_fault, s.steps),
            offroad_rate: ratio(s.offroad, s.offroad_valid),
            log_displacement_m: if s.displacement_n == 0 {
                0.0
            } else {
                s.displacement / s.displacement_n as f64
            },
            plan_consistency_m: if s.consistency_n == 0 {
                f64::NAN
            } else {
                s.consistency / s.consistency_n as f64
            },
            agent_steps: s.steps,
            agent_steps_per_s: if s.seconds > 0.0 {
                s.steps as f64 / s.seconds
            } else {
                0.0
            },
            agents_per_scene: ratio(s.agents, s.scenes),
            scenes: s.scenes,
        })
        .collect())
}
