"""The scenarios an environment draws its episodes from."""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Sequence

from ._core import Scenario
from .config import Builtin, ScenarioSource
from .dataset import ScenarioDataset
from .errors import ConfigError, ScenarioFileNotFoundError
from .loading import FAMILIES, embedded

#: Generated built-in scenarios kept in memory per pool (about 150 kB each).
BUILTIN_CACHE = 512


class ScenarioPool:
    """An indexable set of scenarios resolved from an :class:`EnvConfig` ``scenarios`` value.

    A path or glob is opened as a :class:`ScenarioDataset` (every scenario
    of every matching file, in sorted file order, decoded on demand through
    a lazy index and a bounded cache); built-in scenarios are generated on
    first use and the most recent :data:`BUILTIN_CACHE` kept.
    """

    def __init__(self, source: ScenarioSource) -> None:
        self._builtin: Builtin | None = None
        self._dataset: ScenarioDataset | None = None
        self._loaded: list[Scenario] = []
        self._cache: OrderedDict[int, Scenario] = OrderedDict()
        self._lock = threading.Lock()
        if source is None:
            self._builtin = Builtin()
        elif isinstance(source, Builtin):
            self._builtin = source
        elif isinstance(source, ScenarioDataset):
            self._dataset = source
        elif isinstance(source, (str, os.PathLike)):
            path = os.fspath(source)
            if isinstance(path, bytes):
                raise ConfigError("scenarios paths must be str, not bytes")
            if not os.path.exists(path) and path in FAMILIES:
                self._builtin = Builtin(families=(path,))
            else:
                try:
                    self._dataset = ScenarioDataset(path)
                except ScenarioFileNotFoundError as e:
                    raise ScenarioFileNotFoundError(
                        f"{e} (built-in families: {', '.join(FAMILIES)})", filename=path
                    ) from None
        elif isinstance(source, Sequence):
            items = list(source)
            bad = [i for i, s in enumerate(items) if not isinstance(s, Scenario)]
            if bad:
                raise ConfigError(
                    f"scenarios[{bad[0]}] is a {type(items[bad[0]]).__name__}, not a Scenario "
                    "(pass a path, a Builtin, or a list of loaded scenarios)"
                )
            if not items:
                raise ConfigError("scenarios is an empty list")
            self._loaded = items
        else:
            raise ConfigError(
                f"scenarios must be a path, glob, Builtin, family name or list of Scenario, got {type(source).__name__}"
            )

    @property
    def builtin(self) -> Builtin | None:
        """The built-in set the pool generates, or ``None`` for loaded scenarios."""
        return self._builtin

    @property
    def dataset(self) -> ScenarioDataset | None:
        """The files the pool decodes on demand, or ``None``."""
        return self._dataset

    def batch_source(self) -> tuple[ScenarioDataset | list[Scenario], object]:
        """What a batched env draws from: ``(scenarios, core)``, the dataset
        and its core (decoded on demand), or every scenario twice over
        (built-ins generated now, once)."""
        if self._dataset is not None:
            return self._dataset, self._dataset._core
        scenarios = self.all()
        return scenarios, scenarios

    def __getstate__(self) -> dict[str, object]:
        # Generated built-ins are not pickled: the copy regenerates them; a
        # dataset is reopened from its cached indexes.
        return {"builtin": self._builtin, "dataset": self._dataset, "loaded": self._loaded}

    def __setstate__(self, state: dict[str, object]) -> None:
        self._builtin = state["builtin"]  # type: ignore[assignment]
        self._dataset = state.get("dataset")  # type: ignore[assignment]
        self._loaded = state["loaded"]  # type: ignore[assignment]
        self._cache = OrderedDict()
        self._lock = threading.Lock()

    def __deepcopy__(self, memo: dict[int, object]) -> ScenarioPool:
        # Immutable but for its cache of generated built-ins: copies share it.
        return self

    def __len__(self) -> int:
        if self._builtin is not None:
            return len(self._builtin)
        if self._dataset is not None:
            return len(self._dataset)
        return len(self._loaded)

    def __getitem__(self, k: int) -> Scenario:
        n = len(self)
        if isinstance(k, bool) or not isinstance(k, int) or not -n <= k < n:
            raise ConfigError(f"scenario index {k!r} out of range for {n} scenarios")
        k %= n
        if self._dataset is not None:
            return self._dataset[k]
        if self._builtin is None:
            return self._loaded[k]
        with self._lock:
            hit = self._cache.get(k)
            if hit is not None:
                self._cache.move_to_end(k)
                return hit
        fam = self._builtin.families[k % len(self._builtin.families)]
        seed = self._builtin.seeds[k // len(self._builtin.families)]
        s = embedded(fam, seed)
        with self._lock:
            self._cache[k] = s
            if len(self._cache) > BUILTIN_CACHE:
                self._cache.popitem(last=False)
        return s

    def all(self) -> list[Scenario]:
        """Every scenario (built-ins generated now)."""
        return [self[k] for k in range(len(self))]
