//! nuPlan's closed-loop score, one rule at a time, on hand-built episodes
//! with known answers, and the logged expert on the built-in scenarios.

use crate::common;

use std::sync::Arc;

use common::scenes::{cruising, straight_road};
use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::metrics::NuplanScore;
use mdgsim_env::metrics::nuplan::{ComfortLimits, ComfortSeries};
use mdgsim_env::scenario::{ObjectType, Track};
use mdgsim_env::sim::{Controller, Selector, SimConfig, Simulator};

/// Runs the SDC (track 0) under `controller` against log-replayed others on
/// the straight road and scores it.
fn score(sdc: Track, others: Vec<Track>, controller: Controller) -> NuplanScore {
    let mut tracks = vec![sdc];
    tracks.extend(others);
    let s = straight_road(tracks, 91);
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller,
        ..Default::default()
    };
    let mut sim = Simulator::new(Arc::new(s), config).unwrap();
    sim.run_to_end().unwrap();
    sim.nuplan_score(0, &ComfortLimits::default())
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-4
}

#[test]
fn a_clean_drive_scores_one_on_every_component() {
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![],
        Controller::Log,
    );
    assert_eq!(s.cls(), 1.0, "{s:?}");
    assert!(!s.collided && s.min_ttc_s.is_infinite());
    assert!(close(s.ego_progress_m.unwrap(), 80.0) && close(s.expert_progress_m.unwrap(), 80.0));
    assert!(s.ade_m.unwrap() < 1e-4);
}

#[test]
fn comfort_filters_before_checking_and_bounds_jerk_magnitude() {
    // Speed noise of +-0.15 m/s every step: raw differences reach 3 m/s^2
    // and 60 m/s^3, the filtered series stay within bounds.
    let mut t = cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91);
    for (k, st) in t.states.iter_mut().enumerate() {
        st.vx += if k % 2 == 0 { 0.15 } else { -0.15 };
    }
    let c = ComfortSeries::of(&t.states).unwrap();
    assert!(c.comfortable(&ComfortLimits::default()), "{:?}", c.lon_jerk);
    // A braking step of 6 m/s^2 over 1 s fails the acceleration bound.
    let mut b = cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 40);
    for (k, st) in b.states.iter_mut().enumerate().skip(20).take(10) {
        st.vx = 10.0 - 0.6 * (k - 19) as f32;
    }
    for st in b.states.iter_mut().skip(30) {
        st.vx = 4.0;
    }
    let c = ComfortSeries::of(&b.states).unwrap();
    assert!(c.lon_accel.iter().any(|&a| a < -4.05));
    assert!(!c.comfortable(&ComfortLimits::default()));
    // The same brake at 3 m/s^2 passes acceleration but its jerk
    // magnitude limit alone can fail it.
    let strict = ComfortLimits {
        jerk: 1.0,
        ..Default::default()
    };
    let mut g = cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 40);
    for (k, st) in g.states.iter_mut().enumerate().skip(20).take(10) {
        st.vx = 10.0 - 0.3 * (k - 19) as f32;
    }
    for st in g.states.iter_mut().skip(30) {
        st.vx = 7.0;
    }
    let c = ComfortSeries::of(&g.states).unwrap();
    assert!(c.comfortable(&ComfortLimits::default()));
    assert!(!c.comfortable(&strict), "jerk magnitude is checked");
}

#[test]
fn progress_is_a_ratio_with_a_two_metre_floor() {
    // The expert creeps 8 m (1 m/s); a static ego scores max(0, 2) / 8
    // (and stopping dead from 1 m/s in one step is not comfortable).
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 1.0, 4.5, 91),
        vec![],
        Controller::Static,
    );
    assert!(
        close(s.components.ego_progress_along_expert_route, 0.25),
        "{s:?}"
    );
    assert_eq!(s.components.ego_is_making_progress, 1.0);
    assert_eq!(s.components.ego_is_comfortable, 0.0);
    assert!(
        close(s.cls(), (5.0 * 0.25 + 5.0 + 4.0) / 16.0),
        "{}",
        s.cls()
    );
    // An expert that moves under 2 m: any ego scores 1.
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 0.2, 4.5, 91),
        vec![],
        Controller::Static,
    );
    assert_eq!(s.components.ego_progress_along_expert_route, 1.0);
    // An expert at 10 m/s and a static ego: below 0.2, no progress, CLS 0.
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![],
        Controller::Static,
    );
    assert!(s.components.ego_progress_along_expert_route < 0.2 && s.cls() == 0.0);
}

#[test]
fn driving_against_the_lane_scores_one_half_zero() {
    // nuPlan sums 11 one-step progresses (1.1 s at 10 Hz).
    for (speed, want) in [(1.7f32, 1.0f32), (2.0, 0.5), (5.6, 0.0)] {
        let sdc = cruising(1, 60.0, 0.0, std::f32::consts::PI, speed, 4.5, 91);
        let s = score(sdc, vec![], Controller::ConstantVelocity);
        assert!(
            close(s.min_directional_progress_m, -1.1 * speed),
            "{}",
            s.min_directional_progress_m
        );
        assert_eq!(
            s.components.driving_direction_compliance, want,
            "{speed} m/s against the lane"
        );
    }
}

