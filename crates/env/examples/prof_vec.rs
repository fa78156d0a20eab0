//! scratch
use mdgsim_env::builtin::{Family, generate_with_density};
use mdgsim_env::rl::{EnvConfig, VecEnv, vector::VecOutputs};
use mdgsim_env::sim::{BackgroundMode, Controller, Selector, SimConfig};
use std::sync::Arc;
fn main() {
    let bg = if std::env::args().nth(1).as_deref() == Some("log") {
        BackgroundMode::Log
    } else {
        BackgroundMode::Idm
    };
    let threads: usize = std::env::args()
        .nth(2)
        .map(|v| v.parse().unwrap())
        .unwrap_or(1);
    let scen: Vec<_> = (0..4u64)
        .flat_map(|k| Family::ALL.map(|f| Arc::new(generate_with_density(f, k, 2.0))))
        .collect();
    let config = EnvConfig {
        sim: SimConfig {
            controlled: vec![Selector::Vehicles],
            controller: Controller::External,
            background: bg,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut v = VecEnv::new(scen, config, 16, 64, 0, threads).unwrap();
    let rows = 16 * 64;
    let d = v.layout().dim;
    let (mut obs, mut rew, mut te, mut tr, mut mask, mut done) = (
        vec![0.0; rows * d],
        vec![0.0; rows],
        vec![false; rows],
        vec![false; rows],
        vec![false; rows],
        vec![false; 16],
    );
    v.reset(0, &mut obs, &mut mask).unwrap();
    let a = vec![0.0f32; rows * 2];
    let t0 = std::time::Instant::now();
    let mut n = 0;
    let mut eps = 0;
    for _ in 0..600 {
        n += mask.iter().filter(|m| **m).count();
        v.step(
            &a,
            VecOutputs {
                obs: &mut obs,
                rewards: &mut rew,
                terminated: &mut te,
                truncated: &mut tr,
                mask: &mut mask,
                episode_done: &mut done,
            },
        )
        .unwrap();
        eps += done.iter().filter(|x| **x).count();
    }
    println!(
        "{:.0} agent-steps/s, {} episodes, {:.0} rows live",
        n as f64 / t0.elapsed().as_secs_f64(),
        eps,
        n as f64 / 600.0
    );
}
