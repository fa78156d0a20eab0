//! The building blocks pass gradients to every variable (candle's fused
//! norm and softmax would silently not), the attention mask holds, and the
//! batched-product layouts of the relative attention equal the formula
//! `attention(q_i, k_j + e_ij, v_j + e_ij)` written out directly.

use crate::common;

use candle_core::D;
use candle_core::{DType, Device, Tensor};
use candle_nn::Module;
use candle_nn::{VarBuilder, VarMap};
use mdgsim_policy::model::layers::{
    FourierEmbedding, MixerLayer, Mlp, Norm, Relations, RelativeAttention, mask_bias,
};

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
    let out = attn
        .forward(
            &tokens,
            &tokens,
            &Relations::new(&e, 4).unwrap(),
            &mask_bias(&mask).unwrap(),
        )
        .unwrap();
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
    let bias = mask_bias(&mask).unwrap();
    let a = attn
        .forward(&x, &y, &Relations::new(&rel, 2).unwrap(), &bias)
        .unwrap();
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
    let b = attn
        .forward(&x, &y2, &Relations::new(&rel2, 2).unwrap(), &bias)
        .unwrap();
    let diff = common::max_abs_diff(&a, &b);
    assert!(diff < 1e-6, "{diff}");
    assert!(RelativeAttention::new(10, 4, vb.pp("bad")).is_err());
}

/// `attention(q_i, k_j + e_ij, v_j + e_ij)` written out with broadcasts:
/// `x` `[B, Q, D]`, `y` `[B, K, D]`, `rel` `[B, Q, K, D]`, `mask` `[B, Q, K]`.
fn reference(
    vb: &VarBuilder,
    h: usize,
    x: &Tensor,
    y: &Tensor,
    rel: &Tensor,
    mask: &Tensor,
) -> Tensor {
    let (b, q, d) = x.dims3().unwrap();
    let k = y.dim(1).unwrap();
    let dh = d / h;
    let lin = |name: &str| candle_nn::linear(d, d, vb.pp(name)).unwrap();
    let qs = lin("q")
        .forward(x)
        .unwrap()
        .reshape((b, q, 1, h, dh))
        .unwrap();
    let with_rel = |name: &str| {
        lin(name)
            .forward(y)
            .unwrap()
            .unsqueeze(1)
            .unwrap()
            .broadcast_add(rel)
            .unwrap()
            .reshape((b, q, k, h, dh))
            .unwrap()
    };
    let (ks, vs) = (with_rel("k"), with_rel("v"));
    let scores =
        (qs.broadcast_mul(&ks).unwrap().sum(D::Minus1).unwrap() / (dh as f64).sqrt()).unwrap();
    let allow = mask
        .unsqueeze(3)
        .unwrap()
        .broadcast_as(scores.shape())
        .unwrap();
    let neg = Tensor::full(-1e9f32, scores.shape(), x.device()).unwrap();
    let w = candle_nn::ops::softmax(&allow.where_cond(&scores, &neg).unwrap(), 2).unwrap();
    let mixed = w
        .unsqueeze(4)
        .unwrap()
        .broadcast_mul(&vs)
        .unwrap()
        .sum(2)
        .unwrap();
    lin("out")
        .forward(&mixed.reshape((b, q, d)).unwrap())
        .unwrap()
}

fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
    common::max_abs_diff(a, b)
}

/// A random u8 mask `shape` whose first key is always allowed.
fn random_mask(shape: (usize, usize, usize), dev: &Device) -> Tensor {
    let r = Tensor::rand(0f32, 1.0, shape, dev)
        .unwrap()
        .ge(0.4)
        .unwrap();
    let first = Tensor::ones((shape.0, shape.1, 1), DType::U8, dev).unwrap();
    Tensor::cat(&[first, r.narrow(2, 1, shape.2 - 1).unwrap()], 2).unwrap()
}

