"""Plant base class and integrators: fixed-step RK4 with zero-order hold, and a ``solve_ivp``
reference path.

Pure numerics: no ROS and no message type. The plant node's stepper and the in-process closed
loop (:mod:`spline_stack.closed_loop`) both advance plants through :meth:`ControlAffinePlant.step`.

Conventions
-----------
- A plant is control-affine, ``xdot = f(t, x) + g(t, x) @ u``, with named, unit-annotated
  states, inputs and outputs (:class:`Signals`). ``t`` is passed so that exogenous inputs (the
  reduced slosh model's ``v_x(t)``) fit the same interface.
- The control period is ``dt``; within one period ``u`` is held (zero-order hold) and the plant is
  integrated with ``substeps`` RK4 steps. Sample ``k`` is at the exact time ``t_k = k * dt``.
"""
from __future__ import annotations

import abc
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from spline_msgs_py.signals import Signals, SignalSet

FloatArray = NDArray[np.float64]

__all__ = ["Signals", "ControlAffinePlant", "rk4_step", "step_ivp", "sample_times"]


class ControlAffinePlant(SignalSet, abc.ABC):
    """Base class of every plant: ``xdot = f(t, x) + g(t, x) @ u``, ``y = h(x)``.

    Subclasses set the class or instance attributes :attr:`states`, :attr:`inputs`,
    :attr:`outputs` and implement :meth:`f`, :meth:`g` and :meth:`output`. They may override
    :meth:`rhs` with a faster fused version; tests check it against ``f + g @ u``.
    """

    @abc.abstractmethod
    def f(self, t: float, x: FloatArray) -> FloatArray:
        """Drift, shape (n_states,)."""

    @abc.abstractmethod
    def g(self, t: float, x: FloatArray) -> FloatArray:
        """Input matrix, shape (n_states, n_inputs)."""

    @abc.abstractmethod
    def output(self, x: FloatArray) -> FloatArray:
        """Output ``y = h(x)``, shape (n_outputs,)."""

    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        """State derivative ``f(t, x) + g(t, x) @ u``, shape (n_states,)."""
        return self.f(t, x) + self.g(t, x) @ u

    def default_x0(self) -> FloatArray:
        """Initial state used when a scenario gives none (zeros)."""
        return np.zeros(self.n_states)

    def step(self, t: float, x: FloatArray, u: FloatArray, h: float, substeps: int) -> FloatArray:
        """Advance ``substeps`` RK4 steps of size ``h`` from ``(t, x)`` with ``u`` held.

        Plants may override this with a faster, numerically identical scheme (the scalar plants
        do, in plain floats); tests check overrides against :func:`rk4_step`.
        """
        for j in range(substeps):
            x = rk4_step(self.rhs, t + j * h, x, u, h)
        return x


def rk4_step(
    rhs: Callable[[float, FloatArray, FloatArray], FloatArray],
    t: float,
    x: FloatArray,
    u: FloatArray,
    h: float,
) -> FloatArray:
    """One classical Runge-Kutta step of ``xdot = rhs(t, x, u)`` with ``u`` held."""
    k1 = rhs(t, x, u)
    k2 = rhs(t + 0.5 * h, x + (0.5 * h) * k1, u)
    k3 = rhs(t + 0.5 * h, x + (0.5 * h) * k2, u)
    k4 = rhs(t + h, x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def sample_times(duration: float, dt: float) -> FloatArray:
    """Exact sample times ``k * dt`` for ``k = 0 .. round(duration / dt)``."""
    n = int(round(duration / dt))
    if n < 1 or not math.isclose(n * dt, duration, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"duration: {duration} is not a positive multiple of dt={dt}")
    return np.arange(n + 1, dtype=float) * dt


def step_ivp(
    plant: ControlAffinePlant, t0: float, t1: float, x: FloatArray, u: FloatArray, *,
    rtol: float = 1e-10, atol: float = 1e-12,
) -> FloatArray:
    """The state at ``t1`` from ``x`` at ``t0`` with ``u`` held, by ``scipy.integrate.solve_ivp``
    (DOP853): the accuracy reference for :meth:`ControlAffinePlant.step` in tests."""
    from scipy.integrate import solve_ivp  # noqa: PLC0415 (reference path only)

    sol = solve_ivp(lambda tt, xx: plant.rhs(tt, xx, u), (t0, t1), x, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed at t={t0}: {sol.message}")
    return sol.y[:, -1]
