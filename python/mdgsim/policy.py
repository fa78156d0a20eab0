"""MDG (Masked Denoising Generation): sample joint futures of the agents of
a scenario or a running env from a trained checkpoint.

>>> import mdgsim
>>> policy = mdgsim.MDGPolicy.pretrained()
>>> scene = mdgsim.embedded("highway", 7)
>>> traj, ids = policy.sample(scene, schedule="time", steps=5, num_samples=4, seed=0)
>>> traj.shape   # [S, N, T, (x, y, heading)]: this scene has 24 agents
(4, 24, 80, 3)

The model sees the ``N`` agents nearest the SDC (the SDC first) and
predicts every one of them jointly; ``ids`` holds their track ids in row
order. Positions are in the scenario frame (metres, radians), one row per
0.1 s simulator step after the current one.
"""

from __future__ import annotations

import copy
import json
import math
import weakref
from collections.abc import Callable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import CheckpointError, ConfigError
from .selectors import LIMITS, NAMES, alpha, core_selectors, int_in, selectors

#: File name of the checkpoint shipped inside the package.
PRETRAINED_FILE = "mdg_cpu_small.safetensors"

#: Schedules :meth:`MDGPolicy.sample` takes, and those MDG traffic replans with (Rust's names).
SCHEDULES = NAMES["schedules"]
CLOSED_LOOP_SCHEDULES = NAMES["closed_loop_schedules"]
ROUTE_SOURCES = NAMES["route_sources"]

#: Most samples one call draws (``mdgsim_policy::config::limits::SAMPLES``).
MAX_SAMPLES = int(LIMITS["samples"])
#: Most denoising steps of a schedule (``mdgsim_policy::config::limits::SCHEDULE_STEPS``).
MAX_STEPS = int(LIMITS["schedule_steps"])


