//! Scene tensors from simulator states: local frames, ordering, map pieces,
//! and training targets that the dynamics layer turns back into the log.

use std::sync::Arc;

use candle_core::{Device, Tensor};
use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::sim::{SimConfig, Simulator};
use mdgsim_policy::data::scene::{AGENT_FEATURES, POLYLINE_FEATURES, SceneBuilder, relative_poses};
use mdgsim_policy::model::dynamics::DynamicsLayer;
use mdgsim_policy::{ActionSpace, MdgConfig};

#[test]
fn agents_and_pieces_are_in_their_own_frames() {
    let config = MdgConfig::cpu_small();
    for fam in Family::ALL {
        let s = Arc::new(generate(fam, 2));
        let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
        let scene = SceneBuilder::new(&s, &config).build(&sim.view(&[]));
        let (n, h, nw) = (config.agents, config.history, config.waypoints);
        assert_eq!(scene.agents[0], s.sdc_track_index, "SDC first");
        let sdc = sim.states()[s.sdc_track_index.unwrap()];
        let dist = |i: usize| {
            let st = sim.states()[i];
            (st.x - sdc.x).hypot(st.y - sdc.y)
        };
        let rows: Vec<usize> = scene.agents.iter().flatten().copied().collect();
        assert!(
            rows.windows(2).skip(1).all(|w| dist(w[0]) <= dist(w[1])),
            "nearest first"
        );
        assert_eq!(
            rows.len(),
            n.min(sim.states().iter().filter(|st| st.valid).count())
        );
        for (row, a) in scene.agents.iter().enumerate() {
            let now = &scene.history[(row * h + h - 1) * AGENT_FEATURES..][..AGENT_FEATURES];
            if a.is_some() {
                assert!(scene.history_valid[row * h + h - 1]);
                assert!(
                    now[0].abs() < 1e-4 && now[1].abs() < 1e-4 && now[2].abs() < 1e-6,
                    "{now:?}"
                );
            } else {
                assert!(now.iter().all(|&v| v == 0.0) && !scene.history_valid[row * h + h - 1]);
            }
        }
        assert!(scene.polyline_valid.iter().filter(|v| **v).count() > config.polylines / 2);
        for (row, valid) in scene.polyline_valid.iter().enumerate() {
            if *valid {
                let f = &scene.polylines[row * nw * POLYLINE_FEATURES..][..POLYLINE_FEATURES];
                assert!(
                    f[0].abs() < 1e-6 && f[1].abs() < 1e-6 && f[2].abs() < 1e-5,
                    "first point is the origin"
                );
            }
        }
        if fam == Family::Intersection {
            assert!(
                scene.polyline_signal.iter().any(|&c| c > 0),
                "signal states reach the lanes"
            );
        }
    }
}

#[test]
fn target_actions_roll_out_to_the_logged_future() {
    for (actions, std) in [
        (ActionSpace::Unicycle, [1.0, 0.5]),
        (ActionSpace::Curvature, [1.0, 0.2]),
    ] {
        for family in [Family::Highway, Family::Arterial, Family::Roundabout] {
            let config = MdgConfig {
                actions,
                action_std: std,
                ..MdgConfig::cpu_small()
            };
            targets_roll_out_to_the_log(&config, family);
        }
    }
}

/// The chunk-averaged expert actions of `config`'s action space, rolled
/// out by its layer, follow the logged vehicles of a `family` scene.
fn targets_roll_out_to_the_log(config: &MdgConfig, family: Family) {
    let config = config.clone();
    let s = Arc::new(generate(family, 3));
    let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
    let scene = SceneBuilder::new(&s, &config).build(&sim.view(&[]));
    let (n, t_a) = (config.agents, config.action_steps());
    let dev = Device::Cpu;
    let state: Vec<f32> = scene.agent_state.iter().flatten().copied().collect();
    let st = Tensor::from_vec(state, (n, 4), &dev).unwrap();
    let act = Tensor::from_vec(scene.target_actions.clone(), (n, t_a, 2), &dev).unwrap();
    let lengths = Tensor::from_vec(scene.agent_length.clone(), n, &dev).unwrap();
    let out: Vec<Vec<Vec<f32>>> = DynamicsLayer::new(&config)
        .rollout(&st, &lengths, &act)
        .unwrap()
        .to_vec3()
        .unwrap();
    let (mut checked, mut total) = (0, 0.0f32);
    for (row, a) in scene.agents.iter().enumerate() {
        let Some(i) = *a else { continue };
        if s.tracks[i].object_type != mdgsim_env::scenario::ObjectType::Vehicle {
            continue;
        }
        let k = 4; // after 1 s
        if !(0..=k).all(|q| scene.target_valid[row * t_a + q]) {
            continue;
        }
        let log = s.tracks[i].states[sim.t() + (k + 1) * config.chunk];
        let p = &out[row][k];
        let err = (p[0] - log.x).hypot(p[1] - log.y);
        assert!(
            err < 0.5,
            "{family:?} {:?}: agent {i} {err} m from its log after 1 s",
            config.actions
        );
        total += err;
        checked += 1;
    }
    assert!(checked > 3);
    // Chunk-averaged actions are not exact, but close: centimetres on average.
    assert!(
        total / (checked as f32) < 0.15,
        "mean error {}",
        total / checked as f32
    );
}

