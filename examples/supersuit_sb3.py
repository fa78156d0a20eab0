"""SuperSuit + Stable-Baselines3 PPO on the default PettingZoo env, as
SuperSuit's docs use it for envs whose agents finish at different times:
``black_death_v3`` keeps every slot of an episode in the vector env (a
finished agent observes zeros), then ``pettingzoo_env_to_vec_env_v1`` and
``concat_vec_envs_v1``; training runs over many episode ends. No seed goes
to PPO: SuperSuit 3.11's SB3 wrapper forwards it to a ``seed()`` that its
ConcatVecEnv lacks; torch is seeded instead.

The vector env has one row per agent slot (``possible_agents``); an episode
that fills fewer slots leaves the others zero-valued and done.

    .venv/bin/python examples/supersuit_sb3.py
"""

from __future__ import annotations

import supersuit as ss
import torch
from stable_baselines3 import PPO

import mdgsim


def main() -> None:
    env = ss.black_death_v3(mdgsim.parallel_env())
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
    torch.manual_seed(0)
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=2, verbose=0)
    # 256 steps per row: more than three episodes of the logs' 80 steps.
    model.learn(total_timesteps=256 * venv.num_envs)
    print(f"SuperSuit + SB3 PPO: trained {model.num_timesteps} agent-steps on {venv.num_envs} rows")
    venv.close()


if __name__ == "__main__":
    main()
