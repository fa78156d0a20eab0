//! scratch
use mdgsim_env::builtin::{Family, generate_with_density};
use mdgsim_env::rl::{EnvConfig, TerminationConfig, VecEnv, vector::VecOutputs};
use mdgsim_env::sim::{BackgroundMode, Controller, Selector, SimConfig};
use std::sync::Arc;
fn main() {
    let threads: usize = std::env::args()
        .nth(1)
        .map(|v| v.parse().unwrap())
        .unwrap_or(1);
    let scen: Vec<_> = (0..8u64)
        .map(|k| Arc::new(generate_with_density(Family::Highway, k, 6.0)))
        .collect();
    let config = EnvConfig {
        sim: SimConfig {
            controlled: vec![Selector::Vehicles],
            controller: Controller::External,
            background: BackgroundMode::Idm,
            ..Default::default()
        },
        termination: TerminationConfig {
            collision: false,
            offroad: false,
            goal: false,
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
    let a: Vec<f32> = (0..rows * 2)
        .map(|i| ((i * 7919) % 13) as f32 / 13.0 * 0.6 - 0.3)
        .collect();
    let cpu = || {
        let st = std::fs::read_to_string("/proc/self/stat").unwrap();
        let f: Vec<&str> = st.rsplit(')').next().unwrap().split_whitespace().collect();
        (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
    };
    let c0 = cpu();
    let mut total = 0usize;
    let mut best = 0.0f64;
    for _ in 0..12 {
        let t0 = std::time::Instant::now();
        let mut n = 0;
        for _ in 0..160 {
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
        }
        best = best.max(n as f64 / t0.elapsed().as_secs_f64());
        total += n;
    }
    println!(
        "best {best:.0} agent-steps/s (wall); {:.0} per CPU-second",
        total as f64 / (cpu() - c0)
    );
}
