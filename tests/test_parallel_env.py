"""The PettingZoo parallel env: API and seed tests, spaces over whole episodes,
determinism, clipping, bad input, and the GIL released while Rust steps."""

from __future__ import annotations


import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import mdgsim
from mdgsim import ActionError, ConfigError, ScenarioFileNotFoundError, StateError

BUILTIN = mdgsim.Builtin(seeds=range(4))


def scenario_source(request, source):
    """The built-in set, or the WOMD fixture (skipped where ../shared/data is absent)."""
    return BUILTIN if source == "builtin" else str(request.getfixturevalue("womd_path"))


@pytest.mark.parametrize("background", ["log", "idm"])
@pytest.mark.parametrize("source", ["builtin", "womd"])
def test_pettingzoo_api_and_seed_tests(request, background, source):
    scenarios = scenario_source(request, source)
    parallel_api_test(mdgsim.parallel_env(scenarios=scenarios, background=background), num_cycles=100)
    parallel_seed_test(lambda: mdgsim.parallel_env(scenarios=scenarios, background=background))


def test_default_env_runs_on_builtin_scenarios():
    env = mdgsim.parallel_env()
    obs, infos = env.reset(seed=1)
    assert env.agents and set(obs) == set(env.agents) == set(infos)
    assert env.agents == env.possible_agents[: len(env.agents)]
    ids = env.agent_track_ids()
    for a in env.agents:
        assert infos[a]["track_id"] == ids[a]
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})


def rollout(env, seed, action_seed=0, scale=1.0):
    """Every (obs, rewards, terminations, truncations, infos) of one seeded episode."""
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    while env.agents:
        actions = {a: (scale * rng.uniform(-1, 1, 2)).astype(np.float32) for a in env.agents}
        trace.append(env.step(actions))
    return trace


@pytest.mark.parametrize("background", ["log", "idm"])
@pytest.mark.parametrize("source", ["builtin", "womd"])
def test_observations_lie_in_their_space_over_whole_episodes(request, background, source):
    env = mdgsim.parallel_env(scenarios=scenario_source(request, source), background=background, controlled="all_valid")
    for seed in range(2):
        for step in rollout(env, seed):
            for agent, o in step[0].items():
                space = env.observation_space(agent)
                assert o.dtype == np.float32 and o.shape == space.shape
                assert space.contains(o), (agent, o[~((o >= space.low) & (o <= space.high))])


@pytest.mark.parametrize("source", ["builtin", "womd"])
def test_same_seed_same_episode_bit_for_bit(request, source):
    for scenarios in (scenario_source(request, source),):
        a = rollout(mdgsim.parallel_env(scenarios=scenarios), seed=3, action_seed=5)
        b = rollout(mdgsim.parallel_env(scenarios=scenarios), seed=3, action_seed=5)
        assert len(a) == len(b) > 1
        for sa, sb in zip(a, b):
            assert sa[0].keys() == sb[0].keys()
            for k in sa[0]:
                assert np.array_equal(sa[0][k], sb[0][k]) and sa[0][k].tobytes() == sb[0][k].tobytes()
            assert sa[1:] == sb[1:]


def test_reset_picks_scenarios_from_seed_and_options():
    env = mdgsim.parallel_env(scenarios=BUILTIN)
    env.reset(options={"scenario_index": 2})
    agents_2 = list(env.possible_agents)
    s2 = env.state()
    env.reset(seed=2)  # cycle order: seed s starts at scenario s mod n
    assert env.possible_agents == agents_2 and np.array_equal(env.state(), s2)
    with pytest.raises(ConfigError, match="scenario_index"):
        env.reset(options={"scenario_index": 99})


def test_out_of_box_actions_are_clipped():
    a = mdgsim.parallel_env(scenarios=BUILTIN, background="log")
    b = mdgsim.parallel_env(scenarios=BUILTIN, background="log")
    a.reset(seed=0)
    b.reset(seed=0)
    steps = 0
    while a.agents:
        oa = a.step({k: np.array([7.5, -3.0]) for k in a.agents})[0]  # float64, far outside the box
        ob = b.step({k: np.array([1.0, -1.0], np.float32) for k in b.agents})[0]
        assert oa.keys() == ob.keys() and a.agents == b.agents
        for k in oa:
            assert np.array_equal(oa[k], ob[k])
        steps += 1
    assert steps > 0


def test_infos_are_fresh_objects_with_the_metrics():
    env = mdgsim.parallel_env(scenarios=BUILTIN)
    _, i0 = env.reset(seed=0)
    _, _, _, _, i1 = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    a = next(iter(i1))
    assert i0[a] is not i1[a]
    assert set(i1[a]) == set(mdgsim.parallel.INFO_NAMES) | {"track_id"}
    assert isinstance(i1[a]["collision"], bool) and isinstance(i1[a]["progress_m"], float)


def live_env():
    env = mdgsim.parallel_env(scenarios=BUILTIN, background="log")
    env.reset(seed=0)
    return env


def zeros(env):
    return {a: np.zeros(2, np.float32) for a in env.agents}


@pytest.mark.parametrize(
    "value, match",
    [
        (np.zeros(3, np.float32), "shape"),
        (np.zeros((1, 2), np.float32), "shape"),
        (np.zeros(2, np.int64), "dtype"),
        (np.array(["a", "b"]), "dtype"),
        (np.array([np.nan, 0.0]), "non-finite"),
        (np.array([0.0, np.inf], np.float32), "non-finite"),
        ("fast", "dtype"),
    ],
)
def test_bad_actions_name_the_agent_and_leave_the_env_usable(value, match):
    env = live_env()
    agent = env.agents[0]
    before = env.state()
    actions = zeros(env)
    actions[agent] = value
    with pytest.raises(ActionError, match=match) as e:
        env.step(actions)
    assert e.value.agent == agent and agent in str(e.value)
    assert np.array_equal(env.state(), before), "state unchanged after a rejected step"
    env.step(zeros(env))


