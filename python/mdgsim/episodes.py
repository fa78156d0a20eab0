"""What the single-scene envs share: which scenario each episode plays, the
core envs of recent scenarios (built ahead of the reset that needs them),
the fixed agent slots, and exclusive access from one thread at a time."""

from __future__ import annotations

import copy
import os
import threading
from collections import OrderedDict
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np

from . import _core
from .config import EnvConfig
from .errors import ConfigError, StateError
from .scenario_pool import ScenarioPool

#: Core envs (one per recently played scenario) kept per env; about 0.5 MB each.
CORE_CACHE = 8

#: Most scenarios of a file dataset whose controlled agents are counted (by
#: decoding each) to size the agent slots when ``max_agents`` is not set.
COUNT_LIMIT = 256

#: Selectors whose matches a built-in scenario bounds without generating it.
_BOUNDED = ("sdc", "tracks_to_predict", "objects_of_interest")


class ScenarioSelector:
    """Which scenario each episode plays: the seed logic shared by the envs.

    The next draw is made one episode ahead (:meth:`peek`) so that its core
    env can be built while the current episode runs; the sequence of draws
    is the same either way.
    """

    def __init__(self, pool: ScenarioPool, order: str, own_rng: bool = True) -> None:
        self.pool = pool
        self.order = order
        self.own_rng = own_rng
        self.rng = np.random.default_rng()
        self.offset = 0
        self.episode = 0
        self.drawn: int | None = None

    def _draw(self, rng: np.random.Generator | None) -> int:
        n = len(self.pool)
        if self.order == "sample":
            if rng is not None:
                return int(rng.integers(n))
            if self.drawn is None:
                self.drawn = int(self.rng.integers(n))
            k, self.drawn = self.drawn, None
            return k
        return (self.offset + self.episode) % n

    def next_index(self, seed: int | None, options: dict[str, Any] | None, rng: np.random.Generator | None = None) -> int:
        """The scenario index of the episode that a ``reset(seed, options)``
        starts (``rng``: draw from this generator instead of the selector's).
        A rejected call changes nothing."""
        n = len(self.pool)
        if options is not None and not isinstance(options, dict):
            raise ConfigError(f"options must be a dict or None, got {type(options).__name__}")
        options = dict(options or {})
        # Other keys are ignored (PettingZoo's API test passes arbitrary options).
        index = options.get("scenario_index")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64):
            raise ConfigError(f"seed must be an int in [0, 2**64), got {seed!r}")
        if index is not None and (isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < n):
            raise ConfigError(f"options['scenario_index'] must be an int in [0, {n}), got {index!r}")
        if seed is not None:
            self.rng = np.random.default_rng(int(seed))
            self.offset = int(seed) % n
            self.episode = 0
            self.drawn = None
        k = int(index) if index is not None else self._draw(rng)
        self.episode += 1
        return k

    def peek(self) -> int | None:
        """The index the next seedless reset will play, where it is known."""
        if self.order == "sample" and not self.own_rng:
            return None
        if self.order == "sample":
            if self.drawn is None:
                self.drawn = int(self.rng.integers(len(self.pool)))
            return self.drawn
        return (self.offset + self.episode) % len(self.pool)


class CoreCache:
    """The core envs of recently played scenarios, by pool index, at most
    :data:`CORE_CACHE`; :meth:`prefetch` builds one on a worker thread (the
    Rust work releases the GIL), so that the reset that needs it is a
    lookup. Not pickled: a copy starts empty; a forked child drops the
    parent's pending builds."""

    def __init__(self, pool: ScenarioPool, core_config: dict[str, Any]) -> None:
        self.pool = pool
        self.core_config = core_config
        self._init()

    def _init(self) -> None:
        self._envs: OrderedDict[int, _core.Env] = OrderedDict()
        self._pending: dict[int, Future[_core.Env]] = {}
        self._executor: ThreadPoolExecutor | None = None
        self._pid = os.getpid()

    def _check_fork(self) -> None:
        if os.getpid() != self._pid:
            self._init()

    def build(self, k: int) -> _core.Env:
        """A new core env of scenario ``k``."""
        return _core.Env(self.pool[k], self.core_config)

    def get(self, k: int) -> _core.Env:
        """The core env of scenario ``k`` (to be reset by the caller)."""
        self._check_fork()
        env = self._envs.pop(k, None)
        if env is None:
            pending = self._pending.pop(k, None)
            env = pending.result() if pending is not None else self.build(k)
        self._envs[k] = env
        while len(self._envs) > CORE_CACHE:
            self._envs.popitem(last=False)
        return env

    def prefetch(self, k: int | None) -> None:
        """Starts building scenario ``k``'s core env, unless it is cached or under way."""
        self._check_fork()
        if k is None or k in self._envs or k in self._pending:
            return
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mdgsim-prefetch")
        # Keep only the latest guess: a seeded reset may have made older ones moot.
        for old in list(self._pending):
            if self._pending[old].done():
                del self._pending[old]
        self._pending[k] = self._executor.submit(self.build, k)

    def __getstate__(self) -> dict[str, Any]:
        return {"pool": self.pool, "core_config": self.core_config}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.pool = state["pool"]
        self.core_config = state["core_config"]
        self._init()

    def __deepcopy__(self, memo: dict[int, Any]) -> CoreCache:
        # The pool and config are immutable: share them; the copy builds its own envs.
        return CoreCache(self.pool, self.core_config)


