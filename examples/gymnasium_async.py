"""Gymnasium's async vector env over mdgsim/Ego-v0 (one process per copy:
the env is pickled into each worker).

    .venv/bin/python examples/gymnasium_async.py
"""

from __future__ import annotations

import gymnasium
import numpy as np

import mdgsim  # noqa: F401 - registers mdgsim/Ego-v0


def main() -> None:
    envs = gymnasium.make_vec("mdgsim/Ego-v0", num_envs=2, vectorization_mode="async", horizon=30)
    obs, _ = envs.reset(seed=0)
    total = np.zeros(2)
    for _ in range(60):
        obs, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
        total += rewards
    print(f"make_vec async: observations {obs.shape}, summed rewards {np.round(total, 3).tolist()}")
    envs.close()


if __name__ == "__main__":
    main()
