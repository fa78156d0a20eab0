//! The ego's route pieces (planning): built from the SDC's route ahead,
//! seen directly by the ego alone, trained like every other input, and off
//! (no tensors, no variables) when the config asks for none.

use crate::common;

use common::{scene, tiny};

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use mdgsim_env::builtin::Family;
use mdgsim_env::rng::Rng;
use mdgsim_policy::model::encoder::SceneBatch;
use mdgsim_policy::{Mdg, MdgConfig, Schedule, training_masks};

/// Route pieces, no traffic-light tokens (the T-junction has no lights,
/// which would leave their embedding without a gradient).
fn with_route() -> MdgConfig {
    MdgConfig {
        route_pieces: 3,
        signals: 0,
        ..tiny()
    }
}

#[test]
fn route_pieces_follow_the_sdc_ahead() {
    let c = with_route();
    let s = scene(&c, Family::Highway, 4);
    assert_eq!(s.route_valid, vec![true; 3]);
    let nw = c.waypoints;
    let sdc = s.agent_pose[0];
    for piece in 0..3 {
        let f = &s.route[piece * nw * 3..][..nw * 3];
        // Each piece in its first point's frame: starts at the origin, heads along +x.
        assert_eq!((f[0], f[1]), (0.0, 0.0));
        let end = (f[(nw - 1) * 3], f[(nw - 1) * 3 + 1]);
        let want = 2.0 * nw as f32;
        assert!(
            (end.0 - want).abs() < 0.5 && end.1.abs() < 0.5,
            "piece {piece}: {end:?}"
        );
        // The pieces lie ahead of the SDC, one piece length apart.
        let p = s.route_pose[piece];
        let ahead = (p[0] - sdc[0]) * sdc[2].cos() + (p[1] - sdc[1]) * sdc[2].sin();
        assert!(
            (ahead - want * piece as f32).abs() < 1.0,
            "piece {piece}: {ahead}"
        );
    }
    // Without route pieces in the config, none are built.
    let plain = scene(&tiny(), Family::Highway, 4);
    assert!(plain.route.is_empty() && plain.route_valid.is_empty());
}

#[test]
fn only_the_ego_and_the_route_attend_to_the_route() {
    let c = with_route();
    let dev = Device::Cpu;
    let s = scene(&c, Family::Intersection, 2);
    let batch = SceneBatch::new(std::slice::from_ref(&s), &c, &dev).unwrap();
    let t = c.agents + c.polylines + 3;
    let attend = batch.attend.squeeze(0).unwrap().to_vec2::<u8>().unwrap();
    assert_eq!(attend.len(), t);
    for (i, row) in attend.iter().enumerate() {
        for (j, &a) in row.iter().enumerate().skip(c.agents + c.polylines) {
            let allowed = i == 0 || i >= c.agents + c.polylines;
            assert_eq!(
                a == 1,
                allowed && s.route_valid[j - c.agents - c.polylines],
                "({i}, {j})"
            );
        }
    }
    // Scenes built for another route size are refused.
    let other = scene(
        &MdgConfig {
            route_pieces: 0,
            ..c.clone()
        },
        Family::Intersection,
        2,
    );
    assert!(SceneBatch::new(&[other], &c, &dev).is_err());
}

#[test]
fn the_route_reaches_the_ego_prediction_and_every_route_variable() {
    let c = with_route();
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let m = Mdg::new(&c, VarBuilder::from_varmap(&vm, DType::F32, &dev)).unwrap();
    let s = scene(&c, Family::TJunction, 3);
    let p = m.prepare(std::slice::from_ref(&s), &dev).unwrap();
    let sched = Schedule::one_step(c.agents, c.action_steps(), c.levels as u8);
    let a = m.sample(&p, &sched, 0).unwrap();
    // Bend the route: the ego's prediction changes.
    let mut bent = s.clone();
    for v in bent.route.iter_mut().skip(1).step_by(3) {
        *v += 3.0;
    }
    let pb = m.prepare(std::slice::from_ref(&bent), &dev).unwrap();
    let b = m.sample(&pb, &sched, 0).unwrap();
    let ego = |x: &Tensor| x.narrow(1, 0, 1).unwrap();
    let d = common::max_abs_diff(&ego(&a), &ego(&b));
    assert!(d > 0.0);
    // Every variable, the route embedding included, gets a gradient.
    let rows = c.agents;
    let levels = training_masks(
        1,
        rows,
        c.action_steps(),
        c.levels as u8,
        &mut Rng::new(2, 0),
    )[0]
    .mask
    .levels
    .clone();
    let eps = Tensor::randn(0f32, 1.0, (rows, c.action_steps(), 2), &dev).unwrap();
    let grads = m.loss(&p, &levels, &eps).unwrap().total.backward().unwrap();
    common::assert_every_variable_has_a_gradient(&vm, &grads, 1);
    assert!(vm.data().lock().unwrap().contains_key("encoder.route"));
}
