//! IDM behaviour on hand-built scenes: car following, stopping, signals,
//! stop signs, yielding to crossing traffic.

use crate::common;

use std::sync::Arc;

use common::scenes::{cruising, edge, lane, line, straight_road};
use mdgsim_env::idm::IdmParams;
use mdgsim_env::scenario::*;
use mdgsim_env::sim::{Controller, Selector, SimConfig, Simulator};

fn idm_on(track_ids: Vec<i64>) -> SimConfig {
    SimConfig {
        controlled: vec![Selector::TrackIds(track_ids)],
        controller: Controller::Idm,
        ..Default::default()
    }
}

fn run(sim: &mut Simulator, mut each: impl FnMut(&Simulator)) {
    while !sim.done() {
        sim.step(&[], &[], None).unwrap();
        each(sim);
    }
}

/// Gap from the follower's front bumper to the leader's rear bumper (along x).
fn gap(f: &TrackState, l: &TrackState) -> f32 {
    (l.x - 0.5 * l.length) - (f.x + 0.5 * f.length)
}

#[test]
fn follower_converges_to_the_equilibrium_gap_behind_a_slower_leader() {
    let steps = 900;
    let s = straight_road(
        vec![
            cruising(1, 0.0, 0.0, 0.0, 14.0, 4.5, steps),
            cruising(2, 40.0, 0.0, 0.0, 8.0, 4.5, steps),
        ],
        steps,
    );
    let mut sim = Simulator::new(Arc::new(s), idm_on(vec![1])).unwrap();
    let mut collided = false;
    run(&mut sim, |sim| collided |= sim.metrics().collision[0]);
    assert!(!collided);
    let st = sim.states();
    let p = IdmParams::default();
    let want = p.equilibrium_gap(8.0, 15.0);
    let got = gap(&st[0], &st[1]);
    assert!(
        (got - want).abs() <= 0.05 * want,
        "gap {got:.2} m, equilibrium {want:.2} m"
    );
    assert!((st[0].vx - 8.0).abs() < 0.1, "speed {}", st[0].vx);
}

#[test]
fn stops_behind_a_stopped_vehicle_at_the_minimum_gap_without_overlap() {
    let steps = 400;
    let s = straight_road(
        vec![
            cruising(1, 0.0, 0.0, 0.0, 15.0, 4.5, steps),
            cruising(2, 150.0, 0.0, 0.0, 0.0, 4.5, steps),
        ],
        steps,
    );
    let mut sim = Simulator::new(Arc::new(s), idm_on(vec![1])).unwrap();
    let mut min_gap = f32::MAX;
    run(&mut sim, |sim| {
        assert!(!sim.metrics().collision[0], "overlap at step {}", sim.t());
        min_gap = min_gap.min(gap(&sim.states()[0], &sim.states()[1]));
    });
    let st = sim.states();
    let g = gap(&st[0], &st[1]);
    assert!(st[0].vx.abs() < 0.05, "still moving at {}", st[0].vx);
    let s0 = IdmParams::default().min_gap;
    assert!(
        g >= 0.9 * s0 && g <= s0 + 0.3,
        "stopped at a gap of {g:.3} m (s0 = {s0})"
    );
    assert!(min_gap > 0.0);
}

