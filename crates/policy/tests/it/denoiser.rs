//! The denoiser on real scenes: shapes, a gradient for every variable of
//! encoder and denoiser under the state loss, and overfitting one batch.

use crate::common;

use common::{scene, tiny};

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use mdgsim_env::builtin::Family;
use mdgsim_env::rng::Rng;
use mdgsim_policy::data::scene::SceneTensors;
use mdgsim_policy::model::denoiser::{Denoiser, DenoiserContext};
use mdgsim_policy::model::encoder::{SceneBatch, SceneEncoder};
use mdgsim_policy::{MdgConfig, NoiseSchedule, training_masks};

struct Model {
    enc: SceneEncoder,
    den: Denoiser,
}

/// The state loss of one noised batch: mean squared state error over the
/// valid (agent, step) pairs.
fn loss(
    m: &Model,
    c: &MdgConfig,
    scenes: &[SceneTensors],
    levels: &[u8],
    eps: &Tensor,
    dev: &Device,
) -> Tensor {
    let (b, n, ta) = (scenes.len(), c.agents, c.action_steps());
    let batch = SceneBatch::new(scenes, c, dev).unwrap();
    let (tokens, rel) = m.enc.forward(&batch).unwrap();
    let state: Vec<f32> = scenes
        .iter()
        .flat_map(|s| s.agent_state.iter().flatten().copied())
        .collect();
    let state = Tensor::from_vec(state, (b * n, 4), dev).unwrap();
    let lengths: Vec<f32> = scenes
        .iter()
        .flat_map(|s| s.agent_length.iter().copied())
        .collect();
    let lengths = Tensor::from_vec(lengths, b * n, dev).unwrap();
    let ctx = DenoiserContext::new(&tokens, &rel, &batch.attend, &state, &lengths, c).unwrap();
    let x: Vec<f32> = scenes
        .iter()
        .flat_map(|s| s.target_actions.iter().copied())
        .collect();
    let x = Tensor::from_vec(x, (b * n, ta, 2), dev).unwrap();
    let z = NoiseSchedule::new(c.levels)
        .unwrap()
        .corrupt(&x, levels, eps)
        .unwrap();
    let lv = Tensor::from_vec(
        levels.iter().map(|&l| l as u32).collect::<Vec<_>>(),
        (b, n, ta),
        dev,
    )
    .unwrap();
    let x_hat = m
        .den
        .forward(&z.reshape((b, n, ta, 2)).unwrap(), &lv, &ctx)
        .unwrap();
    let dyn_ = m.den.dynamics();
    let s_hat = dyn_
        .rollout(&state, &lengths, &x_hat.reshape((b * n, ta, 2)).unwrap())
        .unwrap();
    let s = dyn_.rollout(&state, &lengths, &x).unwrap();
    let valid: Vec<f32> = scenes
        .iter()
        .flat_map(|s| s.target_valid.iter().map(|&v| v as u8 as f32))
        .collect();
    let count = valid.iter().sum::<f32>().max(1.0);
    let valid = Tensor::from_vec(valid, (b * n, ta, 1), dev).unwrap();
    let err = (s_hat - s)
        .unwrap()
        .sqr()
        .unwrap()
        .broadcast_mul(&valid)
        .unwrap();
    (err.sum_all().unwrap() / count as f64).unwrap()
}

fn setup(c: &MdgConfig) -> (VarMap, Model, Vec<SceneTensors>, Vec<u8>, Tensor, Device) {
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let m = Model {
        enc: SceneEncoder::new(c, vb.pp("encoder")).unwrap(),
        den: Denoiser::new(c, vb.pp("denoiser")).unwrap(),
    };
    let scenes = vec![
        scene(c, Family::Highway, 1),
        scene(c, Family::Intersection, 2),
    ];
    let (n, ta) = (c.agents, c.action_steps());
    let masks = training_masks(1, scenes.len() * n, ta, c.levels as u8, &mut Rng::new(5, 0));
    let levels = masks[0].mask.levels.clone();
    // Seeded noise and weights: the test is the same on every run.
    let mut rng = Rng::new(9, 0);
    let noise: Vec<f32> = (0..scenes.len() * n * ta * 2)
        .map(|_| rng.range(-1.7, 1.7))
        .collect();
    let eps = Tensor::from_vec(noise, (scenes.len() * n, ta, 2), &dev).unwrap();
    mdgsim_policy::train::trainer::seed_variables(&vm, 4).unwrap();
    (vm, m, scenes, levels, eps, dev)
}

#[test]
fn every_variable_of_encoder_and_denoiser_gets_a_gradient() {
    let c = tiny();
    let (vm, m, scenes, levels, eps, dev) = setup(&c);
    let l = loss(&m, &c, &scenes, &levels, &eps, &dev);
    assert!(l.to_scalar::<f32>().unwrap().is_finite());
    let grads = l.backward().unwrap();
    common::assert_every_variable_has_a_gradient(&vm, &grads, 51);
}

#[test]
fn one_fixed_batch_is_overfitted() {
    let c = tiny();
    let (vm, m, scenes, levels, eps, dev) = setup(&c);
    let mut opt = AdamW::new(
        vm.all_vars(),
        ParamsAdamW {
            lr: 3e-3,
            weight_decay: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let first = loss(&m, &c, &scenes, &levels, &eps, &dev)
        .to_scalar::<f32>()
        .unwrap();
    let mut last = first;
    for _ in 0..300 {
        let l = loss(&m, &c, &scenes, &levels, &eps, &dev);
        last = l.to_scalar::<f32>().unwrap();
        opt.backward_step(&l).unwrap();
    }
    eprintln!("overfitting: loss {first} -> {last}");
    assert!(last < 0.1 * first, "loss {first} -> {last}");
}
