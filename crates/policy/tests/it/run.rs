//! Training runs (CSV, PNG, checkpoints, exact resume), scene sources and
//! open-loop evaluation.

use crate::common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use mdgsim_policy::data::sources::{BuiltinScenes, FileScenes, SceneSource};
use mdgsim_policy::eval::{EvalOptions, Method, open_loop};
use mdgsim_policy::train::run::{TrainOptions, read_losses, train};
use mdgsim_policy::{Mdg, MdgConfig, Schedule};

fn builtin() -> SceneSource {
    SceneSource::Builtin(BuiltinScenes::default())
}

fn options(dir: &Path, steps: usize) -> TrainOptions {
    TrainOptions {
        config: common::tiny(),
        steps,
        batch_size: 2,
        seed: 3,
        out_dir: dir.to_path_buf(),
        checkpoint_every: 2,
        resume: None,
        max_seconds: None,
        notes: "test".into(),
        ..TrainOptions::default()
    }
}

fn tensors(file: &Path) -> HashMap<String, Tensor> {
    candle_core::safetensors::load(file, &Device::Cpu).unwrap()
}

/// A model of `c` with freshly initialised weights.
fn fresh_model(c: &MdgConfig) -> Mdg {
    let vm = candle_nn::VarMap::new();
    Mdg::new(
        c,
        candle_nn::VarBuilder::from_varmap(&vm, candle_core::DType::F32, &Device::Cpu),
    )
    .unwrap()
}

/// A one-record WOMD file of a built-in scenario, written here (so the
/// test needs no ../shared).
fn one_record_file(dir: &Path) -> PathBuf {
    let path = dir.join("one.tfrecord");
    let scenario = mdgsim_env::builtin::generate(mdgsim_env::builtin::Family::Highway, 3);
    let mut w = mdgsim_env::io::TfRecordWriter::create(&path).unwrap();
    w.write_record(&mdgsim_env::io::encode_scenario(&scenario))
        .unwrap();
    w.into_inner().unwrap();
    path
}

