"""SuperSuit + Stable-Baselines3 PPO on the PettingZoo env, as SuperSuit's
docs use it for agents that finish at different times: ``black_death_v3``
keeps a finished agent's row (zero observations) until the episode ends,
then ``pettingzoo_env_to_vec_env_v1`` and ``concat_vec_envs_v1``; training
runs over many episode ends, early terminations on. No seed goes to PPO:
SuperSuit 3.11's SB3 wrapper forwards it to a ``seed()`` that its
ConcatVecEnv lacks; torch is seeded instead.

SuperSuit's vector env reads an observation for every agent slot
(``possible_agents``) at each reset, so every episode must fill every
slot: here four vehicles of each built-in scene. (The default selectors,
the SDC and its tracks to predict, fill all nine slots in 282 of the 300
default built-in scenes and five to eight in the other 18 t-junctions;
SuperSuit refuses those at reset, as does TorchRL's wrapper.)

    .venv/bin/python examples/supersuit_sb3.py
"""

from __future__ import annotations

import supersuit as ss
import torch
from stable_baselines3 import PPO

import mdgsim


def main() -> None:
    env = ss.black_death_v3(mdgsim.parallel_env(controlled="vehicles", max_agents=4))
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
    torch.manual_seed(0)
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=2, verbose=0)
    # 256 steps per row: more than three episodes of the logs' 80 steps (fewer with early ends).
    model.learn(total_timesteps=256 * venv.num_envs)
    print(f"SuperSuit + SB3 PPO: trained {model.num_timesteps} agent-steps on {venv.num_envs} rows")
    venv.close()


if __name__ == "__main__":
    main()
