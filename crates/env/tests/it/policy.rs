//! A policy drives its agents through the `Policy` trait, replanning at its own rate.

use crate::common;

use std::sync::Arc;

use common::scenes::{cruising, straight_road};
use mdgsim_env::Result;
use mdgsim_env::sim::{Controller, Plan, Policy, SceneView, Selector, SimConfig, Simulator};

/// Brakes gently; plans 8 steps ahead, replans every 4.
#[derive(Clone)]
struct Braking {
    calls: usize,
}

impl Policy for Braking {
    fn plan(&mut self, view: &SceneView<'_>) -> Result<Plan> {
        self.calls += 1;
        assert!(view.history.len() == view.t + 1);
        Ok(Plan {
            actions: vec![vec![[-1.0, 0.0, 0.0, 0.0]; view.agents.len()]; 8],
        })
    }

    fn replan_interval(&self) -> usize {
        4
    }
}

#[test]
fn policy_agents_follow_the_plan_and_replan_on_schedule() {
    let s = Arc::new(straight_road(
        vec![
            cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
            cruising(8, 40.0, 3.0, 0.0, 10.0, 4.5, 91),
        ],
        91,
    ));
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller: Controller::Policy,
        ..Default::default()
    };
    let mut sim = Simulator::new(s, config).unwrap();
    let mut policy = Braking { calls: 0 };
    for _ in 0..20 {
        sim.step(&[], &[], Some(&mut policy)).unwrap();
    }
    assert_eq!(policy.calls, 5, "20 steps, replanning every 4");
    // -1 m/s^2 for 2 s from 10 m/s.
    assert!(
        (sim.states()[0].vx - 8.0).abs() < 1e-3,
        "{}",
        sim.states()[0].vx
    );
    // The log agent is untouched.
    assert_eq!(sim.states()[1], sim.scenario().tracks[1].states[30]);
}

/// Stops, then asks to turn hard: curvature actions, in its own dynamics.
#[derive(Clone)]
struct StopThenTurn {
    dynamics: mdgsim_env::dynamics::DynamicsModel,
}

impl Policy for StopThenTurn {
    fn plan(&mut self, view: &SceneView<'_>) -> Result<Plan> {
        // -5 m/s^2 for 2 s takes 10 m/s to rest exactly.
        let mut actions = vec![vec![[-5.0, 0.0, 0.0, 0.0]; view.agents.len()]; 20];
        actions.extend(vec![vec![[0.0, 2.0, 0.0, 0.0]; view.agents.len()]; 20]);
        Ok(Plan { actions })
    }

    fn dynamics(&self) -> Option<&mdgsim_env::dynamics::DynamicsModel> {
        Some(&self.dynamics)
    }

    fn replan_interval(&self) -> usize {
        40
    }
}

#[test]
fn a_policy_with_its_own_dynamics_is_stepped_through_them() {
    let s = Arc::new(straight_road(
        vec![cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91)],
        91,
    ));
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller: Controller::Policy,
        ..Default::default()
    };
    // The simulation's own dynamics is the unicycle, whose second action
    // (2 rad/s) would spin the stopped car; the policy's curvature cannot.
    let mut sim = Simulator::new(s, config).unwrap();
    let mut policy = StopThenTurn {
        dynamics: "curvature".parse().unwrap(),
    };
    for _ in 0..40 {
        sim.step(&[], &[], Some(&mut policy)).unwrap();
    }
    let st = sim.states()[0];
    assert!(st.vx.hypot(st.vy) < 1e-6, "stopped");
    assert_eq!(st.heading, 0.0, "a stopped car cannot turn");
}
