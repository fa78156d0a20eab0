//! Training steps, the learning-rate schedule, and checkpoints that round
//! trip exactly and refuse tensors that do not fit.

use crate::common;

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use mdgsim_env::builtin::Family;
use mdgsim_policy::data::scene::SceneTensors;
use mdgsim_policy::model::checkpoint::{self, Metadata};
use mdgsim_policy::train::trainer::{Trainer, learning_rate};
use mdgsim_policy::{Error, Mdg, MdgConfig, Schedule};

/// The shared tiny model with a short warm-up and a higher learning rate.
fn tiny() -> MdgConfig {
    MdgConfig {
        warmup_steps: 5,
        learning_rate: 3e-3,
        ..common::tiny()
    }
}

fn scenes(c: &MdgConfig) -> Vec<SceneTensors> {
    vec![
        common::scene(c, Family::Highway, 5),
        common::scene(c, Family::Intersection, 6),
    ]
}

fn fresh(c: &MdgConfig) -> (VarMap, Mdg) {
    let vm = VarMap::new();
    let m = Mdg::new(c, VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu)).unwrap();
    (vm, m)
}

#[test]
fn learning_rate_warms_up_then_decays() {
    let c = MdgConfig::paper();
    assert!((learning_rate(&c, 0) - 2e-7).abs() < 1e-12);
    assert!((learning_rate(&c, 999) - 2e-4).abs() < 1e-12);
    assert!((learning_rate(&c, 1999) - 2e-4).abs() < 1e-12);
    assert!((learning_rate(&c, 2000) - 2e-4 * 0.98).abs() < 1e-12);
    assert!((learning_rate(&c, 4500) - 2e-4 * 0.98 * 0.98).abs() < 1e-12);
}

#[test]
fn training_steps_lower_the_loss_on_a_fixed_batch() {
    let c = tiny();
    let (vm, m) = fresh(&c);
    let data = scenes(&c);
    let mut t = Trainer::new(m, vm, 1).unwrap();
    let mut first = None;
    let mut last = 0.0;
    for _ in 0..120 {
        let (l, norm) = t.step(&data, &Device::Cpu).unwrap();
        assert!(norm.is_finite());
        let v = l.denoise;
        first.get_or_insert(v);
        last = v;
    }
    assert_eq!(t.step, 120);
    let first = first.unwrap();
    assert!(last < 0.5 * first, "denoising loss {first} -> {last}");
}

#[test]
fn checkpoints_round_trip_and_refuse_tensors_that_do_not_fit() {
    let c = tiny();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mdg.safetensors");
    let (vm, m) = fresh(&c);
    let data = scenes(&c);
    let dev = Device::Cpu;
    let p = m.prepare(&data, &dev).unwrap();
    let sched = Schedule::along_time(c.agents, c.action_steps(), c.levels as u8, 5).unwrap();
    let before = m.sample(&p, &sched, 3).unwrap();
    let meta = Metadata {
        config: c.clone(),
        step: 7,
        seed: 1,
        notes: "test".into(),
        checksum: None,
    };
    checkpoint::save(&vm, &meta, &file).unwrap();
    let read = checkpoint::read_metadata(&file).unwrap();
    let bytes = std::fs::read(&file).unwrap();
    assert_eq!(read.checksum, Some(checkpoint::checksum(&bytes)));
    assert_eq!(
        Metadata {
            checksum: None,
            ..read
        },
        meta
    );
    let (vm2, m2) = fresh(&c);
    checkpoint::load(&vm2, &file).unwrap();
    let after = m2
        .sample(&m2.prepare(&data, &dev).unwrap(), &sched, 3)
        .unwrap();
    let diff = common::max_abs_diff(&before, &after);
    assert_eq!(diff, 0.0, "identical outputs after a round trip");
    // A file with one tensor missing, and one with a tensor of another shape.
    let mut tensors: HashMap<String, Tensor> = candle_core::safetensors::load(&file, &dev).unwrap();
    let name = {
        let mut k: Vec<&String> = tensors.keys().collect();
        k.sort();
        k[0].clone()
    };
    let kept = tensors.remove(&name).unwrap();
    let missing = dir.path().join("missing.safetensors");
    candle_core::safetensors::save(&tensors, &missing).unwrap();
    match checkpoint::load(&vm2, &missing) {
        Err(Error::Checkpoint { detail, .. }) => assert!(
            detail.contains(&name) && detail.contains("missing"),
            "{detail}"
        ),
        other => panic!("expected a checkpoint error, got {other:?}"),
    }
    tensors.insert(
        name.clone(),
        Tensor::zeros(kept.elem_count() + 1, DType::F32, &dev).unwrap(),
    );
    let wrong = dir.path().join("wrong.safetensors");
    candle_core::safetensors::save(&tensors, &wrong).unwrap();
    match checkpoint::load(&vm2, &wrong) {
        Err(Error::Checkpoint { detail, .. }) => assert!(
            detail.contains(&name) && detail.contains("shape"),
            "{detail}"
        ),
        other => panic!("expected a checkpoint error, got {other:?}"),
    }
    // Nothing changed by the refused loads.
    let again = m2
        .sample(&m2.prepare(&data, &dev).unwrap(), &sched, 3)
        .unwrap();
    let orig = m.sample(&p, &sched, 3).unwrap();
    assert_eq!(common::max_abs_diff(&again, &orig), 0.0);
}

