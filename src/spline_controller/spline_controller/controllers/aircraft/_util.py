"""Number helpers shared by the aircraft controller's modules."""
from __future__ import annotations


def _clamp(x: float, lo: float, hi: float) -> float:
    """Clamp a float to ``[lo, hi]``; NaN takes ``lo`` (the convention of the jet model)."""
    if x >= lo:
        return hi if x > hi else x
    return lo  # below, -inf or NaN