#[test]
fn every_layout_equals_the_written_out_formula() {
    let (vm, dev) = setup();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let (d, h) = (12, 3);
    let attn = RelativeAttention::new(d, h, vb.pp("attn")).unwrap();
    let vb = vb.pp("attn");
    let randn = |shape: &[usize]| Tensor::randn(0f32, 1.0, shape, &dev).unwrap();

    // A relation per (query, key).
    let (b, q, k) = (2, 5, 7);
    let (x, y, rel) = (randn(&[b, q, d]), randn(&[b, k, d]), randn(&[b, q, k, d]));
    let mask = random_mask((b, q, k), &dev);
    let fast = attn
        .forward(
            &x,
            &y,
            &Relations::new(&rel, h).unwrap(),
            &mask_bias(&mask).unwrap(),
        )
        .unwrap();
    let diff = max_diff(&fast, &reference(&vb, h, &x, &y, &rel, &mask));
    assert!(diff < 1e-5, "per-query relations: {diff}");

    // Groups (time steps) of agents sharing their relations.
    let (g, n) = (4, 6);
    let x = randn(&[b, g, n, d]);
    let rel = randn(&[b, n, n, d]);
    let mask = random_mask((b, n, n), &dev);
    let fast = attn
        .forward_grouped(
            &x,
            &Relations::new(&rel, h).unwrap(),
            &mask_bias(&mask).unwrap(),
        )
        .unwrap();
    let rep = |t: &Tensor, tail: &[usize]| {
        let mut shape = vec![b, g];
        shape.extend_from_slice(tail);
        let mut flat = vec![b * g];
        flat.extend_from_slice(tail);
        t.unsqueeze(1)
            .unwrap()
            .broadcast_as(shape)
            .unwrap()
            .contiguous()
            .unwrap()
            .reshape(flat)
            .unwrap()
    };
    let flat = x.reshape((b * g, n, d)).unwrap();
    let slow = reference(
        &vb,
        h,
        &flat,
        &flat,
        &rep(&rel, &[n, n, d]),
        &rep(&mask, &[n, n]),
    );
    let diff = max_diff(&fast.reshape((b * g, n, d)).unwrap(), &slow);
    assert!(diff < 1e-5, "grouped: {diff}");

    // Rows (agents) whose queries (time steps) share the row's relations to the keys (map).
    let (r, nq, nk) = (3, 4, 5);
    let x = randn(&[b, r, nq, d]);
    let y = randn(&[b, nk, d]);
    let rel = randn(&[b, r, nk, d]);
    let mask = random_mask((b, r, nk), &dev);
    let fast = attn
        .forward_shared(&x, &y, &rel, &mask_bias(&mask).unwrap())
        .unwrap();
    let ys = y
        .unsqueeze(1)
        .unwrap()
        .broadcast_as((b, r, nk, d))
        .unwrap()
        .contiguous()
        .unwrap()
        .reshape((b * r, nk, d))
        .unwrap();
    let rels = rel
        .unsqueeze(2)
        .unwrap()
        .broadcast_as((b, r, nq, nk, d))
        .unwrap()
        .contiguous()
        .unwrap()
        .reshape((b * r, nq, nk, d))
        .unwrap();
    let masks = mask
        .unsqueeze(2)
        .unwrap()
        .broadcast_as((b, r, nq, nk))
        .unwrap()
        .contiguous()
        .unwrap()
        .reshape((b * r, nq, nk))
        .unwrap();
    let slow = reference(
        &vb,
        h,
        &x.reshape((b * r, nq, d)).unwrap(),
        &ys,
        &rels,
        &masks,
    );
    let diff = max_diff(&fast.reshape((b * r, nq, d)).unwrap(), &slow);
    assert!(diff < 1e-5, "shared: {diff}");

    // No relations, no mask.
    let x = randn(&[b, q, d]);
    let fast = attn.forward_plain(&x).unwrap();
    let zero = Tensor::zeros((b, q, q, d), DType::F32, &dev).unwrap();
    let all = Tensor::ones((b, q, q), DType::U8, &dev).unwrap();
    let diff = max_diff(&fast, &reference(&vb, h, &x, &x, &zero, &all));
    assert!(diff < 1e-5, "plain: {diff}");
}
