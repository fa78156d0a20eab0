//! Metrics on hand-built cases with known answers.

use crate::common;

use std::sync::Arc;

use common::scenes::{cruising, edge, line, straight_road};
use mdgsim_env::metrics::{AgentSummary, OffroadState, collision_flags, offroad_flags};
use mdgsim_env::scenario::{ObjectType, RoadMap, TrackState};
use mdgsim_env::sim::{Controller, Selector, SimConfig, Simulator};
use mdgsim_env::spatial::{EdgeIndex, PointGrid};

fn boxed(x: f32, y: f32, heading: f32, length: f32, width: f32) -> TrackState {
    TrackState {
        x,
        y,
        heading,
        length,
        width,
        height: 1.5,
        valid: true,
        ..Default::default()
    }
}

fn collide(a: TrackState, b: TrackState) -> bool {
    let states = [a, b];
    let mut grid = PointGrid::new(12.0);
    grid.rebuild(states.iter().enumerate().map(|(i, s)| (i, s.x, s.y)));
    let (mut flags, mut pairs) = (Vec::new(), Vec::new());
    collision_flags(&states, &grid, &mut flags, &mut pairs);
    assert_eq!(flags[0], flags[1]);
    flags[0]
}

#[test]
fn boxes_touching_collide_and_one_centimetre_apart_do_not() {
    assert!(collide(
        boxed(0.0, 0.0, 0.0, 4.0, 2.0),
        boxed(4.0, 0.0, 0.0, 4.0, 2.0)
    ));
    assert!(!collide(
        boxed(0.0, 0.0, 0.0, 4.0, 2.0),
        boxed(4.01, 0.0, 0.0, 4.0, 2.0)
    ));
    // Side by side, rotated frames.
    let h = 0.7f32;
    let (s, c) = h.sin_cos();
    assert!(collide(
        boxed(0.0, 0.0, h, 4.0, 2.0),
        boxed(-2.0 * s, 2.0 * c, h, 4.0, 2.0)
    ));
    assert!(!collide(
        boxed(0.0, 0.0, h, 4.0, 2.0),
        boxed(-2.01 * s, 2.01 * c, h, 4.0, 2.0)
    ));
}

fn offroad(y: f32) -> bool {
    // Edge along +x at y = 0: the road lies at y > 0.
    let map = RoadMap {
        road_edges: vec![edge(1, &line((-50.0, 0.0), (50.0, 0.0), 5.0))],
        ..Default::default()
    };
    let edges = EdgeIndex::new(&map, 4.0);
    // A 4 x 2 box whose lower side sits at `y`.
    let states = [boxed(0.0, y + 1.0, 0.0, 4.0, 2.0)];
    let mut out = Vec::new();
    offroad_flags(
        &states,
        &[ObjectType::Vehicle],
        &edges,
        &mut OffroadState::default(),
        &mut out,
    );
    assert!(out[0].1, "offroad applies to a valid vehicle");
    out[0].0
}

#[test]
fn a_corner_ten_centimetres_past_the_edge_is_off_road() {
    assert!(offroad(-0.1));
    assert!(!offroad(0.1));
}

fn episode(
    sdc: mdgsim_env::scenario::Track,
    others: Vec<mdgsim_env::scenario::Track>,
    controller: Controller,
) -> (Simulator, AgentSummary) {
    let steps = 91;
    let mut tracks = vec![sdc];
    tracks.extend(others);
    let s = straight_road(tracks, steps);
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller,
        ..Default::default()
    };
    let mut sim = Simulator::new(Arc::new(s), config).unwrap();
    sim.run_to_end().unwrap();
    let summary = sim.summary(0);
    (sim, summary)
}

#[test]
fn being_rear_ended_is_not_at_fault() {
    // The SDC stands still; a log car drives into it from behind.
    let sdc = cruising(1, 60.0, 0.0, 0.0, 0.0, 4.5, 91);
    let chaser = cruising(2, 0.0, 0.0, 0.0, 10.0, 4.5, 91);
    let (_, s) = episode(sdc, vec![chaser], Controller::Static);
    assert!(s.collided && s.at_fault_with.is_none());
}
