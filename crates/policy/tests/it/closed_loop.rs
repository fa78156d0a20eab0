//! MDG in the loop: the controller drives exactly its agents on its
//! interval, reuse starts from the shifted plan, known rows come back
//! unchanged, guidance moves its targets toward their goals.

use std::path::Path;
use std::sync::{Arc, Mutex};

use candle_core::Device;
use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::sim::{
    BackgroundMode, Controller, Plan, Policy, SceneView, Selector, SimConfig, Simulator,
};
use mdgsim_policy::closed_loop::controller::{ControllerOptions, MdgController, RouteFrom};
use mdgsim_policy::data::scene::SceneBuilder;
use mdgsim_policy::model::checkpoint;
use mdgsim_policy::sampling::guidance::{GoalReaching, Guidance, held_levels};
use mdgsim_policy::sampling::sampler::{KnownRows, SampleOptions};
use mdgsim_policy::{Mdg, Schedule};

fn pretrained() -> Arc<Mdg> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    Arc::new(checkpoint::load_model(&file).unwrap().0)
}

/// `(step, agents)` of every call.
type Calls = Arc<Mutex<Vec<(usize, Vec<usize>)>>>;

/// Delegates to a controller and records the agents of every call.
#[derive(Clone)]
struct Recording {
    inner: MdgController,
    calls: Calls,
}

impl Policy for Recording {
    fn plan(&mut self, view: &SceneView<'_>) -> mdgsim_env::Result<Plan> {
        self.calls
            .lock()
            .unwrap()
            .push((view.t, view.agents.to_vec()));
        self.inner.plan(view)
    }

    fn dynamics(&self) -> Option<&mdgsim_env::dynamics::DynamicsModel> {
        self.inner.dynamics()
    }

    fn replan_interval(&self) -> usize {
        self.inner.replan_interval()
    }
}

#[test]
fn the_controller_drives_exactly_its_agents_and_replans_on_its_interval() {
    let model = pretrained();
    let s = Arc::new(generate(Family::Highway, 11));
    let ids: Vec<i64> = s.tracks.iter().take(3).map(|t| t.id).collect();
    let config = SimConfig {
        controlled: vec![Selector::TrackIds(ids.clone())],
        controller: Controller::Policy,
        horizon: Some(30),
        ..Default::default()
    };
    let mut sim = Simulator::new(s.clone(), config).unwrap();
    let opts = ControllerOptions {
        replan_every: 7,
        ..Default::default()
    };
    let mut policy = Recording {
        inner: MdgController::new(model, opts).unwrap(),
        calls: Default::default(),
    };
    let t0 = sim.t();
    while !sim.done() {
        sim.step(&[], &[], Some(&mut policy)).unwrap();
    }
    let calls = policy.calls.lock().unwrap().clone();
    let steps: Vec<usize> = calls.iter().map(|c| c.0 - t0).collect();
    assert_eq!(steps, vec![0, 7, 14, 21, 28], "replans every 7 of 30 steps");
    let chosen: Vec<usize> = ids.iter().map(|&id| s.track_index(id).unwrap()).collect();
    for (_, agents) in &calls {
        let mut a = agents.clone();
        a.sort_unstable();
        let mut want = chosen.clone();
        want.sort_unstable();
        assert_eq!(a, want, "the policy is asked for exactly its agents");
    }
    // Everyone else replays the log exactly; the driven agents do not.
    let t = sim.t();
    for (i, track) in s.tracks.iter().enumerate() {
        if chosen.contains(&i) {
            assert_ne!(
                sim.states()[i],
                track.states[t],
                "track {} is driven",
                track.id
            );
        } else {
            assert_eq!(
                sim.states()[i],
                track.states[t],
                "track {} replays",
                track.id
            );
        }
    }
}

