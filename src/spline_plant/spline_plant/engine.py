"""Closed-loop engine: plant base class, fixed-step RK4 with zero-order hold, and ``simulate``.

The engine is pure numerics: it imports no ROS and no message type. The plant node, the
``spline-stack simulate`` command, the tests and the benchmarks all drive plants through it.

Conventions
-----------
- A plant is control-affine, ``xdot = f(t, x) + g(t, x) @ u``, with named, unit-annotated
  states, inputs and outputs (:class:`Signals`). ``t`` is passed so that exogenous inputs (the
  reduced slosh model's ``v_x(t)``) fit the same interface.
- A controller has the ros2_control shape: ``reset()`` then ``update(t, dt, x, r) -> u``; ``dt``
  is passed in, never read from a clock.
- A reference has ``evaluate(t) -> ndarray, shape (n_outputs, order + 1)``: row ``i`` holds
  ``y_d_i`` and its first ``order`` time derivatives.
- The control period is ``dt``; within one period ``u`` is held (zero-order hold) and the plant is
  integrated with ``substeps`` RK4 steps. Sample ``k`` is at the exact time ``t_k = k * dt``.
"""
from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "Signals",
    "ControlAffinePlant",
    "Controller",
    "Reference",
    "SimResult",
    "rk4_step",
    "simulate",
    "sample_times",
    "evaluate_reference",
]


@dataclasses.dataclass(frozen=True)
class Signals:
    """Names and units of a vector signal.

    Parameters
    ----------
    names : tuple of str
        One identifier per element (``[A-Za-z_][A-Za-z0-9_]*``).
    units : tuple of str
        One unit string per element (``"rad"``, ``"N"``, ``"1"`` for dimensionless).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "units", tuple(self.units))
        if len(self.names) != len(self.units):
            raise ValueError(
                f"names and units: lengths differ ({len(self.names)} names, {len(self.units)} units)"
            )
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"names: duplicates in {self.names}")
        for n in self.names:
            if not n or not (n[0].isalpha() or n[0] == "_") or not all(c.isalnum() or c == "_" for c in n):
                raise ValueError(f"names: {n!r} is not an identifier")
        for u in self.units:
            if any(c in u for c in ",[]"):
                raise ValueError(f"units: {u!r} may not contain ',', '[' or ']'")

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the element called ``name`` (``KeyError`` naming it if absent)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no signal named {name!r}; have {self.names}") from None


class ControlAffinePlant(abc.ABC):
    """Base class of every plant: ``xdot = f(t, x) + g(t, x) @ u``, ``y = h(x)``.

    Subclasses set the class or instance attributes :attr:`states`, :attr:`inputs`,
    :attr:`outputs` and implement :meth:`f`, :meth:`g` and :meth:`output`. They may override
    :meth:`rhs` with a faster fused version; tests check it against ``f + g @ u``.
    """

    states: Signals
    inputs: Signals
    outputs: Signals

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)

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


@dataclasses.dataclass
class SimResult:
    """Named trajectories of one closed-loop run.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    x : ndarray, shape (N, n_states)
        State at each sample.
    u : ndarray, shape (N, n_inputs)
        Command computed at each sample and held until the next one (the last row is the command
        that would apply after the horizon).
    y, yd : ndarray, shape (N, n_outputs)
        Output and reference.
    e : ndarray, shape (N, n_outputs)
        Tracking error ``y - yd``.
    extras : dict of str to ndarray
        Controller-internal signals logged at each sample (``controller.log()`` if provided).
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    y: FloatArray
    yd: FloatArray
    e: FloatArray
    states: Signals
    inputs: Signals
    outputs: Signals
    extras: dict[str, FloatArray] = dataclasses.field(default_factory=dict)

    def state(self, name: str) -> FloatArray:
        return self.x[:, self.states.index(name)]

    def input(self, name: str) -> FloatArray:
        return self.u[:, self.inputs.index(name)]

    def to_npz(self, path: str) -> None:
        """Save every trajectory with its names and units (``numpy.savez_compressed``)."""
        arrays = {"t": self.t, "x": self.x, "u": self.u, "y": self.y, "yd": self.yd, "e": self.e}
        for sig, key in ((self.states, "states"), (self.inputs, "inputs"), (self.outputs, "outputs")):
            arrays[f"{key}_names"] = np.array(sig.names)
            arrays[f"{key}_units"] = np.array(sig.units)
        for k, v in self.extras.items():
            arrays[f"extra_{k}"] = v
        np.savez_compressed(path, **arrays)


