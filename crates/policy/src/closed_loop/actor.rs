//! [`MdgActor`]: MDG as a drop-in policy for an RL environment's own
//! agents. Each call returns the normalised actions of the env's
//! controlled agents for the current step, in the env's action space; it
//! keeps its plan between calls and replans on its controller's interval
//! (and when the env was reset, switched scenario, or its running agents
//! changed).
//!
//! The plan is in the model's own actions (unicycle or curvature); the
//! actor rolls it out into planned states with the model's dynamics and,
//! at every step, returns the env's dynamics' expert action from each
//! agent's actual state toward its next planned state, so it drives an
//! env of any bounded dynamics.

use mdgsim_env::rl::MultiAgentEnv;
use mdgsim_env::scenario::TrackState;
use mdgsim_env::sim::Policy;

use crate::closed_loop::controller::MdgController;
use crate::error::{Error, Result};

/// The plan being executed.
#[derive(Clone, Debug)]
struct Current {
    scenario: String,
    t0: usize,
    agents: Vec<usize>,
    /// The planned states `[steps][agents]`: the plan rolled out with the
    /// model's dynamics from the states at `t0`.
    planned: Vec<Vec<TrackState>>,
}

/// MDG acting for an env's controlled agents (see the module docs).
#[derive(Clone)]
pub struct MdgActor {
    controller: MdgController,
    current: Option<Current>,
}

impl MdgActor {
    /// An actor replanning with `controller`.
    pub fn new(controller: MdgController) -> Self {
        Self {
            controller,
            current: None,
        }
    }

    /// The controller (its options and statistics).
    pub fn controller(&self) -> &MdgController {
        &self.controller
    }

    /// Normalised actions `[num_agents * action_dim]` of `env`'s controlled
    /// agents (in [`MultiAgentEnv::agents`] order) for its current step;
    /// agents no longer running get the env's braking action.
    pub fn act(&mut self, env: &MultiAgentEnv) -> Result<Vec<f32>> {
        let sim = env.sim();
        if env.episode_over() {
            return Err(Error::Env(mdgsim_env::Error::State(
                "the episode is over: reset the env before acting".into(),
            )));
        }
        let live: Vec<usize> = env
            .agents()
            .iter()
            .zip(env.running())
            .filter(|(_, r)| **r)
            .map(|(&i, _)| i)
            .collect();
        let t = sim.t();
        let id = &sim.scenario().scenario_id;
        let interval = self.controller.replan_interval();
        let stale = self.current.as_ref().is_none_or(|c| {
            c.scenario != *id
                || t < c.t0
                || t - c.t0 >= interval.min(c.planned.len())
                || c.agents != live
        });
        if stale {
            if t == sim.scenario().current_time_index {
                // A new episode: forget the last one's plans.
                self.controller.reset();
            }
            let plan = self.controller.plan(&sim.view(&live)).map_err(Error::Env)?;
            let own = self.controller.dynamics().cloned().unwrap_or_default();
            let mut states: Vec<TrackState> = live.iter().map(|&i| sim.states()[i]).collect();
            let planned = plan
                .actions
                .iter()
                .map(|step| {
                    for (s, a) in states.iter_mut().zip(step) {
                        *s = own.step(s, a);
                    }
                    states.clone()
                })
                .collect();
            self.current = Some(Current {
                scenario: id.clone(),
                t0: t,
                agents: live.clone(),
                planned,
            });
        }
        let c = self.current.as_ref().expect("set above");
        let next = &c.planned[t - c.t0];
        let scale = env.action_scale();
        let dynamics = &env.config().sim.dynamics;
        let brake = scale.brake(dynamics);
        let mut out = Vec::with_capacity(env.agents().len() * scale.dim());
        for &i in env.agents() {
            match c.agents.iter().position(|&a| a == i) {
                Some(k) => {
                    let a = dynamics.expert_action(&sim.states()[i], &next[k]);
                    out.extend(scale.to_normalised(&a));
                }
                None => out.extend_from_slice(&brake),
            }
        }
        Ok(out)
    }
}