#[test]
fn the_moving_average_follows_the_weights_at_its_decay() {
    let c = tiny();
    let (vm, m) = fresh(&c);
    let data = scenes(&c);
    let mut t = Trainer::new(m, vm, 1).unwrap();
    let snapshot = |vm: &VarMap| -> HashMap<String, Vec<f32>> {
        vm.data()
            .lock()
            .unwrap()
            .iter()
            .map(|(k, v)| {
                (
                    k.clone(),
                    v.as_tensor().flatten_all().unwrap().to_vec1().unwrap(),
                )
            })
            .collect()
    };
    let w0 = snapshot(&t.vars);
    t.enable_ema(0.9, None).unwrap();
    t.step(&data, &Device::Cpu).unwrap();
    let w1 = snapshot(&t.vars);
    let ema = t.ema.as_ref().unwrap();
    assert_eq!(ema.decay(), 0.9);
    // The saved average is 0.9 w0 + 0.1 w1.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("m.safetensors");
    t.save(&file, "").unwrap();
    let saved =
        candle_core::safetensors::load(mdgsim_policy::train::ema::ema_path(&file), &Device::Cpu)
            .unwrap();
    let mut moved = 0;
    for (name, a) in &w0 {
        let b = &w1[name];
        let e: Vec<f32> = saved[name].flatten_all().unwrap().to_vec1().unwrap();
        for ((x, y), z) in a.iter().zip(b).zip(&e) {
            assert!(
                (0.9 * x + 0.1 * y - z).abs() <= 1e-6 * (1.0 + x.abs()),
                "{name}"
            );
        }
        moved += usize::from(a != b);
    }
    assert!(moved > 10, "the step changed {moved} variables");
    assert!(ema.model.config == c);
    let meta = checkpoint::read_metadata(&mdgsim_policy::train::ema::ema_path(&file)).unwrap();
    assert!(meta.notes.contains("EMA"), "{}", meta.notes);
    // A decay outside (0, 1) is refused.
    assert!(mdgsim_policy::train::ema::Ema::new(&t.model, &t.vars, 1.0).is_err());
}

#[test]
fn a_training_step_does_not_depend_on_the_number_of_threads() {
    let c = tiny();
    let data = [scenes(&c), scenes(&c)].concat();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (vm, m) = fresh(&c);
            let mut t = Trainer::new(m, vm, 4).unwrap();
            let mut out = Vec::new();
            for _ in 0..2 {
                let (l, norm) = t.step(&data, &Device::Cpu).unwrap();
                out.push((l.denoise, l.predict, norm));
            }
            let mut names: Vec<String> = t.vars.data().lock().unwrap().keys().cloned().collect();
            names.sort();
            let w: Vec<Vec<f32>> = names
                .iter()
                .map(|n| {
                    t.vars.data().lock().unwrap()[n]
                        .as_tensor()
                        .flatten_all()
                        .unwrap()
                        .to_vec1()
                        .unwrap()
                })
                .collect();
            (out, w)
        })
    };
    assert_eq!(run(1), run(3));
    assert_eq!(mdgsim_policy::train::trainer::shard_sizes(4), vec![2, 2]);
    assert_eq!(mdgsim_policy::train::trainer::shard_sizes(3), vec![2, 1]);
    assert_eq!(mdgsim_policy::train::trainer::shard_sizes(1), vec![1]);
}
