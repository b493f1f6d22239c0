"""The shapes a controller and a reference have (structural protocols).

- A controller has the ros2_control shape: ``reset()`` then ``update(t, dt, x, r) -> u``; ``dt``
  is passed in, never read from a clock.
- A reference has ``evaluate(t) -> ndarray, shape (n_outputs, order + 1)``: row ``i`` holds
  ``y_d_i`` and its first ``order`` time derivatives.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["Controller", "Reference", "evaluate_reference"]


@runtime_checkable
class Controller(Protocol):
    """The ros2_control shape: ``reset`` then ``update(t, dt, x, r) -> u``."""

    n_inputs: int

    def reset(self) -> None: ...

    def update(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray: ...


@runtime_checkable
class Reference(Protocol):
    """A reference signal with analytic derivatives."""

    order: int
    n_outputs: int

    def evaluate(self, t: float) -> FloatArray:
        """Values and derivatives, shape (n_outputs, order + 1)."""
        ...


def evaluate_reference(reference: Reference, t: FloatArray) -> FloatArray:
    """Reference at every time in ``t``: shape (len(t), n_outputs, order + 1).

    Uses the reference's vectorised ``evaluate_many`` when it has one.
    """
    many = getattr(reference, "evaluate_many", None)
    if many is not None:
        return np.asarray(many(t), dtype=float)
    return np.array([reference.evaluate(float(tt)) for tt in t])