#[test]
fn stops_before_a_red_signal_and_goes_on_green() {
    let steps = 500;
    let mut s = straight_road(vec![cruising(1, 0.0, 0.0, 0.0, 12.0, 4.5, steps)], steps);
    let green_at = 300;
    s.dynamic_map_states = (0..steps)
        .map(|t| DynamicMapState {
            lane_states: vec![SignalLaneState {
                lane_id: 2,
                state: if t < green_at {
                    SignalState::Stop
                } else {
                    SignalState::Go
                },
                stop_point: MapPoint::new(100.0, 0.0, 0.0),
            }],
        })
        .collect();
    let mut sim = Simulator::new(Arc::new(s), idm_on(vec![1])).unwrap();
    let mut front_before_green = f32::MIN;
    let mut speed_at_green = f32::MAX;
    run(&mut sim, |sim| {
        let st = sim.states()[0];
        if sim.t() < green_at {
            front_before_green = front_before_green.max(st.x + 0.5 * st.length);
        }
        if sim.t() == green_at {
            speed_at_green = st.vx;
        }
    });
    assert!(
        front_before_green <= 100.0,
        "front bumper reached x = {front_before_green}"
    );
    assert!(
        front_before_green > 95.0,
        "stopped too early, at {front_before_green}"
    );
    assert!(speed_at_green < 0.05);
    assert!(
        sim.states()[0].x > 150.0,
        "did not go on green: x = {}",
        sim.states()[0].x
    );
}

#[test]
fn stops_at_a_stop_sign_then_proceeds() {
    let steps = 400;
    let mut s = straight_road(vec![cruising(1, 0.0, 0.0, 0.0, 12.0, 4.5, steps)], steps);
    s.map.stop_signs.push(StopSign {
        id: 30,
        controlled_lanes: vec![1],
        position: MapPoint::new(100.0, -3.0, 0.0),
    });
    let mut sim = Simulator::new(Arc::new(s), idm_on(vec![1])).unwrap();
    let mut stopped_near_line = false;
    run(&mut sim, |sim| {
        let st = sim.states()[0];
        let front = st.x + 0.5 * st.length;
        if st.vx < 0.3 && front > 95.0 && front <= 100.0 {
            stopped_near_line = true;
        }
    });
    assert!(stopped_near_line, "never stopped before the line");
    assert!(
        sim.states()[0].x > 200.0,
        "did not proceed: x = {}",
        sim.states()[0].x
    );
}

#[test]
fn yields_to_a_crossing_vehicle_in_its_corridor() {
    let steps = 400;
    // Crossing road along +y at x = 80; a slow crosser occupies the corridor from 2.5 s to 9.5 s.
    let crosser = cruising(2, 80.0, -6.0, std::f32::consts::FRAC_PI_2, 1.0, 4.5, steps);
    let mut s = straight_road(
        vec![cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, steps), crosser],
        steps,
    );
    s.map.lanes.push(lane(
        3,
        &line((80.0, -60.0), (80.0, 60.0), 2.0),
        10.0,
        vec![],
        vec![],
    ));
    s.map.road_edges.clear();
    s.map
        .road_edges
        .push(edge(12, &line((-60.0, -4.0), (2010.0, -4.0), 5.0)));
    let mut sim = Simulator::new(Arc::new(s), idm_on(vec![1])).unwrap();
    let mut min_speed = f32::MAX;
    run(&mut sim, |sim| {
        assert!(!sim.metrics().collision[0], "collided at step {}", sim.t());
        min_speed = min_speed.min(sim.states()[0].vx);
    });
    assert!(
        min_speed < 3.0,
        "never slowed for the crossing vehicle (min speed {min_speed})"
    );
    assert!(sim.states()[0].x > 150.0, "stuck behind the crossing");
}

#[test]
fn per_agent_parameters_override_the_default() {
    let steps = 400;
    let s = straight_road(vec![cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, steps)], steps);
    let config = SimConfig {
        idm_overrides: vec![(
            1,
            IdmParams {
                desired_speed: Some(6.0),
                ..Default::default()
            },
        )],
        ..idm_on(vec![1])
    };
    let mut sim = Simulator::new(Arc::new(s), config).unwrap();
    run(&mut sim, |_| {});
    assert!(
        (sim.states()[0].vx - 6.0).abs() < 0.05,
        "{}",
        sim.states()[0].vx
    );
    assert!(
        Simulator::new(
            Arc::new(straight_road(
                vec![cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91)],
                91
            )),
            SimConfig {
                idm_overrides: vec![(77, IdmParams::default())],
                ..idm_on(vec![1])
            }
        )
        .is_err()
    );
}

