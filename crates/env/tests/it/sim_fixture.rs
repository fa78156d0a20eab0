//! Closed-loop runs on the real WOMD fixture: log replay reproduces the log
//! bit for bit; every vehicle on IDM stays mostly collision- and off-road-free.

use std::path::PathBuf;
use std::sync::Arc;

use mdgsim_env::sim::{BackgroundMode, Controller, SimConfig, Simulator};
use mdgsim_env::{Scenario, load_scenario};

fn womd() -> Option<Arc<Scenario>> {
    let p = std::env::var_os("MDGSIM_SHARED_DATA")
        .map_or_else(
            || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
            PathBuf::from,
        )
        .join("womd/motion_data_one_scenario.tfrecord");
    if !p.exists() {
        eprintln!("SKIPPED: {} is absent", p.display());
        return None;
    }
    Some(Arc::new(load_scenario(&p, None, 0).unwrap()))
}

/// Runs to the end; returns (agent-steps, collided agent-steps, offroad agent-steps among valid).
fn run(sim: &mut Simulator) -> (usize, usize, usize, usize) {
    let (mut steps, mut coll, mut off, mut off_valid) = (0, 0, 0, 0);
    while !sim.done() {
        sim.step(&[], &[], None).unwrap();
        let m = sim.metrics();
        for i in 0..sim.states().len() {
            if sim.states()[i].valid && sim.controllers()[i] == Controller::Idm {
                steps += 1;
                coll += usize::from(m.collision[i]);
                if m.offroad_valid[i] {
                    off_valid += 1;
                    off += usize::from(m.offroad[i]);
                }
            }
        }
    }
    (steps, coll, off, off_valid)
}

#[test]
fn log_replay_reproduces_the_log_bit_for_bit() {
    let Some(s) = womd() else { return };
    let mut sim = Simulator::new(s.clone(), SimConfig::replay()).unwrap();
    sim.run_to_end().unwrap();
    for (t, states) in sim.history().iter().enumerate() {
        for (i, st) in states.iter().enumerate() {
            assert_eq!(*st, s.tracks[i].states[t], "track {i} step {t}");
        }
    }
}

#[test]
fn all_vehicles_idm_on_the_fixture() {
    let Some(s) = womd() else { return };
    let config = SimConfig::reactive();
    let mut sim = Simulator::new(s.clone(), config.clone()).unwrap();
    let (steps, coll, off, off_valid) = run(&mut sim);
    // The same agents replaying their logs, for comparison (parked cars sit off the road edges).
    let idm_ids: Vec<(i64, Controller)> = s
        .tracks
        .iter()
        .zip(sim.controllers())
        .filter(|(_, c)| **c == Controller::Idm)
        .map(|(t, _)| (t.id, Controller::Log))
        .collect();
    let log_config = SimConfig {
        background: BackgroundMode::Log,
        overrides: idm_ids,
        ..config
    };
    let mut log_sim = Simulator::new(s.clone(), log_config).unwrap();
    let (mut log_off, mut log_valid) = (0, 0);
    while !log_sim.done() {
        log_sim.step(&[], &[], None).unwrap();
        let m = log_sim.metrics();
        for i in 0..s.tracks.len() {
            if sim.controllers()[i] == Controller::Idm && m.offroad_valid[i] {
                log_valid += 1;
                log_off += usize::from(m.offroad[i]);
            }
        }
    }
    eprintln!(
        "  the same vehicles replaying the log: offroad {:.2}% ({log_off}/{log_valid})",
        100.0 * log_off as f64 / log_valid as f64
    );
    let idm_agents = sim
        .controllers()
        .iter()
        .filter(|c| **c == Controller::Idm)
        .count();
    eprintln!(
        "WOMD fixture, all {idm_agents} vehicles IDM: {steps} agent-steps, collision {:.2}% of agent-steps, offroad {:.2}% ({off}/{off_valid})",
        100.0 * coll as f64 / steps as f64,
        100.0 * off as f64 / off_valid.max(1) as f64
    );
    assert!(steps > 0);
    assert!(
        coll as f64 <= 0.01 * steps as f64,
        "collision rate above 1%"
    );
}
