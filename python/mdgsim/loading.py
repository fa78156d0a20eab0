"""Loading scenario files: WOMD TFRecord (plain or gzip), GPUDrive and Nocturne JSON."""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator

from . import _core
from ._core import Scenario

FORMATS = ("womd", "gpudrive", "nocturne")


def load_scenarios(path: str | os.PathLike[str], format: str | None = None) -> Iterator[Scenario]:
    """Stream the scenarios of one file, decoding one record at a time.

    Args:
        path: a WOMD ``.tfrecord`` file (shards such as
            ``training.tfrecord-00000-of-01000`` too; gzip is detected from
            the content), or a GPUDrive / Nocturne ``.json`` file.
        format: ``"womd"``, ``"gpudrive"`` or ``"nocturne"``; ``None`` infers
            it from the file name. Nocturne JSON cannot be told apart from
            GPUDrive JSON and is never inferred.

    Returns:
        An iterator of :class:`Scenario`; it has no ``len()``, and memory use
        is one record whatever the file size.

    Raises:
        ScenarioFileNotFoundError, FormatError, CorruptRecordError,
        TruncatedFileError, DecodeError, SchemaError, ConfigError.
    """
    return _core.ScenarioReader(os.fspath(path), format)


def load_scenario(path: str | os.PathLike[str], index: int = 0, format: str | None = None) -> Scenario:
    """Load the scenario at ``index`` (0-based) of a file; earlier records are skipped undecoded."""
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        from .errors import ConfigError

        raise ConfigError(f"index must be a non-negative int, got {index!r}")
    return _core.load_scenario(os.fspath(path), format, index)


def save_scenarios(path: str | os.PathLike[str], scenarios: Iterable[Scenario], gzip: bool = False) -> int:
    """Write scenarios to a WOMD TFRecord file in global coordinates; returns the number written."""
    return _core.save_scenarios(os.fspath(path), list(scenarios), gzip)
