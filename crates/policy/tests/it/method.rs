//! The method's arithmetic: noise schedule and re-noising, training masks,
//! inference schedules, and the unicycle layer against the simulator's model.

use candle_core::{Device, Tensor};
use mdgsim_env::dynamics::{DynamicsModel, signed_speed};
use mdgsim_env::rng::Rng;
use mdgsim_env::scenario::TrackState;
use mdgsim_policy::model::dynamics::DynamicsLayer;
use mdgsim_policy::model::masks::Mask;
use mdgsim_policy::{ActionSpace, MaskKind, MdgConfig, NoiseSchedule, Schedule, training_masks};

#[test]
fn noise_levels_and_the_renoising_formula() {
    let s = NoiseSchedule::new(5).unwrap();
    assert_eq!(s.alpha(0), 1.0);
    assert!((s.alpha(1) - 0.99).abs() < 1e-6 && (s.alpha(5) - 0.01).abs() < 1e-6);
    for k in 1..5 {
        let step = s.alpha(k) - s.alpha(k + 1);
        assert!((step - 0.245).abs() < 1e-5, "linear spacing");
    }
    let dev = Device::Cpu;
    let x = Tensor::new(&[[[1.0f32, -2.0], [0.5, 0.25]]], &dev).unwrap(); // [1, 2, 2]
    let eps = Tensor::new(&[[[0.3f32, 0.7], [-1.0, 2.0]]], &dev).unwrap();
    let z = s.corrupt(&x, &[0, 5], &eps).unwrap();
    let z: Vec<Vec<Vec<f32>>> = z.to_vec3().unwrap();
    assert_eq!(z[0][0], vec![1.0, -2.0], "level 0 is clean");
    let (a, b) = (0.01f32.sqrt(), 0.99f32.sqrt());
    assert!((z[0][1][0] - (a * 0.5 - b)).abs() < 1e-6);
    assert!((z[0][1][1] - (a * 0.25 + b * 2.0)).abs() < 1e-6);
    let re = s
        .renoise(&x, &[0, 5], &eps)
        .unwrap()
        .to_vec3::<f32>()
        .unwrap();
    assert_eq!(re, z);
    assert!(s.corrupt(&x, &[0, 6], &eps).is_err(), "level above K");
    assert!(s.corrupt(&x, &[0], &eps).is_err(), "wrong number of levels");
}

#[test]
fn training_masks_spread_rates_and_keep_their_structure() {
    let (b, n, t, k) = (64, 12, 40, 5u8);
    let masks = training_masks(b, n, t, k, &mut Rng::new(3, 0));
    assert_eq!(masks.len(), b);
    let (mut temporal, mut agent) = (0, 0);
    for (i, m) in masks.iter().enumerate() {
        // Stratified: sample i's rate lies in its own slice of [0, 1), the
        // last one is pinned to 1 (fully masked).
        if i + 1 == b {
            assert_eq!(m.rate, 1.0);
            assert!(m.mask.all_at(k), "delta = 1 is the fully noised mask");
        } else {
            assert!(m.rate >= i as f32 / b as f32 && m.rate < (i + 1) as f32 / b as f32);
        }
        assert!(m.mask.levels.iter().all(|&l| l <= k));
        match m.kind {
            MaskKind::Temporal => {
                temporal += 1;
                let masked = (m.rate * t as f32).ceil() as usize;
                for a in 0..n {
                    let row: Vec<u8> = (0..t).map(|s| m.mask.get(a, s)).collect();
                    assert!(
                        row.windows(2).all(|w| w[0] <= w[1]),
                        "non-decreasing in time"
                    );
                    assert!(
                        row[t - masked..].iter().all(|&l| l == k),
                        "the last delta T_a at K"
                    );
                    assert!(row[..t - masked].iter().all(|&l| l < k));
                }
            }
            MaskKind::Agent => {
                agent += 1;
                let mut at_k = 0;
                for a in 0..n {
                    let l0 = m.mask.get(a, 0);
                    assert!((0..t).all(|s| m.mask.get(a, s) == l0), "constant in time");
                    at_k += (l0 == k) as usize;
                }
                assert!(at_k >= (m.rate * n as f32).round() as usize);
            }
        }
    }
    assert!(
        temporal > 10 && agent > 10,
        "{temporal} temporal, {agent} agent"
    );
    // Deterministic per seed, different across seeds.
    assert_eq!(masks, training_masks(b, n, t, k, &mut Rng::new(3, 0)));
    // At batch 4 (the shipped preset's), a quarter of every batch is fully
    // masked, and no sample is left clean.
    for seed in 0..50 {
        let batch = training_masks(4, n, t, k, &mut Rng::new(seed, 0));
        let full = batch.iter().filter(|m| m.mask.all_at(k)).count();
        assert!((1..=2).contains(&full), "{full} fully masked of 4");
        assert!(batch.iter().all(|m| !m.mask.all_at(0)));
        assert_eq!(batch[3].rate, 1.0);
    }
    assert_ne!(masks, training_masks(b, n, t, k, &mut Rng::new(4, 0)));
}