#[test]
fn at_fault_collisions_follow_nuplan_classes() {
    // Into a stopped car ahead: at fault (stopped track), vehicle: 0.
    let stopped = cruising(2, 60.0, 0.0, 0.0, 0.0, 4.5, 91);
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![stopped],
        Controller::ConstantVelocity,
    );
    assert!(
        s.collided
            && s.at_fault_collisions == [0, 1, 0]
            && s.components.no_at_fault_collisions == 0.0
    );
    assert_eq!(s.components.time_to_collision_within_bound, 0.0);
    assert_eq!(s.cls(), 0.0);
    // Rear-ended while stopped: not at fault.
    let chaser = cruising(2, 0.0, 0.0, 0.0, 10.0, 4.5, 91);
    let s = score(
        cruising(1, 60.0, 0.0, 0.0, 0.0, 4.5, 91),
        vec![chaser],
        Controller::Static,
    );
    assert!(s.collided && !s.at_fault() && s.components.no_at_fault_collisions == 1.0);
    // A static object ahead counts once (threshold 1): 1 - 1 / 2.
    let mut cone = cruising(2, 60.0, 0.0, 0.0, 0.0, 0.5, 91);
    cone.object_type = ObjectType::Other;
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![cone],
        Controller::ConstantVelocity,
    );
    assert_eq!(s.at_fault_collisions, [0, 0, 1]);
    assert!(close(s.components.no_at_fault_collisions, 0.5));
    // Side by side in one lane, the other drifting in: lateral, in one
    // lane, not at fault.
    let mut side = cruising(2, 2.0, 2.3, 0.0, 10.0, 4.5, 91);
    for (k, st) in side.states.iter_mut().enumerate() {
        st.y = (2.3 - 0.02 * k as f32).max(1.5);
    }
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        vec![side],
        Controller::ConstantVelocity,
    );
    assert!(s.collided && !s.at_fault(), "{s:?}");
}

#[test]
fn drivable_area_allows_thirty_centimetres() {
    // Edges at y = +-4; a 2 m wide car centred at y = 3.2 has corners
    // 0.2 m past the edge (compliant), at 3.5 0.5 m (not).
    let s = score(
        cruising(1, 0.0, 3.2, 0.0, 10.0, 4.5, 91),
        vec![],
        Controller::Log,
    );
    assert!(
        close(s.max_drivable_violation_m, 0.2) && s.components.drivable_area_compliance == 1.0,
        "{s:?}"
    );
    let s = score(
        cruising(1, 0.0, 3.5, 0.0, 10.0, 4.5, 91),
        vec![],
        Controller::Log,
    );
    assert!(close(s.max_drivable_violation_m, 0.5) && s.components.drivable_area_compliance == 0.0);
    assert_eq!(s.cls(), 0.0);
}

#[test]
fn ttc_looks_ahead_three_seconds_and_skips_a_stopped_ego() {
    // The ego's log keeps its distance to a lead at 5 m/s but reports 10
    // m/s: under constant velocities it closes at 5 m/s on every step.
    let follow = |gap_centres: f32| {
        let lead = cruising(2, gap_centres, 0.0, 0.0, 5.0, 4.5, 91);
        let mut ego = cruising(1, 0.0, 0.0, 0.0, 5.0, 4.5, 91);
        for st in &mut ego.states {
            st.vx = 10.0;
        }
        score(ego, vec![lead], Controller::Log)
    };
    // Bumper gap 10.5 m: TTC 2.1 s, passes.
    let s = follow(15.0);
    assert!(
        close(s.min_ttc_s, 2.1) && s.components.time_to_collision_within_bound == 1.0,
        "{s:?}"
    );
    // Bumper gap 2.5 m: TTC 0.5 s, fails.
    let s = follow(7.0);
    assert!(
        close(s.min_ttc_s, 0.5)
            && s.components.time_to_collision_within_bound == 0.0
            && !s.collided,
        "{s:?}"
    );
    // Gap 40 m: beyond the 3 s horizon.
    assert!(follow(44.5).min_ttc_s.is_infinite());
    // A stopped ego with a car driving at it head-on: skipped while stopped.
    let oncoming = cruising(2, 40.0, 0.0, std::f32::consts::PI, 1.0, 4.5, 91);
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 0.0, 4.5, 91),
        vec![oncoming],
        Controller::Static,
    );
    assert!(s.min_ttc_s.is_infinite());
}

#[test]
fn speed_limit_compliance_integrates_overspeed() {
    // 1.115 m/s over the 15 m/s limit all the way: 0.5.
    let s = score(
        cruising(1, 0.0, 0.0, 0.0, 16.115, 4.5, 91),
        vec![],
        Controller::Log,
    );
    assert!(
        close(s.components.speed_limit_compliance, 0.5),
        "{}",
        s.components.speed_limit_compliance
    );
    assert!(close(s.cls(), 14.0 / 16.0));
}

/// The logged expert on held-out built-in seeds, replayed in its own log:
/// nuPlan's expert scores 0.935 CLS-NR on Val14; ours must reach 0.90.
#[test]
fn the_logged_expert_scores_as_nuplans_does() {
    let mut total = 0.0f64;
    let mut n = 0usize;
    for family in Family::ALL {
        for seed in 1000..1010 {
            let s = Arc::new(generate(family, seed));
            let config = SimConfig {
                controlled: vec![Selector::Sdc],
                controller: Controller::Log,
                ..Default::default()
            };
            let mut sim = Simulator::new(s.clone(), config).unwrap();
            sim.run_to_end().unwrap();
            let sdc = s.sdc_track_index.unwrap();
            let sc = sim.nuplan_score(sdc, &ComfortLimits::default());
            total += f64::from(sc.cls());
            n += 1;
        }
    }
    let mean = total / n as f64;
    assert!(mean >= 0.90, "expert CLS-NR {mean:.3}");
}