#[test]
fn a_resumed_run_ends_bit_identical_to_an_uninterrupted_one() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let whole = train(&options(a.path(), 6), &mut builtin(), |_| true).unwrap();
    assert_eq!(whole.step, 6);
    assert!(!whole.stopped_early);
    // Stop after 3 steps through the callback, then resume to 6.
    let part = train(&options(b.path(), 6), &mut builtin(), |p| p.step < 3).unwrap();
    assert_eq!(part.step, 3);
    assert!(part.stopped_early);
    let resumed = TrainOptions {
        resume: Some(part.checkpoint.clone()),
        ..options(b.path(), 6)
    };
    let done = train(&resumed, &mut builtin(), |_| true).unwrap();
    assert_eq!(done.step, 6);
    let (ta, tb) = (tensors(&whole.checkpoint), tensors(&done.checkpoint));
    assert_eq!(ta.len(), tb.len());
    for (name, x) in &ta {
        let y = &tb[name];
        let d = common::max_abs_diff(x, y);
        assert_eq!(d, 0.0, "{name} differs after resuming");
    }
    // The moving average of the weights too (on by default).
    let ema = |c: &Path| tensors(&mdgsim_policy::train::ema::ema_path(c));
    let (ea, eb) = (ema(&whole.checkpoint), ema(&done.checkpoint));
    assert_eq!(ea.len(), ta.len());
    for (name, x) in &ea {
        assert_eq!(
            common::max_abs_diff(x, &eb[name]),
            0.0,
            "EMA {name} differs after resuming"
        );
        assert!(
            common::max_abs_diff(x, &ta[name]) > 0.0 || name.contains("norm"),
            "EMA {name} equals the weights"
        );
    }
    // The CSV holds each step once, the same losses as the whole run.
    let rows_a = read_losses(&a.path().join("losses.csv")).unwrap();
    let rows_b = read_losses(&b.path().join("losses.csv")).unwrap();
    let steps: Vec<usize> = rows_b.iter().map(|r| r.step).collect();
    assert_eq!(steps, vec![1, 2, 3, 4, 5, 6]);
    for (pa, pb) in rows_a.iter().zip(&rows_b) {
        assert_eq!(pa.total, pb.total, "step {}", pa.step);
    }
    // A PNG loss curve and the metadata beside the weights.
    let png = std::fs::read(b.path().join("loss.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let meta = mdgsim_policy::model::checkpoint::read_metadata(&done.checkpoint).unwrap();
    assert_eq!((meta.step, meta.seed, meta.notes.as_str()), (6, 3, "test"));
}

#[test]
fn resuming_with_another_config_is_refused() {
    let a = tempfile::tempdir().unwrap();
    let run = train(&options(a.path(), 2), &mut builtin(), |_| true).unwrap();
    let other = TrainOptions {
        config: MdgConfig {
            dim: 32,
            ..common::tiny()
        },
        resume: Some(run.checkpoint),
        ..options(a.path(), 4)
    };
    let err = train(&other, &mut builtin(), |_| true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("config differs"), "{err}");
}

#[test]
fn a_resumed_run_may_change_the_learning_rate_and_records_it() {
    let a = tempfile::tempdir().unwrap();
    let run = train(&options(a.path(), 2), &mut builtin(), |_| true).unwrap();
    let annealed = TrainOptions {
        config: MdgConfig {
            learning_rate: common::tiny().learning_rate / 4.0,
            lr_decay_every: 7,
            ..common::tiny()
        },
        resume: Some(run.checkpoint.clone()),
        ..options(a.path(), 4)
    };
    let done = train(&annealed, &mut builtin(), |_| true).unwrap();
    assert_eq!(done.step, 4);
    let meta = mdgsim_policy::model::checkpoint::read_metadata(&done.checkpoint).unwrap();
    assert_eq!(meta.config, annealed.config);
    let lr: Vec<f64> = read_losses(&a.path().join("losses.csv"))
        .unwrap()
        .iter()
        .map(|r| r.lr)
        .collect();
    assert_eq!(lr.len(), 4);
    assert!(
        lr[3] < lr[1],
        "the learning rate of steps 3-4 is the new one: {lr:?}"
    );
}

#[test]
fn file_scenes_stream_and_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let path = one_record_file(dir.path());
    let mut src = SceneSource::Files(FileScenes::new(vec![path.clone()]).unwrap());
    let c = common::tiny();
    let a = src.scenario(0).unwrap();
    // One scenario in the file: scene 2 is the same scenario again.
    let b = src.scenario(2).unwrap();
    assert_eq!(a.scenario_id, b.scenario_id);
    let err = src.scenario(1).unwrap_err().to_string();
    assert!(err.contains("requested after"), "{err}");
    let batch = src.batch(3, 2, &c).unwrap();
    assert_eq!(batch.len(), 2);
    assert_eq!(batch[0], batch[1]);
    let missing = FileScenes::new(vec![PathBuf::from("/no/such/file.tfrecord")]).unwrap_err();
    assert!(
        missing.to_string().contains("/no/such/file.tfrecord"),
        "{missing}"
    );
    assert!(FileScenes::new(vec![]).is_err());
}

