//! The whole model: the total loss reaches every variable, and sampling is
//! seeded, shaped and follows any schedule.

use crate::common;

use common::{scene, tiny};

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use mdgsim_env::builtin::Family;
use mdgsim_env::rng::Rng;
use mdgsim_policy::{Mdg, Schedule, training_masks};

fn model() -> (VarMap, Mdg, mdgsim_policy::model::mdg::Prepared) {
    let c = tiny();
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let m = Mdg::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let scenes = [
        scene(&c, Family::Intersection, 3),
        scene(&c, Family::TJunction, 1),
    ];
    let p = m.prepare(&scenes, &dev).unwrap();
    (vm, m, p)
}

#[test]
fn the_total_loss_reaches_every_variable() {
    let (vm, m, p) = model();
    let c = &m.config;
    let rows = 2 * c.agents;
    let levels = training_masks(
        1,
        rows,
        c.action_steps(),
        c.levels as u8,
        &mut Rng::new(1, 0),
    )[0]
    .mask
    .levels
    .clone();
    let eps = Tensor::randn(0f32, 1.0, (rows, c.action_steps(), 2), &Device::Cpu).unwrap();
    let l = m.loss(&p, &levels, &eps).unwrap();
    assert!(l.denoise.is_finite() && l.predict.is_finite() && l.denoise > 0.0);
    let grads = l.total.backward().unwrap();
    common::assert_every_variable_has_a_gradient(&vm, &grads, 1);
}

#[test]
fn samples_are_seeded_and_follow_the_schedule() {
    let (_vm, m, p) = model();
    let c = &m.config;
    let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
    let schedules = [
        Schedule::one_step(n, ta, k),
        Schedule::along_time(n, ta, k, 5).unwrap(),
        Schedule::along_agents(&[2, 0, 1, 3], ta, k, 2).unwrap(),
    ];
    for s in &schedules {
        let a = m.sample(&p, s, 7).unwrap();
        assert_eq!(a.dims(), [2, n, ta, 2]);
        let b = m.sample(&p, s, 7).unwrap();
        let c2 = m.sample(&p, s, 8).unwrap();
        let d = |x: &Tensor, y: &Tensor| common::max_abs_diff(x, y);
        assert_eq!(d(&a, &b), 0.0, "same seed, same samples");
        assert!(d(&a, &c2) > 0.0, "another seed, other samples");
        assert!(
            a.flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
                .iter()
                .all(|v| v.is_finite())
        );
    }
    assert!(m.sample(&p, &Schedule::one_step(n + 1, ta, k), 0).is_err());
}

#[test]
fn dropout_changes_training_outputs_and_not_eval_outputs() {
    let c = mdgsim_policy::MdgConfig {
        dropout: 0.5,
        ..tiny()
    };
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let m = Mdg::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    // The same variables without dropout.
    let plain = Mdg::new(
        &mdgsim_policy::MdgConfig {
            dropout: 0.0,
            ..c.clone()
        },
        VarBuilder::from_varmap(&vm, DType::F32, &dev),
    )
    .unwrap();
    let scenes = [scene(&c, Family::Intersection, 3)];
    let p = m.prepare(&scenes, &dev).unwrap();
    let rows = c.agents;
    let levels = vec![c.levels as u8; rows * c.action_steps()];
    let eps = Tensor::ones((rows, c.action_steps(), 2), DType::F32, &dev).unwrap();
    let loss = |model: &Mdg, seeded: Option<(u64, u64)>| {
        model.set_training(seeded);
        let l = model.loss(&p, &levels, &eps).unwrap().denoise;
        model.set_training(None);
        l
    };
    let eval = loss(&m, None);
    assert_eq!(eval, loss(&plain, None), "no dropout outside training");
    let a = loss(&m, Some((1, 0)));
    assert_ne!(a, eval, "dropout changes the training loss");
    assert_eq!(
        a,
        loss(&m, Some((1, 0))),
        "seeded masks: the same step drops the same units"
    );
    assert_ne!(a, loss(&m, Some((1, 1))), "another step, other masks");
    assert_eq!(loss(&plain, Some((1, 0))), eval, "dropout 0 drops nothing");
    // Sampling never drops.
    let s = Schedule::one_step(c.agents, c.action_steps(), c.levels as u8);
    let x = m.sample(&p, &s, 3).unwrap();
    let y = plain.sample(&p, &s, 3).unwrap();
    assert_eq!(common::max_abs_diff(&x, &y), 0.0);
}

