"""The PettingZoo contract as the clients read it, on built-in scenarios (so
it runs with or without ../shared): PettingZoo's own tests (parallel API,
AEC API through parallel_to_aec, seed, state, render), fixed agent slots,
truncation at the horizon, SuperSuit's vector conversion, pickling and
deep copies that continue bitwise, and misuse from several threads."""

from __future__ import annotations

import copy
import math
import pickle
import threading

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test
from pettingzoo.test.state_test import state_test
from pettingzoo.utils.conversions import parallel_to_aec

import mdgsim
from mdgsim import StateError

BUILTIN = mdgsim.Builtin(seeds=range(4))


def make(**kw):
    return mdgsim.parallel_env(scenarios=kw.pop("scenarios", BUILTIN), **kw)


def test_pettingzoo_parallel_api_on_the_default_multi_scenario_set():
    parallel_api_test(mdgsim.parallel_env(), num_cycles=300)


def test_pettingzoo_aec_api_through_parallel_to_aec():
    api_test(parallel_to_aec(mdgsim.parallel_env()), num_cycles=300)


def test_pettingzoo_seed_test():
    parallel_seed_test(lambda: make(background="idm"))


def test_pettingzoo_state_test():
    state_test(parallel_to_aec(make()), make(), num_cycles=200)


def test_pettingzoo_render_test():
    render_test(lambda render_mode=None: parallel_to_aec(make(render_mode=render_mode, render_width=64, render_height=48)))


def test_possible_agents_and_spaces_never_change_across_scenarios():
    env = make(controlled="all_valid")
    names = list(env.possible_agents)
    spaces = {a: (env.observation_space(a), env.action_space(a)) for a in names}
    state_space = env.state_space
    counts = set()
    for seed in range(len(BUILTIN)):
        obs, _ = env.reset(seed=seed)
        counts.add(len(obs))
        assert env.possible_agents == names
        assert set(env.agents) <= set(names) and env.agents == names[: len(env.agents)]
        for a in names:
            assert env.observation_space(a) is spaces[a][0] and env.action_space(a) is spaces[a][1]
        s = env.state()
        assert s.shape == state_space.shape and state_space.contains(s)
    assert len(counts) > 1, "the set should hold scenarios with different agent counts"
    assert max(counts) == len(names), "slots: the most agents of any scenario"


def test_slots_follow_max_agents_and_the_state_rows_lead_with_them():
    env = make(controlled="all_valid", max_agents=5, state_tracks=20)
    assert env.possible_agents == [f"agent_{k}" for k in range(5)]
    _, infos = env.reset(seed=0)
    s = env.state()
    assert s.shape == (20, 8)
    core = env._core
    ids = core.agent_ids()
    scenario = env._cores.pool[0]
    t = scenario.current_time_index
    traj = scenario.trajectories()[:, t]
    for k, a in enumerate(env.agents):
        i = list(scenario.track_ids).index(ids[k])
        assert infos[a]["track_id"] == ids[k]
        assert np.allclose(s[k, :2], traj[i, :2]) and s[k, 7] == 1


def test_default_builtin_set_needs_no_generation_for_its_slots():
    env = mdgsim.parallel_env()
    assert len(env.possible_agents) == 1 + mdgsim._core.BUILTIN_MAX_TRACKS_TO_PREDICT
    assert len(env._cores.pool._cache) <= 2  # scenario 0 (and the prefetched next), not all 300


def test_every_live_agent_is_truncated_at_the_horizon_even_when_it_terminates_there():
    # Goal radius large enough that every agent "reaches its goal" on the last step.
    env = make(horizon=4, controlled="all_valid", background="log", terminate_on_collision=False,
               terminate_on_offroad=False)
    env.reset(seed=1)
    for _ in range(3):
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    live = list(env.agents)
    _, _, term, trunc, _ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert set(trunc) == set(live) and all(trunc.values())
    assert env.agents == []
    # RLlib's __all__ flags: every agent of the last step is truncated.
    assert all(trunc[a] for a in trunc)


