//! The RL layer: observations in bounds and in the agent's frame, action
//! scaling and clipping, rewards and terminations, rejected steps leaving
//! state unchanged, batches equal to scenes stepped alone; and rendering.

use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::render::{Colour, RenderConfig, View, render};
use mdgsim_env::rl::vector::VecOutputs;
use mdgsim_env::rl::{Candidate, EnvConfig, MapChunks, MultiAgentEnv, VecEnv};
use mdgsim_env::sim::{BackgroundMode, Controller, MapIndex, Selector, SimConfig};
use mdgsim_env::{Error, Scenario};

fn config(background: BackgroundMode) -> EnvConfig {
    EnvConfig {
        sim: SimConfig {
            controlled: vec![Selector::Sdc, Selector::TracksToPredict],
            controller: Controller::External,
            background,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn env(s: &Arc<Scenario>, c: EnvConfig) -> MultiAgentEnv {
    let map = Arc::new(MapIndex::new(s));
    let chunks = Arc::new(MapChunks::new(&s.map, &c.obs));
    MultiAgentEnv::new(s.clone(), map, chunks, c).unwrap()
}

/// Output buffers of a batch.
struct Buffers {
    obs: Vec<f32>,
    rew: Vec<f32>,
    te: Vec<bool>,
    tr: Vec<bool>,
    mask: Vec<bool>,
    done: Vec<bool>,
}

impl Buffers {
    fn new(v: &VecEnv) -> Self {
        let rows = v.num_envs() * v.slots();
        Self {
            obs: vec![0.0; rows * v.layout().dim],
            rew: vec![0.0; rows],
            te: vec![false; rows],
            tr: vec![false; rows],
            mask: vec![false; rows],
            done: vec![false; v.num_envs()],
        }
    }

    fn outputs(&mut self) -> VecOutputs<'_> {
        VecOutputs {
            obs: &mut self.obs,
            rewards: &mut self.rew,
            terminated: &mut self.te,
            truncated: &mut self.tr,
            mask: &mut self.mask,
            episode_done: &mut self.done,
        }
    }
}

fn observe(e: &mut MultiAgentEnv) -> Vec<f32> {
    let mut o = vec![0.0; e.agents().len() * e.layout().dim];
    e.observe(&mut o);
    o
}

#[test]
fn observations_stay_in_bounds_and_are_ego_centric() {
    for fam in Family::ALL {
        let s = Arc::new(generate(fam, 5));
        let mut e = env(&s, config(BackgroundMode::Idm));
        let (lo, hi) = (e.bounds().0.to_vec(), e.bounds().1.to_vec());
        let d = e.layout().dim;
        let n = e.agents().len();
        let mut steps = 0;
        while !e.episode_over() {
            let o = observe(&mut e);
            for (k, v) in o.iter().enumerate() {
                let f = k % d;
                assert!(
                    v.is_finite() && *v >= lo[f] && *v <= hi[f],
                    "feature {f} = {v}"
                );
            }
            // The nearest observed agent is where the states say, in the agent's frame.
            let me = e.sim().states()[e.agents()[0]];
            let a = e.layout().agents;
            if o[a] == 1.0 {
                let (x, y) = (o[a + 1], o[a + 2]);
                let r = x.hypot(y);
                let found = e
                    .sim()
                    .states()
                    .iter()
                    .any(|st| st.valid && ((st.x - me.x).hypot(st.y - me.y) - r).abs() < 1e-3);
                assert!(found, "observed agent at range {r} matches no state");
            }
            e.step(&vec![0.2; n * 2]).unwrap();
            steps += 1;
        }
        assert!(steps > 0);
    }
}

#[test]
fn search_radii_below_the_first_search_box_observe_within_them() {
    // Radii smaller than where the nearest-agent and map-piece searches
    // start (20 and 12 m) once panicked on the search's clamp.
    let s = Arc::new(generate(Family::Intersection, 2));
    let mut c = config(BackgroundMode::Idm);
    c.obs.agent_radius_m = 5.0;
    c.obs.map_radius_m = 3.0;
    let mut e = env(&s, c);
    let a = e.layout().agents;
    let n = e.agents().len();
    for _ in 0..20 {
        let o = observe(&mut e);
        let me = e.sim().states()[e.agents()[0]];
        if o[a] == 1.0 {
            assert!(
                o[a + 1].hypot(o[a + 2]) <= 5.0 + 1e-3,
                "observed beyond the radius"
            );
        }
        let others = e.sim().states().iter().enumerate().filter(|(j, st)| {
            *j != e.agents()[0] && st.valid && (st.x - me.x).hypot(st.y - me.y) <= 5.0
        });
        assert_eq!(
            o[a] == 1.0,
            others.count() > 0,
            "the nearest agent within 5 m"
        );
        e.step(&vec![0.0; n * 2]).unwrap();
    }
}

#[test]
fn rejected_steps_change_nothing_and_finished_agents_are_ignored() {
    let s = Arc::new(generate(Family::Intersection, 2));
    let mut e = env(&s, config(BackgroundMode::Log));
    let n = e.agents().len();
    let before = observe(&mut e);
    let mut bad = vec![0.0; n * 2];
    bad[1] = f32::NAN;
    match e.step(&bad) {
        Err(Error::InvalidAction { agent, .. }) => assert_eq!(agent, s.tracks[e.agents()[0]].id),
        other => panic!("expected InvalidAction, got {other:?}"),
    }
    assert!(matches!(
        e.step(&[0.0; 3]),
        Err(Error::InvalidAction { .. })
    ));
    assert_eq!(
        observe(&mut e),
        before,
        "state unchanged after a rejected step"
    );
    assert_eq!(e.sim().t(), s.current_time_index);
    // Out-of-range finite actions are clipped: the same as the bounds.
    let mut e2 = env(&s, config(BackgroundMode::Log));
    e.step(&vec![5.0; n * 2]).unwrap();
    e2.step(&vec![1.0; n * 2]).unwrap();
    assert_eq!(observe(&mut e), observe(&mut e2));
}

#[test]
fn collisions_terminate_and_cost_reward() {
    // Drive the SDC at full acceleration with a hard turn until something ends it.
    let s = Arc::new(generate(Family::Intersection, 1));
    let mut c = config(BackgroundMode::Log);
    c.sim.controlled = vec![Selector::Sdc];
    let mut e = env(&s, c);
    let mut total = 0.0;
    while !e.episode_over() {
        e.step(&[1.0, 1.0]).unwrap();
        total += e.rewards()[0];
        if e.terminated()[0] {
            let info = e.info(0);
            assert!(
                info[0] == 1.0 || info[1] == 1.0 || info[3] == 1.0,
                "{info:?}"
            );
        }
    }
    assert!(!e.running()[0]);
    assert!(total.is_finite());
    assert!(matches!(e.step(&[0.0, 0.0]), Err(Error::State(_))));
}

#[test]
fn a_batch_equals_its_scenes_stepped_alone_on_any_thread_count() {
    let scen: Vec<Arc<Scenario>> = (0..3u64)
        .map(|k| Arc::new(generate(Family::ALL[k as usize], 10 + k)))
        .collect();
    let c = config(BackgroundMode::Idm);
    let (num_envs, slots) = (4, 8);
    let run = |threads: usize| {
        let mut v = VecEnv::new(scen.clone(), c.clone(), num_envs, slots, 7, threads).unwrap();
        let rows = num_envs * slots;
        let mut b = Buffers::new(&v);
        v.reset(7, &mut b.obs, &mut b.mask).unwrap();
        let picks = v.scenario_indices().to_vec();
        let mut trace = vec![b.obs.clone()];
        for k in 0..30 {
            let a: Vec<f32> = (0..rows * 2)
                .map(|i| ((i + k) % 7) as f32 / 7.0 - 0.4)
                .collect();
            v.step(&a, b.outputs()).unwrap();
            trace.push(b.obs.clone());
            trace.push(b.rew.clone());
        }
        (picks, trace)
    };
    let (picks, one) = run(1);
    let (_, two) = run(2);
    assert_eq!(one, two, "1 and 2 threads agree bit for bit");
    // Env 0 alone, with the same actions.
    let mut e = env(&scen[picks[0]], {
        let mut c = c.clone();
        c.sim.max_controlled = Some(slots);
        c
    });
    let n = e.agents().len();
    let d = e.layout().dim;
    assert_eq!(&observe(&mut e)[..], &one[0][..n * d]);
    for k in 0..30 {
        if e.episode_over() {
            break;
        }
        let a: Vec<f32> = (0..slots * 2)
            .map(|i| ((i + k) % 7) as f32 / 7.0 - 0.4)
            .take(n * 2)
            .collect();
        e.step(&a).unwrap();
        assert_eq!(&observe(&mut e)[..], &one[1 + 2 * k][..n * d], "step {k}");
        assert_eq!(e.rewards(), &one[2 + 2 * k][..n], "step {k}");
    }
}

#[test]
fn rendered_agents_carry_their_controller_colour() {
    let s = Arc::new(generate(Family::Highway, 4));
    let mut c = config(BackgroundMode::Idm);
    c.sim.controlled = vec![Selector::Sdc];
    let e = env(&s, c);
    let cfg = RenderConfig {
        width: 200,
        height: 160,
        view: View::Sdc { radius_m: 40.0 },
    };
    let canvas = render(e.sim(), &cfg).unwrap();
    assert_eq!(canvas.to_rgb().len(), 200 * 160 * 3);
    // The SDC sits at the centre of the frame.
    assert_eq!(canvas.get(100, 80), Colour::External);
    let sdc = e.sim().states()[s.sdc_track_index.unwrap()];
    let controllers = e.sim().controllers();
    let mut checked = 0;
    for (i, st) in e.sim().states().iter().enumerate() {
        if !st.valid || Some(i) == s.sdc_track_index {
            continue;
        }
        let p = canvas.to_pixel(st.x, st.y);
        let (col, row) = (p[0].floor(), p[1].floor());
        let alone = e.sim().states().iter().enumerate().all(|(j, o)| {
            j == i || !o.valid || (o.x - st.x).hypot(o.y - st.y) > o.length.max(st.length)
        });
        if alone && col >= 0.0 && row >= 0.0 && col < 200.0 && row < 160.0 {
            assert_eq!(
                canvas.get(col as usize, row as usize),
                Colour::of(controllers[i])
            );
            checked += 1;
        }
    }
    assert!(
        checked > 0,
        "no isolated agent in view (SDC at {}, {})",
        sdc.x,
        sdc.y
    );
    assert!(render(e.sim(), &RenderConfig { width: 0, ..cfg }).is_err());
}

#[test]
fn reused_envs_start_episodes_exactly_like_new_ones() {
    let scen: Vec<Arc<Scenario>> = (0..2u64)
        .map(|k| Arc::new(generate(Family::ALL[k as usize], 20 + k)))
        .collect();
    let mut c = config(BackgroundMode::Idm);
    c.sim.horizon = Some(3);
    let (num_envs, slots) = (3, 6);
    let mut v = VecEnv::new(scen.clone(), c.clone(), num_envs, slots, 1, 2).unwrap();
    let rows = num_envs * slots;
    let d = v.layout().dim;
    let mut b = Buffers::new(&v);
    v.reset(1, &mut b.obs, &mut b.mask).unwrap();
    let mut fresh_obs = Vec::new();
    for s in &scen {
        let mut c = c.clone();
        c.sim.max_controlled = Some(slots);
        let mut e = env(s, c);
        fresh_obs.push(observe(&mut e));
    }
    let mut restarts = 0;
    for _ in 0..20 {
        let a = vec![0.3; rows * 2];
        v.step(&a, b.outputs()).unwrap();
        for e in 0..num_envs {
            if b.done[e] {
                let first = &fresh_obs[v.scenario_indices()[e]];
                assert_eq!(
                    &b.obs[e * slots * d..e * slots * d + first.len()],
                    &first[..]
                );
                restarts += 1;
            }
        }
    }
    assert!(restarts >= num_envs * 4, "{restarts} restarts");
}

#[test]
fn every_running_agent_is_truncated_at_the_horizon_even_when_it_terminates_there() {
    let s = Arc::new(generate(Family::Highway, 3));
    let mut c = config(BackgroundMode::Log);
    c.sim.horizon = Some(2);
    // Everyone is within the goal radius from the start: terminated at once.
    c.sim.goal_radius_m = 5_000.0;
    let mut e = env(&s, c);
    let n = e.agents().len();
    e.step(&vec![0.0; n * 2]).unwrap();
    assert!(e.terminated().iter().all(|t| *t));
    assert!(!e.truncated().iter().any(|t| *t), "not the last step yet");
    let mut c = config(BackgroundMode::Log);
    c.sim.horizon = Some(1);
    c.sim.goal_radius_m = 5_000.0;
    let mut e = env(&s, c);
    e.step(&vec![0.0; n * 2]).unwrap();
    assert!(e.terminated().iter().all(|t| *t) && e.truncated().iter().all(|t| *t));
}

#[test]
fn a_clone_and_a_replay_continue_bitwise() {
    let s = Arc::new(generate(Family::Intersection, 12));
    let mut e = env(&s, config(BackgroundMode::Idm));
    let n = e.agents().len();
    let act = |k: usize| -> Vec<f32> {
        (0..n * 2)
            .map(|i| ((i * 3 + k) % 11) as f32 / 11.0 - 0.5)
            .collect()
    };
    for k in 0..20 {
        e.step(&act(k)).unwrap();
    }
    let mut twin = e.clone();
    let mut replayed = env(&s, config(BackgroundMode::Idm));
    replayed.replay(e.episode_actions()).unwrap();
    assert_eq!(observe(&mut replayed), observe(&mut e));
    for k in 20..40 {
        if e.episode_over() {
            break;
        }
        for x in [&mut e, &mut twin, &mut replayed] {
            x.step(&act(k)).unwrap();
        }
        let o = observe(&mut e);
        assert_eq!(observe(&mut twin), o, "clone, step {k}");
        assert_eq!(observe(&mut replayed), o, "replay, step {k}");
        assert_eq!(twin.rewards(), e.rewards());
    }
    assert!(
        replayed.replay(&[0.0; 3]).is_err(),
        "a log of part of a step"
    );
}

#[test]
fn batch_snapshots_restore_and_clones_continue_bitwise() {
    let scen: Vec<Arc<Scenario>> = (0..3u64)
        .map(|k| Arc::new(generate(Family::ALL[k as usize], 30 + k)))
        .collect();
    let mut c = config(BackgroundMode::Idm);
    c.sim.horizon = Some(12);
    let (num_envs, slots) = (3, 5);
    let mut v = VecEnv::new(scen.clone(), c.clone(), num_envs, slots, 4, 2).unwrap();
    let rows = num_envs * slots;
    let mut b = Buffers::new(&v);
    v.reset(4, &mut b.obs, &mut b.mask).unwrap();
    let act = |k: usize| -> Vec<f32> {
        (0..rows * 2)
            .map(|i| ((i + k) % 5) as f32 / 5.0 - 0.4)
            .collect()
    };
    for k in 0..17 {
        v.step(&act(k), b.outputs()).unwrap();
    }
    let mut clone = v.try_clone().unwrap();
    let mut restored = VecEnv::new(scen.clone(), c.clone(), num_envs, slots, 0, 1).unwrap();
    restored.restore(v.seed(), &v.snapshot()).unwrap();
    let (mut bc, mut br) = (Buffers::new(&v), Buffers::new(&v));
    for k in 17..40 {
        v.step(&act(k), b.outputs()).unwrap();
        clone.step(&act(k), bc.outputs()).unwrap();
        restored.step(&act(k), br.outputs()).unwrap();
        assert_eq!(
            (&b.obs, &b.rew, &b.done),
            (&bc.obs, &bc.rew, &bc.done),
            "clone, step {k}"
        );
        assert_eq!(
            (&b.obs, &b.rew, &b.done),
            (&br.obs, &br.rew, &br.done),
            "restored, step {k}"
        );
    }
    assert_eq!(v.scenario_indices(), restored.scenario_indices());
    let mut bad = v.snapshot();
    bad[0].scenario = 99;
    assert!(restored.restore(1, &bad).is_err());
}

#[test]
fn sizes_over_the_limits_are_refused_before_allocation() {
    use mdgsim_env::rl::limits;
    let s = Arc::new(generate(Family::Highway, 3));
    for edit in [
        (|c: &mut EnvConfig| c.obs.max_agents = limits::OBS_AGENTS + 1) as fn(&mut EnvConfig),
        |c| c.obs.map_chunks = usize::MAX,
        |c| c.obs.chunk_points = 1,
        |c| c.obs.route_lookahead_m = vec![1.0; 100],
        |c| c.obs.map_radius_m = f32::INFINITY,
        |c| c.sim.horizon = Some(1_000_000_000),
        |c| c.reward.progress = 1e30,
        |c| c.sim.max_controlled = Some(0),
    ] {
        let mut c = config(BackgroundMode::Log);
        edit(&mut c);
        let map = Arc::new(MapIndex::new(&s));
        let chunks = Arc::new(MapChunks::new(&s.map, &EnvConfig::default().obs));
        let err = MultiAgentEnv::new(s.clone(), map, chunks, c)
            .err()
            .expect("refused");
        assert!(matches!(err, Error::Config(_)), "{err}");
    }
    let c = config(BackgroundMode::Log);
    for (envs, slots, threads) in [
        (1 << 20, 64, 1),
        (4, 1 << 20, 1),
        (4, 4, 100_000),
        (4, 4, 0),
    ] {
        let err = VecEnv::new(vec![s.clone()], c.clone(), envs, slots, 0, threads)
            .err()
            .expect("refused");
        assert!(matches!(err, Error::Config(_)), "{err}");
    }
}

/// The `count` nearest pieces within `radius` of `(x, y)`, by sorting every piece.
fn nearest_pieces(chunks: &MapChunks, x: f32, y: f32, count: usize, radius: f32) -> Vec<u32> {
    let mut all: Vec<(f32, u32)> = (0..chunks.len())
        .map(|c| (chunks.distance2(c, x, y), c as u32))
        .filter(|&(d2, _)| d2 <= radius * radius)
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    all.into_iter().take(count).map(|(_, c)| c).collect()
}

#[test]
fn a_cells_candidates_hold_the_nearest_pieces_of_every_point_in_it() {
    let obs = mdgsim_env::rl::ObsConfig::default();
    let (m, r) = (obs.map_chunks, obs.map_radius_m);
    let mut rng = mdgsim_env::rng::Rng::new(3, 0);
    for fam in Family::ALL {
        let s = generate(fam, 2);
        let chunks = MapChunks::new(&s.map, &obs);
        let pts: Vec<[f32; 2]> = s
            .map
            .lanes
            .iter()
            .flat_map(|l| l.polyline.iter().map(|q| [q.x, q.y]))
            .collect();
        for _ in 0..400 {
            // Near the lanes, and up to past the grid's edge.
            let q = pts[(rng.unit() * pts.len() as f32) as usize % pts.len()];
            let spread = if rng.unit() < 0.8 { 15.0 } else { 3.0 * r };
            let (x, y) = (
                q[0] + rng.range(-spread, spread),
                q[1] + rng.range(-spread, spread),
            );
            let want = nearest_pieces(&chunks, x, y, m, r);
            let Some(list) = chunks.candidates(x, y, m, r) else {
                continue;
            };
            // What the observation does: nearest bound first, stop once
            // the bound passes the K-th distance.
            let mut top: Vec<(f32, u32)> = Vec::new();
            for &Candidate {
                bound,
                piece: c,
                centre,
            } in list
            {
                assert_eq!(centre, chunks.bound(c as usize));
                if top.len() == m && bound > top[m - 1].0.sqrt() {
                    break;
                }
                let d2 = chunks.distance2(c as usize, x, y);
                if d2 <= r * r {
                    top.push((d2, c));
                    top.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    top.truncate(m);
                }
            }
            let got: Vec<u32> = top.into_iter().map(|(_, c)| c).collect();
            assert_eq!(got, want, "{fam:?} at ({x}, {y})");
        }
        // Other settings, a point off the grid or not a number: no list.
        let [x, y] = pts[0];
        assert!(chunks.candidates(x, y, m + 1, r).is_none());
        assert!(chunks.candidates(x, y, m, r + 1.0).is_none());
        assert!(chunks.candidates(x + 1e5, y, m, r).is_none());
        assert!(chunks.candidates(f32::NAN, y, m, r).is_none());
    }
}
