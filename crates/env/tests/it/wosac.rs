//! Sim Agents submissions: the official test submission reads, passes the
//! official validity checks against its scenario and round-trips; each
//! broken rule is an error naming the scenario, rollout and object.

use crate::common::fixture;

use mdgsim_env::load_scenario;
use mdgsim_env::wosac::{self, ROLLOUTS, SIM_STEPS, Submission};

fn official() -> Option<(Submission, mdgsim_env::scenario::Scenario)> {
    let sub = fixture("wosac/test_submission.binproto")?;
    let scen = fixture("womd/motion_data_one_scenario.tfrecord")?;
    Some((
        wosac::read_submission(&sub).unwrap(),
        load_scenario(&scen, None, 0).unwrap(),
    ))
}

#[test]
fn the_official_test_submission_reads_validates_and_round_trips() {
    let Some((sub, scenario)) = official() else {
        return;
    };
    assert_eq!(sub.scenario_rollouts.len(), 1);
    let r = &sub.scenario_rollouts[0];
    assert_eq!(r.scenario_id, "637f20cafde22ff8");
    assert_eq!(r.joint_scenes.len(), ROLLOUTS);
    assert_eq!(
        wosac::sim_agent_ids(&scenario).len(),
        50,
        "the scenario has 50 sim agents"
    );
    assert!(
        r.joint_scenes
            .iter()
            .all(|j| j.simulated_trajectories.len() == 50)
    );
    assert!(
        r.joint_scenes[0]
            .simulated_trajectories
            .iter()
            .all(|t| t.center_x.len() == SIM_STEPS)
    );
    wosac::validate_rollouts(r, &scenario, "test_submission", 0).unwrap();
    let back = wosac::decode_submission(&wosac::encode_submission(&sub), "again").unwrap();
    assert_eq!(back, sub);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("copy.binproto");
    wosac::write_submission(&path, &sub).unwrap();
    assert_eq!(wosac::read_submission(&path).unwrap(), sub);
}

#[test]
fn each_broken_rule_names_its_place() {
    let Some((sub, scenario)) = official() else {
        return;
    };
    let check = |edit: &dyn Fn(&mut wosac::proto::ScenarioRollouts), want: &[&str]| {
        let mut r = sub.scenario_rollouts[0].clone();
        edit(&mut r);
        let e = wosac::validate_rollouts(&r, &scenario, "sub.binproto", 0)
            .unwrap_err()
            .to_string();
        for w in want {
            assert!(e.contains(w), "{e:?} lacks {w:?}");
        }
    };
    check(
        &|r| {
            r.joint_scenes.pop();
        },
        &[
            "sub.binproto",
            "expected 32 joint scenes, got 31",
            "637f20cafde22ff8",
        ],
    );
    check(
        &|r| {
            r.joint_scenes[3].simulated_trajectories.pop();
        },
        &["joint_scenes[3]", "missing [", "50 sim agents"],
    );
    check(
        &|r| {
            r.joint_scenes[5].simulated_trajectories[0].object_id = 999_999;
        },
        &["joint_scenes[5]", "not sim agents [999999]"],
    );
    check(
        &|r| {
            let t = r.joint_scenes[7].simulated_trajectories[1].clone();
            r.joint_scenes[7].simulated_trajectories[0] = t;
        },
        &["joint_scenes[7]", "twice"],
    );
    check(
        &|r| {
            r.joint_scenes[2].simulated_trajectories[4].heading.pop();
        },
        &[
            "joint_scenes[2].simulated_trajectories[4].heading",
            "expected 80 steps, got 79",
        ],
    );
    let id = sub.scenario_rollouts[0].joint_scenes[9].simulated_trajectories[6].object_id;
    check(
        &|r| {
            r.joint_scenes[9].simulated_trajectories[6].center_y[12] = f32::NAN;
        },
        &[
            "joint_scenes[9].simulated_trajectories[6].center_y",
            &format!("object {id}: step 12 is NaN"),
        ],
    );
    check(
        &|r| {
            r.scenario_id = "other".into();
        },
        &["scenario_id", "\"other\""],
    );
}

