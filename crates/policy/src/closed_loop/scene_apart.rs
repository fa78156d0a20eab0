//! Keeping the driven agents' plans apart across the whole scene, after
//! sampling. Each group's guidance only sees its own scene, and an
//! unguided row none, so a plan may still run into an agent of another
//! group, into a neighbour's final plan or into a context row's
//! prediction: [`keep_plans_apart`] holds every driven plan back behind
//! the others (braking in time), tracks it back into actions, and makes a
//! plan that still runs into another agent brake from the start. It reads
//! the current step and the samples only.

use mdgsim_env::dynamics::{DT, DynamicsModel};
use mdgsim_env::geometry::boxes_overlap;

use crate::config::MdgConfig;
use crate::data::scene::SceneTensors;
use crate::sampling::guidance::{self, Rollouts};
use crate::sampling::separation::keep_apart;

/// One driven agent's plan.
pub(crate) struct DrivenPlan {
    /// Track index.
    pub(crate) track: usize,
    /// Column in the view's agents.
    pub(crate) col: usize,
    /// State at the replan `[x, y, heading, speed]`.
    pub(crate) start: [f32; 4],
    /// Box length and width (m).
    pub(crate) length: f32,
    pub(crate) width: f32,
    /// Normalised actions `[T_a][2]`.
    pub(crate) normalised: Vec<[f32; 2]>,
    /// The same, physical, each held `chunk` steps.
    pub(crate) actions: Vec<[f32; 2]>,
    /// What they drive: the states after every simulator step, `[T][x, y,
    /// heading, speed]`, under the model's dynamics.
    pub(crate) states: Vec<[f32; 4]>,
}

/// Keeps the driven agents' plans apart across the whole scene, after
/// sampling: each group's guidance only sees its own scene and an
/// unguided row none, so a plan may still run into an agent of another
/// group, a neighbour's final plan or a context row. Every driven plan is
/// rolled out, held back along its path where its box would overlap
/// another agent's at the same step ([`keep_apart`]) and tracked back into
/// actions where it was held; twice, so that each agent also sees where
/// the others were held and what their tracked actions drive. The others
/// are the other driven plans and every other agent of the scenes at its
/// sampled row (its prediction, or its known future): only the current
/// step and the samples are read. A changed plan's `states` are its new
/// actions' rollout.
pub(crate) fn keep_plans_apart(
    c: &MdgConfig,
    dynamics: &DynamicsModel,
    plans: &mut [DrivenPlan],
    scenes: &[SceneTensors],
    row_actions: &dyn Fn(usize) -> Vec<[f32; 2]>,
) {
    if plans.is_empty() {
        return;
    }
    let chunk = c.chunk;
    let mut all: Vec<Vec<[f32; 4]>> = Vec::new();
    let mut starts = Vec::new();
    let mut lengths = Vec::new();
    let mut widths = Vec::new();
    for p in plans.iter() {
        all.push(p.states.clone());
        starts.push(p.start);
        lengths.push(p.length);
        widths.push(p.width);
    }
    // Every other agent once, from the first scene that holds it.
    let mut seen: std::collections::HashSet<usize> = plans.iter().map(|p| p.track).collect();
    let n = scenes.first().map_or(0, |s| s.agents.len());
    for (b, scene) in scenes.iter().enumerate() {
        for (r, agent) in scene.agents.iter().enumerate() {
            let Some(i) = *agent else { continue };
            if !seen.insert(i) {
                continue;
            }
            let start = scene.agent_state[r];
            all.push(guidance::rollout(
                dynamics,
                start,
                scene.agent_length[r],
                &row_actions(b * n + r),
                chunk,
            ));
            starts.push(start);
            lengths.push(scene.agent_length[r]);
            widths.push(scene.agent_width[r]);
        }
    }
    let rows: Vec<usize> = (0..plans.len()).collect();
    for _ in 0..2 {
        let mut states: Vec<Vec<[f32; 4]>> = all[..plans.len()].to_vec();
        let rollouts = Rollouts {
            all: &all,
            starts: &starts,
            lengths: &lengths,
            widths: &widths,
            rows_per_scene: all.len(),
        };
        keep_apart(&rows, &mut states, &rollouts);
        // Held plans tracked back into actions: what they drive is the
        // next pass's rollout.
        for (k, p) in plans.iter_mut().enumerate() {
            if states[k] == all[k] {
                continue;
            }
            p.actions = guidance::actions_tracking(dynamics, p.start, p.length, &states[k], chunk);
            p.normalised = p.actions.iter().map(|&a| c.normalised_action(a)).collect();
            p.states = guidance::rollout(dynamics, p.start, p.length, &p.actions, chunk);
            all[k].clone_from(&p.states);
        }
    }
    // What holding and tracking could not part: the plan brakes from the
    // start, keeping its curvature or yaw rate.
    let radius = |o: usize| 0.5 * lengths[o].hypot(widths[o]);
    // Where each agent can be: its rollout's bounding box, grown by its
    // box's half diagonal.
    let bounds: Vec<[f32; 4]> = (0..all.len())
        .map(|o| {
            let r = radius(o);
            let mut b = [starts[o][0], starts[o][1], starts[o][0], starts[o][1]];
            for st in &all[o] {
                b = [
                    b[0].min(st[0]),
                    b[1].min(st[1]),
                    b[2].max(st[0]),
                    b[3].max(st[1]),
                ];
            }
            [b[0] - r, b[1] - r, b[2] + r, b[3] + r]
        })
        .collect();
    let meet = |a: usize, b: usize| {
        let (p, q) = (bounds[a], bounds[b]);
        p[0] <= q[2] && q[0] <= p[2] && p[1] <= q[3] && q[1] <= p[3]
    };
    for (k, p) in plans.iter_mut().enumerate() {
        let me = |st: [f32; 4]| [st[0], st[1], st[2], p.length, p.width];
        let conflict = (0..all.len()).any(|o| {
            o != k
                && meet(k, o)
                && !boxes_overlap(
                    me(p.start),
                    [
                        starts[o][0],
                        starts[o][1],
                        starts[o][2],
                        lengths[o],
                        widths[o],
                    ],
                )
                && all[k]
                    .iter()
                    .zip(&all[o])
                    .take(EMERGENCY_STEPS)
                    .any(|(a, b)| {
                        let near = (b[0] - a[0]).hypot(b[1] - a[1]) <= radius(k) + radius(o);
                        let ahead = (b[0] - a[0]) * a[2].cos() + (b[1] - a[1]) * a[2].sin() > 0.0;
                        near && ahead
                            && boxes_overlap(me(*a), [b[0], b[1], b[2], lengths[o], widths[o]])
                    })
        });
        if !conflict || p.start[3] < 0.0 {
            continue;
        }
        let mut v = p.start[3];
        for a in &mut p.actions {
            let brake = (v / (DT * chunk as f32)).min(EMERGENCY_BRAKE_MPS2);
            a[0] = -brake;
            v = (v - brake * DT * chunk as f32).max(0.0);
        }
        p.normalised = p.actions.iter().map(|&a| c.normalised_action(a)).collect();
        p.states = guidance::rollout(dynamics, p.start, p.length, &p.actions, chunk);
    }
}