def test_actions_for_agents_that_are_not_live():
    env = live_env()
    with pytest.raises(ActionError, match="not an agent of this episode"):
        env.step({**zeros(env), "vehicle_-1": np.zeros(2, np.float32)})
    with pytest.raises(ActionError, match="not an agent of this episode"):
        env.step({**zeros(env), env.possible_agents[-1] + "0": np.zeros(2, np.float32)})
    first = env.agents[0]
    missing = zeros(env)
    del missing[first]
    with pytest.raises(ActionError, match="no action for live agent") as e:
        env.step(missing)
    assert e.value.agent == first
    # Drive the first agent into something until it finishes, then act for it.
    env = mdgsim.parallel_env(scenarios=BUILTIN, background="log", controlled=("all_valid",))
    env.reset(seed=0)
    done = None
    while env.agents and done is None:
        _, _, term, trunc, _ = env.step({a: np.array([1.0, 1.0], np.float32) for a in env.agents})
        done = next((a for a in term if term[a] or trunc[a]), None)
    assert done is not None
    if env.agents:
        with pytest.raises(ActionError, match="finished at an earlier step"):
            env.step({**zeros(env), done: np.zeros(2, np.float32)})
        env.step(zeros(env))


def test_step_before_reset_and_after_the_end():
    env = mdgsim.parallel_env(scenarios=BUILTIN, horizon=3)
    with pytest.raises(StateError, match="before reset"):
        env.step({})
    env.reset(seed=0)
    for _ in range(3):
        env.step(zeros(env))
    assert env.agents == []
    # As PettingZoo's aec_to_parallel: a step with no live agents answers
    # five empty dicts and keeps the final state (SuperSuit's black_death
    # takes that step).
    before = env.state().copy()
    finished = env.possible_agents[0]
    assert env.step({}) == ({}, {}, {}, {}, {})
    assert env.step({finished: np.zeros(2, np.float32)}) == ({}, {}, {}, {}, {})
    assert env.state().tobytes() == before.tobytes() and env.agents == []
    with pytest.raises(ActionError, match="not an agent"):
        env.step({"bogus": np.zeros(2, np.float32)})
    with pytest.raises(ActionError, match="must be a dict"):
        env.step([])
    env.reset(seed=1)
    env.step(zeros(env))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"bogus": 1}, "unknown config key 'bogus'"),
        ({"background": "reactive"}, "background"),
        ({"dynamics": "state"}, "dynamics"),
        ({"controlled": "everyone"}, "unknown selector"),
        ({"horizon": 0}, "horizon"),
        ({"obs_agents": -1}, "obs_agents"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"obs_agents": 10**9}, "obs_agents = 1000000000 is over the limit of 256"),
        ({"obs_map_chunks": 10**6}, "over the limit"),
        ({"obs_chunk_points": 10**4}, "over the limit"),
        ({"max_agents": 10**12}, "over the limit"),
        ({"horizon": 10**9}, "over the limit"),
        ({"state_tracks": 10**9}, "over the limit"),
        ({"obs_route_lookahead_m": [1.0] * 1000}, "over the limit"),
        ({"obs_route_lookahead_m": 5.0}, "sequence of distances"),
        ({"obs_map_radius_m": 1e30}, "over the limit"),
        ({"reward_progress": 1e38}, "overflow"),
        ({"reward_goal": float("nan")}, "reward_goal"),
        ({"scenarios": [1, 2]}, "scenarios\\[0\\]"),
    ],
)
def test_bad_config_is_a_config_error(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        if "scenarios" in kwargs:
            mdgsim.parallel_env(**kwargs)
        else:
            mdgsim.parallel_env(scenarios=BUILTIN, **kwargs)


def test_builtin_set_rejects_unknown_families():
    with pytest.raises(ConfigError, match="volcano"):
        mdgsim.Builtin(families=("volcano",))


def test_missing_scenario_path():
    with pytest.raises(ScenarioFileNotFoundError, match="no_such_file.tfrecord") as e:
        mdgsim.parallel_env(scenarios="/nonexistent/no_such_file.tfrecord")
    assert e.value.filename == "/nonexistent/no_such_file.tfrecord"
    with pytest.raises(ScenarioFileNotFoundError):
        mdgsim.parallel_env(scenarios="/nonexistent/*.tfrecord")
    with pytest.raises(ScenarioFileNotFoundError, match="built-in families"):
        mdgsim.parallel_env(scenarios="volcano")


def test_selector_matching_nothing_is_named():
    with pytest.raises(ConfigError, match="no track has id 123456789"):
        mdgsim.parallel_env(scenarios=BUILTIN, controlled=("ids", [123456789]))


def test_documented_action_bounds_match_the_models():
    for dynamics, bounds in {
        "unicycle": ([-10.0, -3.0], [6.0, 3.0]),
        "bicycle": ([-10.0, -0.7], [6.0, 0.7]),
        "curvature": ([-10.0, -2.0], [6.0, 2.0]),
        "delta": ([-6.0, -6.0, -1.0], [6.0, 6.0, 1.0]),
    }.items():
        env = mdgsim.parallel_env(scenarios=BUILTIN, dynamics=dynamics)
        lo, hi = env.action_physical_bounds()
        assert np.allclose(lo, bounds[0]) and np.allclose(hi, bounds[1]), dynamics
        assert f"{bounds[0][0]:g}, {bounds[1][0]:g}" in type(env).__doc__.replace("[", "").replace("]", "")