#[test]
fn bad_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.binproto");
    let e = wosac::read_submission(&missing).unwrap_err().to_string();
    assert!(
        e.contains("none.binproto") && e.contains("no such file"),
        "{e}"
    );
    let junk = dir.path().join("junk.binproto");
    std::fs::write(&junk, [0xff, 0xff, 0xff]).unwrap();
    let e = wosac::read_submission(&junk).unwrap_err().to_string();
    assert!(
        e.contains("junk.binproto") && e.contains("not a SimAgentsChallengeSubmission"),
        "{e}"
    );
}

/// The official scores of the test submission (`../shared/data/wosac/*.json`).
fn official_scores(config: &str) -> Option<serde_json::Value> {
    let p = fixture(&format!(
        "wosac/637f20cafde22ff8__test_submission__{config}.json"
    ))?;
    Some(serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
}

#[test]
fn kinematic_and_interaction_likelihoods_and_ade_match_the_official_scores() {
    let Some((sub, scenario)) = official() else {
        return;
    };
    assert_eq!(
        wosac::metrics::eval_object_ids(&scenario),
        [1675, 1676, 2320, 2406]
    );
    for (name, config) in [
        ("challenge_2024", wosac::MetricsConfig::challenge_2024()),
        ("challenge_2025", wosac::MetricsConfig::challenge_2025()),
    ] {
        let Some(want) = official_scores(name) else {
            return;
        };
        let got = wosac::scenario_metrics(&scenario, &sub.scenario_rollouts[0], &config).unwrap();
        let m = &want["metrics"];
        for (field, value) in [
            ("average_displacement_error", got.average_displacement_error),
            (
                "min_average_displacement_error",
                got.min_average_displacement_error,
            ),
            ("linear_speed_likelihood", got.linear_speed_likelihood),
            (
                "linear_acceleration_likelihood",
                got.linear_acceleration_likelihood,
            ),
            ("angular_speed_likelihood", got.angular_speed_likelihood),
            (
                "angular_acceleration_likelihood",
                got.angular_acceleration_likelihood,
            ),
            (
                "distance_to_nearest_object_likelihood",
                got.distance_to_nearest_object_likelihood,
            ),
            (
                "collision_indication_likelihood",
                got.collision_indication_likelihood,
            ),
            ("simulated_collision_rate", got.simulated_collision_rate),
        ] {
            let w = m[field].as_f64().unwrap();
            let d = (f64::from(value) - w).abs();
            // The bound is 1e-4; every field but the distance to
            // the nearest object is within the 1e-6 mark (that one is 2.7e-5
            // off: some box-distance arithmetic still differs in f32).
            let tol = if field == "distance_to_nearest_object_likelihood" {
                1e-4
            } else {
                1e-6
            };
            eprintln!("{name} {field}: {value} vs official {w} (|d| {d:.2e})");
            assert!(d < tol, "{name} {field}: {value} vs official {w}");
        }
    }
}

#[test]
fn histogram_edges_are_the_official_f32_values() {
    let Some(p) = fixture("wosac/config_edges.json") else {
        return;
    };
    let all: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let c = wosac::MetricsConfig::challenge_2025();
    for (name, f) in [
        ("linear_speed", c.linear_speed),
        ("linear_acceleration", c.linear_acceleration),
        ("angular_speed", c.angular_speed),
        ("angular_acceleration", c.angular_acceleration),
        ("distance_to_nearest_object", c.distance_to_nearest_object),
        ("time_to_collision", c.time_to_collision),
        ("distance_to_road_edge", c.distance_to_road_edge),
    ] {
        let want: Vec<f32> = all["challenge_2025"][name]["edges_f32"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect();
        assert_eq!(f.edges(), want, "{name}");
    }
}