#[test]
fn open_loop_scores_are_consistent() {
    let c = common::tiny();
    let model = fresh_model(&c);
    let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
    let methods = vec![
        Method::Mdg {
            name: "MDG 1-step".into(),
            schedule: Schedule::one_step(n, ta, k),
        },
        Method::ConstantVelocity,
        Method::Idm,
        Method::Log,
    ];
    let opts = EvalOptions {
        scenes: 3,
        first: 0,
        samples: 3,
        seed: 0,
    };
    let mut src = SceneSource::Builtin(BuiltinScenes {
        first_seed: 1_000_000,
        ..BuiltinScenes::default()
    });
    let mut seen = 0;
    let scores = open_loop(&model, &methods, &mut src, &opts, |k| {
        seen = k;
        true
    })
    .unwrap();
    assert_eq!(seen, 3);
    let by = |name: &str| scores.iter().find(|s| s.method == name).unwrap();
    let log = by("log");
    // The log matches itself, and the built-in logs are free of collisions and off-road.
    assert_eq!((log.sade, log.min_sade), (0.0, 0.0));
    assert_eq!((log.collision_rate, log.offroad_rate), (0.0, 0.0));
    let mdg = by("MDG 1-step");
    assert_eq!((mdg.samples, mdg.scenes), (3, 3));
    assert!(mdg.min_sade <= mdg.sade && mdg.min_sade.is_finite());
    for s in &scores {
        assert!(s.agents > 0 && s.agents <= 3 * n, "{s:?}");
        assert!((0.0..=1.0).contains(&s.collision_rate) && (0.0..=1.0).contains(&s.offroad_rate));
    }
    // Single-sample baselines: SADE equals minSADE, and both are positive.
    for name in ["constant velocity", "IDM"] {
        let s = by(name);
        assert_eq!(s.sade, s.min_sade);
        assert!(s.sade > 0.0, "{s:?}");
    }
    // Per class: one SDC per scene; the log is exact for every class; the
    // classes cover every scored agent.
    use mdgsim_policy::eval::AgentClass;
    for s in &scores {
        let count = |c: AgentClass| s.classes.iter().find(|x| x.class == c).unwrap().agents;
        assert_eq!(count(AgentClass::Sdc), 3, "{s:?}");
        let covered = count(AgentClass::Sdc) + count(AgentClass::Other);
        assert!(
            covered <= s.agents
                && covered + count(AgentClass::Turning) + count(AgentClass::Far) >= s.agents
        );
    }
    assert!(
        log.classes
            .iter()
            .all(|c| c.ade == 0.0 && c.offroad_rate == 0.0)
    );
    let cv = by("constant velocity");
    assert!(cv.classes.iter().any(|c| c.ade > 0.0));
    // Stopping early scores the scenes done.
    let early = open_loop(&model, &methods[1..2], &mut src, &opts, |k| k < 2).unwrap();
    assert_eq!(early[0].scenes, 2);
}

#[test]
fn sample_many_equals_one_sample_per_seed() {
    let c = common::tiny();
    let model = fresh_model(&c);
    let scene = BuiltinScenes::default().batch(4, 1, &c).unwrap();
    let p = model.prepare(&scene, &Device::Cpu).unwrap();
    let s = Schedule::along_time(c.agents, c.action_steps(), c.levels as u8, 3).unwrap();
    let many = model.sample_many(&p, &s, &[5, 9]).unwrap();
    for (x, seed) in many.iter().zip([5, 9]) {
        let one = model.sample(&p, &s, seed).unwrap();
        let d = common::max_abs_diff(x, &one);
        assert_eq!(d, 0.0, "seed {seed}");
    }
    // Every simulator step of the rollout, starting from the current states.
    let states = model.rollout(&p, &many[0]).unwrap();
    assert_eq!(states.dims(), [1, c.agents, c.horizon, 4]);
}

