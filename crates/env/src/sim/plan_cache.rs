//! [`PlanCache`]: the plan a [`Policy`](super::Policy) returned, for the
//! agents it was made for, and the next of its steps to apply.

use super::policy::Plan;
use crate::dynamics::Action;
use crate::error::{Error, Result};

/// A checked plan, its agents (track indices) and the next step to apply.
#[derive(Clone, Debug)]
pub struct PlanCache {
    plan: Plan,
    agents: Vec<usize>,
    next: usize,
}

impl PlanCache {
    /// Caches `plan` for `agents` after checking it: at least one step,
    /// one action per agent at every step, finite values.
    pub fn new(plan: Plan, agents: Vec<usize>) -> Result<Self> {
        if plan.actions.is_empty() || plan.actions.iter().any(|a| a.len() != agents.len()) {
            return Err(Error::Policy(format!(
                "plan must hold at least one step of {} actions",
                agents.len()
            )));
        }
        if let Some(v) = plan
            .actions
            .iter()
            .flatten()
            .flatten()
            .find(|v| !v.is_finite())
        {
            return Err(Error::Policy(format!(
                "plan holds a non-finite action value {v}"
            )));
        }
        Ok(Self {
            plan,
            agents,
            next: 0,
        })
    }

    /// Whether a new plan is due: the live agents changed, the plan ran
    /// out, or `interval` steps (at least 1) of it were applied.
    pub fn is_stale(&self, live: &[usize], interval: usize) -> bool {
        self.agents != live || self.next >= self.plan.actions.len() || self.next >= interval.max(1)
    }

    /// The actions of the next step, `(track index, action)` per agent.
    pub fn next_actions(&mut self) -> Vec<(usize, Action)> {
        let out = self
            .agents
            .iter()
            .copied()
            .zip(self.plan.actions[self.next].iter().copied())
            .collect();
        self.next += 1;
        out
    }
}