#[test]
fn lane_context_agrees_with_the_separate_queries() {
    use mdgsim_env::builtin::{Family, generate};
    use mdgsim_env::lanes::LaneIndex;
    for fam in Family::ALL {
        let s = generate(fam, 3);
        let lanes = LaneIndex::new(&s.map);
        let mut hits = 0;
        for track in &s.tracks {
            for st in track.states.iter().filter(|st| st.valid) {
                for dh in [0.0f32, 0.5, 3.0] {
                    let h = st.heading + dh;
                    let (lane, dir) = lanes.lane_context(st.x, st.y, h);
                    assert_eq!(lane, lanes.nearest_lane(st.x, st.y, h).map(|l| l.0));
                    assert_eq!(dir, lanes.nearest_centreline(st.x, st.y).map(|c| c.2));
                    hits += lane.is_some() as usize;
                }
            }
        }
        assert!(hits > 100, "{fam:?}: {hits} matches");
    }
}

/// The lane queries (grid, then a box test before each projection) give
/// what projecting onto every segment of every lane gives: at the tracks'
/// poses, at random points near the lanes, and at points placed at about
/// the match distance or a half width from a segment, on its normal.
#[test]
fn lane_queries_agree_with_projecting_onto_every_segment() {
    use mdgsim_env::builtin::{Family, generate};
    use mdgsim_env::geometry::wrap_angle;
    use mdgsim_env::lanes::{LaneIndex, MATCH_DISTANCE_M, MATCH_HEADING_RAD};
    use mdgsim_env::rng::Rng;
    // Also far from the origin, where f32 spacing is 6 cm.
    for (fam, shift) in Family::ALL
        .into_iter()
        .flat_map(|f| [(f, 0.0f32), (f, 9.0e5)])
    {
        let s = generate(fam, 1);
        let mut map = s.map.clone();
        for l in &mut map.lanes {
            for q in &mut l.polyline {
                q.x += shift;
            }
        }
        let lanes = LaneIndex::new(&map);
        // Every (lane, segment) with its projection, in index order.
        let all = |x: f32, y: f32| {
            let mut out = Vec::new();
            for (lane, l) in lanes.lanes.iter().enumerate() {
                for seg in 0..l.path.points().len().saturating_sub(1) {
                    out.push((lane, seg, l.path.project(x, y, Some((seg, seg)))));
                }
            }
            out
        };
        let inside = |lane: usize, pr: &mdgsim_env::geometry::Projection| {
            let p = &lanes.lanes[lane].path;
            pr.s > 0.0 && pr.s < p.length() || pr.lateral.abs() < 0.5
        };
        let mut rng = Rng::new(11, fam as u64);
        let mut points: Vec<[f32; 3]> = s
            .tracks
            .iter()
            .flat_map(|t| t.states.iter().filter(|st| st.valid).step_by(7))
            .map(|st| [st.x + shift, st.y, st.heading])
            .collect();
        for l in &lanes.lanes {
            let pts = l.path.points();
            for w in pts.windows(2).step_by(3) {
                let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
                let len = dx.hypot(dy);
                let t = rng.unit();
                let (mx, my) = (w[0][0] + t * dx, w[0][1] + t * dy);
                let h = dy.atan2(dx);
                for off in [
                    MATCH_DISTANCE_M - 1e-4,
                    MATCH_DISTANCE_M,
                    MATCH_DISTANCE_M + 1e-4,
                    1.8,
                    -MATCH_DISTANCE_M,
                    rng.range(-8.0, 8.0),
                ] {
                    points.push([
                        mx - off * dy / len,
                        my + off * dx / len,
                        h + rng.range(-1.0, 1.0),
                    ]);
                }
            }
        }
        let (mut out, mut checked) = (Vec::new(), 0);
        for &[x, y, h] in &points {
            let segs = all(x, y);
            // lane_context: the smallest (distance, lane, segment) within
            // the match distance, and among them the heading-matched ones
            // inside the lane.
            let mut any: Option<(f32, usize, usize)> = None;
            let mut matched: Option<(f32, usize, usize)> = None;
            for &(lane, seg, pr) in &segs {
                let d = pr.lateral.abs();
                if d > MATCH_DISTANCE_M {
                    continue;
                }
                if any.is_none_or(|b| (d, lane, seg) < b) {
                    any = Some((d, lane, seg));
                }
                let dh = wrap_angle(lanes.lanes[lane].path.heading_on(pr.s, seg) - h).abs();
                if inside(lane, &pr)
                    && matched.is_none_or(|b| (d, lane, seg) < b)
                    && dh <= MATCH_HEADING_RAD
                {
                    matched = Some((d, lane, seg));
                }
            }
            let want = (
                matched.map(|b| b.1),
                any.map(|b| lanes.lanes[b.1].path.segment_direction(b.2)),
            );
            assert_eq!(lanes.lane_context(x, y, h), want, "{fam:?} at ({x}, {y})");
            checked += 1;
            assert_eq!(
                lanes.nearest_centreline(x, y).map(|c| (c.0, c.2)),
                any.map(|b| (b.1, lanes.lanes[b.1].path.segment_direction(b.2))),
                "{fam:?} at ({x}, {y})"
            );
            // lanes_containing: per lane its smallest (distance, s) within
            // the half width and inside the lane.
            for half in [1.75f32, MATCH_DISTANCE_M] {
                let mut want: Vec<(usize, f32, f32)> = Vec::new();
                for &(lane, _, pr) in &segs {
                    let d = pr.lateral.abs();
                    if d > half || !inside(lane, &pr) {
                        continue;
                    }
                    match want.iter_mut().find(|e| e.0 == lane) {
                        Some(e) if (d, pr.s) < (e.1, e.2) => *e = (lane, d, pr.s),
                        Some(_) => {}
                        None => want.push((lane, d, pr.s)),
                    }
                }
                want.sort_unstable_by_key(|e| e.0);
                lanes.lanes_containing(x, y, half, &mut out);
                assert_eq!(out, want, "{fam:?} at ({x}, {y}), half width {half}");
            }
        }
        assert!(checked > 500, "{fam:?}: {checked} points");
    }
}

