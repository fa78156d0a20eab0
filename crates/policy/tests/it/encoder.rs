//! The scene encoder on real scene tensors: shapes, finite outputs, a
//! gradient for every variable, and padding that does not reach real tokens.

use crate::common;

use common::scene;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use mdgsim_env::builtin::Family;
use mdgsim_policy::MdgConfig;
use mdgsim_policy::data::scene::SceneTensors;
use mdgsim_policy::model::encoder::{SceneBatch, SceneEncoder, all_finite};

fn tiny() -> MdgConfig {
    MdgConfig {
        dim: 16,
        heads: 2,
        feed_forward: 32,
        agents: 6,
        polylines: 10,
        waypoints: 4,
        encoder_layers: 2,
        ..MdgConfig::cpu_small()
    }
}

#[test]
fn encodes_real_scenes_and_passes_gradients_everywhere() {
    let c = tiny();
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let enc = SceneEncoder::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let scenes = [
        scene(&c, Family::Intersection, 1),
        scene(&c, Family::Highway, 2),
    ];
    let batch = SceneBatch::new(&scenes, &c, &dev).unwrap();
    let (tokens, rel) = enc.forward(&batch).unwrap();
    let t = c.agents + c.polylines + c.signals;
    assert_eq!(tokens.dims(), [2, t, c.dim]);
    assert_eq!(rel.dims(), [2, t, t, c.dim]);
    assert!(all_finite(&tokens).unwrap());
    let grads = tokens.sqr().unwrap().sum_all().unwrap().backward().unwrap();
    common::assert_every_variable_has_a_gradient(&vm, &grads, 1);
}

#[test]
fn padding_does_not_reach_real_tokens() {
    let c = MdgConfig {
        agents: 64,
        ..tiny()
    }; // more rows than the scene has agents
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let enc = SceneEncoder::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let mut s = scene(&c, Family::TJunction, 4);
    let pad = s
        .agents
        .iter()
        .position(|a| a.is_none())
        .expect("a padding row");
    let batch = SceneBatch::new(std::slice::from_ref(&s), &c, &dev).unwrap();
    let (a, _) = enc.forward(&batch).unwrap();
    // Garbage in a padding row changes nothing for the real tokens.
    let h = c.history * 7;
    s.history[pad * h..(pad + 1) * h]
        .iter_mut()
        .for_each(|v| *v = 1e3);
    let batch = SceneBatch::new(&[s.clone()], &c, &dev).unwrap();
    let (b, _) = enc.forward(&batch).unwrap();
    let real: Vec<u32> = (0..c.agents + c.polylines)
        .filter(|&t| batch.valid[0][t])
        .map(|t| t as u32)
        .collect();
    let idx = Tensor::new(real.as_slice(), &dev).unwrap();
    let diff = common::max_abs_diff(
        &a.index_select(&idx, 1).unwrap(),
        &b.index_select(&idx, 1).unwrap(),
    );
    assert!(diff < 1e-5, "{diff}");
}

#[test]
fn traffic_lights_are_tokens_that_reach_the_agents() {
    // The signalised intersection: its lights are tokens, and changing
    // their states changes the agents' encodings.
    let c = tiny();
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let enc = SceneEncoder::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let s = scene(&c, Family::Intersection, 1);
    assert!(
        s.signal_valid.iter().any(|v| *v),
        "the intersection has lights"
    );
    assert!(
        s.signal_state
            .iter()
            .zip(&s.signal_valid)
            .all(|(&st, &v)| !v || (1..=3).contains(&st))
    );
    let mut flipped = s.clone();
    for (st, &v) in flipped.signal_state.iter_mut().zip(&s.signal_valid) {
        if v {
            *st = if *st == 1 { 3 } else { 1 };
        }
    }
    let encode = |x: &SceneTensors| {
        let b = SceneBatch::new(std::slice::from_ref(x), &c, &dev).unwrap();
        enc.forward(&b).unwrap().0.narrow(1, 0, c.agents).unwrap()
    };
    let diff = common::max_abs_diff(&encode(&s), &encode(&flipped));
    assert!(diff > 0.0, "signal states reach the agent tokens");
    // Without light tokens (N_s = 0) there is nothing to flip.
    let none = MdgConfig {
        signals: 0,
        ..c.clone()
    };
    assert!(
        scene(&none, Family::Intersection, 1)
            .signal_valid
            .is_empty()
    );
}