/// The braking of a plan that still runs into another agent after it was
/// held back (m/s^2).
pub const EMERGENCY_BRAKE_MPS2: f32 = 8.0;

/// How far ahead such a collision makes a plan brake (steps, 2 s): one
/// further out is left to the next replans, which see it again.
pub const EMERGENCY_STEPS: usize = 20;

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(track: usize, start: [f32; 4], accel: f32, c: &MdgConfig) -> DrivenPlan {
        let actions = vec![[accel, 0.0]; c.action_steps()];
        let dynamics = c.actions.dynamics();
        DrivenPlan {
            states: guidance::rollout(&dynamics, start, 4.5, &actions, c.chunk),
            track,
            col: track,
            start,
            length: 4.5,
            width: 2.0,
            normalised: actions.iter().map(|&a| c.normalised_action(a)).collect(),
            actions,
        }
    }

    /// Two driven agents that no scene holds together (as in two groups):
    /// the follower's plan drives at 10 m/s into the standing leader. The
    /// scene-wide pass holds it back behind the leader; a plan far from
    /// both is left exactly as sampled.
    #[test]
    fn plans_of_different_groups_are_kept_apart() {
        let c = MdgConfig {
            actions: crate::config::ActionSpace::Curvature,
            ..MdgConfig::cpu_small()
        };
        let dynamics = c.actions.dynamics();
        let none = |_: usize| -> Vec<[f32; 2]> { unreachable!("no scenes") };
        let mut plans = vec![
            plan(0, [0.0, 0.0, 0.0, 10.0], 0.0, &c),
            plan(1, [25.0, 0.0, 0.0, 0.0], 0.0, &c),
            plan(2, [0.0, 50.0, 0.0, 10.0], 0.0, &c),
        ];
        let before: Vec<Vec<[f32; 2]>> = plans.iter().map(|p| p.actions.clone()).collect();
        keep_plans_apart(&c, &dynamics, &mut plans, &[], &none);
        let roll =
            |p: &DrivenPlan| guidance::rollout(&dynamics, p.start, p.length, &p.actions, c.chunk);
        let (follower, leader) = (roll(&plans[0]), roll(&plans[1]));
        for (t, (a, b)) in follower.iter().zip(&leader).enumerate() {
            assert!(
                !boxes_overlap([a[0], a[1], a[2], 4.5, 2.0], [b[0], b[1], b[2], 4.5, 2.0]),
                "overlap at step {t}: {a:?} {b:?}"
            );
        }
        assert!(
            follower.last().unwrap()[3].abs() < 0.5,
            "the follower stops"
        );
        assert!(
            follower.last().unwrap()[0] > 10.0,
            "close behind the leader"
        );
        assert_eq!(plans[1].actions, before[1], "the leader is not held");
        assert_eq!(
            plans[2].actions, before[2],
            "an agent far away is untouched"
        );
        assert_ne!(plans[0].actions, before[0]);
        assert_eq!(
            plans[0].normalised,
            plans[0]
                .actions
                .iter()
                .map(|&a| c.normalised_action(a))
                .collect::<Vec<_>>()
        );
    }
}
