"""Checking actions that come from Python before they reach the Rust core."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ActionError


def check_action(agent: str, value: Any, dim: int) -> np.ndarray:
    """``value`` as a float32 array of shape ``(dim,)`` clipped to ``[-1, 1]``.

    Raises :class:`ActionError` naming ``agent`` for a non-numeric or
    non-floating dtype, a wrong shape, or NaN / infinite values.
    """
    try:
        a = np.asarray(value)
    except Exception as e:  # noqa: BLE001 - anything numpy cannot read is a bad action
        raise ActionError(f"action for agent {agent!r} is not an array: {e}", agent=agent) from None
    if a.dtype.kind != "f":
        raise ActionError(
            f"action for agent {agent!r} has dtype {a.dtype}, expected a floating-point array of shape ({dim},)",
            agent=agent,
        )
    if a.shape != (dim,):
        raise ActionError(
            f"action for agent {agent!r} has shape {a.shape}, expected ({dim},)",
            agent=agent,
        )
    if not np.all(np.isfinite(a)):
        raise ActionError(f"action for agent {agent!r} holds non-finite values {a.tolist()}", agent=agent)
    return np.clip(a, -1.0, 1.0).astype(np.float32)
