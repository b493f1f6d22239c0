"""The in-process closed loop: a plant, a controller and a reference joined sample by sample.

At each sample ``t_k = k * dt`` the controller sees ``x_k`` and ``r(t_k)`` and returns ``u_k``;
the plant is then advanced over ``[t_k, t_k + dt]`` with ``u_k`` held (zero-order hold). The
node stack runs the same loop across processes (the plant node's stepper), and lockstep runs
equal this one sample for sample.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spline_controller.protocols import Controller, Reference, evaluate_reference
from spline_msgs_py.signals import Signals
from spline_plant.engine import ControlAffinePlant, sample_times, step_ivp

FloatArray = NDArray[np.float64]

__all__ = ["SimResult", "simulate"]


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
    h = dt / substeps
    R = evaluate_reference(reference, t_grid)
    YD[:] = R[:, :, 0]
    output = plant.output
    update = controller.update
    step = plant.step
    reference_path = integrator == "solve_ivp"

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
        if reference_path:
            x = step_ivp(plant, t, float(t_grid[k + 1]), x, u, rtol=rtol, atol=atol)
        else:
            x = step(t, x, u, h, substeps)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    if progress is not None:
        progress(n, n)
    return SimResult(
        t=t_grid, x=X, u=U, y=Y, yd=YD, e=Y - YD,
        states=plant.states, inputs=plant.inputs, outputs=plant.outputs,
        extras={key: np.array([row[key] for row in logged], dtype=float) for key in (logged[0] if logged else ())},
    )
