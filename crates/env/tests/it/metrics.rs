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
fn driving_against_the_lane_direction_scores_1_then_half_then_0() {
    for (metres_per_second, want) in [(1.9f32, 1.0f32), (2.1, 0.5), (6.5, 0.0)] {
        let sdc = cruising(
            1,
            60.0,
            0.0,
            std::f32::consts::PI,
            metres_per_second,
            4.5,
            91,
        );
        let (_, s) = episode(sdc, vec![], Controller::ConstantVelocity);
        assert!(
            (s.max_wrong_way_1s - metres_per_second).abs() < 1e-3,
            "{}",
            s.max_wrong_way_1s
        );
        assert_eq!(
            s.direction_compliance(),
            want,
            "{metres_per_second} m against the lane in 1 s"
        );
    }
}

#[test]
fn closed_loop_score_of_known_episodes() {
    // Replaying its own constant-speed log below the limit: a perfect score.
    let (_, s) = episode(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![],
        Controller::ConstantVelocity,
    );
    assert!(!s.collided && !s.offroad && s.comfortable && s.min_ttc.is_infinite());
    assert_eq!(s.progress_ratio(), 1.0);
    assert_eq!(s.speed_limit_score, 1.0);
    assert!((s.closed_loop_score() - 1.0).abs() < 1e-6);
    assert!(s.ade.unwrap() < 1e-3 && s.goal_reached);

    // 1.115 m/s over the 15 m/s limit all the way: speed score 0.5, CLS (5 + 5 + 4 * 0.5 + 2) / 16.
    let (_, s) = episode(
        cruising(1, 0.0, 0.0, 0.0, 16.115, 4.5, 91),
        vec![],
        Controller::ConstantVelocity,
    );
    assert!(
        (s.speed_limit_score - 0.5).abs() < 1e-3,
        "{}",
        s.speed_limit_score
    );
    assert!(
        (s.closed_loop_score() - 14.0 / 16.0).abs() < 1e-3,
        "{}",
        s.closed_loop_score()
    );

    // Driving into a stopped car ahead: an at-fault collision zeroes the score.
    let stopped = cruising(2, 60.0, 0.0, 0.0, 0.0, 4.5, 91);
    let (_, s) = episode(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![stopped],
        Controller::ConstantVelocity,
    );
    assert!(s.collided);
    assert_eq!(s.at_fault_with, Some(ObjectType::Vehicle));
    assert!(s.min_ttc < 0.95);
    assert_eq!(s.closed_loop_score(), 0.0);

    // Static at the start while the log drives on: no progress, score 0.
    let (_, s) = episode(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![],
        Controller::Static,
    );
    assert!(s.progress_ratio() < 0.2);
    assert_eq!(s.closed_loop_score(), 0.0);
}

#[test]
fn being_rear_ended_is_not_at_fault() {
    // The SDC stands still; a log car drives into it from behind.
    let sdc = cruising(1, 60.0, 0.0, 0.0, 0.0, 4.5, 91);
    let chaser = cruising(2, 0.0, 0.0, 0.0, 10.0, 4.5, 91);
    let (_, s) = episode(sdc, vec![chaser], Controller::Static);
    assert!(s.collided && s.at_fault_with.is_none());
}
