//! Checks of the actions an external controller passes to a step: shape,
//! agents (live, externally driven, each once, none missing) and values.

use super::config::Controller;
use super::simulator::Simulator;
use crate::error::{Error, Result};

impl Simulator {
    /// Checks the external agents' actions of one step: `values` holds
    /// `action_dim` finite values for each of `agents`, which are live
    /// [`Controller::External`] agents, each once, and every such agent.
    pub(super) fn check_actions(&self, agents: &[usize], values: &[f32]) -> Result<()> {
        let dim = self.config.dynamics.action_dim();
        let id = |i: usize| self.scenario.tracks.get(i).map_or(i as i64, |t| t.id);
        if values.len() != agents.len() * dim {
            return Err(Error::InvalidAction {
                agent: agents.first().map_or(-1, |&i| id(i)),
                detail: format!(
                    "expected {dim} values per agent for the {} model ({} for {} agents), got {}",
                    self.config.dynamics.name(),
                    agents.len() * dim,
                    agents.len(),
                    values.len()
                ),
            });
        }
        let mut seen = vec![false; self.states.len()];
        for (k, &i) in agents.iter().enumerate() {
            if i >= self.states.len() {
                return Err(Error::InvalidAction {
                    agent: i as i64,
                    detail: format!("no agent has index {i} ({} tracks)", self.states.len()),
                });
            }
            if self.controllers[i] != Controller::External {
                return Err(Error::InvalidAction {
                    agent: id(i),
                    detail: format!(
                        "the agent is driven by `{}`, not `external`",
                        self.controllers[i].name()
                    ),
                });
            }
            if !self.states[i].valid {
                return Err(Error::InvalidAction {
                    agent: id(i),
                    detail: "the agent is not live at this step".into(),
                });
            }
            if std::mem::replace(&mut seen[i], true) {
                return Err(Error::InvalidAction {
                    agent: id(i),
                    detail: "two actions for the same agent".into(),
                });
            }
            let a = &values[k * dim..(k + 1) * dim];
            if let Some(v) = a.iter().find(|v| !v.is_finite()) {
                return Err(Error::InvalidAction {
                    agent: id(i),
                    detail: format!("non-finite value {v} in {a:?}"),
                });
            }
        }
        for i in self.live_agents(Controller::External) {
            if !seen[i] {
                return Err(Error::InvalidAction {
                    agent: id(i),
                    detail: "missing: every live external agent needs an action each step".into(),
                });
            }
        }
        Ok(())
    }
}