def _check_vector(name: str, v: ArrayLike, n: int) -> FloatArray:
    a = np.asarray(v, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: not finite: {a}")
    return a


def simulate(
    plant: ControlAffinePlant,
    controller: Controller,
    reference: Reference,
    *,
    duration: float,
    dt: float,
    x0: ArrayLike | None = None,
    substeps: int = 1,
    integrator: str = "rk4",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run ``plant`` under ``controller`` tracking ``reference`` for ``duration`` seconds.

    At each sample ``t_k = k * dt`` the controller sees ``x_k`` and ``r(t_k)`` and returns
    ``u_k``; the plant is then integrated over ``[t_k, t_k + dt]`` with ``u_k`` held.

    Parameters
    ----------
    integrator : {"rk4", "solve_ivp"}
        ``"rk4"``: ``substeps`` classical RK4 steps per period (the production path).
        ``"solve_ivp"``: ``scipy.integrate.solve_ivp`` (DOP853, ``rtol``/``atol``) over each
        period, the accuracy reference used in tests.
    progress : callable, optional
        Called as ``progress(k, n)`` every 1000 samples and at the end.
    """
    if dt <= 0 or not math.isfinite(dt):
        raise ValueError(f"dt: must be positive and finite, got {dt}")
    if substeps < 1:
        raise ValueError(f"substeps: must be >= 1, got {substeps}")
    if integrator not in ("rk4", "solve_ivp"):
        raise ValueError(f"integrator: unknown {integrator!r} (rk4 or solve_ivp)")
    t_grid = sample_times(duration, dt)
    x = _check_vector("x0", plant.default_x0() if x0 is None else x0, plant.n_states).copy()
    n = len(t_grid)
    X = np.empty((n, plant.n_states))
    U = np.empty((n, plant.n_inputs))
    Y = np.empty((n, plant.n_outputs))
    YD = np.empty((n, plant.n_outputs))
    log = getattr(controller, "log", None)
    logged: list[dict[str, float]] = []
    controller.reset()
    rhs = plant.rhs
    h = dt / substeps
    R = evaluate_reference(reference, t_grid)
    YD[:] = R[:, :, 0]
    output = plant.output
    update = controller.update
    step = plant.step
    solve_ivp = None
    if integrator == "solve_ivp":
        from scipy.integrate import solve_ivp  # noqa: PLC0415 (test-only path)

    for k in range(n):
        t = float(t_grid[k])
        u = update(t, dt, x, R[k])
        X[k] = x
        U[k] = u
        Y[k] = output(x)
        if log is not None:
            logged.append(log())
        if k == n - 1:
            break
        if solve_ivp is None:
            x = step(t, x, u, h, substeps)
        else:
            sol = solve_ivp(
                lambda tt, xx: rhs(tt, xx, u), (t, t_grid[k + 1]), x, method="DOP853",
                rtol=rtol, atol=atol,
            )
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at t={t}: {sol.message}")
            x = sol.y[:, -1]
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    if progress is not None:
        progress(n, n)
    return SimResult(
        t=t_grid, x=X, u=U, y=Y, yd=YD, e=Y - YD,
        states=plant.states, inputs=plant.inputs, outputs=plant.outputs,
        extras={key: np.array([row[key] for row in logged], dtype=float) for key in (logged[0] if logged else ())},
    )
