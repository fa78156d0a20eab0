"""The checks every setting shares (numbers, counts, ints in a range,
selectors), and the names and limits that Rust owns, read once from the
core (``mdgsim._core.names()`` / ``limits()``) so that Python offers
exactly what Rust accepts. A leaf module: it imports nothing of mdgsim but
the core and the errors, so that every other module may use it."""

from __future__ import annotations

import math
from typing import Any, Union

import numpy as np

from . import _core
from .errors import ConfigError

#: Size limits of the Rust core, by name, checked before allocation.
LIMITS: dict[str, float] = dict(_core.limits())
#: The names each setting accepts, owned by Rust (``mdgsim._core.names()``).
NAMES: dict[str, tuple[str, ...]] = {k: tuple(v) for k, v in _core.names()}

SELECTOR_NAMES = NAMES["selectors"]
SELECTOR_KINDS = NAMES["selector_kinds"]

Selector = Union[str, tuple[str, Any]]


def number(name: str, value: Any, *, positive: bool = False, allow_zero: bool = True) -> float:
    """``value`` as a finite float (non-negative with ``positive``, and
    non-zero without ``allow_zero``), or a :class:`ConfigError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        raise ConfigError(f"{name} must be {'positive' if not allow_zero else 'non-negative'}, got {value!r}")
    return float(value)


def count(name: str, value: Any, *, minimum: int = 0, optional: bool = False, limit: str | None = None) -> int | None:
    """``value`` as an int at least ``minimum`` (and at most ``LIMITS[limit]``);
    ``None`` passes with ``optional``."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        kind = "an int or None" if optional else "an int"
        raise ConfigError(f"{name} must be {kind} >= {minimum}, got {value!r}")
    if limit is not None and value > LIMITS[limit]:
        raise ConfigError(f"{name} = {value} is over the limit of {int(LIMITS[limit])}")
    return int(value)


def int_in(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an int in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ConfigError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")
    return int(value)


def alpha(name: str, value: Any) -> float:
    """A guidance alpha: a number in ``(0, 1]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise ConfigError(f"{name} must be a number in (0, 1], got {value!r}")
    if not 0.0 < float(value) <= 1.0:
        raise ConfigError(f"{name} must be in (0, 1], got {value!r}")
    return float(value)


def choice(name: str, value: Any, allowed: tuple[Any, ...]) -> Any:
    """``value`` if it is one of ``allowed``."""
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value


def _is_pair(value: Any) -> bool:
    return isinstance(value, tuple) and len(value) == 2 and value[0] in SELECTOR_KINDS


def selectors(value: Any, argument: str) -> tuple[Selector, ...]:
    """One selector or a sequence of them as a tuple (id lists as tuples of
    ints, radii as floats), checked by Rust's selector parser; errors name
    ``argument`` (``"controlled"``, ``"agents"``)."""
    if isinstance(value, str) or _is_pair(value):
        items: tuple[Any, ...] = (value,)
    else:
        try:
            items = tuple(value)
        except TypeError:
            raise ConfigError(f"{argument} must be a selector or a sequence of selectors, got {value!r}") from None
    if not items:
        raise ConfigError(f"{argument} needs at least one selector")
    out = tuple(_coerce(it, argument) for it in items)
    _core.check_selectors(core_selectors(out), argument)
    return out


def _coerce(item: Any, argument: str) -> Selector:
    """A name as it is; ``(kind, value)`` with the value's numpy scalars
    and sequences made plain (what the value must be is Rust's rule)."""
    if isinstance(item, str):
        return item
    if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str)):
        raise ConfigError(f"cannot read selector {item!r} in {argument}: expected a name or a (kind, value) tuple")
    kind, v = item
    if isinstance(v, (np.integer, np.floating)):
        v = v.item()
    elif not isinstance(v, (str, bytes)) and hasattr(v, "__iter__"):
        v = tuple(x.item() if isinstance(x, (np.integer, np.floating)) else x for x in v)
    return (kind, v)


def core_selectors(items: tuple[Selector, ...]) -> list[Any]:
    """Checked selectors in the form the core reads (lists for id lists)."""
    return [s if isinstance(s, str) else (s[0], list(s[1]) if isinstance(s[1], tuple) else s[1]) for s in items]
