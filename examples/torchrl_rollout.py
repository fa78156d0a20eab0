"""TorchRL: PettingZooWrapper on the default env, check_env_specs and a
random rollout, as TorchRL's docs use it (no settings for TorchRL's sake:
metrics that do not apply are mdgsim.NOT_APPLICABLE, a NaN, by default).

TorchRL's wrapper reads an observation for every agent of its group map at
each reset: past an episode's end, use an env whose episodes fill every
slot (here four vehicles of each built-in scene); agents that finish early
are masked (``use_mask=True``).

    .venv/bin/python examples/torchrl_rollout.py
"""

from __future__ import annotations

from torchrl.envs import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import mdgsim


def main() -> None:
    env = PettingZooWrapper(env=mdgsim.parallel_env(), use_mask=True)
    check_env_specs(env)
    print("check_env_specs: ok")
    rollout = env.rollout(100)  # to the first episode end
    group = next(iter(env.group_map))
    print("rollout batch size", tuple(rollout.batch_size))
    print("keys", sorted(str(k) for k in rollout.keys(True, True))[:8], "...")
    print("mean reward", float(rollout["next", group, "reward"].float().mean()))
    # Over several episodes: every reset fills all four slots.
    many = PettingZooWrapper(env=mdgsim.parallel_env(controlled="vehicles", max_agents=4, horizon=30), use_mask=True)
    check_env_specs(many)
    long = many.rollout(100, break_when_any_done=False)
    print("rollout over episode ends: batch size", tuple(long.batch_size))


if __name__ == "__main__":
    main()
