"""What infos hold for a measure that does not apply (off-road for a
pedestrian, TTC with nobody ahead, ...).

:data:`NOT_APPLICABLE` is a NaN (a ``float``: ``math.isnan`` is true and
arithmetic gives NaN) that compares equal to itself. Tensor-building
clients such as TorchRL read it as the NaN it is, where ``None`` cannot
be read at all; and two runs with the same seed give infos that compare
equal, as PettingZoo's and Gymnasium's seed tests require (a plain NaN is
never equal to anything, itself included). It is one object: it pickles
and copies to itself.
"""

from __future__ import annotations

import math
from typing import Any


class NotApplicable(float):
    """The type of :data:`NOT_APPLICABLE`: a NaN equal to itself."""

    __slots__ = ()

    def __new__(cls) -> NotApplicable:
        return super().__new__(cls, math.nan)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NotApplicable)

    def __ne__(self, other: object) -> bool:
        return not isinstance(other, NotApplicable)

    def __hash__(self) -> int:
        return hash(NotApplicable)

    def __repr__(self) -> str:
        return "NOT_APPLICABLE"

    def __reduce__(self) -> Any:
        return (_not_applicable, ())

    def __copy__(self) -> NotApplicable:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> NotApplicable:
        return self


def _not_applicable() -> NotApplicable:
    return NOT_APPLICABLE


#: The value of info entries whose measure does not apply (the default ``info_fill``).
NOT_APPLICABLE = NotApplicable()
