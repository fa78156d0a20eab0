"""Datasets of scenario shards that stream: a lazy record index per shard,
decoding on demand with a bounded cache, and a prefetch thread."""

from __future__ import annotations

import glob
import os
from collections.abc import Iterator, Sequence

from . import _core
from ._core import Scenario
from .errors import ConfigError, ScenarioFileNotFoundError, ScenarioIndexError

#: Most decoded scenarios a dataset may cache, and most it may decode ahead.
MAX_CACHE_SCENARIOS = 1 << 16
MAX_PREFETCH = 1 << 10


def expand(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> list[str]:
    """Files of a path, a glob (sorted) or a list of those, in order.

    Index files (``.NAME.mdgidx``) are hidden, so globs do not match them.
    A path or glob that matches no file is a :class:`ScenarioFileNotFoundError`.
    """
    items = [paths] if isinstance(paths, (str, os.PathLike)) else paths
    if isinstance(items, (bytes, bytearray)) or not isinstance(items, Sequence):
        raise ConfigError(f"paths must be a path, a glob or a list of those, got {type(paths).__name__}")
    out: list[str] = []
    for item in items:
        try:
            p = os.fspath(item)
        except TypeError:
            raise ConfigError(f"paths must be str or os.PathLike, got {type(item).__name__}") from None
        if isinstance(p, bytes):
            raise ConfigError("paths must be str, not bytes")
        if glob.has_magic(p):
            hits = sorted(f for f in glob.glob(p) if not f.endswith(".mdgidx"))
            if not hits:
                raise ScenarioFileNotFoundError(f"scenarios: no file matches {p!r}", filename=p)
            out.extend(hits)
        elif os.path.isdir(p):
            raise ConfigError(f"{p!r} is a directory: pass its files or a glob such as {os.path.join(p, '*.tfrecord*')!r}")
        elif not os.path.exists(p):
            raise ScenarioFileNotFoundError(f"scenarios: no such file {p!r}", filename=p)
        else:
            out.append(p)
    if not out:
        raise ConfigError("a dataset needs at least one file")
    return out


def _count(name: str, value: object, top: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= top:
        raise ConfigError(f"{name} must be an int in [0, {top}], got {value!r}")
    return value


class ScenarioDataset(Sequence[Scenario]):
    """The scenarios of many shards, decoded when asked for.

    Opening reads one small index per TFRecord shard (record offsets,
    cached in a hidden ``.NAME.mdgidx`` file beside the shard, or in
    ``cache_dir``, or the user cache directory where the shard's directory
    is read-only); an index that no longer matches its shard (size or
    modification time) is rebuilt from the record headers. Scenarios are
    decoded on demand; the ``cache_scenarios`` most recently used are kept,
    and after each access the next ``prefetch`` are decoded on a background
    thread. Memory is bounded by the cache whatever the dataset's size.

    Args:
        paths: a WOMD TFRecord shard (plain or gzip; a gzip shard is read
            in order and re-read from its start to go back), a GPUDrive /
            Nocturne JSON file, a glob, or a list of those, in this order.
        format: ``"womd"``, ``"gpudrive"`` or ``"nocturne"``; ``None`` infers
            it from each file's name.
        cache_dir: where index files are written (default: beside the shards).
        cache_scenarios: decoded scenarios kept in memory.
        prefetch: scenarios decoded ahead of each access (0: none).

    A record that cannot be read (a CRC mismatch, a truncated shard) is
    reported, naming its file and record, when it is reached.
    """

    def __init__(
        self,
        paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
        format: str | None = None,
        cache_dir: str | os.PathLike[str] | None = None,
        cache_scenarios: int = 32,
        prefetch: int = 2,
    ) -> None:
        self._files = expand(paths)
        if cache_dir is not None:
            try:
                cache_dir = os.fspath(cache_dir)
            except TypeError:
                raise ConfigError(f"cache_dir must be a path, got {type(cache_dir).__name__}") from None
        self._args = (format, cache_dir, _count("cache_scenarios", cache_scenarios, MAX_CACHE_SCENARIOS),
                      _count("prefetch", prefetch, MAX_PREFETCH))
        self._core = _core.ScenarioDataset(self._files, *self._args)

    def __reduce__(self) -> tuple[object, ...]:
        # Reopened from the cached indexes in the copy (no scenario decoded).
        format, cache_dir, cache, prefetch = self._args
        return (ScenarioDataset, (self._files, format, cache_dir, cache, prefetch))

    def __len__(self) -> int:
        return len(self._core)

    def _index(self, k: object) -> int:
        n = len(self)
        if isinstance(k, bool) or not isinstance(k, int):
            raise ConfigError(f"scenario index must be an int, got {type(k).__name__}")
        if not -n <= k < n:
            raise ScenarioIndexError(f"scenario index {k} out of range for a dataset of {n} scenarios")
        return k % n

    def __getitem__(self, k: int) -> Scenario:  # type: ignore[override]
        return self._core.get(self._index(k))

    def __iter__(self) -> Iterator[Scenario]:
        for k in range(len(self)):
            yield self._core.get(k)

    def locate(self, k: int) -> tuple[str, int]:
        """``(file, record)`` of scenario ``k``."""
        path, record = self._core.locate(self._index(k))
        return os.fspath(path), record

    @property
    def files(self) -> list[str]:
        """The shards, in order."""
        return list(self._files)

    def cached(self) -> int:
        """Decoded scenarios in memory now."""
        return int(self._core.cached())

    def __repr__(self) -> str:
        return f"ScenarioDataset({len(self)} scenarios in {len(self._files)} files)"
