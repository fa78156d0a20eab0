"""``mdgsim/Ego-v0``: single-agent control of the self-driving car (Gymnasium API)."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _core
from .actions import check_action
from .config import EnvConfig
from .errors import ConfigError, StateError
from .episodes import CoreCache, EpisodeCopies, Exclusive, ScenarioSelector
from .parallel import FrameRendering, HumanWindow
from .scenario_pool import ScenarioPool


class EgoEnv(EpisodeCopies, FrameRendering, gymnasium.Env):
    """Drive the SDC through real logs or built-in scenarios (Gymnasium API).

    ## Description

    The self-driving car takes the actions; everyone else follows the
    ``background`` (``"idm"``: reactive lane-aware IDM for vehicles,
    ``"log"``: replay). Episodes start at the scenario's current time index
    and step 0.1 s at a time. Scenarios without an SDC are an error.

    ## Action Space

    ``Box(-1, 1, (d,), float32)``, normalised exactly as in
    :class:`mdgsim.parallel.MdgsimParallelEnv` (0 is the physical zero, +1 /
    -1 the dynamics model's bounds; finite values outside are clipped).

    ## Observation Space

    ``Box(low, high, (D,), float32)``: the same ego-centric layout as the
    parallel env (ego state and goal, route ahead, K nearest agents, M
    nearest map pieces with signal states; D = 375 with the defaults).

    ## Rewards

    ``reward_progress`` per metre along the route, ``reward_collision`` /
    ``reward_offroad`` per step in collision / off-road, ``reward_goal`` on
    reaching the goal (the SDC's last logged position).

    ## Episode End

    Terminated on collision, off-road or goal (each switchable); truncated
    at the end of the horizon.

    ## Arguments

    The fields of :class:`EnvConfig` as keywords (``controlled`` and
    ``max_agents`` are fixed to the SDC): ``gymnasium.make("mdgsim/Ego-v0",
    background="log", scenarios="path/to/file.tfrecord")``.

    ## Copies

    Pickles and deep-copies like the parallel env: a copy made mid-episode
    continues bitwise like the original. One thread at a time.

    ## Version History

    * v0: initial release.
    """

    _SHARED = ("config", "observation_space", "action_space")

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any) -> None:
        for key in ("controlled", "max_agents"):
            if key in kwargs:
                raise ConfigError(f"{key} is fixed to the SDC in mdgsim/Ego-v0")
        base = EnvConfig.build(config, **kwargs)
        self.config = dataclasses.replace(base, controlled=("sdc",), max_agents=1)
        self.render_mode = self.config.render_mode
        pool = ScenarioPool(self.config.scenarios)
        self._selector = ScenarioSelector(pool, self.config.scenario_order, own_rng=False)
        self._core_config = self.config.to_core()
        self._cores = CoreCache(pool, self._core_config)
        self._window = HumanWindow(self.metadata["render_fps"]) if self.render_mode == "human" else None
        self._exclusive = Exclusive()
        self._core_index = 0
        self._core = self._cores.get(0)
        lo, hi = self._core.obs_bounds()
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self._core.action_dim,), dtype=np.float32)
        self._started = False
        self._over = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        with self._exclusive("reset()"):
            # Checked before super().reset, so that a rejected seed changes nothing.
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64):
                raise ConfigError(f"seed must be an int in [0, 2**64), got {seed!r}")
            super().reset(seed=seed)
            k = self._selector.next_index(seed, options, rng=self.np_random)
            core = self._cores.get(k)
            obs, info = core.reset()
            self._core, self._core_index = core, k
            self._started = True
            self._over = False
            self._cores.prefetch(self._selector.peek())
            return obs[0], info[0]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        with self._exclusive("step()"):
            if not self._started:
                raise StateError("step() called before reset()")
            if self._over:
                raise StateError("the episode is over: call reset() to start a new one")
            name = f"sdc_{self._core.agent_ids()[0]}"
            a = check_action(name, action, self.action_space.shape[0])
            obs, rew, term, trunc, info = self._core.step(a[None, :])
            terminated, truncated = bool(term[0]), bool(trunc[0])
            self._over = terminated or truncated
            return obs[0], float(rew[0]), terminated, truncated, info[0]