class MDGPolicy:
    """A trained MDG model.

    Load one with :meth:`load` (a ``.safetensors`` file written by
    ``mdgsim train``, with its ``.json`` metadata beside it) or
    :meth:`pretrained` (the ``cpu-small`` checkpoint shipped with mdgsim).

    The model pickles as its checkpoint's bytes (an unpickled copy needs no
    file); the actors :meth:`act` keeps per env are left out. A deep copy
    shares the (immutable) model and copies those actors, each keyed by the
    copy of its env where the same ``deepcopy`` call copied the env too:
    ``copy.deepcopy((env, policy))`` continues bitwise like the original.
    """

    def __init__(self, core: Any) -> None:
        self._core = core
        self.metadata: dict[str, Any] = json.loads(core.metadata_json)
        #: The model's settings (``MdgConfig``), e.g. ``config["agents"]``.
        self.config: dict[str, Any] = self.metadata["config"]
        self._actors: weakref.WeakKeyDictionary[Any, MDGActor] = weakref.WeakKeyDictionary()

    def __getstate__(self) -> dict[str, Any]:
        return {"core": self._core}

    def __setstate__(self, state: dict[str, Any]) -> None:
        MDGPolicy.__init__(self, state["core"])

    def __deepcopy__(self, memo: dict[int, Any]) -> MDGPolicy:
        new = MDGPolicy(self._core)
        memo[id(self)] = new
        for env, actor in list(self._actors.items()):
            new._actors[memo.get(id(env), env)] = copy.deepcopy(actor, memo)
        return new

    @classmethod
    def load(cls, path: str | Path) -> MDGPolicy:
        """Loads a checkpoint; raises :class:`mdgsim.CheckpointError` naming
        the file and the tensor when it does not fit the model."""
        try:
            p = Path(path)
        except TypeError:
            raise CheckpointError(f"checkpoint path must be a str or path, got {type(path).__name__}", file=repr(path)) from None
        if not p.is_file():
            raise CheckpointError(f"{p}: no such checkpoint", file=str(p))
        return cls(_core.MdgPolicy.load(str(p)))

    @classmethod
    def pretrained(cls) -> MDGPolicy:
        """The ``cpu-small`` checkpoint trained on built-in scenarios and
        shipped with the package (see ``docs/mdg.md`` for how it was trained
        and its open-loop scores)."""
        path = resources.files("mdgsim").joinpath("weights", PRETRAINED_FILE)
        with resources.as_file(path) as p:
            return cls.load(p)

    @property
    def path(self) -> Path:
        """The checkpoint file."""
        return Path(self._core.path)

    @property
    def agents(self) -> int:
        """Agent rows N of the model."""
        return int(self.config["agents"])

    @property
    def horizon(self) -> int:
        """Predicted simulator steps T (0.1 s each)."""
        return int(self.config["horizon"])

    @property
    def actions(self) -> str:
        """The model's action space and dynamics: ``"unicycle"``
        (acceleration, yaw rate) or ``"curvature"`` (acceleration,
        curvature); checkpoints from before the setting are unicycle."""
        return str(self.config.get("actions", "unicycle"))

    def sample(
        self,
        scene_or_env: Any,
        schedule: str = "one_step",
        steps: int = 1,
        num_samples: int = 1,
        seed: int = 0,
        order: list[int] | None = None,
        masks: npt.ArrayLike | None = None,
        goals: Mapping[int, tuple[float, float]] | None = None,
        guidance_alpha: float = 0.8,
        objective: Callable[[npt.NDArray[np.float32], list[int]], npt.ArrayLike] | None = None,
        targets: list[int] | None = None,
        keep_apart: bool = True,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]:
        """Joint future trajectories of the scene's agents.

        Args:
            scene_or_env: a :class:`mdgsim.Scenario` (taken at its current
                time index) or an mdgsim env (``parallel_env``, ``Ego-v0``,
                taken at its current state).
            schedule: ``"one_step"``; ``"time"`` (``steps`` denoising steps
                along the action steps); ``"agents"`` (``steps`` groups of
                agents fixed one after another, in ``order`` of track ids,
                default nearest the SDC first); ``"custom"`` with ``masks``.
            steps: denoising steps L of the ``time`` and ``agents`` schedules.
            num_samples: S joint samples.
            seed: the same seed gives the same samples.
            order: track ids, for the ``agents`` schedule.
            masks: ``[L + 1, N, T_a]`` noise levels (uint8), for ``custom``:
                the first all ``K``, the last all 0, never rising.
            goals: ``{track_id: (x, y)}`` (scenario frame, m): guidance
                moves these agents so that they end the horizon at their
                goal (the paper's guidance imposition; other agents are
                generated along the schedule).
            guidance_alpha: the signal fraction the guided agents are
                re-noised at after each step, in ``(0, 1]`` (the paper's 0.8).
            objective: instead of goal reaching, ``J`` as a callable
                ``objective(states, track_ids) -> states``: ``states`` is
                ``[targets, T, 4]`` float32 ``(x, y, heading, speed)`` of the
                target agents after each step; it returns the moved states
                ``[targets, T, >= 2]`` (x and y are read back and tracked
                with the model's dynamics). Targets: the keys of ``goals``,
                else ``targets``.
            targets: track ids guided by ``objective`` (without ``goals``).
            keep_apart: guidance also holds each guided agent back along
                its moved path wherever its box would overlap a neighbour's
                (so that goals do not drive agents into each other).

        Returns:
            ``(trajectories, track_ids)``: ``[S, N, T, 3]`` float32
            ``(x, y, heading)`` after each 0.1 s step in the scenario frame,
            and the ``[N]`` track ids of the rows (``N`` at most the model's
            agent rows: fewer when the scene has fewer agents).
        """
        if schedule not in SCHEDULES:
            raise ConfigError(f"unknown schedule {schedule!r}: expected one of {', '.join(SCHEDULES)}")
        source = getattr(scene_or_env, "unwrapped", scene_or_env)
        source = getattr(source, "_core", source)
        steps = int_in("steps", steps, 1, MAX_STEPS)
        num_samples = int_in("num_samples", num_samples, 1, MAX_SAMPLES)
        seed = int_in("seed", seed, 0, 2**64 - 1)
        if order is not None:
            try:
                order = [int_in("order[i]", i, -(2**63), 2**63 - 1) for i in order]
            except TypeError:
                raise ConfigError(f"order must be a list of track ids, got {order!r}") from None
        m = None
        if masks is not None:
            try:
                raw = np.asarray(masks)
            except Exception as e:  # noqa: BLE001 - anything numpy cannot read is a bad mask
                raise ConfigError(f"masks cannot be read as an array: {e}") from None
            if raw.ndim != 3:
                raise ConfigError(f"masks must have shape [L + 1, N, T_a], got {raw.shape}")
            if raw.shape[0] > MAX_STEPS + 1:
                raise ConfigError(f"masks hold {raw.shape[0]} levels, over the limit of {MAX_STEPS + 1}")
            if raw.dtype.kind not in "biu" or (raw.size and (raw.min() < 0 or raw.max() > 255)):
                raise ConfigError(f"masks must be integer noise levels in [0, 255], got dtype {raw.dtype}")
            m = np.ascontiguousarray(raw, dtype=np.uint8)
        if not isinstance(keep_apart, bool):
            raise ConfigError(f"keep_apart must be a bool, got {keep_apart!r}")
        target_ids, goal_xy = _guidance_args(goals, objective, targets)
        if target_ids is not None:
            guidance_alpha = alpha("guidance_alpha", guidance_alpha)
        traj, ids = self._core.sample(
            source,
            schedule=schedule,
            steps=steps,
            num_samples=num_samples,
            seed=seed,
            order=order,
            masks=m,
            targets=target_ids,
            goals=goal_xy,
            guidance_alpha=float(guidance_alpha),
            objective=objective,
            keep_apart=keep_apart,
        )
        return traj, ids

    def traffic(self, **settings: Any) -> MDGTraffic:
        """This model as background traffic: ``MDGTraffic(self, **settings)``."""
        return MDGTraffic(self, **settings)

    def actor(self, **settings: Any) -> MDGActor:
        """An actor for an env's own agents with the settings of :class:`MDGTraffic`."""
        return MDGActor(MDGTraffic(self, **settings))

    def act(self, env: Any) -> Any:
        """Actions for the env's own agents from this model, in the env's
        action space: a dict for ``env.agents`` of a parallel env, an array
        for ``Ego-v0``. The env's dynamics must be the model's own
        (``unicycle`` or ``curvature``, its config's ``actions``). One actor
        per env keeps its plan between calls and replans every 10 steps
        (1 Hz; :meth:`actor` for other settings)."""
        key = getattr(env, "unwrapped", env)
        _env_core(key)
        actor = self._actors.get(key)
        if actor is None:
            actor = self.actor()
            self._actors[key] = actor
        return actor.act(env)

    def __repr__(self) -> str:
        c = self.config
        return (
            f"MDGPolicy({self.path.name}: D={c['dim']}, N={c['agents']}, "
            f"T={c['horizon']}, trained {self.metadata['step']} steps)"
        )


