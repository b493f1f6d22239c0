"""Scalar plants of Sections 1.1 and 2.2: ``xdot = f(x) + g(x) u``, ``y = x``."""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from spline_msgs_py.validate import finite_fields

from ..engine import ControlAffinePlant, Signals

FloatArray = NDArray[np.float64]

__all__ = ["ScalarAffineParams", "ScalarAffinePlant", "make_scalar_affine"]


@dataclasses.dataclass(frozen=True)
class ScalarAffineParams:
    """``f(x) = f_amp cos(f_freq x)``, ``g(x) = g0 + g1 sin(x)`` (dimensionless example).

    The defaults give Section 1.1's plant ``xdot = cos x + u``.
    """

    f_amp: float = 1.0
    f_freq: float = 1.0
    g0: float = 1.0
    g1: float = 0.0

    def __post_init__(self) -> None:
        finite_fields(self)
        if self.g0 <= abs(self.g1):
            raise ValueError(f"g0: must exceed |g1| so that g(x) > 0 (g0={self.g0}, g1={self.g1})")


class ScalarAffinePlant(ControlAffinePlant):
    """``xdot = f_amp cos(f_freq x) + (g0 + g1 sin x) u``, ``y = x``."""

    states = Signals(("x",), ("1",))
    inputs = Signals(("u",), ("1",))
    outputs = Signals(("y",), ("1",))

    def __init__(self, params: ScalarAffineParams | None = None) -> None:
        self.params = params or ScalarAffineParams()

    def f_fun(self, x: float) -> float:
        """True drift ``f(x)``."""
        p = self.params
        return p.f_amp * math.cos(p.f_freq * x)

    def g_fun(self, x: float) -> float:
        """True input gain ``g(x)``."""
        p = self.params
        return p.g0 + p.g1 * math.sin(x)

    def f(self, t: float, x: FloatArray) -> FloatArray:
        return np.array([self.f_fun(float(x[0]))])

    def g(self, t: float, x: FloatArray) -> FloatArray:
        return np.array([[self.g_fun(float(x[0]))]])

    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        xs = float(x[0])
        return np.array([self.f_fun(xs) + self.g_fun(xs) * float(u[0])])

    def output(self, x: FloatArray) -> FloatArray:
        return np.array([x[0]])

    def step(self, t: float, x: FloatArray, u: FloatArray, h: float, substeps: int) -> FloatArray:
        """RK4 in plain floats (same scheme as :func:`spline_plant.engine.rk4_step`)."""
        p = self.params
        fa, fw, g0, g1 = p.f_amp, p.f_freq, p.g0, p.g1
        cos, sin = math.cos, math.sin
        xs = float(x[0])
        us = float(u[0])
        for _ in range(substeps):
            k1 = fa * cos(fw * xs) + (g0 + g1 * sin(xs)) * us
            x2 = xs + 0.5 * h * k1
            k2 = fa * cos(fw * x2) + (g0 + g1 * sin(x2)) * us
            x3 = xs + 0.5 * h * k2
            k3 = fa * cos(fw * x3) + (g0 + g1 * sin(x3)) * us
            x4 = xs + h * k3
            k4 = fa * cos(fw * x4) + (g0 + g1 * sin(x4)) * us
            xs = xs + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return np.array([xs])


def make_scalar_affine(**params: Any) -> ScalarAffinePlant:
    """Factory for the model registry: keyword parameters of :class:`ScalarAffineParams`."""
    return ScalarAffinePlant(ScalarAffineParams(**params))
