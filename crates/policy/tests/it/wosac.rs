//! Sim Agents rollouts from the simulator: log replay is the official
//! converter's copy of the log, constant velocity its formula, every
//! policy's rollouts pass the official checks and score, the same on any
//! number of threads; the policies that read the logged future say so.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::wosac::{self, LogScene, MetricsConfig, scene::CURRENT};
use mdgsim_policy::Mdg;
use mdgsim_policy::closed_loop::controller::ControllerOptions;
use mdgsim_policy::model::checkpoint;
use mdgsim_policy::wosac::{SimAgentPolicy, WosacJob, WosacOptions, scenario_rollouts, score_jobs};

fn pretrained() -> Arc<Mdg> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    Arc::new(checkpoint::load_model(&file).unwrap().0)
}

fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    p.exists().then_some(p)
}

fn builtin_job(index: u64, family: Family, seed: u64) -> WosacJob {
    let scenario = Arc::new(generate(family, seed));
    let scene = Arc::new(LogScene::from_scenario(&scenario).unwrap());
    WosacJob {
        index,
        scenario,
        scene,
    }
}

fn real_job() -> Option<WosacJob> {
    let p = shared("womd/motion_data_one_scenario.tfrecord")?;
    let (scenario, scene) = wosac::read_log_scenes(&p, None).unwrap().remove(0);
    Some(WosacJob {
        index: 0,
        scenario: Arc::new(scenario),
        scene: Arc::new(scene),
    })
}

#[test]
fn log_and_constant_velocity_rollouts_are_exactly_the_official_baselines() {
    let job = builtin_job(0, Family::Intersection, 11);
    let o = WosacOptions::default();
    let log = scenario_rollouts(&job, &SimAgentPolicy::Log, &o).unwrap();
    wosac::validate_rollouts(&log, &job.scene, "log", 0).unwrap();
    for (t, a) in log.joint_scenes[0]
        .simulated_trajectories
        .iter()
        .zip(&job.scene.agents)
    {
        assert_eq!(i64::from(t.object_id), a.id);
        assert_eq!(t.center_x, a.log.x[11..]);
        assert_eq!(t.heading, a.log.heading[11..]);
    }
    let cv = scenario_rollouts(&job, &SimAgentPolicy::ConstantVelocity, &o).unwrap();
    wosac::validate_rollouts(&cv, &job.scene, "cv", 0).unwrap();
    for (t, a) in cv.joint_scenes[5]
        .simulated_trajectories
        .iter()
        .zip(&job.scene.agents)
    {
        for k in [0usize, 39, 79] {
            let want = a.log.x[CURRENT] + (k + 1) as f32 * 0.1 * a.velocity[0];
            assert!(
                (t.center_x[k] - want).abs() < 1e-3,
                "{} vs {want}",
                t.center_x[k]
            );
        }
        assert!(t.heading.iter().all(|h| *h == a.log.heading[CURRENT]));
        assert!(t.center_z.iter().all(|z| *z == a.log.z[CURRENT]));
    }
    // The log scores itself as a perfect kinematic match and no worse than
    // constant velocity overall.
    let c = MetricsConfig::challenge_2025();
    let ml = wosac::scenario_metrics(&job.scene, &log, &c).unwrap();
    let mc = wosac::scenario_metrics(&job.scene, &cv, &c).unwrap();
    assert_eq!(ml.average_displacement_error, 0.0);
    assert!(
        ml.metametric > mc.metametric,
        "{} vs {}",
        ml.metametric,
        mc.metametric
    );
    assert!(SimAgentPolicy::Log.reads_logged_future());
    assert!(!SimAgentPolicy::ConstantVelocity.reads_logged_future());
}

#[test]
fn idm_rollouts_score_and_threads_do_not_matter() {
    assert!(SimAgentPolicy::Idm.reads_logged_future());
    let mut jobs = vec![builtin_job(0, Family::Highway, 3)];
    jobs.extend(real_job());
    let c = MetricsConfig::challenge_2025();
    let o = WosacOptions::default();
    let one = score_jobs(&jobs, &SimAgentPolicy::Idm, &c, &o, 1, true).unwrap();
    let two = score_jobs(&jobs, &SimAgentPolicy::Idm, &c, &o, 2, true).unwrap();
    assert_eq!(one, two, "threads changed the rollouts");
    for ((m, r), job) in one.iter().zip(&jobs) {
        wosac::validate_rollouts(r.as_ref().unwrap(), &job.scene, "idm", 0).unwrap();
        assert!(m.metametric > 0.3 && m.metametric < 1.0, "{m:?}");
    }
}

