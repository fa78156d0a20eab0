//! Property tests (proptest) of geometry and dynamics: for any input in
//! range, angles wrap into `(-pi, pi]`, box overlap is symmetric and
//! reflexive, a point on a path projects back to its arc length, clipped
//! actions stay in bounds, and an expert action reproduces a feasible
//! next state.

use mdgsim_env::dynamics::DynamicsModel;
use mdgsim_env::geometry::{Path, box_corners, boxes_overlap, point_in_polygon, wrap_angle};
use mdgsim_env::scenario::TrackState;
use proptest::prelude::*;

const PI: f32 = std::f32::consts::PI;

fn state(x: f32, y: f32, heading: f32, speed: f32) -> TrackState {
    TrackState {
        x,
        y,
        z: 0.0,
        heading,
        vx: speed * heading.cos(),
        vy: speed * heading.sin(),
        length: 4.5,
        width: 2.0,
        height: 1.5,
        valid: true,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn angles_wrap_into_the_half_open_circle(a in -1000.0f32..1000.0) {
        let w = wrap_angle(a);
        prop_assert!(w > -PI - 1e-5 && w <= PI + 1e-5, "{a} -> {w}");
        let turns = (a - w) / (2.0 * PI);
        prop_assert!((turns - turns.round()).abs() < 1e-3, "{a} - {w} is not whole turns");
    }

    #[test]
    fn box_overlap_is_symmetric_and_a_box_overlaps_itself(
        a in (-20.0f32..20.0, -20.0f32..20.0, -4.0f32..4.0, 0.5f32..8.0, 0.5f32..3.0),
        b in (-20.0f32..20.0, -20.0f32..20.0, -4.0f32..4.0, 0.5f32..8.0, 0.5f32..3.0),
    ) {
        let (a, b) = ([a.0, a.1, a.2, a.3, a.4], [b.0, b.1, b.2, b.3, b.4]);
        prop_assert_eq!(boxes_overlap(a, b), boxes_overlap(b, a));
        prop_assert!(boxes_overlap(a, a));
        // A box contains its centre; a box whose centre lies inside another overlaps it.
        let corners = box_corners(a[0], a[1], a[2], a[3], a[4]);
        prop_assert!(point_in_polygon([a[0], a[1]], &corners));
        if point_in_polygon([b[0], b[1]], &corners) {
            prop_assert!(boxes_overlap(a, b));
        }
    }

    #[test]
    fn a_point_on_a_path_projects_back_to_its_arc_length(
        turns in proptest::collection::vec(-0.6f32..0.6, 1..6),
        seg in 2.0f32..20.0,
        frac in 0.0f32..1.0,
    ) {
        let (mut x, mut y, mut h) = (0.0f32, 0.0f32, 0.0f32);
        let mut pts = vec![[x, y]];
        for t in &turns {
            h += t;
            x += seg * h.cos();
            y += seg * h.sin();
            pts.push([x, y]);
        }
        let path = Path::new(pts).expect("a path of distinct points");
        let s = frac * path.length();
        let p = path.at(s, false);
        let proj = path.project(p.x, p.y, None);
        prop_assert!(proj.lateral.abs() < 1e-2, "lateral {}", proj.lateral);
        let q = path.at(proj.s, false);
        prop_assert!((q.x - p.x).hypot(q.y - p.y) < 1e-2, "{s} projected to {}", proj.s);
    }

    #[test]
    fn clipped_actions_stay_in_bounds(
        model in 0usize..3,
        a in proptest::array::uniform4(-100.0f32..100.0),
    ) {
        let m: DynamicsModel = DynamicsModel::NORMALISABLE[model].parse().unwrap();
        let (lo, hi) = m.bounds();
        let c = m.clip(&a);
        for i in 0..m.action_dim() {
            prop_assert!(lo[i] <= c[i] && c[i] <= hi[i]);
        }
    }

    #[test]
    fn an_expert_action_reproduces_a_feasible_next_state(
        model in 0usize..3,
        start in (-50.0f32..50.0, -50.0f32..50.0, -3.0f32..3.0, 0.5f32..25.0),
        a in proptest::array::uniform4(-0.5f32..0.5),
    ) {
        let m: DynamicsModel = DynamicsModel::NORMALISABLE[model].parse().unwrap();
        let s = state(start.0, start.1, start.2, start.3);
        // A next state reached by an action well inside the bounds.
        let (lo, hi) = m.bounds();
        let mut act = [0.0f32; 4];
        for i in 0..m.action_dim() {
            act[i] = 0.5 * (lo[i] + hi[i]) + a[i] * (hi[i] - lo[i]) * 0.5;
        }
        let next = m.step(&s, &act);
        let again = m.step(&s, &m.expert_action(&s, &next));
        prop_assert!((again.x - next.x).hypot(again.y - next.y) < 5e-3,
            "{}: ({}, {}) vs ({}, {})", m.name(), again.x, again.y, next.x, next.y);
        prop_assert!(wrap_angle(again.heading - next.heading).abs() < 5e-3);
    }
}
