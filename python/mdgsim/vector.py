"""The batched multi-agent API: many scenes stepped together in Rust.

Every controlled agent of every scene is one row of flat NumPy arrays that
Rust writes in place (no copies), PufferLib / GPUDrive style::

    venv = mdgsim.VectorEnv(num_envs=16, agents_per_env=32, threads=2)
    obs, mask = venv.reset(seed=0)
    while training:
        actions = policy(obs)                  # (rows, action_dim)
        obs, rewards, terminated, truncated, mask, episode_done = venv.step(actions)

The returned arrays are the same objects on every call (copy them to keep
a step's values). The batch returns no per-agent infos, so it computes only
the metrics that rewards and terminations need (collisions, off-road,
progress, goal distance), which makes it faster per agent than the
PettingZoo env. Scenes restart automatically: when scene ``e`` finishes
an episode, ``episode_done[e]`` is set, its rows' rewards and done flags
describe the final step, and its observation and mask rows already belong
to the first step of its next episode.
"""

from __future__ import annotations

import copy
import os
from typing import Any

import numpy as np
from gymnasium import spaces

from . import _core
from .config import LIMITS, EnvConfig
from .errors import ActionError, ConfigError, StateError
from .episodes import Exclusive
from .scenario_pool import ScenarioPool


class VectorEnv:
    """``num_envs`` scenes with up to ``agents_per_env`` controlled agents each.

    Args:
        config: an :class:`EnvConfig` (its ``scenarios`` are all loaded or
            generated now; its fields can also be given as keywords).
        num_envs: scenes stepped together.
        agents_per_env: rows per scene (a scene's controlled agents beyond
            this are left to their log / IDM; fewer leave rows masked out).
        threads: worker threads (default: all cores).
        seed: seed of the scenario draws (each scene's next scenario is a
            function of the seed, the scene and its episode count).

    Attributes:
        scenarios: every scenario the scenes draw from.
        observations: ``(rows, obs_dim)`` float32, rows = num_envs * agents_per_env.
        rewards: ``(rows,)`` float32.
        terminated, truncated: ``(rows,)`` bool, for the step just taken.
        mask: ``(rows,)`` bool: the row holds an agent that acts next step.
        episode_done: ``(num_envs,)`` bool: the scene was reset at this step.
    """

    def __init__(
        self,
        config: EnvConfig | None = None,
        *,
        num_envs: int = 16,
        agents_per_env: int = 64,
        threads: int | None = None,
        seed: int = 0,
        **kwargs: Any,
    ) -> None:
        for name, v, limit in (
            ("num_envs", num_envs, "num_envs"),
            ("agents_per_env", agents_per_env, "agents_per_scene"),
        ):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be a positive int, got {v!r}")
            if v > LIMITS[limit]:
                raise ConfigError(f"{name} = {v} is over the limit of {int(LIMITS[limit])}")
        if num_envs * agents_per_env > LIMITS["batch_rows"]:
            raise ConfigError(
                f"num_envs x agents_per_env = {num_envs} x {agents_per_env} rows is over the limit of "
                f"{int(LIMITS['batch_rows'])}"
            )
        if threads is None:
            threads = min(os.cpu_count() or 1, int(LIMITS["threads"]))
        if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= LIMITS["threads"]:
            raise ConfigError(f"threads must be an int in [1, {int(LIMITS['threads'])}], got {threads!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
            raise ConfigError(f"seed must be an int in [0, 2**64), got {seed!r}")
        self.config = EnvConfig.build(config, **kwargs)
        # A dataset is decoded on demand (each scenario checked when a scene
        # first draws it); other sources are all prepared and checked now.
        self.scenarios, source = ScenarioPool(self.config.scenarios).batch_source()
        self._core = _core.VecEnv(source, self.config.to_core(), num_envs, agents_per_env, seed, threads)
        self._seed = seed
        self.num_envs = num_envs
        self.agents_per_env = agents_per_env
        self.threads = threads
        rows = num_envs * agents_per_env
        self.num_rows = rows
        lo, hi = self._core.obs_bounds()
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self._core.action_dim,), dtype=np.float32)
        self.observation_space = spaces.Box(
            np.tile(lo, (rows, 1)), np.tile(hi, (rows, 1)), dtype=np.float32
        )
        self.action_space = spaces.Box(-1.0, 1.0, (rows, self._core.action_dim), dtype=np.float32)
        self.observations = np.zeros((rows, self._core.obs_dim), dtype=np.float32)
        self.rewards = np.zeros(rows, dtype=np.float32)
        self.terminated = np.zeros(rows, dtype=bool)
        self.truncated = np.zeros(rows, dtype=bool)
        self.mask = np.zeros(rows, dtype=bool)
        self.episode_done = np.zeros(num_envs, dtype=bool)
        self._actions = np.zeros((rows, self._core.action_dim), dtype=np.float32)
        self._started = False
        self._exclusive = Exclusive()

    metadata: dict[str, Any] = {"autoreset_mode": "next_step_observation_in_place"}
    closed = False

    def close(self) -> None:
        """Releases the scenes and their threads; the env cannot be used after."""
        self._core = None
        self.closed = True

    def _live(self) -> Any:
        if self._core is None:
            raise StateError("the VectorEnv is closed")
        return self._core

    def __getstate__(self) -> dict[str, Any]:
        """Pickled: the config, sizes, buffers and each scene's current
        episode as its actions (replayed on unpickling: bitwise the same)."""
        with self._exclusive("pickle"):
            state = {k: v for k, v in self.__dict__.items() if k not in ("_core", "scenarios")}
            state["_snapshot"] = None if self._core is None else self._core.snapshot()
            return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        snapshot = state.pop("_snapshot")
        self.__dict__.update(state)
        self.scenarios, source = ScenarioPool(self.config.scenarios).batch_source()
        self._core = None
        if snapshot is not None:
            core = _core.VecEnv(
                source, self.config.to_core(), self.num_envs, self.agents_per_env, self._seed, self.threads
            )
            core.restore(self._seed, snapshot)
            self._core = core

    def __deepcopy__(self, memo: dict[int, Any]) -> VectorEnv:
        """A copy in the same state (scenes cloned in Rust, own buffers and threads)."""
        with self._exclusive("deepcopy"):
            new = self.__class__.__new__(self.__class__)
            memo[id(self)] = new
            for k, v in self.__dict__.items():
                if k == "_core":
                    new._core = None if v is None else v.copy()
                elif k in ("scenarios", "config", "single_observation_space", "single_action_space",
                           "observation_space", "action_space"):
                    setattr(new, k, v)
                else:
                    setattr(new, k, copy.deepcopy(v, memo))
            return new

    def scenario_indices(self) -> list[int]:
        """Index into :attr:`scenarios` of the scenario each scene is playing."""
        return self._live().scenario_indices()

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Restarts every scene; returns ``(observations, mask)``."""
        with self._exclusive("reset()"):
            return self._reset(seed)

    def _reset(self, seed: int | None) -> tuple[np.ndarray, np.ndarray]:
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64):
            raise ConfigError(f"seed must be an int in [0, 2**64), got {seed!r}")
        seed = self._seed if seed is None else seed
        self._live().reset(seed, self.observations, self.mask)
        self._seed = seed
        self.rewards[:] = 0.0
        self.terminated[:] = False
        self.truncated[:] = False
        self.episode_done[:] = False
        self._started = True
        return self.observations, self.mask

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Steps every scene with ``actions`` ``(rows, action_dim)`` (normalised,
        clipped to [-1, 1]; rows where ``mask`` is false are ignored).

        Returns ``(observations, rewards, terminated, truncated, mask, episode_done)``.
        """
        with self._exclusive("step()"):
            return self._step(actions)

    def _step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        core = self._live()
        if not self._started:
            raise StateError("step() called before reset()")
        a = np.asarray(actions)
        if a.dtype.kind != "f":
            raise ActionError(f"actions have dtype {a.dtype}, expected a floating-point array")
        if a.shape != self._actions.shape:
            raise ActionError(f"actions have shape {a.shape}, expected {self._actions.shape}")
        mask = self.mask
        # A replaced mask buffer of another kind is refused by the core below, naming it.
        usable = isinstance(mask, np.ndarray) and mask.dtype == bool and mask.shape == (self.num_rows,)
        live = a[mask] if usable else a[:0]
        if not np.all(np.isfinite(live)):
            row = int(np.flatnonzero(mask)[np.flatnonzero(~np.isfinite(live).all(axis=1))[0]])
            env, slot = divmod(row, self.agents_per_env)
            raise ActionError(
                f"non-finite action in row {row} (env {env}, slot {slot}): {a[row].tolist()}", agent=row
            )
        np.clip(np.nan_to_num(a, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0, out=self._actions)
        core.step(
            self._actions,
            self.observations,
            self.rewards,
            self.terminated,
            self.truncated,
            self.mask,
            self.episode_done,
        )
        return self.observations, self.rewards, self.terminated, self.truncated, self.mask, self.episode_done
