"""TorchRL: PettingZooWrapper, check_env_specs and a random rollout.

    .venv/bin/python examples/torchrl_rollout.py
"""

from __future__ import annotations

from torchrl.envs import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import mdgsim


def main() -> None:
    env = PettingZooWrapper(
        # TorchRL builds tensors from infos: metrics that do not apply are NaN, not None.
        mdgsim.parallel_env(max_agents=4, horizon=30, info_fill=float("nan")), use_mask=True, group_map={"agents": [f"agent_{k}" for k in range(4)]}
    )
    check_env_specs(env)
    print("check_env_specs: ok")
    rollout = env.rollout(30)
    print("rollout batch size", tuple(rollout.batch_size))
    print("keys", sorted(str(k) for k in rollout.keys(True, True))[:8], "...")
    print("mean reward", float(rollout["next", "agents", "reward"].float().mean()))


if __name__ == "__main__":
    main()