#[test]
fn off_road_rate_skips_agents_already_off_road_and_pedestrians() {
    // A highway whose vehicle nearest the SDC is parked 60 m off the road
    // for the whole log: the log must still score OR 0 (it is off-road
    // already at the current step), while it would count if scored.
    let mut s = mdgsim_env::builtin::generate(mdgsim_env::builtin::Family::Highway, 5);
    let t0 = s.current_time_index;
    let sdc = s.sdc_track_index.unwrap();
    let p = s.tracks[sdc].states[t0];
    let victim = (0..s.tracks.len())
        .filter(|&i| i != sdc && s.tracks[i].states[t0].valid)
        .min_by(|&a, &b| {
            let d = |i: usize| {
                let q = s.tracks[i].states[t0];
                (q.x - p.x).hypot(q.y - p.y)
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    for st in s.tracks[victim].states.iter_mut().filter(|x| x.valid) {
        st.y += 60.0;
    }
    // The setup holds: the simulator sees the vehicle off-road now.
    let sim = mdgsim_env::sim::Simulator::new(
        std::sync::Arc::new(s.clone()),
        mdgsim_env::sim::SimConfig::replay(),
    )
    .unwrap();
    assert!(sim.metrics().offroad[victim] && sim.metrics().offroad_valid[victim]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("parked.tfrecord");
    let mut w = mdgsim_env::io::TfRecordWriter::create(&path).unwrap();
    w.write_record(&mdgsim_env::io::encode_scenario(&s))
        .unwrap();
    w.into_inner().unwrap();
    let c = common::tiny();
    let model = fresh_model(&c);
    let opts = EvalOptions {
        scenes: 1,
        first: 0,
        samples: 1,
        seed: 0,
    };
    let mut src = SceneSource::Files(FileScenes::new(vec![path]).unwrap());
    let scores = open_loop(&model, &[Method::Log], &mut src, &opts, |_| true).unwrap();
    assert_eq!(
        scores[0].offroad_rate, 0.0,
        "the parked vehicle is not scored"
    );
    assert_eq!(scores[0].collision_rate, 0.0);
}

#[test]
fn the_learning_curve_is_written_and_kept_across_a_resume() {
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        eval_every: 2,
        eval_scenes: 2,
        eval_samples: 1,
        ..options(dir.path(), 4)
    };
    // Stop after 3 steps, then resume to 4.
    let part = train(&opts, &mut builtin(), |p| p.step < 3).unwrap();
    let path = dir.path().join("eval.csv");
    let rows = mdgsim_policy::train::run::read_learning_curve(&path).unwrap();
    let steps: Vec<usize> = rows.iter().map(|r| r.step).collect();
    assert_eq!(steps, vec![2, 3], "every 2 steps and at the stop");
    let resumed = TrainOptions {
        resume: Some(part.checkpoint),
        ..opts.clone()
    };
    train(&resumed, &mut builtin(), |_| true).unwrap();
    // Its plot beside the loss curve.
    let png = std::fs::read(dir.path().join("eval.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let rows = mdgsim_policy::train::run::read_learning_curve(&path).unwrap();
    assert_eq!(
        rows.iter().map(|r| r.step).collect::<Vec<_>>(),
        vec![2, 3, 4]
    );
    for r in &rows {
        let line = format!("{r:?}");
        let f = [
            r.step as f64,
            r.collision_rate,
            r.offroad_rate,
            r.sade,
            r.min_sade,
        ];
        assert!(
            (0.0..=1.0).contains(&f[1]) && (0.0..=1.0).contains(&f[2]),
            "{line}"
        );
        assert!(
            f[4] > 0.0 && f[4] <= f[3] + 1e-9 && f[4].is_finite(),
            "{line}"
        );
    }
}

#[test]
fn built_in_training_data_cycles_densities_over_the_seeds() {
    let src = BuiltinScenes {
        densities: vec![0.5, 2.0],
        ..BuiltinScenes::default()
    };
    // One scene per family at each seed: seed 0 at 0.5, seed 1 at 2.0,
    // then 0.5 again.
    let f = src.families.len();
    let d: Vec<f32> = (0..3 * f as u64).map(|k| src.density(k)).collect();
    let want: Vec<f32> = [0.5, 2.0, 0.5]
        .iter()
        .flat_map(|&x| std::iter::repeat_n(x, f))
        .collect();
    assert_eq!(d, want);
    let k = f as u64; // seed 1 of the first family
    let busy = src.scenario(k).unwrap();
    let calm = BuiltinScenes::default().scenario(k).unwrap();
    assert_eq!(busy.scenario_id, calm.scenario_id, "same family and seed");
    assert!(busy.tracks.len() > calm.tracks.len(), "density 2 is busier");
    let bad = BuiltinScenes {
        densities: vec![f32::NAN],
        ..BuiltinScenes::default()
    };
    assert!(bad.scenario(0).is_err());
}

#[test]
fn the_shipped_runs_records_read_and_bad_rows_name_their_line() {
    use mdgsim_policy::train::records::{EvalRow, LossRow, read_rows};
    let run = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../training/mdg-v2");
    let losses: Vec<LossRow> = read_rows(&run.join("losses.csv")).unwrap();
    assert!(losses.len() > 1000 && losses.windows(2).all(|w| w[0].step < w[1].step));
    let curve: Vec<EvalRow> = read_rows(&run.join("eval.csv")).unwrap();
    assert!(
        !curve.is_empty()
            && curve
                .iter()
                .all(|r| (0.0..=1.0).contains(&r.collision_rate))
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("losses.csv");
    std::fs::write(
        &bad,
        "step,total,denoise,predict,grad_norm,lr,samples_per_s,elapsed_s\n1,2,3,4,5,6,7,8\n2,x,3,4,5,6,7,8\n",
    )
    .unwrap();
    let err = read_rows::<LossRow>(&bad).unwrap_err().to_string();
    assert!(
        err.contains("losses.csv") && err.contains("line 3"),
        "{err}"
    );
}