fn assert_well_formed(s: &Schedule, k: u8) {
    let m = s.masks();
    assert!(m[0].levels.iter().all(|&l| l == k), "starts fully noised");
    assert!(
        m.last().unwrap().levels.iter().all(|&l| l == 0),
        "ends clean"
    );
    for w in m.windows(2) {
        assert!(
            w[1].levels.iter().zip(&w[0].levels).all(|(a, b)| a <= b),
            "never rises"
        );
    }
}

#[test]
fn schedules_end_clean_and_move_along_their_axis() {
    let (n, t, k) = (6, 40, 5u8);
    let one = Schedule::one_step(n, t, k);
    assert_eq!(one.steps(), 1);
    assert_well_formed(&one, k);
    let time = Schedule::along_time(n, t, k, 5).unwrap();
    assert_eq!(time.steps(), 5);
    assert_well_formed(&time, k);
    for m in &time.masks()[1..time.steps()] {
        for a in 0..n {
            let row: Vec<u8> = (0..t).map(|s| m.get(a, s)).collect();
            assert!(
                row.windows(2).all(|w| w[0] <= w[1]),
                "earlier steps are cleaner"
            );
            assert_eq!(
                row,
                (0..t).map(|s| m.get(0, s)).collect::<Vec<_>>(),
                "same for every agent"
            );
        }
        assert!(m.get(0, 0) < k && m.get(0, t - 1) > 0, "partly denoised");
    }
    assert_eq!(Schedule::along_time(n, t, k, 1).unwrap(), one);
    let order = [3usize, 0, 5, 1, 4, 2];
    let agents = Schedule::along_agents(&order, t, k, 3).unwrap();
    assert_well_formed(&agents, k);
    let m1 = &agents.masks()[1];
    assert!(
        (0..t).all(|s| m1.get(3, s) == 0 && m1.get(0, s) == 0),
        "first group fixed first"
    );
    assert!((0..t).all(|s| m1.get(5, s) == k && m1.get(2, s) == k));
    assert!(Schedule::along_agents(&[0, 0, 1], t, k, 2).is_err());
    // User-given schedules are checked.
    let clean = Mask::filled(n, t, 0);
    let full = Mask::filled(n, t, k);
    assert!(Schedule::custom(vec![full.clone(), clean.clone()], k).is_ok());
    assert!(
        Schedule::custom(vec![clean.clone(), full.clone()], k).is_err(),
        "rises"
    );
    assert!(
        Schedule::custom(vec![full.clone(), Mask::filled(n, t, 1)], k).is_err(),
        "not clean"
    );
    assert!(Schedule::custom(vec![full.clone()], k).is_err(), "one mask");
    assert!(
        Schedule::custom(vec![full, Mask::filled(n, t + 1, 0)], k).is_err(),
        "shapes differ"
    );
}

#[test]
fn the_dynamics_layer_equals_the_simulators_model() {
    for (actions, std) in [
        (ActionSpace::Unicycle, [1.0, 0.5]),
        (ActionSpace::Curvature, [1.0, 0.1]),
    ] {
        let config = MdgConfig {
            actions,
            action_std: std,
            ..MdgConfig::cpu_small()
        };
        layer_equals_model(&config, &actions.dynamics());
    }
}