/// The values of `t` as bits (for bitwise comparisons).
fn bits(t: &Tensor) -> Vec<u32> {
    t.flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()
        .into_iter()
        .map(f32::to_bits)
        .collect()
}

#[test]
fn scenes_encoded_and_denoised_on_their_own_equal_the_batch_bit_for_bit() {
    // The shipped preset's sizes, where the products are large enough for
    // the matrix kernels to block them.
    let c = mdgsim_policy::MdgConfig::cpu_small();
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let m = Mdg::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let scenes = [
        scene(&c, Family::Intersection, 3),
        scene(&c, Family::Highway, 1),
        scene(&c, Family::TJunction, 2),
        scene(&c, Family::Roundabout, 4),
    ];
    let p = m.prepare(&scenes, &dev).unwrap();
    let whole = m.context(&p).unwrap();
    let each = m.contexts(&p).unwrap();
    assert_eq!(each.len(), 4);
    let tokens: Vec<Tensor> = each.iter().map(|x| x.agent_tokens.clone()).collect();
    assert_eq!(
        bits(&Tensor::cat(&tokens, 0).unwrap()),
        bits(&whole.agent_tokens)
    );
    let (rows, ta) = (4 * c.agents, c.action_steps());
    let mut rng = Rng::new(5, 0);
    let z: Vec<f32> = (0..rows * ta * 2).map(|_| rng.normal()).collect();
    let z = Tensor::from_vec(z, (rows, ta, 2), &dev).unwrap();
    let levels: Vec<u8> = (0..rows * ta)
        .map(|_| (rng.unit() * (c.levels as f32 + 1.0)).min(c.levels as f32) as u8)
        .collect();
    let batched = m
        .denoise(&z, &levels, std::slice::from_ref(&whole))
        .unwrap();
    let alone = m.denoise(&z, &levels, &each).unwrap();
    assert_eq!(bits(&alone), bits(&batched));
    // Contexts that cover other rows than the input's are refused.
    assert!(m.denoise(&z, &levels, &each[..3]).is_err());
}

#[test]
fn a_loaded_model_samples_what_the_same_weights_as_variables_do_bit_for_bit() {
    use mdgsim_policy::model::checkpoint;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    // Constant weights: no backward graph, products' biases and GELUs in place.
    let (constant, meta) = checkpoint::load_model(&file).unwrap();
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let variable = Mdg::new(&meta.config, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    checkpoint::load(&vm, &file).unwrap();
    let c = &meta.config;
    let scenes = [
        scene(c, Family::Intersection, 3),
        scene(c, Family::Arterial, 2),
    ];
    let p = constant.prepare(&scenes, &dev).unwrap();
    let s = Schedule::along_time(c.agents, c.action_steps(), c.levels as u8, 2).unwrap();
    assert!(constant.relation_memo().is_empty());
    let a = constant.sample(&p, &s, 3).unwrap();
    let b = variable.sample(&p, &s, 3).unwrap();
    assert!(b.track_op() && !a.track_op());
    assert_eq!(bits(&a), bits(&b));
    // The static pairs (map pieces, traffic lights) memoised, the agents' not.
    let t = c.agents + c.polylines + c.signals;
    let statics = (t - c.agents) * (t - c.agents);
    let memoised = constant.relation_memo().len();
    assert!(
        memoised > 0 && memoised <= 2 * statics,
        "{memoised} of {statics}"
    );
    assert!(variable.relation_memo().is_empty());
    // Sampled again from the memo: the same bits.
    let again = constant.sample(&p, &s, 3).unwrap();
    assert_eq!(constant.relation_memo().len(), memoised);
    assert_eq!(bits(&again), bits(&b));
    // Another scene's poses join the memo; its samples are the variables' too.
    let q = constant
        .prepare(&[scene(c, Family::Roundabout, 5)], &dev)
        .unwrap();
    let (x, y) = (
        constant.sample(&q, &s, 4).unwrap(),
        variable.sample(&q, &s, 4).unwrap(),
    );
    assert!(constant.relation_memo().len() > memoised);
    assert_eq!(bits(&x), bits(&y));
}