#[test]
fn a_replan_with_reuse_starts_from_the_previous_plan_shifted() {
    let model = pretrained();
    let c = model.config.clone();
    let (ta, k) = (c.action_steps(), c.levels as u8);
    let s = Arc::new(generate(Family::Intersection, 4));
    let config = SimConfig {
        controlled: vec![Selector::Vehicles],
        controller: Controller::Policy,
        horizon: Some(12),
        ..Default::default()
    };
    let mut sim = Simulator::new(s, config).unwrap();
    let mut ctl = MdgController::new(
        model,
        ControllerOptions {
            replan_every: 10,
            reuse: true,
            reuse_level: 2,
            ..Default::default()
        },
    )
    .unwrap();
    let t_first = sim.t();
    sim.step(&[], &[], Some(&mut ctl)).unwrap();
    let agents = sim.selected().to_vec();
    let first: Vec<Vec<[f32; 2]>> = agents
        .iter()
        .map(|&i| ctl.last_plan(i).unwrap().1.to_vec())
        .collect();
    assert!(agents.iter().all(|&i| ctl.reused_start(i).is_none()));
    for _ in 0..10 {
        sim.step(&[], &[], Some(&mut ctl)).unwrap();
    }
    // 10 steps executed = 5 action steps of 2: the start is the old plan
    // from its sixth action step, re-noised at level 2; the tail fresh.
    let shift = 10 / c.chunk;
    for (k_agent, &i) in agents.iter().enumerate() {
        let (actions, levels) = ctl.reused_start(i).expect("reused");
        for j in 0..ta {
            if j + shift < ta {
                assert_eq!(actions[j], first[k_agent][j + shift]);
                assert_eq!(levels[j], 2);
            } else {
                assert_eq!(levels[j], k);
            }
        }
        assert_eq!(ctl.last_plan(i).unwrap().0, t_first + 10, "a new plan");
    }
    assert!(ctl.stats().consistency_m().is_finite());
    // Without reuse nothing is reused.
    let mut plain = MdgController::new(
        pretrained(),
        ControllerOptions {
            reuse: false,
            ..Default::default()
        },
    )
    .unwrap();
    sim.reset().unwrap();
    for _ in 0..11 {
        sim.step(&[], &[], Some(&mut plain)).unwrap();
    }
    assert_eq!(plain.stats().reused_rows, 0);
    assert!(agents.iter().all(|&i| plain.reused_start(i).is_none()));
}

#[test]
fn known_rows_come_back_unchanged_and_the_others_are_sampled() {
    let model = pretrained();
    let c = model.config.clone();
    let ta = c.action_steps();
    let s = Arc::new(generate(Family::TJunction, 2));
    let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
    let scene = SceneBuilder::new(&s, &c).build(&sim.view(&[]));
    let row = 1;
    assert!(
        scene.target_valid[row * ta..(row + 1) * ta]
            .iter()
            .all(|&v| v)
    );
    let given = scene.target_actions[row * ta * 2..(row + 1) * ta * 2].to_vec();
    let p = model
        .prepare(std::slice::from_ref(&scene), &Device::Cpu)
        .unwrap();
    for sched in [
        Schedule::one_step(c.agents, ta, c.levels as u8),
        Schedule::along_time(c.agents, ta, c.levels as u8, 5).unwrap(),
    ] {
        let mut opts = SampleOptions::new(sched, 2, 3).unwrap();
        opts.known = Some(KnownRows {
            rows: vec![row],
            actions: given.clone(),
        });
        for sample in model.sample_with(&p, &opts, None).unwrap() {
            let v = sample.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(&v[row * ta * 2..(row + 1) * ta * 2], &given[..]);
            assert_ne!(&v[0..ta * 2], &scene.target_actions[0..ta * 2]);
        }
    }
    // Bad known rows are refused.
    let mut opts = SampleOptions::new(Schedule::one_step(c.agents, ta, 5), 1, 0).unwrap();
    opts.known = Some(KnownRows {
        rows: vec![c.agents],
        actions: given,
    });
    assert!(model.sample_with(&p, &opts, None).is_err());
}

