//! The benchmark runner: every planner against every background, rows that
//! agree with the simulator's own metrics, the same results on any number
//! of threads, and clear errors.

use std::path::Path;
use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::sim::{Controller, Selector, SimConfig, Simulator};
use mdgsim_policy::Mdg;
use mdgsim_policy::bench::{Background, BenchOptions, Planner, ScenarioJob, run, summarise};
use mdgsim_policy::closed_loop::controller::{ControllerOptions, replan_suffix};
use mdgsim_policy::model::checkpoint;

fn pretrained() -> Arc<Mdg> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/mdgsim/weights/mdg_cpu_small.safetensors");
    Arc::new(checkpoint::load_model(&file).unwrap().0)
}

fn jobs(n: u64) -> Vec<ScenarioJob> {
    (0..n)
        .map(|k| ScenarioJob {
            index: k,
            scenario: Arc::new(generate(Family::ALL[(k % 3) as usize], 5000 + k / 3)),
        })
        .collect()
}

#[test]
fn every_planner_runs_against_every_background_and_threads_do_not_matter() {
    let model = pretrained();
    let planners = [
        Planner::Log,
        Planner::ConstantVelocity,
        Planner::Idm,
        Planner::Mdg {
            name: "mdg".into(),
            model: model.clone(),
            options: ControllerOptions::default(),
        },
    ];
    let backgrounds = [
        Background::Log,
        Background::Idm,
        Background::Mdg {
            name: "mdg".into(),
            model,
            options: ControllerOptions::default(),
        },
    ];
    let options = BenchOptions {
        horizon: Some(30),
        seed: 3,
        ..Default::default()
    };
    let set = jobs(3);
    let one = run(&set, &planners, &backgrounds, &options, 1).unwrap();
    assert_eq!(one.len(), 3 * 4 * 3);
    let two = run(&set, &planners, &backgrounds, &options, 2).unwrap();
    assert_eq!(one, two, "rows depend on the thread count");
    // Chunks of the set give the same rows as the whole (streaming, Ray).
    let mut chunked = run(&set[..1], &planners, &backgrounds, &options, 2).unwrap();
    chunked.extend(run(&set[1..], &planners, &backgrounds, &options, 2).unwrap());
    assert_eq!(one, chunked);
    for r in &one {
        assert!((0.0..=1.0).contains(&r.cls), "{r:?}");
        if r.planner == "log" && r.background == "log" {
            assert!(!r.ego_collision && r.ade_m.unwrap() == 0.0, "{r:?}");
        }
    }
    let summaries = summarise(&one);
    assert_eq!(summaries.len(), 12);
    assert!(summaries.iter().all(|s| s.scenarios == 3));
    let dir = tempfile::tempdir().unwrap();
    mdgsim_policy::bench::plot::write_plots(dir.path(), &summaries, &one).unwrap();
    for f in ["cls.png", "components.png", "cls_hist.png"] {
        assert!(
            std::fs::metadata(dir.path().join(f)).unwrap().len() > 1000,
            "{f}"
        );
    }
}

#[test]
fn an_idm_ego_against_the_log_reproduces_the_simulators_summary() {
    let set = jobs(3);
    let rows = run(
        &set,
        &[Planner::Idm],
        &[Background::Log],
        &BenchOptions::default(),
        1,
    )
    .unwrap();
    for (job, row) in set.iter().zip(&rows) {
        let config = SimConfig {
            controlled: vec![Selector::Sdc],
            controller: Controller::Idm,
            ..Default::default()
        };
        let mut sim = Simulator::new(job.scenario.clone(), config).unwrap();
        sim.run_to_end().unwrap();
        let sdc = job.scenario.sdc_track_index.unwrap();
        let summary = sim.summary(sdc);
        assert_eq!(row.ego_collision, summary.collided, "{}", job.index);
        let (a, b) = (row.ade_m.unwrap(), summary.ade.unwrap());
        assert!((a - b).abs() < 1e-4, "ADE {a} vs the simulator's {b}");
        assert_eq!(row.cls, sim.nuplan_score(sdc, &Default::default()).cls());
    }
}

