"""One owner for every name and limit: the Python layer offers exactly the
names Rust accepts (``mdgsim._core.names()``) and reads Rust's limits
(``mdgsim._core.limits()``); each name Python offers works end to end, and
a name Rust refuses is refused by Python with an error naming the argument."""

from __future__ import annotations

import numpy as np
import pytest

import mdgsim
from mdgsim import _core, config, loading, policy, selectors

NAMES = dict(_core.names())
LIMITS = dict(_core.limits())


def test_python_reads_its_lists_and_limits_from_rust() -> None:
    assert config.DYNAMICS == tuple(NAMES["env_dynamics"])
    assert set(NAMES["env_dynamics"]) < set(NAMES["dynamics"])
    assert set(config.BACKGROUNDS) | {"policy"} == set(NAMES["backgrounds"])
    assert config.RENDER_VIEWS == tuple(NAMES["render_views"])
    assert selectors.SELECTOR_NAMES == tuple(NAMES["selectors"])
    assert selectors.SELECTOR_KINDS == tuple(NAMES["selector_kinds"])
    assert loading.FORMATS == tuple(NAMES["formats"]) == mdgsim.FORMATS
    assert loading.FAMILIES == tuple(NAMES["families"]) == mdgsim.FAMILIES
    assert policy.SCHEDULES == tuple(NAMES["schedules"])
    assert policy.CLOSED_LOOP_SCHEDULES == tuple(NAMES["closed_loop_schedules"])
    assert policy.MAX_SAMPLES == LIMITS["samples"] and policy.MAX_STEPS == LIMITS["schedule_steps"]
    assert config.LIMITS == LIMITS


@pytest.mark.parametrize("dynamics", NAMES["dynamics"])
def test_every_dynamics_name_steps_or_is_refused_for_its_unbounded_actions(dynamics: str) -> None:
    if dynamics not in NAMES["env_dynamics"]:
        with pytest.raises(mdgsim.ConfigError, match="dynamics"):
            mdgsim.parallel_env(scenarios="intersection", dynamics=dynamics)
        core = mdgsim.EnvConfig(scenarios="intersection").to_core()
        with pytest.raises(mdgsim.ConfigError, match="unbounded actions.*unicycle, bicycle, curvature, delta"):
            _core.Env(mdgsim.embedded("intersection", 0), {**core, "dynamics": dynamics})
        return
    env = mdgsim.parallel_env(scenarios="intersection", dynamics=dynamics, horizon=3)
    env.reset(seed=0)
    env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})


@pytest.mark.parametrize("name", NAMES["selectors"])
def test_every_selector_name_reaches_rust(name: str) -> None:
    try:
        mdgsim.parallel_env(scenarios=[mdgsim.embedded("highway", 3)], controlled=name)
    except mdgsim.ConfigError as e:  # a selector that matches nothing in this scene
        assert "unknown" not in str(e) and name in str(e), e


@pytest.mark.parametrize("background", config.BACKGROUNDS)
def test_every_background_name_runs(background: str) -> None:
    env = mdgsim.parallel_env(scenarios="t_junction", background=background, horizon=2)
    env.reset(seed=0)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})


@pytest.mark.parametrize("view", NAMES["render_views"])
def test_every_render_view_draws(view: str) -> None:
    env = mdgsim.parallel_env(scenarios="highway", render_mode="rgb_array", render_view=view, render_width=64,
                              render_height=48)
    env.reset(seed=0)
    assert env.render().shape == (48, 64, 3)


def test_every_format_and_family_name_is_read(tmp_path) -> None:
    path = tmp_path / "one.tfrecord"
    mdgsim.save_scenarios(path, [mdgsim.embedded(NAMES["families"][0], 1)])
    for family in NAMES["families"]:
        assert mdgsim.embedded(family, 1).num_tracks > 0
    for fmt in NAMES["formats"]:
        try:
            mdgsim.load_scenario(path, format=fmt)
        except mdgsim.DataError:  # a TFRecord read as JSON: refused as data, not as a name
            assert fmt != "womd"


@pytest.mark.parametrize("schedule", NAMES["schedules"])
def test_every_schedule_name_samples(schedule: str) -> None:
    p = mdgsim.MDGPolicy.pretrained()
    scene = mdgsim.embedded("intersection", 2)
    masks = None
    if schedule == "custom":
        n, ta, k = p.agents, p.horizon // int(p.config["chunk"]), int(p.config["levels"])
        masks = np.stack([np.full((n, ta), k, np.uint8), np.zeros((n, ta), np.uint8)])
    traj, _ = p.sample(scene, schedule=schedule, steps=2, masks=masks)
    assert np.isfinite(traj).all()
    if schedule in NAMES["closed_loop_schedules"]:
        assert mdgsim.MDGTraffic(p, schedule=schedule, steps=2).options["schedule"] == schedule


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"dynamics": "rocket"}, "dynamics"),
        ({"background": "policy"}, "background"),
        ({"controlled": "everyone"}, "in controlled"),
        ({"render_view": "birdseye"}, "render_view"),
    ],
)
def test_a_name_rust_refuses_python_refuses_naming_the_argument(kwargs: dict, says: str) -> None:
    with pytest.raises(mdgsim.ConfigError, match=says):
        mdgsim.EnvConfig(**kwargs)


def test_rust_refuses_unknown_names_listing_what_it_accepts() -> None:
    core = mdgsim.EnvConfig(scenarios="highway").to_core()
    scene = mdgsim.embedded("highway", 0)
    for key, bad, listed in (("dynamics", "rocket", "unicycle"), ("background", "bogus", "idm"),
                             ("controlled", ["everyone"], "tracks_to_predict")):
        with pytest.raises(mdgsim.ConfigError, match=listed):
            _core.Env(scene, {**core, key: bad})
    with pytest.raises(mdgsim.ConfigError, match="obs_agents"):
        _core.Env(scene, {**core, "obs_agents": "many"})
    with pytest.raises(mdgsim.ConfigError, match="bogus_key"):
        _core.Env(scene, {**core, "bogus_key": 1})


def test_traffic_agents_errors_name_agents() -> None:
    with pytest.raises(mdgsim.ConfigError, match="in agents"):
        mdgsim.MDGTraffic(agents="everyone")
