"""RLlib PPO (new API stack) on the PettingZoo env, one policy shared by every agent slot.

The env goes through ``mdgsim.rllib.rllib_env``: RLlib's own
``ParallelPettingZooEnv`` with the spaces of every agent slot declared (the
plain wrapper takes them from the first episode's agents, and the default
built-in set has scenes with fewer agents than slots).

    .venv/bin/python examples/rllib_ppo.py          # two training iterations
"""

from __future__ import annotations

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.tune.registry import register_env

from mdgsim.rllib import rllib_env


def make_env(_config: dict):
    # The SDC and its tracks to predict: 9 slots, filled differently per scene.
    return rllib_env(horizon=40)


def main() -> None:
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    register_env("mdgsim", make_env)
    config = (
        PPOConfig()
        .environment("mdgsim")
        .env_runners(num_env_runners=0, rollout_fragment_length=100)
        .training(train_batch_size_per_learner=400, minibatch_size=100, num_epochs=2)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **k: "shared")
    )
    algo = config.build_algo()
    for i in range(2):
        result = algo.train()
        runners = result["env_runners"]
        print(
            f"iteration {i + 1}: {runners['num_env_steps_sampled_lifetime']} env steps, "
            f"{runners.get('num_episodes_lifetime', 0)} episodes, "
            f"mean episode return {runners.get('episode_return_mean', float('nan')):.3f}"
        )
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
