"""RLlib adapter: :func:`rllib_env` wraps a parallel env for RLlib's new API stack.

RLlib's own ``ParallelPettingZooEnv`` takes its agent ids and spaces from the
agents alive after its first ``reset()``, not from ``possible_agents``; on a
scenario set where a later episode fills more agent slots than the first,
RLlib then meets agent ids it has no space for (``KeyError: 'agent_13'``).
This adapter is that wrapper with every slot's spaces declared up front.
Ray is imported only when it is used.
"""

from __future__ import annotations

from typing import Any

from .config import EnvConfig
from .parallel import MdgsimParallelEnv, parallel_env


def rllib_env(config: EnvConfig | None = None, **kwargs: Any) -> Any:
    """An RLlib ``MultiAgentEnv`` over ``mdgsim.parallel_env(config, **kwargs)``
    whose agent ids and spaces are all of ``possible_agents``."""
    import gymnasium
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    class MdgsimRLlibEnv(ParallelPettingZooEnv):  # type: ignore[misc]
        def __init__(self, env: MdgsimParallelEnv) -> None:
            super().__init__(env)
            names = list(env.possible_agents)
            self._agent_ids = set(names)
            self.possible_agents = names
            self.observation_space = gymnasium.spaces.Dict({a: env.observation_space(a) for a in names})
            self.action_space = gymnasium.spaces.Dict({a: env.action_space(a) for a in names})

    return MdgsimRLlibEnv(parallel_env(config, **kwargs))