fn layer_equals_model(config: &MdgConfig, model: &DynamicsModel) {
    let layer = DynamicsLayer::new(config);
    let (n, t_a) = (16, config.action_steps());
    let mut rng = Rng::new(11, 0);
    let mut state = Vec::new();
    let mut starts = Vec::new();
    let mut lengths = Vec::new();
    for k in 0..n {
        let (x, y, h, v) = (
            rng.range(-50.0, 50.0),
            rng.range(-50.0, 50.0),
            rng.range(-3.1, 3.1),
            // Some agents at rest, which the curvature model cannot turn.
            if k % 4 == 0 {
                0.0
            } else {
                rng.range(-2.0, 15.0)
            },
        );
        // Pedestrians, cars and trucks: the curvature bound's classes.
        let length = [0.6, 4.5, 12.0][k % 3];
        state.extend([x, y, h, v]);
        lengths.push(length);
        starts.push(TrackState {
            x,
            y,
            heading: h,
            vx: v * h.cos(),
            vy: v * h.sin(),
            length,
            width: 2.0,
            valid: true,
            ..Default::default()
        });
    }
    // Normalised actions, some beyond the bounds (clipped alike).
    let actions: Vec<f32> = (0..n * t_a * 2).map(|_| rng.range(-3.0, 3.0)).collect();
    let dev = Device::Cpu;
    let st = Tensor::from_vec(state, (n, 4), &dev).unwrap();
    let act = Tensor::from_vec(actions.clone(), (n, t_a, 2), &dev).unwrap();
    let len = Tensor::from_vec(lengths, n, &dev).unwrap();
    let out: Vec<Vec<Vec<f32>>> = layer.rollout(&st, &len, &act).unwrap().to_vec3().unwrap();
    let mut worst = 0.0f32;
    for i in 0..n {
        let mut s = starts[i];
        for k in 0..t_a {
            let a = &actions[(i * t_a + k) * 2..(i * t_a + k) * 2 + 2];
            let phys = [
                a[0] * config.action_std[0] + config.action_mean[0],
                a[1] * config.action_std[1] + config.action_mean[1],
                0.0,
                0.0,
            ];
            for _ in 0..config.chunk {
                s = model.step(&s, &phys);
            }
            let o = &out[i][k];
            let diff = |a: f32, b: f32| (a - b).abs();
            worst = worst
                .max(diff(o[0], s.x))
                .max(diff(o[1], s.y))
                .max(diff(o[2], s.heading))
                .max(diff(o[3], signed_speed(&s)));
        }
    }
    assert!(worst < 1e-5, "{}: largest difference {worst}", model.name());
}

#[test]
fn the_dynamics_layer_passes_gradients_to_actions() {
    for actions in [ActionSpace::Unicycle, ActionSpace::Curvature] {
        let config = MdgConfig {
            actions,
            ..MdgConfig::cpu_small()
        };
        layer_passes_gradients(&config);
    }
}

fn layer_passes_gradients(config: &MdgConfig) {
    let layer = DynamicsLayer::new(config);
    let dev = Device::Cpu;
    let t_a = config.action_steps();
    let act = candle_core::Var::from_tensor(
        &Tensor::zeros((2, t_a, 2), candle_core::DType::F32, &dev).unwrap(),
    )
    .unwrap();
    let st = Tensor::new(&[[0.0f32, 0.0, 0.0, 5.0], [1.0, 2.0, 1.0, 3.0]], &dev).unwrap();
    let lengths = Tensor::new(&[4.5f32, 4.5], &dev).unwrap();
    let loss = layer
        .rollout(&st, &lengths, act.as_tensor())
        .unwrap()
        .sqr()
        .unwrap()
        .sum_all()
        .unwrap();
    let grads = loss.backward().unwrap();
    let g = grads
        .get(act.as_tensor())
        .unwrap()
        .abs()
        .unwrap()
        .sum_all()
        .unwrap();
    assert!(g.to_scalar::<f32>().unwrap() > 0.0);
}

#[test]
fn presets_are_consistent() {
    for c in [MdgConfig::paper(), MdgConfig::cpu_small()] {
        c.validate().unwrap();
        assert_eq!(c.action_steps(), 40);
        assert_eq!((c.levels, c.modes, c.history), (5, 6, 11));
    }
    let bad = MdgConfig {
        chunk: 3,
        ..MdgConfig::paper()
    };
    assert!(bad.validate().is_err());
}