def _guidance_args(
    goals: Mapping[int, tuple[float, float]] | None,
    objective: Any,
    targets: list[int] | None,
) -> tuple[list[int] | None, list[tuple[float, float]] | None]:
    """Checks the guidance arguments: ``(target ids, goals)``, both None
    without guidance."""
    if objective is not None and not callable(objective):
        raise ConfigError(f"objective must be a callable, got {type(objective).__name__}")
    if goals is None:
        if objective is None:
            if targets is not None:
                raise ConfigError("targets are guided by an objective: pass objective= (or goals=)")
            return None, None
        if targets is None:
            raise ConfigError("an objective needs its targets: pass goals= or targets=")
        try:
            ids = [int_in("targets[i]", t, -(2**63), 2**63 - 1) for t in targets]
        except TypeError:
            raise ConfigError(f"targets must be a list of track ids, got {targets!r}") from None
        if not ids:
            raise ConfigError("targets must name at least one track")
        return ids, None
    if not isinstance(goals, Mapping):
        raise ConfigError(f"goals must be a dict {{track_id: (x, y)}}, got {type(goals).__name__}")
    if not goals:
        raise ConfigError("goals must name at least one track")
    if targets is not None:
        raise ConfigError("pass goals= or targets=, not both (the goals' keys are the targets)")
    ids, xy = [], []
    for k, v in goals.items():
        ids.append(int_in("a goal's track id", k, -(2**63), 2**63 - 1))
        try:
            x, y = (float(c) for c in v)
        except (TypeError, ValueError):
            raise ConfigError(f"the goal of track {k} must be (x, y), got {v!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ConfigError(f"the goal of track {k} must be finite, got {v!r}")
        xy.append((x, y))
    return ids, xy


class MDGTraffic:
    """MDG driving the background traffic of an env inside Rust, with no
    Python per step: ``mdgsim.parallel_env(background=MDGTraffic(policy))``
    (``background="mdg"`` is ``MDGTraffic()``), also for ``VectorEnv``,
    ``Ego-v0`` and ``mdgsim render --background mdg``.

    Args:
        policy: the model (default :meth:`MDGPolicy.pretrained`).
        replan_every: simulator steps between replans (10: 1 Hz, as the
            paper's WOSAC runs; 1: 10 Hz).
        reuse: start each plan from the previous one, shifted (the paper's
            closed-loop reuse).
        schedule, steps: the mask schedule (``"one_step"``, ``"time"``,
            ``"agents"``) and its denoising steps.
        reuse_level: the noise level (1 to K) the kept part of a reused plan
            is re-noised at.
        known_log: give log-replayed agents whose log covers the horizon as
            clean rows (conditional behaviour prediction).
        seed: seed of the sampling noise (with the step).
        agents: which background agents MDG drives (selectors as in
            ``controlled``); default every vehicle the caller does not drive.
        route_guidance: guide every driven agent's plan onto its route's
            centreline, the model keeping its speed profile; off, the
            shipped model leaves the road more often (docs/mdg.md).
        guidance_alpha: the route guidance's alpha, in ``(0, 1]``.
        route_from: where the routes come from: ``"log"`` (each vehicle's
            logged path matched to the lanes, as IDM drives it: reads the
            logged future) or ``"lane_graph"`` (re-chosen at every replan
            from the vehicle's pose along the lane graph toward its own
            predicted endpoint: reads only the history, as a sim agent
            must; with ``known_log=False`` nothing reads the log).
        keep_apart: route guidance also holds each driven agent back along
            its route where its box would overlap a neighbour's, and every
            driven plan is then held back behind the other agents across
            the whole scene, braking in time (a plan that still runs into
            another agent within 2 s brakes from the start).
    """

    def __init__(
        self,
        policy: MDGPolicy | None = None,
        replan_every: int = 10,
        reuse: bool = True,
        schedule: str = "one_step",
        steps: int = 1,
        reuse_level: int = 1,
        known_log: bool = True,
        seed: int = 0,
        agents: Any = None,
        route_guidance: bool = True,
        guidance_alpha: float = 0.8,
        route_from: str = "log",
        keep_apart: bool = True,
    ) -> None:
        if policy is None:
            policy = MDGPolicy.pretrained()
        if not isinstance(policy, MDGPolicy):
            raise ConfigError(f"policy must be an MDGPolicy, got {type(policy).__name__}")
        if schedule not in CLOSED_LOOP_SCHEDULES:
            raise ConfigError(f"unknown schedule {schedule!r}: expected one of {', '.join(CLOSED_LOOP_SCHEDULES)}")
        if route_from not in ROUTE_SOURCES:
            raise ConfigError(f"unknown route_from {route_from!r}: expected one of {', '.join(ROUTE_SOURCES)}")
        for name, v in (("reuse", reuse), ("known_log", known_log), ("route_guidance", route_guidance),
                        ("keep_apart", keep_apart)):
            if not isinstance(v, bool):
                raise ConfigError(f"{name} must be a bool, got {v!r}")
        self.policy = policy
        self.agents = None if agents is None else core_selectors(selectors(agents, "agents"))
        self._core = policy._core.traffic(
            replan_every=int_in("replan_every", replan_every, 1, policy.horizon),
            reuse=reuse,
            schedule=schedule,
            steps=int_in("steps", steps, 1, MAX_STEPS),
            reuse_level=int_in("reuse_level", reuse_level, 1, 255),
            known_log=known_log,
            seed=int_in("seed", seed, 0, 2**64 - 1),
            route_guidance=route_guidance,
            guidance_alpha=alpha("guidance_alpha", guidance_alpha),
            route_from=route_from,
            keep_apart=keep_apart,
        )

    @property
    def options(self) -> dict[str, Any]:
        """The closed-loop settings."""
        return dict(json.loads(self._core.options_json()))

    def __repr__(self) -> str:
        o = self.options
        return f"MDGTraffic(replan_every={o['replan_every']}, reuse={o['reuse']}, schedule={o['schedule']!r})"


def traffic_named(name: str, policy: MDGPolicy | None = None, **settings: Any) -> MDGTraffic | None:
    """The :class:`MDGTraffic` a background name asks for, with
    ``settings``: ``"mdg"`` its defaults, ``"mdg:R"`` replanning every R
    simulator steps (a bad R is a :class:`ConfigError` naming the
    background); ``None`` for any other name."""
    if name == "mdg":
        return MDGTraffic(policy, **settings)
    suffix = _core.replan_suffix(name, ["mdg"])
    if suffix is None:
        return None
    try:
        return MDGTraffic(policy, replan_every=suffix[1], **settings)
    except ConfigError as e:
        raise ConfigError(f"background {name!r}: {e}") from None


def _env_core(env: Any) -> Any:
    """The core ``Env`` of an mdgsim parallel env or ``Ego-v0`` (unwrapped)."""
    core = getattr(env, "_core", None)
    if not isinstance(core, _core.Env):
        raise ConfigError(
            f"act() takes an mdgsim parallel env or Ego-v0, got {type(env).__name__} "
            "(for VectorEnv, let MDG drive the background: background='mdg')"
        )
    return core


class MDGActor:
    """MDG acting for an env's own agents (see :meth:`MDGPolicy.act`): it
    keeps its plan between calls and replans on its interval, on a reset,
    and when the running agents change."""

    def __init__(self, traffic: MDGTraffic) -> None:
        self.traffic = traffic
        self._core = _core.MdgActor(traffic._core)

    def __deepcopy__(self, memo: dict[int, Any]) -> MDGActor:
        new = MDGActor.__new__(MDGActor)
        memo[id(self)] = new
        new.traffic = copy.deepcopy(self.traffic, memo)
        new._core = self._core.copy()
        return new

    def __reduce__(self) -> Any:
        raise ConfigError(
            "an MDGActor's current plan does not pickle: deep-copy it (copy.deepcopy), "
            "or pickle its MDGTraffic and make a new actor from it"
        )

    def act(self, env: Any) -> Any:
        """The actions of ``env``'s agents for its current step (a dict for
        ``env.agents`` of a parallel env, an array for ``Ego-v0``)."""
        raw = getattr(env, "unwrapped", env)
        actions = self._core.act(_env_core(raw))
        if hasattr(raw, "possible_agents"):
            rows = {name: k for k, name in enumerate(raw.possible_agents)}
            return {name: actions[rows[name]] for name in raw.agents}
        return actions[0]

    @property
    def stats(self) -> dict[str, float]:
        """Replans, scenes sampled and plan consistency (m) since the last episode began."""
        replans, scenes, consistency = self._core.stats()
        return {"replans": replans, "scenes": scenes, "consistency_m": consistency}
