//! The batched stepper gives the same results as stepping one by one, on 1
//! and 2 threads, deterministically.

use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::scenario::TrackState;
use mdgsim_env::sim::{BackgroundMode, BatchSimulator, Controller, Selector, SimConfig, Simulator};

fn sims() -> Vec<Simulator> {
    (0..6u64)
        .map(|k| {
            let s = Arc::new(generate(Family::ALL[(k % 3) as usize], 40 + k));
            let config = SimConfig {
                controlled: vec![Selector::Sdc],
                controller: Controller::ConstantVelocity,
                background: BackgroundMode::Idm,
                ..Default::default()
            };
            Simulator::new(s, config).unwrap()
        })
        .collect()
}

fn histories(sims: &[Simulator]) -> Vec<Vec<Vec<TrackState>>> {
    sims.iter().map(|s| s.history().to_vec()).collect()
}

#[test]
fn batched_equals_sequential_on_one_and_two_threads() {
    let mut sequential = sims();
    for sim in &mut sequential {
        sim.run_to_end().unwrap();
    }
    let want = histories(&sequential);
    for threads in [1, 2] {
        let mut batch = BatchSimulator::new(sims(), Some(threads)).unwrap();
        for _ in 0..80 {
            batch.step_all(false).unwrap();
        }
        assert!(batch.sims().iter().all(|s| s.done()));
        // Bitwise equality of every state of every step.
        assert_eq!(histories(batch.sims()), want, "{threads} thread(s)");
    }
}

#[test]
fn auto_reset_starts_a_new_episode() {
    let mut batch = BatchSimulator::new(sims(), Some(2)).unwrap();
    let mut finished = 0;
    for _ in 0..85 {
        finished += batch.step_all(true).unwrap().iter().filter(|d| **d).count();
    }
    assert_eq!(finished, 6);
    assert!(batch.sims().iter().all(|s| !s.done() && s.t() == 15));
}
