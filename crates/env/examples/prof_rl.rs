//! scratch
use mdgsim_env::rl::{EnvConfig, MapChunks, MultiAgentEnv, TerminationConfig};
use mdgsim_env::sim::{BackgroundMode, Controller, MapIndex, Selector, SimConfig};
use std::sync::Arc;
fn main() {
    let s = Arc::new(
        mdgsim_env::load_scenario(
            "../shared/data/womd/motion_data_one_scenario.tfrecord",
            None,
            0,
        )
        .unwrap(),
    );
    let config = EnvConfig {
        sim: SimConfig {
            controlled: vec![Selector::Vehicles],
            max_controlled: Some(64),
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
    let map = Arc::new(MapIndex::new(&s));
    let chunks = Arc::new(MapChunks::new(&s.map, &config.obs));
    println!("{} chunks", chunks.len());
    let mut env = MultiAgentEnv::new(s, map, chunks, config).unwrap();
    let n = env.agents().len();
    let d = env.layout().dim;
    let mut obs = vec![0.0; n * d];
    let acts = vec![0.1f32; n * 2];
    let mode = std::env::args().nth(1).unwrap_or_default();
    let t0 = std::time::Instant::now();
    let mut steps = 0u64;
    let (mut ts, mut to) = (0.0, 0.0);
    for _ in 0..30 {
        env.reset().unwrap();
        while !env.episode_over() {
            let a = std::time::Instant::now();
            if mode != "obs" {
                env.step(&acts).unwrap();
            }
            let b = std::time::Instant::now();
            env.observe(&mut obs);
            to += b.elapsed().as_secs_f64();
            ts += (b - a).as_secs_f64();
            steps += n as u64;
            if mode == "obs" && steps > 200000 {
                break;
            }
        }
    }
    println!(
        "{n} agents: {:.0} agent-steps/s; step {:.1} us/agent, observe {:.1} us/agent",
        steps as f64 / t0.elapsed().as_secs_f64(),
        ts * 1e6 / steps as f64,
        to * 1e6 / steps as f64
    );
}
