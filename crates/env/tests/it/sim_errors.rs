//! Bad input to the simulator: clear errors, state unchanged.

use crate::common;

use std::sync::Arc;

use common::scenes::{cruising, straight_road};
use mdgsim_env::Error;
use mdgsim_env::scenario::{RoadMap, TrackState};
use mdgsim_env::sim::{Controller, Selector, SimConfig, Simulator};

fn sim() -> Simulator {
    let tracks = vec![
        cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91),
        cruising(8, 30.0, 0.0, 0.0, 10.0, 4.5, 91),
    ];
    let mut s = straight_road(tracks, 91);
    // Track 9 appears only at step 50.
    let mut late = cruising(9, 60.0, 0.0, 0.0, 10.0, 4.5, 91);
    for st in &mut late.states[..50] {
        *st = TrackState::default();
    }
    s.tracks.push(late);
    let config = SimConfig {
        controlled: vec![Selector::TrackIds(vec![7, 9])],
        controller: Controller::External,
        ..Default::default()
    };
    Simulator::new(Arc::new(s), config).unwrap()
}

fn unchanged(sim: &mut Simulator, agents: &[usize], values: &[f32], expect: &str) {
    let (t, states) = (sim.t(), sim.states().to_vec());
    let err = sim.step(agents, values, None).unwrap_err();
    assert!(err.to_string().contains(expect), "{err}");
    assert_eq!(sim.t(), t);
    assert_eq!(sim.states(), &states[..]);
    // Still usable.
    sim.step(&[0], &[0.0, 0.0], None).unwrap();
}

#[test]
fn non_finite_actions_are_rejected() {
    let mut s = sim();
    unchanged(
        &mut s,
        &[0],
        &[f32::NAN, 0.0],
        "action for agent 7: non-finite value NaN",
    );
    unchanged(&mut s, &[0], &[0.0, f32::INFINITY], "non-finite value inf");
}

#[test]
fn actions_for_unknown_or_not_live_or_log_agents_are_rejected() {
    let mut s = sim();
    unchanged(&mut s, &[0, 99], &[0.0; 4], "no agent has index 99");
    unchanged(&mut s, &[0, 2], &[0.0; 4], "agent 9: the agent is not live");
    unchanged(
        &mut s,
        &[0, 1],
        &[0.0; 4],
        "agent 8: the agent is driven by `log`",
    );
    unchanged(&mut s, &[0, 0], &[0.0; 4], "two actions for the same agent");
    unchanged(&mut s, &[], &[], "agent 7: missing");
}

#[test]
fn wrong_action_dimensionality_is_rejected() {
    let mut s = sim();
    unchanged(
        &mut s,
        &[0],
        &[0.0, 0.0, 0.0],
        "expected 2 values per agent for the unicycle model",
    );
}

#[test]
fn stepping_a_finished_episode_is_an_error_until_reset() {
    let mut s = sim();
    while !s.done() {
        let live: Vec<usize> = s.live_agents(Controller::External);
        let values = vec![0.0; live.len() * 2];
        s.step(&live, &values, None).unwrap();
    }
    let err = s.step(&[0, 2], &[0.0; 4], None).unwrap_err();
    assert!(
        matches!(err, Error::State(_)) && err.to_string().contains("reset"),
        "{err}"
    );
    s.reset().unwrap();
    s.step(&[0], &[0.0, 0.0], None).unwrap();
}

#[test]
fn selectors_matching_nothing_name_the_selector() {
    let s = Arc::new(straight_road(
        vec![cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91)],
        91,
    ));
    for (sel, expect) in [
        (Selector::TrackIds(vec![1234]), "no track has id 1234"),
        (
            Selector::TracksToPredict,
            "tracks_to_predict: matches no track",
        ),
        (
            Selector::WithinRadiusOfSdc(-1.0),
            "(\"within_m\", -1): matches no track",
        ),
    ] {
        let config = SimConfig {
            controlled: vec![sel],
            ..Default::default()
        };
        let err = Simulator::new(s.clone(), config).err().unwrap();
        assert!(
            matches!(err, Error::Selection { .. }) && err.to_string().contains(expect),
            "{err}"
        );
    }
}