def agent_slots(config: EnvConfig, pool: ScenarioPool, core_config: dict[str, Any]) -> int:
    """The number of agent slots (``possible_agents``): ``max_agents``, or
    else the most agents the selectors choose in any scenario of the pool.

    Built-in scenarios are generated when first used, so for them the
    bound of the selectors is used where it is known without generating
    (the SDC, up to 8 tracks to predict besides it, no objects of interest,
    listed ids); other selectors on built-ins generate and count every
    scenario of the set once. A file dataset of more than
    :data:`COUNT_LIMIT` scenarios needs ``max_agents``.
    """
    if config.max_agents is not None:
        return config.max_agents
    if pool.builtin is not None:
        names = [s for s in config.controlled if isinstance(s, str)]
        pairs = [s for s in config.controlled if not isinstance(s, str)]
        if all(n in _BOUNDED for n in names) and all(p[0] == "ids" for p in pairs):
            ttp = "tracks_to_predict" in names
            bound = (1 + _core.BUILTIN_MAX_TRACKS_TO_PREDICT) if ttp else int("sdc" in names)
            bound += sum(len(p[1]) for p in pairs)
            return max(bound, 1)
    if pool.dataset is not None and len(pool) > COUNT_LIMIT:
        raise ConfigError(
            f"the scenarios are a dataset of {len(pool)} scenarios: set max_agents (the agent slots); "
            f"counting the controlled agents of more than {COUNT_LIMIT} scenarios would decode every one"
        )
    return max(_core.controlled_count(pool[k], core_config) for k in range(len(pool)))


class EpisodeCopies:
    """Pickling and deep copies of a single-scene env (a mixin of the
    parallel env and ``Ego-v0``): pickled as the config, the scenario
    choice so far and the current episode's actions, replayed on
    unpickling; deep-copied by cloning the Rust core. Either copy continues
    bitwise like the original. The env has ``_core``, ``_cores``,
    ``_core_index``, ``_core_config``, ``_started`` and ``_exclusive``;
    attributes named in ``_SHARED`` (immutable) are shared by copies."""

    _SHARED: tuple[str, ...] = ("config",)
    _core: _core.Env
    _cores: CoreCache
    _core_index: int
    _core_config: dict[str, Any]
    _started: bool
    _exclusive: Exclusive

    def _restored(self) -> None:
        """Called once an unpickled copy has replayed its episode."""

    def __getstate__(self) -> dict[str, Any]:
        with self._exclusive("pickle"):
            state = {k: v for k, v in self.__dict__.items() if k not in ("_core", "_cores")}
            state["_pool"] = self._cores.pool
            state["_episode_actions"] = self._core.episode_actions() if self._started else None
            return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        actions = state.pop("_episode_actions")
        pool = state.pop("_pool")
        self.__dict__.update(state)
        self._cores = CoreCache(pool, self._core_config)
        self._core = self._cores.get(self._core_index)
        if self._started:
            self._core.replay(actions)
            self._restored()

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        with self._exclusive("deepcopy"):
            new = self.__class__.__new__(self.__class__)
            memo[id(self)] = new
            for k, v in self.__dict__.items():
                if k == "_core":
                    new._core = v.copy()
                elif k in self._SHARED:
                    setattr(new, k, v)
                else:
                    setattr(new, k, copy.deepcopy(v, memo))
            return new


class Exclusive:
    """Refuses a call on an env that another thread is inside of (the core
    env is not shared between threads): a :class:`StateError` instead of
    a corrupted state or pyo3's borrow error."""

    def __init__(self) -> None:
        self._lock = threading.Lock()

    @contextmanager
    def __call__(self, what: str) -> Iterator[None]:
        if not self._lock.acquire(blocking=False):
            raise StateError(
                f"{what}: another thread is using this env; an env serves one thread at a time "
                "(give each thread its own env, or use mdgsim.VectorEnv)"
            )
        try:
            yield
        finally:
            self._lock.release()

    def __getstate__(self) -> dict[str, Any]:
        return {}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._lock = threading.Lock()

    def __deepcopy__(self, memo: dict[int, Any]) -> Exclusive:
        return Exclusive()