#[test]
fn mdg_rollouts_sample_per_seed_and_threads_do_not_matter() {
    let model = pretrained();
    let mdg = SimAgentPolicy::from_name("mdg", Some(model.clone())).unwrap();
    let no_reuse = SimAgentPolicy::from_name("mdg_no_reuse", Some(model)).unwrap();
    assert!(!mdg.reads_logged_future() && !no_reuse.reads_logged_future());
    let traffic = SimAgentPolicy::from_name("mdg_traffic", Some(pretrained())).unwrap();
    assert!(
        traffic.reads_logged_future(),
        "MDGTraffic's route guidance follows the logged path"
    );
    let job = builtin_job(3, Family::TJunction, 8);
    let o = WosacOptions {
        rollouts: 3,
        seed: 7,
    };
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(|| scenario_rollouts(&job, &mdg, &o).unwrap());
    let two = pool(2).install(|| scenario_rollouts(&job, &mdg, &o).unwrap());
    assert_eq!(one, two, "threads changed the rollouts");
    wosac::validate_rollouts(
        &mdgsim_env::wosac::proto::ScenarioRollouts {
            joint_scenes: vec![one.joint_scenes[0].clone(); 32],
            ..one.clone()
        },
        &job.scene,
        "mdg",
        0,
    )
    .unwrap();
    assert_ne!(one.joint_scenes[0], one.joint_scenes[1], "rollouts sample");
    let other = scenario_rollouts(&job, &mdg, &WosacOptions { seed: 8, ..o }).unwrap();
    assert_ne!(
        other.joint_scenes[0], one.joint_scenes[0],
        "the seed matters"
    );
    let plain = scenario_rollouts(&job, &no_reuse, &o).unwrap();
    assert_ne!(plain.joint_scenes[0], one.joint_scenes[0], "reuse matters");
    let guided = scenario_rollouts(&job, &traffic, &o).unwrap();
    assert_ne!(
        guided.joint_scenes[0], one.joint_scenes[0],
        "route guidance matters"
    );
}

#[test]
fn bad_settings_are_clear_errors() {
    let job = builtin_job(0, Family::TJunction, 2);
    let e = scenario_rollouts(
        &job,
        &SimAgentPolicy::Idm,
        &WosacOptions {
            rollouts: 0,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("rollouts must be between 1 and 1024, got 0"),
        "{e}"
    );
    let e = SimAgentPolicy::from_name("mdg", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("needs a model"), "{e}");
    let e = SimAgentPolicy::from_name("walk", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown sim-agent policy \"walk\""), "{e}");
}

