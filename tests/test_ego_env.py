"""``mdgsim/Ego-v0``: Gymnasium's env checker in both background modes, on
built-in scenarios and the WOMD fixture."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mdgsim
from mdgsim import ConfigError, StateError


@pytest.mark.parametrize("background", ["log", "idm"])
@pytest.mark.parametrize("source", ["builtin", "womd"])
def test_check_env(womd_path, background, source):
    scenarios = mdgsim.Builtin(seeds=range(3)) if source == "builtin" else str(womd_path)
    env = gymnasium.make("mdgsim/Ego-v0", scenarios=scenarios, background=background, render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and obs.dtype == np.float32
    steps = 0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert type(terminated) is bool and type(truncated) is bool and isinstance(reward, float)
        done = terminated or truncated
        steps += 1
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    with pytest.raises(StateError):
        env.step(env.action_space.sample())


def test_ego_env_fixes_the_controlled_agent():
    with pytest.raises(ConfigError, match="fixed to the SDC"):
        gymnasium.make("mdgsim/Ego-v0", controlled="vehicles")
    with pytest.raises(ConfigError, match="unknown config key"):
        gymnasium.make("mdgsim/Ego-v0", colour="red")