#[test]
fn guidance_moves_its_targets_toward_their_goals() {
    let model = pretrained();
    let c = model.config.clone();
    let ta = c.action_steps();
    let mut closer = 0;
    let mut total = 0;
    for seed in 0..4u64 {
        let s = Arc::new(generate(Family::Intersection, 20 + seed));
        let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
        let scene = SceneBuilder::new(&s, &c).build(&sim.view(&[]));
        let p = model
            .prepare(std::slice::from_ref(&scene), &Device::Cpu)
            .unwrap();
        // Goals: the logged positions at the end of the horizon.
        let t_end = sim.t() + c.horizon;
        let targets: Vec<usize> = (0..4)
            .filter(|&r| {
                scene.agents[r]
                    .is_some_and(|i| s.tracks[i].states.get(t_end).is_some_and(|st| st.valid))
            })
            .collect();
        let goals: Vec<[f32; 2]> = targets
            .iter()
            .map(|&r| {
                let st = s.tracks[scene.agents[r].unwrap()].states[t_end];
                [st.x, st.y]
            })
            .collect();
        let sched = Schedule::along_agents(&(0..c.agents).collect::<Vec<_>>(), ta, 5, 5).unwrap();
        let opts = SampleOptions::new(sched, 1, seed).unwrap();
        let end = |actions: &candle_core::Tensor| -> Vec<[f32; 2]> {
            let states = model.rollout(&p, actions).unwrap().squeeze(0).unwrap();
            let v = states.to_vec3::<f32>().unwrap();
            targets
                .iter()
                .map(|&r| [v[r][c.horizon - 1][0], v[r][c.horizon - 1][1]])
                .collect()
        };
        let free = model.sample_with(&p, &opts, None).unwrap().remove(0);
        let mut objective = GoalReaching {
            goals: goals.clone(),
        };
        let mut g = Guidance {
            rows: targets.clone(),
            alpha: 0.8,
            objective: &mut objective,
            keep_apart: false,
        };
        let guided = model
            .sample_with(&p, &opts, Some(&mut g))
            .unwrap()
            .remove(0);
        for ((a, b), goal) in end(&free).iter().zip(end(&guided)).zip(&goals) {
            let d = |q: &[f32; 2]| (q[0] - goal[0]).hypot(q[1] - goal[1]);
            closer += (d(&b) < d(a)) as usize;
            total += 1;
        }
    }
    assert!(total >= 8, "{total} targets");
    assert!(
        4 * closer >= 3 * total,
        "{closer} of {total} targets closer with guidance"
    );
}

#[test]
fn guidance_holds_its_targets_and_leaves_the_others_levels() {
    let levels: Vec<u8> = vec![5, 4, 3, 0, 5, 4, 3, 0, 5, 4, 3, 0];
    let held = held_levels(&levels, &[1], 4, 2);
    assert_eq!(&held[0..4], &levels[0..4]);
    assert_eq!(&held[4..8], &[5, 4, 3, 2]);
    assert_eq!(&held[8..12], &levels[8..12]);
    // Bad guidance is refused: alpha outside (0, 1], rows out of range.
    let model = pretrained();
    let c = model.config.clone();
    let s = Arc::new(generate(Family::Highway, 1));
    let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
    let scene = SceneBuilder::new(&s, &c).build(&sim.view(&[]));
    let p = model
        .prepare(std::slice::from_ref(&scene), &Device::Cpu)
        .unwrap();
    let opts = SampleOptions::new(Schedule::one_step(c.agents, c.action_steps(), 5), 1, 0).unwrap();
    for (rows, alpha) in [
        (vec![0], 0.0),
        (vec![0], 1.5),
        (vec![0], f32::NAN),
        (vec![c.agents], 0.8),
    ] {
        let mut objective = GoalReaching {
            goals: vec![[0.0, 0.0]],
        };
        let mut g = Guidance {
            rows,
            alpha,
            objective: &mut objective,
            keep_apart: true,
        };
        assert!(model.sample_with(&p, &opts, Some(&mut g)).is_err());
    }
}

#[test]
fn mdg_as_reactive_background_traffic_behind_an_external_agent() {
    let model = pretrained();
    let s = Arc::new(generate(Family::TJunction, 5));
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller: Controller::External,
        background: BackgroundMode::Policy,
        horizon: Some(20),
        ..Default::default()
    };
    let mut sim = Simulator::new(s, config).unwrap();
    let sdc = sim.selected()[0];
    let driven = sim.live_agents(Controller::Policy);
    assert!(!driven.is_empty() && !driven.contains(&sdc));
    let mut ctl = MdgController::new(model, ControllerOptions::default()).unwrap();
    while !sim.done() {
        sim.step(&[sdc], &[0.0, 0.0], Some(&mut ctl)).unwrap();
    }
    // Every 10 steps, and again whenever an agent appears or leaves.
    assert!(ctl.stats().replans >= 2, "{:?}", ctl.stats());
    // A background selector that matches nothing is an error.
    let bad = SimConfig {
        background: BackgroundMode::Policy,
        policy_agents: vec![Selector::TrackIds(vec![987_654])],
        ..Default::default()
    };
    assert!(Simulator::new(Arc::new(generate(Family::TJunction, 5)), bad).is_err());
}

