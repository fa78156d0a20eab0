"""Configuration of the RL environments: one frozen dataclass, also accepted as keywords."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, Union

from ._core import Scenario
from .dataset import ScenarioDataset
from .errors import ConfigError
from .infos import NOT_APPLICABLE
from .loading import FAMILIES
from .policy import MDGTraffic, traffic_named
from .selectors import LIMITS, NAMES, Selector, choice, core_selectors, count, number, selectors

#: What ``background`` names: Rust's log and IDM modes, and ``"mdg"`` for
#: an :class:`MDGTraffic` with its defaults (Rust's ``policy`` mode), or
#: ``"mdg:R"`` for one replanning every R steps.
BACKGROUNDS = tuple(b for b in NAMES["backgrounds"] if b != "policy")
#: The dynamics an env can normalise actions of (the simulator also has ``state``).
DYNAMICS = NAMES["env_dynamics"]
RENDER_MODES = (None, "rgb_array", "human")
RENDER_VIEWS = NAMES["render_views"]
SCENARIO_ORDERS = ("cycle", "sample")


@dataclass(frozen=True)
class Builtin:
    """Built-in procedural scenarios: every family in ``families`` for every seed in ``seeds``.

    Scenario ``k`` of the set is family ``families[k % len(families)]`` with
    seed ``seeds[k // len(families)]``; scenarios are generated when first
    used (a few milliseconds each) and a few are kept in memory.
    """

    families: tuple[str, ...] = FAMILIES
    seeds: Sequence[int] = range(100)

    def __post_init__(self) -> None:
        families = (self.families,) if isinstance(self.families, str) else tuple(self.families)
        object.__setattr__(self, "families", families)
        if not families:
            raise ConfigError("Builtin needs at least one family")
        for f in families:
            if f not in FAMILIES:
                raise ConfigError(f"unknown built-in family {f!r}: expected one of {', '.join(FAMILIES)}")
        if len(self.seeds) == 0:
            raise ConfigError("Builtin needs at least one seed")
        for s in self.seeds:
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**64:
                raise ConfigError(f"Builtin seeds must be ints in [0, 2**64), got {s!r}")

    def __len__(self) -> int:
        return len(self.families) * len(self.seeds)


ScenarioSource = Union[str, "os.PathLike[str]", Builtin, ScenarioDataset, Sequence[Scenario], None]


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


@dataclass(frozen=True)
class EnvConfig:
    """Settings of :func:`mdgsim.parallel_env`, ``mdgsim/Ego-v0`` and :class:`mdgsim.VectorEnv`.

    Args:
        scenarios: where episodes come from: a WOMD TFRecord or GPUDrive JSON
            path or glob (every scenario of every matching file, opened as a
            :class:`ScenarioDataset`: decoded on demand through a cached
            index), a :class:`ScenarioDataset`, a list of loaded :class:`Scenario` objects, a
            :class:`Builtin` set, or a built-in family name. ``None``: every
            built-in family with seeds 0..99.
        controlled: which agents the caller drives: one selector or several
            (union): ``"sdc"``, ``"tracks_to_predict"``, ``"objects_of_interest"``,
            ``"all_valid"``, ``"vehicles"``, ``("ids", [track ids])``,
            ``("within_m", r)`` (valid agents within r metres of the SDC).
            Only agents valid at the scenario's current step are controlled.
        max_agents: at most this many controlled agents, nearest the SDC first.
        background: ``"idm"`` (reactive: vehicles follow lane-aware IDM),
            ``"log"`` (non-reactive replay), ``"mdg"`` (reactive learned
            traffic: the shipped MDG model drives the vehicles in Rust at
            1 Hz with reuse and route guidance), ``"mdg:R"`` (the same
            replanning every R steps: ``"mdg:40"`` at 0.25 Hz) or an
            :class:`mdgsim.MDGTraffic` (a model and its closed-loop settings).
        dynamics: ``"unicycle"`` (acceleration, yaw rate), ``"bicycle"``
            (acceleration, steering angle), ``"curvature"`` (acceleration,
            curvature: the yaw rate is speed x curvature, so an agent at
            rest cannot turn; the curvature is bounded by the agent's
            length) or ``"delta"`` (dx, dy, dheading);
            the simulator's ``"state"`` model has unbounded actions, which an
            env cannot normalise.
        horizon: steps per episode; ``None`` runs to the end of the log.
        goal_radius_m: distance to the goal (the agent's last logged position)
            that counts as reaching it.
        reward_progress, reward_collision, reward_offroad, reward_goal: reward
            weights (per metre along the route, per step in collision, per
            step off-road, once on reaching the goal).
        terminate_on_collision, terminate_on_offroad, terminate_on_goal: which
            events end an agent's episode.
        obs_agents, obs_agent_radius_m: the K nearest agents within this radius.
        obs_map_chunks, obs_chunk_points, obs_chunk_length_m, obs_map_radius_m:
            the M nearest map pieces (lanes, road lines, road edges, crosswalk
            outlines cut into pieces of at most this length, P points each).
        obs_route_lookahead_m: distances along the route of the route points.
        info_fill: what infos hold for a metric that does not apply (e.g.
            off-road for a pedestrian): by default
            :data:`mdgsim.NOT_APPLICABLE`, a NaN that compares equal to
            itself (flags then read False), which clients that build tensors
            from infos, such as TorchRL, read as NaN and seed tests compare
            equal (any NaN given is taken as it); another number; or
            ``None`` for ``None`` in both float and flag entries.
        state_tracks: rows of the parallel env's ``state()`` (at least the
            number of agent slots; tracks beyond are left out).
        scenario_order: ``"cycle"`` (episode k of seed s plays scenario
            (s + k) mod n) or ``"sample"`` (uniformly, from the seed).
        render_mode: ``None``, ``"rgb_array"`` or ``"human"`` (a matplotlib window).
        render_width, render_height, render_view, render_radius_m: frame size
            and view (``"sdc"``: centred on the SDC, ``render_radius_m`` to the
            nearer border; ``"scene"``: everything).
    """

    scenarios: ScenarioSource = None
    controlled: Any = ("sdc", "tracks_to_predict")
    max_agents: int | None = None
    background: Any = "idm"
    dynamics: str = "unicycle"
    horizon: int | None = None
    goal_radius_m: float = 2.0
    reward_progress: float = 0.01
    reward_collision: float = -1.0
    reward_offroad: float = -1.0
    reward_goal: float = 1.0
    terminate_on_collision: bool = True
    terminate_on_offroad: bool = True
    terminate_on_goal: bool = True
    obs_agents: int = 8
    obs_agent_radius_m: float = 50.0
    obs_map_chunks: int = 16
    obs_chunk_points: int = 4
    obs_chunk_length_m: float = 10.0
    obs_map_radius_m: float = 50.0
    obs_route_lookahead_m: tuple[float, ...] = (5.0, 10.0, 20.0, 30.0, 50.0)
    state_tracks: int = 128
    info_fill: float | None = NOT_APPLICABLE
    scenario_order: str = "cycle"
    render_mode: str | None = None
    render_width: int = 400
    render_height: int = 400
    render_view: str = "sdc"
    render_radius_m: float = 50.0

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("controlled", selectors(self.controlled, "controlled"))
        set_("max_agents", count("max_agents", self.max_agents, minimum=1, optional=True, limit="agents_per_scene"))
        if isinstance(self.background, str) and (traffic := traffic_named(self.background)) is not None:
            set_("background", traffic)
        named = isinstance(self.background, str) and self.background in BACKGROUNDS
        if not named and not isinstance(self.background, MDGTraffic):
            raise ConfigError(
                f"background must be one of {', '.join(map(repr, BACKGROUNDS))}, 'mdg', 'mdg:R' or an MDGTraffic, "
                f"got {self.background!r}"
            )
        choices = [("dynamics", DYNAMICS), ("scenario_order", SCENARIO_ORDERS), ("render_view", RENDER_VIEWS)]
        for name, allowed in choices:
            choice(name, getattr(self, name), allowed)
        if self.render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode must be None, 'rgb_array' or 'human', got {self.render_mode!r}")
        set_("horizon", count("horizon", self.horizon, minimum=1, optional=True, limit="horizon"))
        set_("goal_radius_m", number("goal_radius_m", self.goal_radius_m, positive=True))
        for name in ("reward_progress", "reward_collision", "reward_offroad", "reward_goal"):
            w = number(name, getattr(self, name))
            if abs(w) > LIMITS["reward_weight"]:
                raise ConfigError(
                    f"{name} = {w} is over the limit of {LIMITS['reward_weight']:g} in magnitude (rewards would overflow)"
                )
            set_(name, w)
        for name in ("terminate_on_collision", "terminate_on_offroad", "terminate_on_goal"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be a bool, got {getattr(self, name)!r}")
        set_("obs_agents", count("obs_agents", self.obs_agents, limit="obs_agents"))
        set_("obs_map_chunks", count("obs_map_chunks", self.obs_map_chunks, limit="obs_map_chunks"))
        set_("obs_chunk_points", count("obs_chunk_points", self.obs_chunk_points, minimum=2, limit="obs_chunk_points"))
        for name in ("obs_agent_radius_m", "obs_chunk_length_m", "obs_map_radius_m", "render_radius_m"):
            v = number(name, getattr(self, name), positive=True, allow_zero=False)
            if v > LIMITS["distance_m"]:
                raise ConfigError(f"{name} = {v} is over the limit of {LIMITS['distance_m']:g} m")
            set_(name, v)
        try:
            look = tuple(number("obs_route_lookahead_m", v) for v in self.obs_route_lookahead_m)
        except TypeError:
            raise ConfigError(
                f"obs_route_lookahead_m must be a sequence of distances, got {self.obs_route_lookahead_m!r}"
            ) from None
        if len(look) > LIMITS["obs_route_points"]:
            raise ConfigError(f"obs_route_lookahead_m has {len(look)} points, over the limit of {int(LIMITS['obs_route_points'])}")
        set_("obs_route_lookahead_m", look)
        if _is_nan(self.info_fill):
            set_("info_fill", NOT_APPLICABLE)
        elif self.info_fill is not None:
            set_("info_fill", number("info_fill", self.info_fill))
        set_("state_tracks", count("state_tracks", self.state_tracks, minimum=1, limit="state_rows"))
        for name in ("render_width", "render_height"):
            v = count(name, getattr(self, name), minimum=1)
            if v is not None and v > LIMITS["render_side"]:
                raise ConfigError(f"{name} must be at most {int(LIMITS['render_side'])}, got {v}")

    @classmethod
    def build(cls, config: EnvConfig | None = None, **kwargs: Any) -> EnvConfig:
        """``config`` with ``kwargs`` replacing its fields; unknown names are a :class:`ConfigError`."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ConfigError(
                f"unknown config key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
                f"valid keys: {', '.join(sorted(names))}"
            )
        if config is None:
            return cls(**kwargs)
        if not isinstance(config, EnvConfig):
            raise ConfigError(f"config must be an EnvConfig, got {type(config).__name__}")
        return dataclasses.replace(config, **kwargs) if kwargs else config

    def _background_core(self) -> dict[str, Any]:
        if isinstance(self.background, str):
            return {"background": self.background}
        out: dict[str, Any] = {"background": "policy", "background_policy": self.background._core}
        if self.background.agents is not None:
            out["policy_agents"] = self.background.agents
        return out

    def to_core(self) -> dict[str, Any]:
        """The flat dict the Rust core reads."""
        return {
            "controlled": core_selectors(self.controlled),
            "max_agents": self.max_agents,
            **self._background_core(),
            "dynamics": self.dynamics,
            "horizon": self.horizon,
            "goal_radius_m": self.goal_radius_m,
            "reward_progress": self.reward_progress,
            "reward_collision": self.reward_collision,
            "reward_offroad": self.reward_offroad,
            "reward_goal": self.reward_goal,
            "terminate_on_collision": self.terminate_on_collision,
            "terminate_on_offroad": self.terminate_on_offroad,
            "terminate_on_goal": self.terminate_on_goal,
            "obs_agents": self.obs_agents,
            "obs_agent_radius_m": self.obs_agent_radius_m,
            "obs_map_chunks": self.obs_map_chunks,
            "obs_chunk_points": self.obs_chunk_points,
            "obs_chunk_length_m": self.obs_chunk_length_m,
            "obs_map_radius_m": self.obs_map_radius_m,
            "obs_route_lookahead_m": list(self.obs_route_lookahead_m),
            "info_fill": self.info_fill,
        }
