"""The batched API: arrays written in place, a done mask with automatic
resets, the same results as stepping each scene alone, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import mdgsim
from mdgsim import ActionError, ConfigError, StateError
from mdgsim._core import Env

SCENES = [mdgsim.embedded(f, s) for s in range(2) for f in mdgsim.FAMILIES]


def make(threads=1, **kw):
    return mdgsim.VectorEnv(scenarios=SCENES, num_envs=4, agents_per_env=8, threads=threads, seed=3, **kw)


def actions_at(k, rows):
    return (np.sin(np.arange(rows * 2, dtype=np.float32) * 0.37 + k) * 0.6).reshape(rows, 2)


def test_buffers_are_shared_and_shaped():
    v = make()
    obs, mask = v.reset()
    assert obs is v.observations and mask is v.mask
    assert obs.shape == (32, v.single_observation_space.shape[0]) and obs.dtype == np.float32
    out = v.step(actions_at(0, 32))
    assert out[0] is obs and out[4] is mask and out[1].dtype == np.float32 and out[2].dtype == bool
    assert v.single_observation_space.contains(obs[mask][0])


def test_batched_equals_each_scene_alone_and_threads_agree():
    traces = []
    for threads in (1, 2):
        v = make(threads)
        v.reset()
        picks = v.scenario_indices()
        trace = [v.observations.copy()]
        for k in range(25):
            v.step(actions_at(k, v.num_rows))
            trace += [v.observations.copy(), v.rewards.copy(), v.terminated.copy(), v.mask.copy()]
        traces.append(trace)
    for a, b in zip(*traces):
        assert np.array_equal(a, b)
    trace = traces[0]
    core_cfg = mdgsim.EnvConfig(scenarios=SCENES, max_agents=8).to_core()
    for e, j in enumerate(picks):
        env = Env(SCENES[j], core_cfg)
        obs, _ = env.reset()
        n = obs.shape[0]
        rows = slice(e * 8, e * 8 + n)
        assert np.array_equal(trace[0][rows], obs)
        for k in range(25):
            if env.episode_over:
                break
            o, r, te, _, _ = env.step(actions_at(k, 32)[rows])
            assert np.array_equal(trace[1 + 4 * k][rows], o), (e, k)
            assert np.array_equal(trace[2 + 4 * k][rows], r)
            assert np.array_equal(trace[3 + 4 * k][rows], te)


def test_done_scenes_restart_automatically():
    v = mdgsim.VectorEnv(scenarios=SCENES, num_envs=2, agents_per_env=4, threads=1, horizon=5)
    v.reset(seed=0)
    for k in range(5):
        v.step(np.zeros((8, 2), np.float32))
    assert v.episode_done.all() and v.truncated[v.mask].all() or v.episode_done.all()
    assert v.mask.any(), "restarted scenes act again"
    v.step(np.zeros((8, 2), np.float32))
    assert not v.episode_done.any()


def test_masked_rows_are_ignored_and_bad_actions_rejected():
    v = make()
    v.reset()
    a = actions_at(0, 32)
    a[~v.mask] = np.nan  # rows without an agent may hold anything
    v.step(a)
    before = v.observations.copy()
    row = int(np.flatnonzero(v.mask)[0])
    a = actions_at(1, 32)
    a[row, 0] = np.inf
    with pytest.raises(ActionError, match=f"row {row}"):
        v.step(a)
    with pytest.raises(ActionError, match="shape"):
        v.step(np.zeros((31, 2), np.float32))
    with pytest.raises(ActionError, match="dtype"):
        v.step(np.zeros((32, 2), np.int32))
    assert np.array_equal(v.observations, before)
    v.step(actions_at(1, 32))


def test_bad_arguments():
    with pytest.raises(StateError):
        make().step(np.zeros((32, 2), np.float32))
    with pytest.raises(ConfigError, match="num_envs"):
        mdgsim.VectorEnv(scenarios=SCENES, num_envs=0)
    with pytest.raises(ConfigError, match="unknown config key"):
        mdgsim.VectorEnv(scenarios=SCENES, flavour=1)


def small_venv(**kw):
    return mdgsim.VectorEnv(scenarios=mdgsim.Builtin(seeds=range(3)), num_envs=3, agents_per_env=4, threads=2, **kw)


@pytest.mark.parametrize(
    "name, make, match",
    [
        ("observations", lambda v: np.asfortranarray(v.observations), "C-contiguous"),
        ("observations", lambda v: v.observations.astype(np.float64), "float32"),
        ("rewards", lambda v: v.rewards.astype(np.float64), "float32"),
        ("mask", lambda v: v.mask.astype(np.uint8), "bool"),
        ("observations", lambda v: _readonly(v.observations.copy()), "read-only"),
        ("rewards", lambda v: v.observations[:, 0], "C-contiguous"),
        ("truncated", lambda v: v.terminated, "overlaps"),
        ("observations", lambda v: [[0.0]], "NumPy array"),
    ],
)
def test_bad_buffers_are_refused_and_change_nothing(name, make, match):
    v = small_venv()
    v.reset(seed=0)
    before = v.observations.copy()
    good = getattr(v, name)
    setattr(v, name, make(v))
    with pytest.raises(mdgsim.ConfigError, match=match):
        v.step(np.zeros((v.num_rows, 2), np.float32))
    setattr(v, name, good)
    assert np.array_equal(v.observations, before)
    v.step(np.zeros((v.num_rows, 2), np.float32))


def _readonly(a):
    a.flags.writeable = False
    return a


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"num_envs": 10**6}, "num_envs = 1000000 is over the limit"),
        ({"agents_per_env": 10**7}, "over the limit"),
        ({"num_envs": 60_000, "agents_per_env": 4000}, "rows is over the limit"),
        ({"threads": 10**5}, "threads must be an int in \\[1, 256\\]"),
        ({"threads": 0}, "threads"),
        ({"obs_map_chunks": 1024, "obs_chunk_points": 64, "num_envs": 512, "agents_per_env": 1024}, "over the limit"),
    ],
)
def test_absurd_batch_sizes_are_refused_before_allocation(kw, match):
    base = {"num_envs": 2, "agents_per_env": 2, "threads": 1}
    with pytest.raises(mdgsim.ConfigError, match=match):
        mdgsim.VectorEnv(scenarios=mdgsim.Builtin(seeds=range(1)), **{**base, **kw})


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_vector_env_copies_continue_bitwise(how):
    import copy
    import pickle

    v = small_venv(horizon=15)
    v.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):  # past an automatic reset
        v.step(rng.uniform(-1, 1, (v.num_rows, 2)).astype(np.float32))
    twin = pickle.loads(pickle.dumps(v)) if how == "pickle" else copy.deepcopy(v)
    assert twin.observations is not v.observations
    for _ in range(25):
        a = rng.uniform(-1, 1, (v.num_rows, 2)).astype(np.float32)
        x = [b.copy() for b in v.step(a)]
        y = [b.copy() for b in twin.step(a)]
        for p, q in zip(x, y):
            assert p.tobytes() == q.tobytes()
    assert v.scenario_indices() == twin.scenario_indices()
    v.close()
    with pytest.raises(mdgsim.StateError, match="closed"):
        v.step(np.zeros((v.num_rows, 2), np.float32))
    twin.step(np.zeros((twin.num_rows, 2), np.float32))


def test_vector_env_spaces_follow_gymnasium():
    v = small_venv()
    assert v.observation_space.shape == (v.num_rows, v.single_observation_space.shape[0])
    assert v.action_space.shape == (v.num_rows, 2)
    obs, _ = v.reset(seed=0)
    assert v.observation_space.contains(obs)


def test_one_vector_env_stepped_from_two_threads_is_refused():
    import threading

    v = mdgsim.VectorEnv(scenarios=mdgsim.Builtin(seeds=range(2)), num_envs=6, agents_per_env=16, threads=1,
                         obs_map_chunks=256, obs_map_radius_m=200.0)
    v.reset(seed=0)
    errors = []
    start = threading.Barrier(3)
    refused = threading.Event()

    def work():
        start.wait()
        # The GIL is released inside a step, so the threads overlap within a
        # few steps; stop once a refusal has been seen (bounded either way).
        for _ in range(500):
            if refused.is_set():
                return
            try:
                v.step(np.zeros((v.num_rows, 2), np.float32))
            except Exception as e:  # noqa: BLE001 - anything but StateError is the failure looked for
                errors.append(e)
                refused.set()

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors, "no call was refused: the threads never overlapped inside a step"
    assert all(isinstance(e, mdgsim.StateError) and "another thread" in str(e) for e in errors), errors


def test_a_replaced_mask_of_another_dtype_is_a_config_error():
    v = mdgsim.VectorEnv(scenarios=mdgsim.Builtin(seeds=range(1)), num_envs=2, agents_per_env=2, threads=1)
    v.reset(seed=0)
    v.mask = v.mask.astype(np.float32)
    with pytest.raises(mdgsim.ConfigError, match="mask"):
        v.step(np.zeros((v.num_rows, 2), np.float32))