def test_terminated_and_truncated_together_on_the_last_step():
    env = make(horizon=3, controlled="all_valid", background="log", goal_radius_m=10_000.0,
               terminate_on_goal=False)
    env.reset(seed=0)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    env2 = make(horizon=3, controlled="all_valid", background="log", goal_radius_m=10_000.0)
    env2.reset(seed=0)
    _, _, term, trunc, _ = env2.step({a: np.zeros(2, np.float32) for a in env2.agents})
    assert all(term.values()), "every agent is within its goal radius: terminated at once"
    env3 = make(horizon=1, controlled="all_valid", background="log", goal_radius_m=10_000.0)
    env3.reset(seed=0)
    _, _, term, trunc, _ = env3.step({a: np.zeros(2, np.float32) for a in env3.agents})
    assert all(term.values()) and all(trunc.values()), (term, trunc)


def test_supersuit_black_death_vector_env_runs_over_episode_ends():
    ss = pytest.importorskip("supersuit", reason="supersuit is not installed")
    # As SuperSuit's docs use it for agents that finish at different times
    # (early terminations on): black_death takes one more step once every
    # agent has finished, which the env answers with five empty dicts.
    # SuperSuit reads every slot at reset: four vehicles fill them in every
    # built-in scene, across the scenes the resets cycle through.
    env = ss.black_death_v3(make(controlled="vehicles", max_agents=4, horizon=10))
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 2, num_cpus=0, base_class="gymnasium")
    rows = venv.num_envs
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (rows, venv.observation_space.shape[0])
    ends = 0
    rng = np.random.default_rng(0)
    for _ in range(60):  # at least three episode ends of each scene (automatic resets)
        obs, rew, term, trunc, _ = venv.step(rng.uniform(-1, 1, (rows, 2)).astype(np.float32))
        ends += int(term[: rows // 2].all())
        assert obs.shape[0] == rows and np.isfinite(obs).all() and np.isfinite(rew).all()
    assert ends >= 3, ends
    venv.close()


def test_infos_hold_a_nan_equal_to_itself_where_a_metric_does_not_apply():
    env = make(controlled="all_valid", horizon=5)
    _, infos = env.reset(seed=0)
    values = [v for info in infos.values() for v in info.values()]
    assert all(isinstance(v, (bool, int, float)) for v in values), "no None by default (TorchRL reads every entry)"
    missing = [v for v in values if isinstance(v, float) and v != v + 0.0]
    assert missing and all(v is mdgsim.NOT_APPLICABLE for v in missing)
    na = mdgsim.NOT_APPLICABLE
    assert na == na and math.isnan(na) and math.isnan(na + 1.0) and na != float("nan")
    assert pickle.loads(pickle.dumps(na)) is na and copy.deepcopy(na) is na
    assert mdgsim.EnvConfig(info_fill=float("nan")).info_fill is na
    config = mdgsim.EnvConfig(horizon=20)
    assert pickle.loads(pickle.dumps(config)) == config
    _, none_infos = make(controlled="all_valid", horizon=5, info_fill=None).reset(seed=0)
    assert any(v is None for info in none_infos.values() for v in info.values())
    _, zero_infos = make(controlled="all_valid", horizon=5, info_fill=0.0).reset(seed=0)
    assert not any(v is None or v is na for info in zero_infos.values() for v in info.values())


def test_torchrl_check_env_specs_and_rollout_on_the_default_env():
    pytest.importorskip("torchrl", reason="torchrl is not installed")
    from torchrl.envs import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = PettingZooWrapper(env=mdgsim.parallel_env(), use_mask=True)
    check_env_specs(env)
    rollout = env.rollout(50)
    group = next(iter(env.group_map))
    assert rollout["next", group, "reward"].isfinite().all()


def episode(env, action_seed):
    rng = np.random.default_rng(action_seed)
    out = []
    while env.agents:
        o, r, te, tr, i = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        out.append(({a: v.tobytes() for a, v in o.items()}, r, te, tr))
    return out


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_mid_episode_continues_bitwise(how):
    env = make(controlled="all_valid", background="idm")
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(15):
        env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert twin.agents == env.agents and np.array_equal(twin.state(), env.state())
    a, b = episode(env, 7), episode(twin, 7)
    assert len(a) > 10 and a == b
    # The scenario choice goes on alike too.
    assert np.array_equal(env.reset()[0]["agent_0"], twin.reset()[0]["agent_0"])


def test_copies_before_reset_and_of_the_other_envs():
    env = make()
    pickle.loads(pickle.dumps(env)).reset(seed=0)
    copy.deepcopy(env).reset(seed=0)
    ego = mdgsim.EgoEnv(scenarios=BUILTIN, background="idm", terminate_on_collision=False,
                        terminate_on_offroad=False, terminate_on_goal=False)
    ego.reset(seed=3)
    for _ in range(5):
        ego.step(np.array([0.2, 0.0], np.float32))
    for how in (pickle, copy):
        twin = pickle.loads(pickle.dumps(ego)) if how is pickle else copy.deepcopy(ego)
        for k in range(10):
            a = np.array([0.3, -0.1 * (k % 3)], np.float32)
            oa, ra, ta, ua, _ = ego.step(a)
            ob, rb, tb, ub, _ = twin.step(a)
            assert (oa.tobytes(), ra, ta, ua) == (ob.tobytes(), rb, tb, ub)
            if ta or ua:
                break
        ego = twin
    config = mdgsim.EnvConfig(scenarios=[mdgsim.embedded("highway", 1)], horizon=20)
    assert pickle.loads(pickle.dumps(config)) == config


def test_scenarios_pickle_by_their_bytes():
    for s in (mdgsim.embedded("intersection", 3), mdgsim.embedded("t_junction", 9, density=2.0)):
        t = pickle.loads(pickle.dumps(s))
        assert t == s and t is not s and t.to_bytes() == s.to_bytes()
        assert np.array_equal(t.trajectories(), s.trajectories())
        assert copy.deepcopy(s) == s


def test_scenarios_from_files_pickle(womd_path, gpudrive_path):
    for s in (mdgsim.load_scenario(womd_path), mdgsim.load_scenario(gpudrive_path)):
        t = pickle.loads(pickle.dumps(s))
        assert t == s and t.origin == s.origin and t.map_features().__len__() == s.map_features().__len__()


def test_one_env_stepped_from_two_threads_is_refused_not_corrupted():
    env = make(controlled="all_valid", background="idm", obs_map_chunks=256, obs_map_radius_m=200.0,
               terminate_on_collision=False, terminate_on_offroad=False, terminate_on_goal=False)
    env.reset(seed=0)
    errors: list[BaseException] = []
    steps = [0]
    start = threading.Barrier(3)

    def work():
        start.wait()
        for _ in range(30):
            try:
                if not env.agents:
                    return
                env.step({a: np.zeros(2, np.float32) for a in list(env.agents)})
                steps[0] += 1
            except StateError as e:
                errors.append(e)
            except Exception as e:  # noqa: BLE001 - anything else is the failure this test looks for
                errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(isinstance(e, (StateError, mdgsim.ActionError)) for e in errors), errors
    # The GIL is released inside a step, so the three threads overlap.
    assert any(isinstance(e, StateError) and "another thread" in str(e) for e in errors), "no call was refused"
    # The env is consistent: a twin stepped alone the same number of times agrees.
    twin = make(controlled="all_valid", background="idm", obs_map_chunks=256, obs_map_radius_m=200.0,
                terminate_on_collision=False, terminate_on_offroad=False, terminate_on_goal=False)
    twin.reset(seed=0)
    for _ in range(steps[0]):
        twin.step({a: np.zeros(2, np.float32) for a in twin.agents})
    assert np.array_equal(env.state(), twin.state())


def test_a_rejected_reset_consumes_no_seed():
    env = make(scenario_order="sample")
    env.reset(seed=5)
    twin = copy.deepcopy(env)
    with pytest.raises(mdgsim.ConfigError):
        env.reset(seed=-1)
    with pytest.raises(mdgsim.ConfigError):
        env.reset(options={"scenario_index": 10**9})
    assert np.array_equal(env.reset()[0]["agent_0"], twin.reset()[0]["agent_0"])
    ego = mdgsim.EgoEnv(scenarios=BUILTIN)
    with pytest.raises(mdgsim.ConfigError):
        ego.reset(seed=-3)
    ego.reset(seed=0)