/// The MDG policies take a replan suffix: `mdg:40` is `mdg` (a valid sim
/// agent, lane-graph routes) replanning every 40 steps, `mdg_traffic:20`
/// the benchmark's traffic (reads the log) every 20; a bad suffix is an error.
#[test]
fn mdg_policies_replan_every_r_steps_of_their_name() {
    let model = pretrained();
    let options = |name: &str| match SimAgentPolicy::from_name(name, Some(model.clone())).unwrap() {
        p @ SimAgentPolicy::Mdg { .. } => {
            assert_eq!(p.name(), name);
            let reads = p.reads_logged_future();
            let SimAgentPolicy::Mdg { options, .. } = p else {
                unreachable!()
            };
            (options, reads)
        }
        other => panic!("{name}: {other:?}"),
    };
    let (quarter, reads) = options("mdg:40");
    let (plain, plain_reads) = options("mdg");
    assert_eq!(quarter.replan_every, 40);
    assert!(!reads && !plain_reads);
    assert_eq!(
        ControllerOptions {
            replan_every: 10,
            ..quarter
        },
        plain
    );
    let (traffic, reads) = options("mdg_traffic:20");
    assert_eq!(traffic.replan_every, 20);
    assert!(reads);
    assert_eq!(options("mdg_no_reuse:10").0, options("mdg_no_reuse").0);
    for (name, want) in [
        ("mdg:0", "a positive integer"),
        ("mdg_unguided:81", "horizon of 80 steps, got 81"),
    ] {
        let e = SimAgentPolicy::from_name(name, Some(model.clone()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{name}: {e}");
    }
}

/// A car the log shows only after the current step, standing across the
/// SDC's lane just ahead of it: a sim agent cannot know of it, so the
/// simulated rollouts (IDM's and MDG's) are the same with it and without.
#[test]
fn objects_that_appear_after_the_current_step_do_not_exist_for_sim_agents() {
    let job = builtin_job(0, Family::Highway, 5);
    let s = &job.scenario;
    let now = s.current_time_index;
    let sdc = s.sdc_track_index.expect("a built-in scene has an SDC");
    let here = s.tracks[sdc].states[now];
    let mut late = s.tracks[sdc].clone();
    late.id = 987_654;
    let (sin, cos) = here.heading.sin_cos();
    for (k, st) in late.states.iter_mut().enumerate() {
        *st = mdgsim_env::scenario::TrackState {
            x: here.x + 12.0 * cos,
            y: here.y + 12.0 * sin,
            heading: here.heading + std::f32::consts::FRAC_PI_2,
            vx: 0.0,
            vy: 0.0,
            valid: k > now + 5,
            ..here
        };
    }
    let mut with_late = (**s).clone();
    with_late.tracks.push(late);
    let scene = Arc::new(LogScene::from_scenario(&with_late).unwrap());
    assert_eq!(
        scene.agents.len(),
        job.scene.agents.len(),
        "not a sim agent"
    );
    let other = WosacJob {
        index: job.index,
        scenario: Arc::new(with_late),
        scene,
    };
    let o = WosacOptions {
        rollouts: 1,
        seed: 3,
    };
    for policy in [
        SimAgentPolicy::Idm,
        SimAgentPolicy::from_name("mdg", Some(pretrained())).unwrap(),
    ] {
        let a = scenario_rollouts(&job, &policy, &o).unwrap();
        let b = scenario_rollouts(&other, &policy, &o).unwrap();
        assert_eq!(
            a.joint_scenes,
            b.joint_scenes,
            "{} saw the late car",
            policy.name()
        );
    }
}

/// MDG drives every sim agent, pedestrians and cyclists too (under IDM
/// they keep their velocity): their rollouts are not constant velocity's.
#[test]
fn mdg_drives_the_pedestrians_and_cyclists_too() {
    let job = builtin_job(0, Family::Arterial, 3);
    let walkers: Vec<usize> = job
        .scene
        .agents
        .iter()
        .enumerate()
        .filter(|(_, a)| a.object_type != 1)
        .map(|(k, _)| k)
        .collect();
    assert!(!walkers.is_empty(), "the arterial family has crossings");
    let o = WosacOptions {
        rollouts: 1,
        seed: 0,
    };
    let cv = scenario_rollouts(&job, &SimAgentPolicy::ConstantVelocity, &o).unwrap();
    let idm = scenario_rollouts(&job, &SimAgentPolicy::Idm, &o).unwrap();
    let mdg = scenario_rollouts(
        &job,
        &SimAgentPolicy::from_name("mdg", Some(pretrained())).unwrap(),
        &o,
    )
    .unwrap();
    for &k in &walkers {
        let (c, i, m) = (
            &cv.joint_scenes[0].simulated_trajectories[k],
            &idm.joint_scenes[0].simulated_trajectories[k],
            &mdg.joint_scenes[0].simulated_trajectories[k],
        );
        // IDM's walkers keep their velocity (the simulator's f32 steps).
        let dx = (c.center_x[79] - i.center_x[79]).abs() + (c.center_y[79] - i.center_y[79]).abs();
        assert!(
            dx < 0.05,
            "IDM's walker {k} is not at constant velocity: {dx}"
        );
        assert_ne!(c.center_x, m.center_x, "MDG's walker {k} kept its velocity");
    }
}
