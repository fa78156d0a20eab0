"""The PettingZoo parallel environment over the Rust simulator."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _core
from .actions import check_action
from .config import EnvConfig
from .errors import ActionError, ConfigError, StateError
from .scenario_pool import ScenarioPool

#: Per-agent info keys (booleans: collision, offroad, at_fault_collision,
#: goal_reached, comfortable, kinematic_infeasible; the others floats;
#: ``None`` where a metric does not apply, e.g. off-road for a pedestrian).
INFO_NAMES: tuple[str, ...] = tuple(_core.Env.info_names())


class ScenarioSelector:
    """Which scenario each episode plays: the seed logic shared by the envs."""

    def __init__(self, pool: ScenarioPool, order: str) -> None:
        self.pool = pool
        self.order = order
        self.rng = np.random.default_rng()
        self.offset = 0
        self.episode = 0

    def next_index(self, seed: int | None, options: dict[str, Any] | None, rng: np.random.Generator | None = None) -> int:
        """The scenario index of the episode that a ``reset(seed, options)`` starts."""
        n = len(self.pool)
        options = dict(options or {})
        # Other keys are ignored (PettingZoo's API test passes arbitrary options).
        index = options.get("scenario_index")
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ConfigError(f"seed must be a non-negative int, got {seed!r}")
            self.rng = np.random.default_rng(int(seed))
            self.offset = int(seed) % n
            self.episode = 0
        rng = rng if rng is not None else self.rng
        if index is not None:
            if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < n:
                raise ConfigError(f"options['scenario_index'] must be an int in [0, {n}), got {index!r}")
            k = int(index)
        elif self.order == "sample":
            k = int(rng.integers(n))
        else:
            k = (self.offset + self.episode) % n
        self.episode += 1
        return k


def render_frame(core: _core.Env, config: EnvConfig, started: bool) -> np.ndarray | None:
    """``core``'s current frame with ``config``'s render settings (``None``, with a warning, without a render mode)."""
    if config.render_mode is None:
        gymnasium.logger.warn("render() called with render_mode=None: nothing to render")
        return None
    if not started:
        raise StateError("render() called before reset()")
    return core.render(config.render_width, config.render_height, config.render_view, config.render_radius_m)


def agent_names(core: _core.Env) -> list[str]:
    """``"<type>_<track id>"`` of each controlled agent, e.g. ``"vehicle_1234"``."""
    return [f"{t}_{i}" for t, i in zip(core.agent_types(), core.agent_ids())]


class MdgsimParallelEnv(ParallelEnv):
    """Multi-agent driving on real logs or built-in scenarios (PettingZoo parallel API).

    ## Description

    Every agent the ``controlled`` selectors choose (valid at the scenario's
    current step, at most ``max_agents``) is driven by the caller's actions;
    everyone else follows the ``background``: ``"idm"`` (reactive,
    lane-aware IDM for vehicles; pedestrians and cyclists replay their logs)
    or ``"log"`` (non-reactive replay). An episode starts at the scenario's
    current time index (11 steps of history) and steps 0.1 s at a time.
    Agent names are ``"<type>_<track id>"`` (``"vehicle_1234"``).
    ``possible_agents`` is fixed for an episode; ``agents`` shrinks as
    agents finish.

    ## Action Space

    ``Box(-1, 1, (d,), float32)`` per agent, normalised: 0 is the physical
    zero, +1 the dynamics model's upper bound, -1 its lower bound (piecewise
    linear). Unicycle (default, d = 2): acceleration in [-10, 6] m/s^2 and
    yaw rate in [-3, 3] rad/s; bicycle: acceleration in [-10, 6] m/s^2 and
    steering angle in [-0.7, 0.7] rad; delta: dx, dy in [-6, 6] m and
    dheading in [-1, 1] rad per step
    (``action_physical_bounds()`` gives the exact bounds). Finite values
    outside the box are clipped to it; NaN, infinite, wrongly shaped or
    non-floating actions raise :class:`ActionError` naming the agent.

    ## Observation Space

    ``Box(low, high, (D,), float32)`` per agent, computed in Rust, in the
    agent's frame (x forward, y left, metres; headings relative to the
    agent's), every feature clipped to its finite bounds. With the default
    settings (K = 8 agents, M = 16 map pieces of P = 4 points, R = 5 route
    points) D = 375:

    ====== ========== ==========================================================
    offset length     features
    ====== ========== ==========================================================
    0      8          ego: speed (m/s), acceleration (m/s^2), yaw rate (rad/s),
                      length, width (m), goal x, goal y (m), goal known (0/1)
    8      3 R        route ahead at ``obs_route_lookahead_m``: x, y, valid
    23     12 K       nearest agents first: valid, x, y, cos / sin of relative
                      heading, vx, vy (m/s), length, width, vehicle, pedestrian,
                      cyclist (one-hot)
    119    (8+2P) M   nearest map pieces first: valid, P points (x, y), lane,
                      road line, road edge, crosswalk (one-hot), signal stop /
                      caution / go (one-hot, for signalised lanes)
    ====== ========== ==========================================================

    Empty rows are zero. ``observation_blocks()`` returns the offsets for the
    configured sizes.

    ## Rewards

    Per agent and step: ``reward_progress`` per metre gained along its route
    (its log map-matched onto the lanes), ``reward_collision`` per step in
    collision, ``reward_offroad`` per step off-road, ``reward_goal`` once on
    coming within ``goal_radius_m`` of its goal (its last logged position).

    ## Episode End

    An agent terminates on collision, off-road or reaching its goal (each
    switchable: ``terminate_on_*``) and leaves ``agents``; it stays in the
    scene and brakes to a stop. Everyone still running is truncated at the
    end of the horizon (``horizon`` steps, default the log's end).

    ## Infos

    Per agent, fresh dicts on every call: ``collision``, ``offroad``,
    ``at_fault_collision``, ``goal_reached``, ``comfortable``,
    ``kinematic_infeasible`` (bools), ``progress_m``, ``goal_distance_m``,
    ``log_displacement_m``, ``ttc_s``, ``speed_excess_mps``, ``wrong_way_m``
    (floats); ``None`` where a metric does not apply.

    ## Arguments

    An :class:`EnvConfig` and / or its fields as keywords (see its
    docstring): ``scenarios``, ``controlled``, ``max_agents``,
    ``background``, ``dynamics``, ``horizon``, reward weights, termination
    rules, observation sizes, ``scenario_order``, ``render_mode``
    (``"rgb_array"``) and frame settings. ``reset(seed)`` picks the scenario
    reproducibly from the seed; ``reset(options={"scenario_index": k})``
    picks scenario ``k`` (other option keys are ignored).

    ## Version History

    * v0: initial release.
    """

    metadata = {
        "name": "mdgsim_parallel_v0",
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any) -> None:
        self.config = EnvConfig.build(config, **kwargs)
        self.render_mode = self.config.render_mode
        self._pool = ScenarioPool(self.config.scenarios)
        self._selector = ScenarioSelector(self._pool, self.config.scenario_order)
        self._core_config = self.config.to_core()
        self._core_index = 0
        self._core: _core.Env = _core.Env(self._pool[0], self._core_config)
        lo, hi = self._core.obs_bounds()
        self._obs_space = spaces.Box(lo, hi, dtype=np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (self._core.action_dim,), dtype=np.float32)
        self._act_shape = (self._core.action_dim,)
        self._set_agents()
        self.agents = []
        self._started = False

    def _set_agents(self) -> None:
        self.possible_agents = agent_names(self._core)
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self.observation_spaces = {a: self._obs_space for a in self.possible_agents}
        self.action_spaces = {a: self._act_space for a in self.possible_agents}
        self._core.set_names(self.possible_agents)

    def observation_space(self, agent: str) -> spaces.Box:
        """The observation space (one object shared by every agent)."""
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        """The action space (one object shared by every agent)."""
        return self._act_space

    def observation_blocks(self) -> list[tuple[str, int, int]]:
        """``(name, offset, length)`` of the observation blocks for this config."""
        return list(self._core.obs_blocks())

    def action_physical_bounds(self) -> tuple[list[float], list[float]]:
        """What -1 and +1 mean for each action component, in physical units."""
        return self._core.action_physical_bounds()

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        k = self._selector.next_index(seed, options)
        if k == self._core_index:
            obs, info = self._core.reset()
        else:
            self._core = _core.Env(self._pool[k], self._core_config)
            self._core_index = k
            obs, info = self._core.reset()
        self._set_agents()
        self.agents = list(self.possible_agents)
        self._started = True
        infos = info
        return (
            {a: obs[i] for i, a in enumerate(self.possible_agents)},
            {a: infos[i] for i, a in enumerate(self.possible_agents)},
        )

    def step(self, actions: dict[str, Any]) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self._started:
            raise StateError("step() called before reset()")
        if not self.agents:
            raise StateError("every agent has finished: call reset() to start a new episode")
        if not isinstance(actions, dict):
            raise ActionError(f"actions must be a dict from agent name to action, got {type(actions).__name__}")
        # Checks (unknown, finished and missing agents, shapes, dtypes,
        # non-finite values, all naming the agent), the step and the output
        # dicts happen in Rust; other array-likes go through check_action.
        obs, rewards, terminations, truncations, infos, still = self._core.step_named(actions, check_action)
        self.agents = still
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global view: every track's state, ``[num_tracks, 8]`` float32:
        x, y (m, scenario frame), heading (rad), vx, vy (m/s), length, width (m), valid."""
        if not self._started:
            raise StateError("state() called before reset()")
        return self._core.state()

    def render(self) -> np.ndarray | None:
        """The current top-down frame ``(H, W, 3)`` uint8 when ``render_mode="rgb_array"``."""
        return render_frame(self._core, self.config, self._started)

    def close(self) -> None:
        """Nothing to release."""


def parallel_env(config: EnvConfig | None = None, **kwargs: Any) -> MdgsimParallelEnv:
    """A PettingZoo parallel env; ``mdgsim.parallel_env()`` runs on built-in scenarios."""
    return MdgsimParallelEnv(config, **kwargs)
