"""MDG in the loop from Python: goal guidance and objectives in sample(),
MDG as an env's background traffic (parallel env, Ego-v0, VectorEnv,
render), MDGPolicy.act(env) for the env's own agents, the evaluation
commands, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import mdgsim
from mdgsim.cli import main


@pytest.fixture(scope="module")
def policy() -> mdgsim.MDGPolicy:
    return mdgsim.MDGPolicy.pretrained()


def _end_goals(scene: mdgsim.Scenario, ids: np.ndarray, horizon: int, rows: range) -> dict[int, tuple[float, float]]:
    """Logged positions at the end of the horizon of the given rows."""
    t = scene.current_time_index + horizon
    traj, valid, all_ids = scene.trajectories(), scene.valid(), list(scene.track_ids)
    goals = {}
    for r in rows:
        tid = int(ids[r])
        k = all_ids.index(tid)
        if valid[k, t]:
            goals[tid] = (float(traj[k, t, 0]), float(traj[k, t, 1]))
    return goals


def test_goal_guidance_moves_targets_toward_their_goals(policy: mdgsim.MDGPolicy) -> None:
    free_d, guided_d = [], []
    for seed in range(3):
        scene = mdgsim.embedded("intersection", 40 + seed)
        free, ids = policy.sample(scene, schedule="agents", steps=5, seed=seed)
        goals = _end_goals(scene, ids, policy.horizon, range(1, 5))
        assert goals
        # Goal reaching alone (keeping boxes apart holds some targets short
        # of their goals behind the generated traffic ahead).
        guided, ids2 = policy.sample(scene, schedule="agents", steps=5, seed=seed, goals=goals, guidance_alpha=0.8,
                                     keep_apart=False)
        assert list(ids2) == list(ids)
        for tid, g in goals.items():
            r = list(ids).index(tid)
            free_d.append(np.hypot(*(free[0, r, -1, :2] - g)))
            guided_d.append(np.hypot(*(guided[0, r, -1, :2] - g)))
    assert np.mean(guided_d) < 0.5 * np.mean(free_d), (np.mean(guided_d), np.mean(free_d))
    assert np.median(guided_d) < 1.0, guided_d


def test_a_python_objective_is_applied_to_the_targets(policy: mdgsim.MDGPolicy) -> None:
    scene = mdgsim.embedded("highway", 3)
    free, ids = policy.sample(scene, seed=1)
    target = int(ids[2])
    seen = []

    def shift_left(states: np.ndarray, track_ids: list[int]) -> np.ndarray:
        seen.append((states.shape, list(track_ids)))
        out = states.copy()
        out[:, :, 1] += 4.0
        return out

    guided, _ = policy.sample(scene, seed=1, targets=[target], objective=shift_left)
    assert seen and all(s == ((1, policy.horizon, 4), [target]) for s in seen)
    assert guided[0, 2, -1, 1] > free[0, 2, -1, 1] + 0.5

    def fails(states: np.ndarray, track_ids: list[int]) -> np.ndarray:
        raise ValueError("objective says no")

    with pytest.raises(ValueError, match="objective says no"):
        policy.sample(scene, targets=[target], objective=fails)
    with pytest.raises(mdgsim.ConfigError, match="shape"):
        policy.sample(scene, targets=[target], objective=lambda s, i: s[:, :3])
    with pytest.raises(mdgsim.ConfigError, match="finite"):
        policy.sample(scene, targets=[target], objective=lambda s, i: s * np.nan)


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"goals": {987654: (0.0, 0.0)}}, "987654"),
        ({"goals": {"GOAL": (0.0, 0.0)}}, "track id"),
        ({"goals": "north"}, "dict"),
        ({"goals": {}}, "at least one"),
        ({"guidance_alpha": 0.0}, "guidance_alpha"),
        ({"guidance_alpha": 1.5}, "guidance_alpha"),
        ({"guidance_alpha": float("nan")}, "guidance_alpha"),
        ({"objective": 3}, "callable"),
        ({"targets": [1]}, "objective"),
    ],
)
def test_bad_guidance_is_a_config_error_and_leaves_the_env_usable(
    policy: mdgsim.MDGPolicy, kwargs: dict, says: str
) -> None:
    env = mdgsim.parallel_env(scenarios="highway", horizon=5)
    env.reset(seed=0)
    _, ids = policy.sample(env)
    if "guidance_alpha" in kwargs:
        kwargs = {"goals": {int(ids[1]): (0.0, 0.0)}, **kwargs}
    with pytest.raises(mdgsim.ConfigError, match=says):
        policy.sample(env, **kwargs)
    with pytest.raises(mdgsim.ConfigError, match="finite"):
        policy.sample(env, goals={int(ids[1]): (float("nan"), 0.0)})
    env.step({a: env.action_space(a).sample() for a in env.agents})


def test_act_returns_actions_in_the_action_space_for_exactly_the_env_agents(policy: mdgsim.MDGPolicy) -> None:
    env = mdgsim.parallel_env(scenarios="intersection", controlled="all_valid", max_agents=6, horizon=25)
    env.reset(seed=2)
    actor = policy.actor(replan_every=5)
    steps = 0
    while env.agents:
        acts = actor.act(env)
        assert set(acts) == set(env.agents)
        for a, v in acts.items():
            assert env.action_space(a).contains(v), (a, v)
        env.step(acts)
        steps += 1
    assert steps == 25
    # Replans on its interval: 25 steps at every 5, more if agents finish.
    assert actor.stats["replans"] >= 5
    # The policy's own act() keeps one actor per env, and a reset restarts it.
    env.reset(seed=2)
    first = policy.act(env)
    env.reset(seed=2)
    again = policy.act(env)
    assert all(np.array_equal(first[a], again[a]) for a in first)
    ego = gymnasium.make("mdgsim/Ego-v0", scenarios="highway", horizon=5)
    ego.reset(seed=0)
    a = policy.act(ego)
    assert ego.action_space.contains(a)
    with pytest.raises(mdgsim.ConfigError, match="act"):
        policy.act(object())


def test_act_drives_envs_of_any_bounded_dynamics_along_the_same_plan(policy: mdgsim.MDGPolicy) -> None:
    # The actor tracks the model's planned states with the env's own
    # dynamics, so the agents end up where the plan takes them whatever
    # the env's action space.
    ends = {}
    for dynamics in ("unicycle", "bicycle", "curvature", "delta"):
        env = mdgsim.parallel_env(scenarios="highway", controlled="all_valid", max_agents=4, dynamics=dynamics, horizon=10)
        env.reset(seed=0)
        actor = policy.actor()
        while env.agents:
            acts = actor.act(env)
            assert all(env.action_space(a).contains(v) for a, v in acts.items()), dynamics
            env.step(acts)
        ends[dynamics] = _vehicle_positions(env)
    for dynamics, xy in ends.items():
        assert np.abs(xy - ends[policy.actions]).max() < 0.5, dynamics


def _vehicle_positions(env: mdgsim.MdgsimParallelEnv) -> np.ndarray:
    return env.state()[:, :2].copy()


def test_mdg_background_drives_the_traffic_in_rust(policy: mdgsim.MDGPolicy) -> None:
    def run(background: object) -> np.ndarray:
        env = mdgsim.parallel_env(scenarios="intersection", background=background, horizon=20)
        env.reset(seed=1)
        while env.agents:
            env.step({a: np.zeros(2, np.float32) for a in env.agents})
        return _vehicle_positions(env)

    log = run("log")
    mdg = run(mdgsim.MDGTraffic(policy, replan_every=10))
    again = run(mdgsim.MDGTraffic(policy, replan_every=10))
    assert np.array_equal(mdg, again), "the same seed gives the same rollout"
    assert not np.allclose(mdg, log), "MDG moves the background"
    assert np.isfinite(run("mdg")).all()
    # "mdg:R" names the shipped model's traffic replanning every R steps.
    assert np.array_equal(run("mdg:20"), run(mdgsim.MDGTraffic(replan_every=20)))
    assert not np.array_equal(run("mdg:20"), run("mdg"))
    for name, says in [("mdg:81", "background 'mdg:81': replan_every"), ("mdg:x", "positive integer"),
                       ("idm:3", "'mdg:R' or an MDGTraffic, got 'idm:3'")]:
        with pytest.raises(mdgsim.ConfigError, match=says):
            mdgsim.parallel_env(scenarios="intersection", background=name)
    traffic = mdgsim.MDGTraffic(policy, replan_every=1, reuse=False, schedule="time", steps=2, route_guidance=False)
    o = traffic.options
    assert (o["replan_every"], o["schedule"], o["reuse"], o["route_guidance"]) == (1, "time", False, False)


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"replan_every": 0}, "replan_every"),
        ({"replan_every": 10_000}, "replan_every"),
        ({"schedule": "diagonal"}, "schedule"),
        ({"reuse_level": 0}, "reuse_level"),
        ({"reuse": "yes"}, "reuse"),
        ({"route_guidance": 1}, "route_guidance"),
        ({"guidance_alpha": 0.0}, "guidance_alpha"),
        ({"policy": "pretrained"}, "MDGPolicy"),
    ],
)
def test_bad_traffic_settings_are_config_errors(policy: mdgsim.MDGPolicy, kwargs: dict, says: str) -> None:
    kwargs = {"policy": policy, **kwargs}
    with pytest.raises(mdgsim.ConfigError, match=says):
        mdgsim.MDGTraffic(**kwargs)


def test_a_background_selector_matching_nothing_is_an_error(policy: mdgsim.MDGPolicy) -> None:
    traffic = mdgsim.MDGTraffic(policy, agents=("ids", [987654]))
    with pytest.raises(mdgsim.MdgsimError, match="987654"):
        mdgsim.parallel_env(scenarios="highway", background=traffic).reset(seed=0)
    with pytest.raises(mdgsim.ConfigError, match="background"):
        mdgsim.parallel_env(scenarios="highway", background=3)
    # A selection MDG drives: the SDC is the caller's, two tracks are MDG's.
    scene = mdgsim.embedded("highway", 0)
    sdc = int(scene.track_ids[scene.sdc_track_index])
    ids = [int(t) for t in scene.track_ids if t != sdc][:2]
    env = mdgsim.parallel_env(scenarios=[scene], background=mdgsim.MDGTraffic(policy, agents=("ids", ids)), horizon=12)
    env.reset(seed=0)
    while env.agents:
        env.step({a: np.zeros(2, np.float32) for a in env.agents})


def obs_rows(venv: mdgsim.VectorEnv) -> int:
    return venv.num_envs * venv.agents_per_env


def test_vector_env_and_ego_with_mdg_traffic(policy: mdgsim.MDGPolicy) -> None:
    traffic = mdgsim.MDGTraffic(policy)
    venv = mdgsim.VectorEnv(num_envs=2, agents_per_env=2, scenarios="highway", background=traffic, horizon=12)
    venv.reset(seed=0)
    done = 0
    for _ in range(15):
        obs, rew, term, trunc, mask, episode_done = venv.step(np.zeros((obs_rows(venv), 2), np.float32))
        done += int(episode_done.sum())
    assert np.isfinite(obs).all() and done == 2, "both scenes ended at the horizon and restarted"
    # Bitwise the same on any number of threads.
    runs = []
    for threads in (1, 2):
        v = mdgsim.VectorEnv(num_envs=2, agents_per_env=2, scenarios="highway", background=traffic, horizon=12, threads=threads)
        v.reset(seed=3)
        for _ in range(12):
            out = v.step(np.full((obs_rows(v), 2), 0.3, np.float32))
        runs.append(out[0])
    assert np.array_equal(runs[0], runs[1])
    ego = gymnasium.make("mdgsim/Ego-v0", scenarios="t_junction", background="mdg", horizon=12)
    ego.reset(seed=0)
    for _ in range(12):
        _, _, term, trunc, _ = ego.step(np.zeros(2, np.float32))
        if term or trunc:
            break


def test_render_with_mdg_background(tmp_path: Path) -> None:
    out = tmp_path / "mdg.gif"
    assert main(["render", "builtin:highway:2", "--out", str(out), "--background", "mdg", "--horizon", "12"]) == 0
    assert out.read_bytes()[:6] == b"GIF89a"


def test_eval_guidance_and_closed_loop_commands(tmp_path: Path) -> None:
    g = tmp_path / "guidance.json"
    assert main(["eval-guidance", "pretrained", "--scenes", "2", "--samples", "2", "--steps", "1,3", "--json", str(g), "--quiet"]) == 0
    rows = json.loads(g.read_text())
    keys = {"method", "steps", "guided", "collision_rate", "goal_reach_rate", "sade", "ms_per_scene"}
    assert all(keys <= set(r) for r in rows)
    assert [(r["steps"], r["guided"], r["keep_apart"]) for r in rows[:6]] == [
        (1, False, False), (3, False, False), (1, True, False), (3, True, False), (1, True, True), (3, True, True),
    ]
    assert all(0.0 <= r["goal_reach_rate"] <= 1.0 for r in rows)
    c = tmp_path / "closed.json"
    assert main(["eval-closedloop", "pretrained", "--scenes", "2", "--horizon", "20", "--json", str(c), "--quiet"]) == 0
    rows = json.loads(c.read_text())
    assert [r["method"] for r in rows] == [
        "MDG 1 Hz, reuse, log routes",
        "MDG 1 Hz, log routes",
        "MDG 1 Hz, reuse, lane-graph routes, no logged rows",
        "MDG 1 Hz, reuse",
        "MDG 1 Hz",
        "IDM",
        "log",
    ]
    assert all(r["agent_steps"] > 0 for r in rows)
    assert rows[-1]["collision_rate"] <= 0.05
    assert all(0.0 <= r["at_fault_collision_rate"] <= r["collision_rate"] for r in rows)
    assert main(["eval-guidance", "pretrained", "--scenes", "1", "--alpha", "2", "--quiet"]) == 1


def _run(env, steps: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        if not env.agents:
            break
        o, r, te, tr, _ = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        out.append(({a: v.tobytes() for a, v in o.items()}, r, te, tr, env.state().tobytes()))
    return out


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_an_env_with_mdg_traffic_copies_mid_episode_and_continues_bitwise(
    policy: mdgsim.MDGPolicy, how: str
) -> None:
    import copy
    import pickle

    env = mdgsim.parallel_env(scenarios="intersection", background=policy.traffic(replan_every=5), horizon=40)
    env.reset(seed=3)
    _run(env, 12, seed=1)  # mid-plan: the last replan was at step 10
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert twin.agents == env.agents and twin.state().tobytes() == env.state().tobytes()
    a, b = _run(env, 20, seed=2), _run(twin, 20, seed=2)
    assert len(a) >= 10 and a == b


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_ego_with_mdg_traffic_copies_mid_episode_and_continues_bitwise(how: str) -> None:
    import copy
    import pickle

    ego = gymnasium.make("mdgsim/Ego-v0", scenarios="highway", background="mdg", horizon=30).unwrapped
    ego.reset(seed=1)
    for _ in range(7):
        ego.step(np.array([0.2, 0.0], np.float32))
    twin = pickle.loads(pickle.dumps(ego)) if how == "pickle" else copy.deepcopy(ego)
    for k in range(15):
        act = np.array([0.3, -0.1 * (k % 3)], np.float32)
        oa, ra, ta, ua, _ = ego.step(act)
        ob, rb, tb, ub, _ = twin.step(act)
        assert (oa.tobytes(), ra, ta, ua) == (ob.tobytes(), rb, tb, ub)
        if ta or ua:
            break


def test_policy_and_traffic_pickle_and_copy(policy: mdgsim.MDGPolicy) -> None:
    import copy
    import pickle

    scene = mdgsim.embedded("t_junction", 5)
    want, _ = policy.sample(scene, seed=4)
    back = pickle.loads(pickle.dumps(policy))
    got, _ = back.sample(scene, seed=4)
    assert got.tobytes() == want.tobytes() and back.metadata == policy.metadata
    assert copy.deepcopy(policy)._core is policy._core and copy.copy(policy._core) is policy._core
    traffic = policy.traffic(replan_every=3, reuse=False, seed=9)
    for twin in (pickle.loads(pickle.dumps(traffic)), copy.deepcopy(traffic)):
        assert twin.options == traffic.options
    # One copy of the weights however many settings share them.
    blob = pickle.dumps([traffic, policy.traffic(seed=1), policy])
    assert len(blob) < 1.5 * len(pickle.dumps(policy))


def test_an_actor_deep_copies_with_its_plan_and_refuses_pickling(policy: mdgsim.MDGPolicy) -> None:
    import copy
    import pickle

    env = mdgsim.parallel_env(scenarios="intersection", horizon=30)
    env.reset(seed=0)
    for _ in range(4):
        env.step(policy.act(env))
    env2, policy2 = copy.deepcopy((env, policy))
    for _ in range(8):
        if not env.agents:
            break
        a, b = policy.act(env), policy2.act(env2)
        assert {k: v.tobytes() for k, v in a.items()} == {k: v.tobytes() for k, v in b.items()}
        env.step(a)
        env2.step(b)
    with pytest.raises(mdgsim.ConfigError, match="deepcopy"):
        pickle.dumps(policy.actor())
