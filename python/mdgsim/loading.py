"""Loading scenario files: WOMD TFRecord (plain or gzip), GPUDrive and Nocturne JSON."""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator

from . import _core
from ._core import Scenario
from .selectors import LIMITS, NAMES

#: File formats (Rust's names; ``tfrecord`` and ``json`` are also read as womd and gpudrive).
FORMATS = NAMES["formats"]


def _path(path: object) -> str:
    """``path`` as a str, or a :class:`ConfigError` naming what was given."""
    from .errors import ConfigError

    try:
        p = os.fspath(path)  # type: ignore[arg-type]
    except TypeError:
        raise ConfigError(f"path must be a str or os.PathLike, got {type(path).__name__}") from None
    if isinstance(p, bytes):
        raise ConfigError("paths must be str, not bytes")
    return p


def load_scenarios(path: str | os.PathLike[str], format: str | None = None) -> Iterator[Scenario]:
    """Stream the scenarios of one file, decoding one record at a time.

    Args:
        path: a WOMD ``.tfrecord`` file (shards such as
            ``training.tfrecord-00000-of-01000`` too; gzip is detected from
            the content), or a GPUDrive / Nocturne ``.json`` file.
        format: ``"womd"``, ``"gpudrive"`` or ``"nocturne"``; ``None`` infers
            it from the file name, and a ``.json`` file's flavour from its
            objects (GPUDrive's carry ``id`` and ``height``, Nocturne's
            neither). A zero length or width is an unknown size: such
            states take their type's default box (``summary()["unknown_sizes"]``
            counts them); negative or non-finite sizes are refused.

    Returns:
        An iterator of :class:`Scenario`; it has no ``len()``, and memory use
        is one record whatever the file size.

    Raises:
        ScenarioFileNotFoundError, FormatError, CorruptRecordError,
        TruncatedFileError, DecodeError, SchemaError, ConfigError.
    """
    return _core.ScenarioReader(_path(path), format)


def load_scenario(path: str | os.PathLike[str], index: int = 0, format: str | None = None) -> Scenario:
    """Load the scenario at ``index`` (0-based) of a file; earlier records are skipped undecoded."""
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < 2**63:
        from .errors import ConfigError

        raise ConfigError(f"index must be an int in [0, 2**63), got {index!r}")
    return _core.load_scenario(_path(path), format, index)


def save_scenarios(path: str | os.PathLike[str], scenarios: Iterable[Scenario], gzip: bool = False) -> int:
    """Write scenarios to a WOMD TFRecord file in global coordinates; returns the number written."""
    from .errors import ConfigError

    try:
        items = list(scenarios)
    except TypeError:
        raise ConfigError(f"scenarios must be an iterable of Scenario, got {type(scenarios).__name__}") from None
    bad = next((i for i, s in enumerate(items) if not isinstance(s, Scenario)), None)
    if bad is not None:
        raise ConfigError(f"scenarios[{bad}] is a {type(items[bad]).__name__}, not a Scenario")
    if not isinstance(gzip, bool):
        raise ConfigError(f"gzip must be a bool, got {gzip!r}")
    return _core.save_scenarios(_path(path), items, gzip)


#: Built-in scenario families (Rust's names).
FAMILIES = NAMES["families"]


def embedded(family: str = "intersection", seed: int = 0, density: float = 1.0) -> Scenario:
    """A built-in procedural scenario, deterministic per ``(family, seed)``.

    Families: ``"intersection"`` (signalised four-way with turn lanes and
    crosswalks), ``"t_junction"`` (all-way stop), ``"highway"`` (three lanes
    and an on-ramp merge). Each holds a full map and a 91-step log recorded
    from a simulation of varied traffic; no download needed. ``density``
    multiplies every arrival rate (busier scenes for stress tests and
    benchmarks; a highway saturates at about 85 vehicles).
    """
    from .errors import ConfigError

    if family not in FAMILIES:
        raise ConfigError(f"unknown built-in family {family!r}: expected one of {', '.join(FAMILIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise ConfigError(f"seed must be an int in [0, 2**64), got {seed!r}")
    top = LIMITS["density"]
    if isinstance(density, bool) or not isinstance(density, (int, float)) or not 0 < density <= top:
        raise ConfigError(f"density must be a number in (0, {top:g}], got {density!r}")
    return _core.embedded(family, seed, float(density))
