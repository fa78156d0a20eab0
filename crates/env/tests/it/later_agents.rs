//! The scene of a sim agent: with `later_agents` off, agents the log shows
//! only after the current step never appear, whatever drives them; on (the
//! default), they join when the log shows them.

use crate::common;

use std::sync::Arc;

use common::scenes::{cruising, straight_road};
use mdgsim_env::scenario::TrackState;
use mdgsim_env::sim::{BackgroundMode, Controller, SimConfig, Simulator};

#[test]
fn agents_of_the_later_log_join_only_when_asked_to() {
    let mut s = straight_road(vec![cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91)], 91);
    // Tracks 8 (log-replayed) and 9 (IDM) appear at step 30.
    for id in [8, 9] {
        let mut late = cruising(id, 60.0 + id as f32 * 10.0, 0.0, 0.0, 10.0, 4.5, 91);
        for st in &mut late.states[..30] {
            *st = TrackState::default();
        }
        s.tracks.push(late);
    }
    let s = Arc::new(s);
    let run = |later_agents: bool| {
        let config = SimConfig {
            controlled: Vec::new(),
            background: BackgroundMode::Log,
            overrides: vec![(9, Controller::Idm)],
            later_agents,
            ..Default::default()
        };
        let mut sim = Simulator::new(s.clone(), config).unwrap();
        let mut seen = [false; 3];
        while !sim.done() {
            sim.step(&[], &[], None).unwrap();
            for (k, st) in sim.states().iter().enumerate() {
                seen[k] |= st.valid;
            }
            assert!(sim.states()[0].valid);
        }
        seen
    };
    assert_eq!(run(true), [true, true, true]);
    assert_eq!(run(false), [true, false, false]);
}
