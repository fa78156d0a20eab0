"""SuperSuit + Stable-Baselines3 PPO on the PettingZoo env (SuperSuit's
vector-env tutorial): every agent slot is one row of a vector env sharing
one policy. SuperSuit's vector env needs the same agents alive at every
step, so each episode fills all four slots (four vehicles of each built-in
scene) and no rule ends an agent early; everyone is truncated together at
the horizon. (SuperSuit's black_death wrapper, meant for agents that finish
early, ends an episode only when every agent is both terminated and
truncated, which no PettingZoo env that truncates at a horizon produces.) No seed
goes to PPO: SuperSuit 3.11's SB3 wrapper forwards it to a ``seed()``
that its ConcatVecEnv lacks; torch is seeded instead.

    .venv/bin/python examples/supersuit_sb3.py
"""

from __future__ import annotations

import supersuit as ss
import torch
from stable_baselines3 import PPO

import mdgsim


def main() -> None:
    env = mdgsim.parallel_env(
        controlled="vehicles", max_agents=4, horizon=40,
        terminate_on_collision=False, terminate_on_offroad=False, terminate_on_goal=False,
    )
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
    torch.manual_seed(0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=2, verbose=0)
    model.learn(total_timesteps=1024)
    print(f"SuperSuit + SB3 PPO: trained {model.num_timesteps} agent-steps on {venv.num_envs} rows")
    venv.close()


if __name__ == "__main__":
    main()
