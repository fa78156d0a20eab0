"""Stable-Baselines3 PPO on mdgsim/Ego-v0 (the SDC alone, reactive IDM traffic).

    .venv/bin/python examples/sb3_ego.py
"""

from __future__ import annotations

import gymnasium
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env

import mdgsim  # noqa: F401 - registers mdgsim/Ego-v0


def main() -> None:
    env = gymnasium.make("mdgsim/Ego-v0", background="idm", horizon=50)
    check_env(env.unwrapped)
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=2, verbose=0, seed=0)
    model.learn(total_timesteps=512)
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        done = terminated or truncated
    print(f"SB3 PPO on Ego-v0: {model.num_timesteps} steps trained, evaluation return {total:.3f}")


if __name__ == "__main__":
    main()
