//! Sim Agents submissions: the official test submission reads, passes the
//! official validity checks against its scenario and round-trips; each
//! broken rule is an error naming the scenario, rollout and object.

use crate::common::fixture;

use mdgsim_env::wosac::{self, ROLLOUTS, SIM_STEPS, Submission};

fn official() -> Option<(Submission, wosac::LogScene)> {
    let sub = fixture("wosac/test_submission.binproto")?;
    let scen = fixture("womd/motion_data_one_scenario.tfrecord")?;
    Some((
        wosac::read_submission(&sub).unwrap(),
        wosac::read_log_scenes(&scen, None).unwrap().remove(0).1,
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
        scenario.sim_agent_ids().len(),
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

/// Every field of the official `SimAgentMetrics` and buckets, from the
/// reference JSON of `config`, against ours.
fn compare(config: &str, got: &wosac::SimAgentMetrics, tol: f64) -> f64 {
    let Some(want) = official_scores(config) else {
        return 0.0;
    };
    let c = wosac::MetricsConfig::from_name(config).unwrap();
    let ours = serde_json::to_value(got).unwrap();
    let buckets = serde_json::to_value(wosac::bucketed(got, &c)).unwrap();
    let mut worst = 0.0f64;
    for (section, mine) in [("metrics", &ours), ("bucketed", &buckets)] {
        let fields = want[section].as_object().unwrap();
        for (field, w) in fields {
            if field == "scenario_id" {
                assert_eq!(mine[field], *w);
                continue;
            }
            let Some(v) = mine[field].as_f64() else {
                panic!("{config}: we have no {section}.{field}");
            };
            let d = (v - w.as_f64().unwrap()).abs();
            eprintln!("{config} {section}.{field}: {v} vs official {w} (|d| {d:.2e})");
            worst = worst.max(d);
            assert!(d < tol, "{config} {section}.{field}: {v} vs official {w}");
        }
        assert_eq!(
            fields.len(),
            mine.as_object().unwrap().len(),
            "{config} {section}: as many fields as the official"
        );
    }
    worst
}

#[test]
fn every_metric_matches_the_official_scores_in_every_config() {
    let Some((sub, scene)) = official() else {
        return;
    };
    assert_eq!(scene.eval_ids(), [1675, 1676, 2320, 2406]);
    let mut worst = 0.0f64;
    for name in ["challenge_2024", "challenge_2025", "testdata_test_config"] {
        let config = wosac::MetricsConfig::from_name(name).unwrap();
        let got = wosac::scenario_metrics(&scene, &sub.scenario_rollouts[0], &config).unwrap();
        worst = worst.max(compare(name, &got, 1e-6));
    }
    eprintln!("largest difference from the official scores: {worst:.2e}");
}

#[test]
fn a_written_submission_scores_the_same() {
    let Some((sub, scene)) = official() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("again.binproto");
    wosac::write_submission(&path, &sub).unwrap();
    let back = wosac::read_submission(&path).unwrap();
    let c = wosac::MetricsConfig::challenge_2025();
    assert_eq!(
        wosac::scenario_metrics(&scene, &back.scenario_rollouts[0], &c).unwrap(),
        wosac::scenario_metrics(&scene, &sub.scenario_rollouts[0], &c).unwrap()
    );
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

#[test]
fn a_submission_must_match_its_scenarios_and_be_whole() {
    let Some((sub, scene)) = official() else {
        return;
    };
    let c = wosac::MetricsConfig::challenge_2025();
    let scenes = [scene.clone()];
    assert_eq!(
        wosac::score_submission(&scenes, &sub, &c, "s.bin").unwrap()[0],
        wosac::scenario_metrics(&scene, &sub.scenario_rollouts[0], &c).unwrap()
    );
    let mut other = scene.clone();
    other.scenario_id = "other".into();
    let e = wosac::score_submission(&[other.clone()], &sub, &c, "s.bin")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("s.bin") && e.contains("637f20cafde22ff8 is in the submission but in none"),
        "{e}"
    );
    let e = wosac::score_submission(&[scene.clone(), other], &sub, &c, "s.bin")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no rollouts of scenario other"), "{e}");
    let mut twice = sub.clone();
    twice
        .scenario_rollouts
        .push(sub.scenario_rollouts[0].clone());
    let e = wosac::score_submission(&scenes, &twice, &c, "s.bin")
        .unwrap_err()
        .to_string();
    assert!(e.contains("submitted twice"), "{e}");
    // A truncated file names itself.
    let bytes = wosac::encode_submission(&sub);
    let e = wosac::decode_submission(&bytes[..bytes.len() / 2], "cut.bin")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cut.bin") && e.contains("not a SimAgentsChallengeSubmission"),
        "{e}"
    );
}

/// The official traffic-light test's idea on the real scenario: moving the
/// SDC across a stop line on red makes it run the light; the log does not.
#[test]
fn red_lights_are_run_only_when_crossed_on_red() {
    let Some((_, scene)) = official() else {
        return;
    };
    let map = wosac::features::PreparedMap::new(&scene);
    let log = wosac::features::sample_features(&scene, &map, &scene.log_sample());
    assert!(
        log.iter()
            .all(|f| !f.traffic_light_violation.contains(&true))
    );
    // A red signal with its stop point: send the SDC through it.
    let red = scene
        .signals
        .iter()
        .enumerate()
        .skip(11)
        .find_map(|(t, s)| {
            s.iter()
                .find(|x| x.state == 4 || x.state == 1)
                .map(|x| (t, *x))
        });
    let Some((t, signal)) = red else {
        eprintln!("no red signal in the scenario");
        return;
    };
    let (_, lane) = scene
        .lanes
        .iter()
        .find(|(id, _)| *id == signal.lane)
        .unwrap();
    // The lane's direction at its point nearest the stop point.
    let p = signal.stop_point;
    let k = (0..lane.len() - 1)
        .min_by(|&i, &j| {
            let d = |i: usize| (lane[i][0] - p[0]).hypot(lane[i][1] - p[1]);
            d(i).total_cmp(&d(j))
        })
        .unwrap();
    let (dx, dy) = (lane[k + 1][0] - lane[k][0], lane[k + 1][1] - lane[k][1]);
    let n = dx.hypot(dy);
    let (ux, uy) = (dx / n, dy / n);
    let mut sample = scene.log_sample();
    let row = scene.eval[scene.eval.len() - 1];
    // One metre before the stop point at t - 1, one metre past it at t.
    let t = t.max(12);
    for (step, off) in [(t - 1, -1.0f32), (t, 1.0)] {
        sample.traj[row].x[step] = p[0] + off * ux;
        sample.traj[row].y[step] = p[1] + off * uy;
        sample.valid[row][step] = true;
    }
    let got = wosac::features::sample_features(&scene, &map, &sample);
    let e = scene.eval.iter().position(|&r| r == row).unwrap();
    eprintln!("red signal on lane {} at step {t}", signal.lane);
    assert!(
        got[e].traffic_light_violation.contains(&true),
        "driving through the red light of lane {} is a violation",
        signal.lane
    );
    // Green or not crossing: no violation (the log at those steps).
    assert!(
        !got[e].traffic_light_violation[..t - 12].contains(&true),
        "no violation before the crossing"
    );
}

#[test]
fn chosen_records_are_read_in_one_pass() {
    let Some(p) = fixture("womd/motion_data_one_scenario.tfrecord") else {
        return;
    };
    let all = wosac::read_log_scenes(&p, None).unwrap();
    let one = wosac::read_log_scenes_at(&p, None, &[0]).unwrap();
    assert_eq!(one[0].1, all[0].1);
    let e = wosac::read_log_scenes_at(&p, None, &[0, 3])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("motion_data_one_scenario") && e.contains('3'),
        "{e}"
    );
    assert!(wosac::read_log_scenes_at(&p, None, &[1, 0]).is_err());
}
