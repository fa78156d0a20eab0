//! Sampling options, named schedules, the agent order by track id, and
//! presets with overrides: what the Python bindings hand to the policy
//! crate.

use crate::common;

use mdgsim_env::builtin::Family;
use mdgsim_policy::sampling::sampler::{
    SampleOptions, named_schedule, rows_in_order, trajectories,
};
use mdgsim_policy::{Error, MdgConfig, Schedule};

#[test]
fn presets_by_name_and_overrides() {
    assert_eq!(
        MdgConfig::preset("cpu-small").unwrap(),
        MdgConfig::cpu_small()
    );
    assert_eq!(
        MdgConfig::preset("cpu_small").unwrap(),
        MdgConfig::cpu_small()
    );
    assert_eq!(MdgConfig::preset("paper").unwrap(), MdgConfig::paper());
    assert!(matches!(MdgConfig::preset("huge"), Err(Error::Config(m)) if m.contains("huge")));
    let c = MdgConfig::cpu_small()
        .with_overrides(r#"{"dim": 96, "learning_rate": 1e-3}"#)
        .unwrap();
    assert_eq!((c.dim, c.learning_rate), (96, 1e-3));
    for (bad, says) in [
        (r#"{"width": 3}"#, "width"),
        ("[1, 2]", "JSON object"),
        ("{", "config overrides"),
        (r#"{"dim": "wide"}"#, "config overrides"),
        (r#"{"dim": 0}"#, "dim"),
    ] {
        match MdgConfig::cpu_small().with_overrides(bad) {
            Err(Error::Config(m)) => assert!(m.contains(says), "{bad}: {m}"),
            other => panic!("{bad}: {other:?}"),
        }
    }
}

#[test]
fn named_schedules_and_the_agent_order() {
    let c = common::tiny();
    let (n, ta, k) = (c.agents, c.action_steps(), c.levels as u8);
    assert_eq!(
        named_schedule(&c, "one_step", 1, None, None).unwrap(),
        Schedule::one_step(n, ta, k)
    );
    assert_eq!(
        named_schedule(&c, "time", 3, None, None).unwrap(),
        Schedule::along_time(n, ta, k, 3).unwrap()
    );
    assert!(named_schedule(&c, "diagonal", 1, None, None).is_err());
    assert!(named_schedule(&c, "custom", 1, None, None).is_err());
    assert!(named_schedule(&c, "custom", 1, None, Some(vec![vec![k; 3]])).is_err());
    let ids = [40, 7, 12];
    assert_eq!(
        rows_in_order(&ids, &[12, 40], 5).unwrap(),
        vec![2, 0, 1, 3, 4]
    );
    assert!(rows_in_order(&ids, &[99], 5).is_err());
    assert!(rows_in_order(&ids, &[7, 7], 5).is_err());
}

#[test]
fn trajectories_cover_the_real_rows_and_are_seeded() {
    let c = common::tiny();
    let vm = candle_nn::VarMap::new();
    let m = mdgsim_policy::Mdg::new(
        &c,
        candle_nn::VarBuilder::from_varmap(&vm, candle_core::DType::F32, &candle_core::Device::Cpu),
    )
    .unwrap();
    let scene = common::scene(&c, Family::Highway, 3);
    let rows = scene.agents.iter().flatten().count();
    let sched = Schedule::one_step(c.agents, c.action_steps(), c.levels as u8);
    let opts = SampleOptions::new(sched.clone(), 2, 5).unwrap();
    let a = trajectories(&m, &scene, &opts, None).unwrap();
    assert_eq!((a.samples, a.rows, a.steps), (2, rows, c.horizon));
    assert_eq!(a.values.len(), 2 * rows * c.horizon * 3);
    assert!(a.values.iter().all(|v| v.is_finite()));
    assert_eq!(a, trajectories(&m, &scene, &opts, None).unwrap());
    let other = trajectories(
        &m,
        &scene,
        &SampleOptions::new(sched.clone(), 2, 6).unwrap(),
        None,
    )
    .unwrap();
    assert_ne!(a.values, other.values);
    assert!(SampleOptions::new(sched.clone(), 0, 0).is_err());
    assert!(SampleOptions::new(sched, mdgsim_policy::config::limits::SAMPLES + 1, 0).is_err());
}