#[test]
fn idm_without_lanes_cannot_route_but_log_replay_works() {
    let mut s = straight_road(vec![cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91)], 91);
    s.map = RoadMap::default();
    let s = Arc::new(s);
    let config = SimConfig::reactive();
    let err = Simulator::new(s.clone(), config).err().unwrap();
    assert!(
        matches!(err, Error::CannotRoute { .. }) && err.to_string().contains("the map has none"),
        "{err}"
    );
    let mut sim = Simulator::new(s, SimConfig::replay()).unwrap();
    sim.run_to_end().unwrap();
}

#[test]
fn a_policy_agent_without_a_policy_is_an_error() {
    let s = Arc::new(straight_road(
        vec![cruising(7, 0.0, 0.0, 0.0, 10.0, 4.5, 91)],
        91,
    ));
    let config = SimConfig {
        controlled: vec![Selector::Sdc],
        controller: Controller::Policy,
        ..Default::default()
    };
    let mut sim = Simulator::new(s, config).unwrap();
    let err = sim.step(&[], &[], None).unwrap_err();
    assert!(
        err.to_string()
            .contains("driven by a policy but none was given"),
        "{err}"
    );
    assert_eq!(sim.t(), 10);
}

#[test]
fn every_name_parses_back_to_its_value_and_unknown_names_list_the_accepted_ones() {
    use mdgsim_env::builtin::Family;
    use mdgsim_env::dynamics::DynamicsModel;
    use mdgsim_env::names::Named;
    use mdgsim_env::render::View;
    use mdgsim_env::sim::{BackgroundMode, Controller, NamedSelector};
    for (name, v) in Controller::NAMES {
        assert_eq!(name.parse::<Controller>().unwrap(), *v);
        assert_eq!(v.name(), *name);
    }
    for (name, v) in BackgroundMode::NAMES {
        assert_eq!(name.parse::<BackgroundMode>().unwrap(), *v);
    }
    for (name, v) in NamedSelector::NAMES {
        let sel: Selector = name.parse().unwrap();
        assert_eq!(sel, Selector::from(*v));
        assert_eq!(sel.describe(), *name);
    }
    for name in DynamicsModel::NAMES {
        assert_eq!(name.parse::<DynamicsModel>().unwrap().name(), name);
    }
    for name in View::NAMES {
        View::from_name(name, 10.0).unwrap();
    }
    for f in Family::ALL {
        assert_eq!(Family::from_name(f.name()).unwrap(), f);
    }
    for name in mdgsim_env::Format::NAMES {
        assert!(mdgsim_env::Format::from_name(name).is_some());
    }
    let err = "rocket".parse::<DynamicsModel>().unwrap_err().to_string();
    assert!(
        err.contains("\"unicycle\", \"bicycle\", \"curvature\", \"delta\", \"state\""),
        "{err}"
    );
    let err = "everyone".parse::<Selector>().unwrap_err().to_string();
    assert!(
        err.contains("\"vehicles\"") && err.contains("within_m"),
        "{err}"
    );
    let err = "bogus".parse::<BackgroundMode>().unwrap_err().to_string();
    assert!(err.contains("\"log\", \"idm\", \"policy\""), "{err}");
}

#[test]
fn env_specs_name_the_bad_key() {
    use mdgsim_env::rl::EnvSpec;
    let read = |json: &str| {
        EnvSpec::from_deserializer(&mut serde_json::Deserializer::from_str(json))
            .and_then(EnvSpec::into_config)
    };
    let c = read(
        r#"{"controlled": ["sdc", ["ids", [3, 4]], ["within_m", 20.0]], "dynamics": "bicycle"}"#,
    )
    .unwrap();
    assert_eq!(
        c.sim.controlled,
        vec![
            Selector::Sdc,
            Selector::TrackIds(vec![3, 4]),
            Selector::WithinRadiusOfSdc(20.0)
        ]
    );
    for (json, says) in [
        (r#"{"obs_agents": "many"}"#, "obs_agents"),
        (r#"{"controlled": ["sdc", "everyone"]}"#, "controlled[1]"),
        (r#"{"controlled": [["ids", []]]}"#, "non-empty list"),
        (r#"{"bogus": 1}"#, "bogus"),
        (r#"{"dynamics": "rocket"}"#, "unknown dynamics"),
        (r#"{"obs_chunk_points": 1}"#, "obs_chunk_points"),
    ] {
        let err = read(json).unwrap_err().to_string();
        assert!(err.contains(says), "{json}: {err}");
    }
}
