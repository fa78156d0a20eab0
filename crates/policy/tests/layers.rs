//! The building blocks pass gradients to every variable (candle's fused
//! norm and softmax would silently not), and the attention mask holds.

mod common;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use mdgsim_policy::layers::{FourierEmbedding, MixerLayer, Mlp, Norm, RelativeAttention};

fn setup() -> (VarMap, Device) {
    (VarMap::new(), Device::Cpu)
}

#[test]
fn every_variable_gets_a_gradient() {
    let (vm, dev) = setup();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let d = 16;
    let mixer = MixerLayer::new(11, d, vb.pp("mixer")).unwrap();
    let embed = Mlp::new(7, d, d, vb.pp("embed")).unwrap();
    let norm = Norm::new(d, vb.pp("norm")).unwrap();
    let rel = FourierEmbedding::new(4, d, vb.pp("rel")).unwrap();
    let attn = RelativeAttention::new(d, 4, vb.pp("attn")).unwrap();
    let hist = Tensor::randn(0f32, 1.0, (3, 11, 7), &dev).unwrap();
    // Agents: embed, mix along time, max-pool, norm.
    let tokens = mixer
        .forward(&embed.forward(&hist).unwrap())
        .unwrap()
        .max(1)
        .unwrap();
    let tokens = norm.forward(&tokens).unwrap().unsqueeze(0).unwrap(); // [1, 3, D]
    let poses = Tensor::randn(0f32, 10.0, (1, 3, 3, 3), &dev).unwrap();
    let e = rel.forward(&poses).unwrap(); // [1, 3, 3, D]
    let mask = Tensor::new(&[[[1u8, 1, 0], [1, 1, 1], [0, 0, 1]]], &dev).unwrap();
    let out = attn.forward(&tokens, &tokens, &e, &mask).unwrap();
    let loss = out.sqr().unwrap().sum_all().unwrap();
    let grads = loss.backward().unwrap();
    common::assert_every_variable_has_a_gradient(&vm, &grads, 21);
}

#[test]
fn masked_keys_do_not_matter() {
    let (vm, dev) = setup();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let d = 8;
    let attn = RelativeAttention::new(d, 2, vb.pp("attn")).unwrap();
    let x = Tensor::randn(0f32, 1.0, (1, 2, d), &dev).unwrap();
    let y = Tensor::randn(0f32, 1.0, (1, 3, d), &dev).unwrap();
    let rel = Tensor::randn(0f32, 1.0, (1, 2, 3, d), &dev).unwrap();
    let mask = Tensor::new(&[[[1u8, 1, 0], [1, 1, 0]]], &dev).unwrap();
    let a = attn.forward(&x, &y, &rel, &mask).unwrap();
    // Change the masked key (index 2) and its relations.
    let y2 = Tensor::cat(
        &[
            y.narrow(1, 0, 2).unwrap(),
            (y.narrow(1, 2, 1).unwrap() * 100.0).unwrap(),
        ],
        1,
    )
    .unwrap();
    let rel2 = Tensor::cat(
        &[
            rel.narrow(2, 0, 2).unwrap(),
            (rel.narrow(2, 2, 1).unwrap() + 5.0).unwrap(),
        ],
        2,
    )
    .unwrap();
    let b = attn.forward(&x, &y2, &rel2, &mask).unwrap();
    let diff = (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!(diff < 1e-6, "{diff}");
    assert!(RelativeAttention::new(10, 4, vb.pp("bad")).is_err());
}