/// `Route::toward` follows the lane graph to the reachable lane nearest a
/// goal and on past it: from the southern approach of the built-in
/// intersection, a goal in the western exit is reached through the left
/// turn, one in the northern exit straight through; the route then runs
/// past the goal, and a pose off every lane gets none.
#[test]
fn routes_toward_a_goal_follow_the_lane_graph_and_run_on() {
    use mdgsim_env::lanes::{LaneIndex, Route};
    let s = mdgsim_env::builtin::generate(mdgsim_env::builtin::Family::Intersection, 0);
    let index = LaneIndex::new(&s.map);
    let lane_of = |id: i64| index.lane_by_id(id).unwrap();
    // Arm 0 (south): the left-turn lane 110 at x = 1.85 heading north.
    let pose = [1.85, -60.0, std::f32::consts::FRAC_PI_2];
    let west = Route::toward(&index, pose, [-60.0, 1.85], 200.0).unwrap();
    let lanes: Vec<usize> = west.spans.iter().map(|sp| sp.lane).collect();
    assert!(
        lanes.contains(&lane_of(220)),
        "through the left turn: {lanes:?}"
    );
    assert!(
        west.path.length() > 60.0 + 16.0 + 60.0,
        "and on past the goal"
    );
    let pose = [5.55, -60.0, std::f32::consts::FRAC_PI_2];
    let north = Route::toward(&index, pose, [1.85, 60.0], 200.0).unwrap();
    let lanes: Vec<usize> = north.spans.iter().map(|sp| sp.lane).collect();
    assert!(lanes.contains(&lane_of(200)), "straight through: {lanes:?}");
    assert!(Route::toward(&index, [400.0, 400.0, 0.0], [0.0, 0.0], 200.0).is_none());
}