#[test]
fn relative_poses_are_in_the_tokens_frame() {
    let r = relative_poses(
        &[[1.0, 1.0, std::f32::consts::FRAC_PI_2]],
        &[[1.0, 3.0, 0.0], [1.0, 1.0, std::f32::consts::FRAC_PI_2]],
    );
    assert!(
        (r[0][0] - 2.0).abs() < 1e-6 && r[0][1].abs() < 1e-6,
        "ahead of a token facing +y"
    );
    assert!((r[0][2] + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    assert_eq!(r[1], [0.0, 0.0, 0.0]);
}

#[test]
fn built_in_batches_are_a_function_of_their_seeds() {
    use mdgsim_policy::data::sources::BuiltinScenes;
    let config = MdgConfig::cpu_small();
    let data = BuiltinScenes::default();
    let a = data.batch(3, 2, &config).unwrap();
    assert_eq!(a, data.batch(3, 2, &config).unwrap());
    assert_eq!(a[0], data.scene(3, &config).unwrap());
    assert_ne!(a[0], a[1]);
    assert!(
        a.iter()
            .all(|s| s.agents[0].is_some() && s.target_valid.iter().any(|&v| v))
    );
}

/// Distance from each agent row to its nearest chosen map point (m),
/// from the pieces' local points and poses.
fn nearest_piece_m(scene: &mdgsim_policy::data::scene::SceneTensors, nw: usize) -> Vec<f32> {
    let mut pts = Vec::new();
    for (m, pose) in scene.polyline_pose.iter().enumerate() {
        if !scene.polyline_valid[m] {
            continue;
        }
        let (sin, cos) = pose[2].sin_cos();
        for k in 0..nw {
            let f = &scene.polylines[(m * nw + k) * POLYLINE_FEATURES..];
            pts.push((
                pose[0] + f[0] * cos - f[1] * sin,
                pose[1] + f[0] * sin + f[1] * cos,
            ));
        }
    }
    scene
        .agents
        .iter()
        .zip(&scene.agent_pose)
        .filter(|(a, _)| a.is_some())
        .map(|(_, p)| {
            pts.iter()
                .map(|q| (q.0 - p[0]).hypot(q.1 - p[1]))
                .fold(f32::INFINITY, f32::min)
        })
        .collect()
}

#[test]
fn every_agent_row_sees_map_within_10_m_when_pieces_cover_all_agents() {
    use mdgsim_policy::MapAround;
    let mut worst_sdc_only = 0.0f32;
    for fam in Family::ALL {
        for seed in 0..4 {
            let s = Arc::new(generate(fam, 40 + seed));
            let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
            let config = MdgConfig::cpu_small();
            assert_eq!(config.map_around, MapAround::Agents);
            let scene = SceneBuilder::new(&s, &config).build(&sim.view(&[]));
            let d = nearest_piece_m(&scene, config.waypoints);
            assert!(d.iter().all(|&x| x <= 10.0), "{fam:?} {seed}: {d:?}");
            let old = MdgConfig {
                map_around: MapAround::Sdc,
                ..config.clone()
            };
            let scene = SceneBuilder::new(&s, &old).build(&sim.view(&[]));
            worst_sdc_only = nearest_piece_m(&scene, old.waypoints)
                .into_iter()
                .fold(worst_sdc_only, f32::max);
        }
    }
    // The old choice (around the SDC only) leaves some agents far from any piece.
    assert!(worst_sdc_only > 10.0, "{worst_sdc_only}");
}

#[test]
fn checkpoints_without_the_setting_keep_the_old_choice() {
    let mut json = serde_json::to_value(MdgConfig::cpu_small()).unwrap();
    json.as_object_mut().unwrap().remove("map_around");
    let c: MdgConfig = serde_json::from_value(json).unwrap();
    assert_eq!(c.map_around, mdgsim_policy::MapAround::Sdc);
}
