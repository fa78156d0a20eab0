//! Helpers shared by the policy tests.

#![allow(dead_code)]

use std::sync::Arc;

use candle_core::backprop::GradStore;
use candle_nn::VarMap;
use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::sim::{SimConfig, Simulator};
use mdgsim_policy::MdgConfig;
use mdgsim_policy::data::scene::{SceneBuilder, SceneTensors};

/// A model small enough for tests: D = 16, one layer of each kind, 4
/// agents, 8 map pieces of 4 points, 2 s horizon, 3 modes.
pub fn tiny() -> MdgConfig {
    MdgConfig {
        dim: 16,
        heads: 2,
        feed_forward: 32,
        agents: 4,
        polylines: 8,
        waypoints: 4,
        encoder_layers: 1,
        denoiser_blocks: 1,
        layers_per_block: 1,
        horizon: 20,
        modes: 3,
        ..MdgConfig::cpu_small()
    }
}

/// The scene tensors of built-in `fam` / `seed` at its current step (log replay).
pub fn scene(c: &MdgConfig, fam: Family, seed: u64) -> SceneTensors {
    let s = Arc::new(generate(fam, seed));
    let sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
    SceneBuilder::new(&s, c).build(&sim.view(&[]))
}

/// Asserts that every variable of `vm` (at least `min` of them) has a
/// non-zero gradient in `grads`, naming the first that has none.
pub fn assert_every_variable_has_a_gradient(vm: &VarMap, grads: &GradStore, min: usize) {
    let vars = vm.data().lock().unwrap();
    assert!(vars.len() >= min, "{} variables", vars.len());
    let mut names: Vec<&String> = vars.keys().collect();
    names.sort();
    for name in names {
        let g = grads
            .get(vars[name].as_tensor())
            .unwrap_or_else(|| panic!("no gradient for {name}"));
        let size = g
            .abs()
            .unwrap()
            .sum_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!(size > 0.0, "zero gradient for {name}");
    }
}

/// The largest absolute difference between two tensors of one shape.
pub fn max_abs_diff(a: &candle_core::Tensor, b: &candle_core::Tensor) -> f32 {
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}