#[test]
fn an_empty_set_or_no_planner_is_an_error() {
    let e = run(
        &[],
        &[Planner::Log],
        &[Background::Log],
        &BenchOptions::default(),
        1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("scenario set is empty"), "{e}");
    let e = run(
        &jobs(1),
        &[],
        &[Background::Log],
        &BenchOptions::default(),
        1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("at least one planner"), "{e}");
}

/// An MDG planner and an MDG background of different models share one
/// simulation through the planner's dynamics: a unicycle planner (the
/// first round's checkpoint) with the curvature background has the
/// background's plan tracked into unicycle actions, and a background
/// vehicle standing still stays on its heading.
#[test]
fn mdg_planner_and_background_of_different_action_spaces_share_a_simulation() {
    let v2 =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../training/mdg-v2/model.ema.safetensors");
    let unicycle = Arc::new(checkpoint::load_model(&v2).unwrap().0);
    let curvature = pretrained();
    assert_eq!(
        curvature.config.actions,
        mdgsim_policy::ActionSpace::Curvature
    );
    let planner = Planner::Mdg {
        name: "v2".into(),
        model: unicycle,
        options: ControllerOptions::default(),
    };
    let background = Background::Mdg {
        name: "mdg".into(),
        model: curvature.clone(),
        options: ControllerOptions::default(),
    };
    let s = Arc::new(generate(Family::Intersection, 5000));
    let sdc = s.sdc_track_index.unwrap();
    let mut policy =
        mdgsim_policy::bench::planner::episode_policy(&planner, &background, &[sdc], 0)
            .unwrap()
            .unwrap();
    assert_eq!(policy.dynamics().map(|d| d.name()), Some("unicycle"));
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller: Controller::Policy,
        background: mdgsim_env::sim::BackgroundMode::Policy,
        horizon: Some(30),
        ..Default::default()
    };
    let mut sim = Simulator::new(s.clone(), config).unwrap();
    let start = sim.states().to_vec();
    while !sim.done() {
        sim.step(&[], &[], Some(policy.as_mut())).unwrap();
    }
    // Vehicles at rest at the start that the background holds (queued at
    // the red light) keep their heading; none spins on the spot.
    for (i, st) in sim.states().iter().enumerate() {
        let s0 = start[i];
        let still = st.valid && s0.valid && (st.x - s0.x).hypot(st.y - s0.y) < 0.05;
        if still && i != sdc {
            let dh = mdgsim_env::geometry::wrap_angle(st.heading - s0.heading).abs();
            assert!(dh < 0.05, "agent {i} turned {dh} rad on the spot");
        }
    }
}

/// `mdg:R` is MDG traffic replanning every R steps, named so in tables;
/// `mdg:10` is `mdg` (its default), and a bad or too long interval is an
/// error naming the background.
#[test]
fn an_mdg_background_replans_every_r_steps_of_its_name() {
    let model = pretrained();
    let options = |name: &str| match Background::from_name(name, Some(model.clone())).unwrap() {
        Background::Mdg {
            name: n, options, ..
        } => {
            assert_eq!(n, name);
            options
        }
        other => panic!("{name}: {other:?}"),
    };
    assert_eq!(options("mdg:40").replan_every, 40);
    assert_eq!(options("mdg:10"), options("mdg"));
    assert_eq!(options("mdg").replan_every, 10);
    let quarter = Background::from_name("mdg:40", Some(model.clone())).unwrap();
    assert_eq!(quarter.name(), "mdg:40");
    assert!(quarter.reactive());
    for (name, want) in [
        ("mdg:0", "a positive integer"),
        ("mdg:x", "got \"x\""),
        ("mdg:", "got \"\""),
        (
            "mdg:81",
            "background \"mdg:81\": replan_every must be between 1 and the model's horizon of 80 steps, got 81",
        ),
        ("idm:40", "unknown background \"idm:40\""),
    ] {
        let e = Background::from_name(name, Some(model.clone()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{name}: {e}");
    }
    // Only the named bases take a suffix: a checkpoint's name keeps its colon.
    assert_eq!(replan_suffix("run:3", &["mdg"]).unwrap(), None);
    assert_eq!(replan_suffix("mdg", &["mdg"]).unwrap(), None);
    let e = Background::from_name("mdg:40", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("the mdg:40 background needs a model"), "{e}");
}
