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
from .episodes import CoreCache, EpisodeCopies, Exclusive, ScenarioSelector, agent_slots
from .errors import ActionError, ConfigError, StateError
from .scenario_pool import ScenarioPool
from .selectors import LIMITS


#: Per-agent info keys besides ``track_id`` (booleans: collision, offroad,
#: at_fault_collision, goal_reached, comfortable, kinematic_infeasible; the
#: others floats; where a metric does not apply, e.g. off-road for a
#: pedestrian, the config's ``info_fill``: :data:`mdgsim.NOT_APPLICABLE`, a
#: NaN equal to itself, and False by default).
INFO_NAMES: tuple[str, ...] = tuple(_core.Env.info_names())


def render_frame(core: _core.Env, config: EnvConfig, started: bool, window: HumanWindow | None) -> np.ndarray | None:
    """``core``'s current frame with ``config``'s render settings: an
    ``(H, W, 3)`` array in ``"rgb_array"`` mode, shown in ``window`` (and
    ``None`` returned) in ``"human"`` mode; ``None`` with a warning without
    a render mode."""
    if config.render_mode is None:
        gymnasium.logger.warn("render() called with render_mode=None: nothing to render")
        return None
    if not started:
        raise StateError("render() called before reset()")
    frame = core.render(config.render_width, config.render_height, config.render_view, config.render_radius_m)
    if window is not None:
        window.show(frame)
        return None
    return frame


class HumanWindow:
    """The window of ``render_mode="human"``: frames drawn with matplotlib
    (an optional dependency, checked when the env is made) at the env's
    frame rate."""

    def __init__(self, fps: int) -> None:
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:
            raise ConfigError('render_mode="human" draws with matplotlib: pip install matplotlib (or use "rgb_array")')
        self.fps = fps
        self._figure: Any = None
        self._image: Any = None

    def show(self, frame: np.ndarray) -> None:
        import warnings

        import matplotlib.pyplot as plt

        if self._figure is None or not plt.fignum_exists(self._figure.number):
            self._figure, ax = plt.subplots(num="mdgsim", figsize=(frame.shape[1] / 100, frame.shape[0] / 100))
            ax.set_axis_off()
            self._image = ax.imshow(frame)
        else:
            self._image.set_data(frame)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a non-interactive backend (no display) warns on pause
            plt.pause(1.0 / self.fps)

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None

    def __getstate__(self) -> dict[str, Any]:
        return {"fps": self.fps}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.fps = state["fps"]
        self._figure = None
        self._image = None

    def __deepcopy__(self, memo: dict[int, Any]) -> HumanWindow:
        return HumanWindow(self.fps)


class FrameRendering:
    """``render()`` and ``close()`` of a single-scene env (a mixin of the
    parallel env and ``Ego-v0``)."""

    _core: _core.Env
    config: EnvConfig
    _started: bool
    _window: HumanWindow | None
    _exclusive: Exclusive

    def render(self) -> np.ndarray | None:
        """The current top-down frame ``(H, W, 3)`` uint8 with
        ``render_mode="rgb_array"``; shown in a window with ``"human"``."""
        with self._exclusive("render()"):
            return render_frame(self._core, self.config, self._started, self._window)

    def close(self) -> None:
        """Closes the ``"human"`` window, if any."""
        if self._window is not None:
            self._window.close()


def state_space(rows: int) -> spaces.Box:
    """The space of ``state()``: ``rows`` x 8 float32, positions and speeds
    unbounded (headings are not wrapped in logs), sizes non-negative,
    valid in {0, 1}."""
    inf = np.float32(np.inf)
    low = np.array([-inf, -inf, -inf, -inf, -inf, 0, 0, 0], dtype=np.float32)
    high = np.array([inf, inf, inf, inf, inf, inf, inf, 1], dtype=np.float32)
    return spaces.Box(np.tile(low, (rows, 1)), np.tile(high, (rows, 1)), dtype=np.float32)