/// Every vehicle driven by MDG with `options` for 40 steps: the states of
/// every track after every step.
fn mdg_rollout(
    s: Arc<mdgsim_env::scenario::Scenario>,
    options: &ControllerOptions,
) -> Vec<Vec<mdgsim_env::scenario::TrackState>> {
    let config = SimConfig {
        controlled: vec![Selector::Vehicles],
        controller: Controller::Policy,
        horizon: Some(40),
        ..Default::default()
    };
    let mut sim = Simulator::new(s, config).unwrap();
    let mut ctl = MdgController::new(pretrained(), options.clone()).unwrap();
    let mut out = Vec::new();
    while !sim.done() {
        sim.step(&[], &[], Some(&mut ctl)).unwrap();
        out.push(sim.states().to_vec());
    }
    out
}

/// The scenario with the logged future (after the current step) of every
/// vehicle valid now, the ones MDG drives, moved: the turns, stops and
/// speeds a route from the log would read. (Agents that replay the log or
/// appear later are the log by definition.)
fn altered_future(s: &mdgsim_env::scenario::Scenario) -> mdgsim_env::scenario::Scenario {
    let mut out = s.clone();
    let now = s.current_time_index;
    for tr in &mut out.tracks {
        if tr.object_type != mdgsim_env::scenario::ObjectType::Vehicle || !tr.states[now].valid {
            continue;
        }
        for (k, st) in tr.states.iter_mut().enumerate().skip(now + 1) {
            st.x += 0.3 * (k - now) as f32;
            st.y -= 0.2 * (k - now) as f32;
            st.heading += 0.01 * (k - now) as f32;
        }
    }
    out
}

#[test]
fn lane_graph_routes_read_nothing_past_the_current_step() {
    let s = generate(Family::Intersection, 1_004);
    let altered = altered_future(&s);
    assert_ne!(s.tracks, altered.tracks);
    let history_only = ControllerOptions {
        route_from: RouteFrom::LaneGraph,
        known_log: false,
        ..Default::default()
    };
    let a = mdg_rollout(Arc::new(s.clone()), &history_only);
    let b = mdg_rollout(Arc::new(altered.clone()), &history_only);
    assert_eq!(
        a, b,
        "lane-graph routes: the same rollouts whatever the logged future"
    );
    // Routes from the log read it: the same change moves the rollouts.
    let from_log = ControllerOptions {
        known_log: false,
        ..Default::default()
    };
    let c = mdg_rollout(Arc::new(s), &from_log);
    let d = mdg_rollout(Arc::new(altered), &from_log);
    assert!(c != d, "routes from the log follow the logged future");
    // Lane-graph guidance is guidance: it moves the plans.
    let unguided = ControllerOptions {
        route_guidance: false,
        ..history_only
    };
    assert_ne!(
        a,
        mdg_rollout(Arc::new(generate(Family::Intersection, 1_004)), &unguided)
    );
}

#[test]
fn route_guidance_keeps_driven_agents_on_their_routes() {
    let model = pretrained();
    let mut lateral = Vec::new();
    for route_guidance in [true, false] {
        let mut offsets: Vec<f32> = Vec::new();
        for seed in [3u64, 8] {
            let s = Arc::new(generate(Family::Intersection, 1_000 + seed));
            let config = SimConfig {
                controlled: vec![Selector::Vehicles],
                controller: Controller::Policy,
                horizon: Some(40),
                ..Default::default()
            };
            let mut sim = Simulator::new(s, config).unwrap();
            let mut ctl = MdgController::new(
                model.clone(),
                ControllerOptions {
                    route_guidance,
                    ..Default::default()
                },
            )
            .unwrap();
            while !sim.done() {
                sim.step(&[], &[], Some(&mut ctl)).unwrap();
                for &i in sim.selected() {
                    let st = sim.states()[i];
                    if let (true, Some((path, s_now, _))) = (st.valid, sim.route_of(i)) {
                        // Inside the route (past its end nothing is guided).
                        if s_now < path.length() - 1.0 {
                            offsets.push(path.project(st.x, st.y, None).lateral.abs());
                        }
                    }
                }
            }
        }
        lateral.push(offsets.iter().map(|&v| f64::from(v)).sum::<f64>() / offsets.len() as f64);
    }
    assert!(
        lateral[0] < 0.1,
        "mean offset from the route with guidance {lateral:?}"
    );
    assert!(lateral[0] < 0.5 * lateral[1], "{lateral:?}");
}