class MdgsimParallelEnv(EpisodeCopies, FrameRendering, ParallelEnv):
    """Multi-agent driving on real logs or built-in scenarios (PettingZoo parallel API).

    ## Description

    Every agent the ``controlled`` selectors choose (valid at the scenario's
    current step, at most ``max_agents``) is driven by the caller's actions;
    everyone else follows the ``background``: ``"idm"`` (reactive,
    lane-aware IDM for vehicles; pedestrians and cyclists replay their logs)
    or ``"log"`` (non-reactive replay). An episode starts at the scenario's
    current time index (11 steps of history) and steps 0.1 s at a time.

    ## Agents

    ``possible_agents`` is fixed when the env is made, whatever scenario an
    episode plays: slots ``"agent_0"`` .. ``"agent_{S-1}"``, S =
    ``max_agents``, or else the most agents the selectors choose in any
    scenario of the set (for built-in sets, the selectors' bound: 9 for the
    SDC and its tracks to predict). Each episode fills slots ``agent_0``,
    ``agent_1``, ... with its controlled agents, nearest the SDC first;
    ``agents`` lists the filled slots still acting and shrinks as agents
    finish. ``infos[agent]["track_id"]`` says which scenario agent holds a
    slot (also :meth:`agent_track_ids`).

    ## Action Space

    ``Box(-1, 1, (d,), float32)`` per agent, normalised: 0 is the physical
    zero, +1 the dynamics model's upper bound, -1 its lower bound (piecewise
    linear). Unicycle (default, d = 2): acceleration in [-10, 6] m/s^2 and
    yaw rate in [-3, 3] rad/s; bicycle: acceleration in [-10, 6] m/s^2 and
    steering angle in [-0.7, 0.7] rad; curvature: acceleration in
    [-10, 6] m/s^2 and curvature in [-2, 2] 1/m (each agent's curvature
    clipped to 1 / max(0.5 m, 1.1 x its length), its yaw rate, speed x
    curvature, to 3 rad/s: nothing turns in place); delta: dx, dy in
    [-6, 6] m and dheading in [-1, 1] rad per step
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
    scene and brakes to a stop. Every agent still running is truncated at
    the end of the horizon (``horizon`` steps, default the log's end), also
    one that a rule terminates at that same step (both flags set).

    ## Infos

    Per agent, fresh dicts on every call: ``track_id`` (int),
    ``collision``, ``offroad``,
    ``at_fault_collision``, ``goal_reached``, ``comfortable``,
    ``kinematic_infeasible`` (bools), ``progress_m``, ``goal_distance_m``,
    ``log_displacement_m``, ``ttc_s``, ``speed_excess_mps``, ``wrong_way_m``
    (floats). Where a metric does not apply, floats hold ``info_fill``
    (default :data:`mdgsim.NOT_APPLICABLE`, a NaN that compares equal to
    itself, so that infos of two equal runs compare equal) and flags
    False, so that tensor-building clients such as TorchRL read them as
    they are; ``info_fill=None`` puts ``None`` there instead.

    ## Arguments

    An :class:`EnvConfig` and / or its fields as keywords (see its
    docstring): ``scenarios``, ``controlled``, ``max_agents``,
    ``background``, ``dynamics``, ``horizon``, reward weights, termination
    rules, observation sizes, ``state_tracks``, ``scenario_order``,
    ``render_mode`` (``"rgb_array"``, or ``"human"`` with matplotlib) and
    frame settings. ``reset(seed)`` picks the scenario reproducibly from the
    seed; ``reset(options={"scenario_index": k})`` picks scenario ``k``
    (other option keys are ignored).

    ## Copies

    The env pickles (the scenario set by its source: a path is read again,
    loaded scenarios travel as bytes; the current episode as its actions,
    replayed) and deep-copies (the simulator state cloned); either copy
    continues bitwise like the original. An env serves one thread at a
    time: a call while another thread is inside it raises
    :class:`StateError`.

    ## Version History

    * v0: initial release; fixed agent slots, truncation of agents that
      terminate on the last step, ``state_space``, pickling.
    """

    _SHARED = ("config", "_obs_space", "_act_space", "state_space", "observation_spaces", "action_spaces")

    metadata = {
        "name": "mdgsim_parallel_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any) -> None:
        self.config = EnvConfig.build(config, **kwargs)
        self.render_mode = self.config.render_mode
        pool = ScenarioPool(self.config.scenarios)
        self._core_config = self.config.to_core()
        slots = agent_slots(self.config, pool, self._core_config)
        if slots > LIMITS["agents_per_scene"]:
            raise ConfigError(
                f"the scenarios have {slots} controlled agents, over the limit of "
                f"{int(LIMITS['agents_per_scene'])} agent slots: set max_agents"
            )
        # The core never controls more agents than there are slots.
        self._core_config["max_agents"] = slots
        self._state_rows = max(self.config.state_tracks, slots)
        self._selector = ScenarioSelector(pool, self.config.scenario_order)
        self._cores = CoreCache(pool, self._core_config)
        self._window = HumanWindow(self.metadata["render_fps"]) if self.render_mode == "human" else None
        self._exclusive = Exclusive()
        self._core_index = 0
        self._core: _core.Env = self._cores.get(0)
        lo, hi = self._core.obs_bounds()
        self._obs_space = spaces.Box(lo, hi, dtype=np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (self._core.action_dim,), dtype=np.float32)
        self.possible_agents = [f"agent_{k}" for k in range(slots)]
        self.observation_spaces = {a: self._obs_space for a in self.possible_agents}
        self.action_spaces = {a: self._act_space for a in self.possible_agents}
        self.state_space = state_space(self._state_rows)
        self.agents = []
        self._started = False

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

    def agent_track_ids(self) -> dict[str, int]:
        """The track id of the scenario agent in each occupied slot this episode."""
        return dict(zip(self.possible_agents, self._core.agent_ids()))

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        with self._exclusive("reset()"):
            k = self._selector.next_index(seed, options)
            core = self._cores.get(k)
            obs, infos = core.reset()
            names = self.possible_agents[: len(infos)]
            core.set_names(names)
            self._core, self._core_index = core, k
            self.agents = list(names)
            self._started = True
            self._cores.prefetch(self._selector.peek())
            return (
                {a: obs[i] for i, a in enumerate(names)},
                {a: infos[i] for i, a in enumerate(names)},
            )

    def step(self, actions: dict[str, Any]) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        with self._exclusive("step()"):
            if not self._started:
                raise StateError("step() called before reset()")
            if not isinstance(actions, dict):
                raise ActionError(f"actions must be a dict from agent name to action, got {type(actions).__name__}")
            if not self.agents:
                # As PettingZoo's aec_to_parallel answers a step with no live
                # agents (SuperSuit's black_death takes one more): five empty
                # dicts, the final state kept. Only finished agents may be named.
                unknown = [a for a in actions if a not in self.possible_agents]
                if unknown:
                    raise ActionError(f"action for {unknown[0]!r}, which is not an agent of this env", agent=unknown[0])
                return {}, {}, {}, {}, {}
            # Checks (unknown, finished and missing agents, shapes, dtypes,
            # non-finite values, all naming the agent), the step and the output
            # dicts happen in Rust; other array-likes go through check_action.
            obs, rewards, terminations, truncations, infos, still = self._core.step_named(actions, check_action)
            self.agents = still
            return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global view, ``state_space``'s shape ``[R, 8]`` float32 with R =
        max(``state_tracks``, number of agent slots): row k < slots is the
        agent in slot ``agent_k`` (zeros where the slot is empty), the rows
        after them the other tracks valid now, nearest ``agent_0`` first;
        columns x, y (m, scenario frame), heading (rad), vx, vy (m/s),
        length, width (m), valid. Unused rows are zeros; tracks beyond R
        are left out."""
        with self._exclusive("state()"):
            if not self._started:
                raise StateError("state() called before reset()")
            return self._core.state(len(self.possible_agents), self._state_rows)


    def _restored(self) -> None:
        self._core.set_names(self.possible_agents[: len(self._core.agent_ids())])


def parallel_env(config: EnvConfig | None = None, **kwargs: Any) -> MdgsimParallelEnv:
    """A PettingZoo parallel env; ``mdgsim.parallel_env()`` runs on built-in scenarios."""
    return MdgsimParallelEnv(config, **kwargs)
