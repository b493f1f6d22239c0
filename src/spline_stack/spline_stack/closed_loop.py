"""The in-process closed loop: a plant, a controller and a reference joined sample by sample.

At each sample ``t_k = k * dt`` the controller sees ``x_k`` and ``r(t_k)`` and returns ``u_k``;
the plant is then advanced over ``[t_k, t_k + dt]`` with ``u_k`` held (zero-order hold). The
node stack runs the same loop across processes (the plant node's stepper), and lockstep runs
equal this one sample for sample.

With measurement noise and an input disturbance (:class:`spline_plant.noise.Perturbations`) the
controller sees ``x_k + n_k`` and the plant integrates ``u_k + d_k``; :class:`SimResult` keeps
the true state (``x``, ``y``, ``e``: what the metrics use) and the measured one (``x_meas``,
``y_meas``).

With ``track_parameters``, an adaptive controller's estimate (``controller.parameters()`` not
None) is tracked:
``theta_max_abs[k] = max_j |theta_hat_k,j|`` of the estimate used at sample ``k`` (before that
sample's update) and ``theta_final``, the estimate after the last update.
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
from spline_plant.noise import Perturbations

FloatArray = NDArray[np.float64]

__all__ = ["SimResult", "simulate", "replay_parameters"]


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
    x_meas, y_meas : ndarray or None
        The measured state and output the controller saw (None without measurement noise:
        they equal ``x``, ``y``).
    theta_max_abs : ndarray, shape (N,), or None
        ``max_j |theta_hat_j|`` of the estimate used at each sample (None if nothing adapts).
    theta_final : ndarray or None
        The estimate after the last update.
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
    x_meas: FloatArray | None = None
    y_meas: FloatArray | None = None
    theta_max_abs: FloatArray | None = None
    theta_final: FloatArray | None = None

    def state(self, name: str) -> FloatArray:
        return self.x[:, self.states.index(name)]

    def input(self, name: str) -> FloatArray:
        return self.u[:, self.inputs.index(name)]

    def to_npz(self, path: str, *, compress: bool = False) -> None:
        """Save every trajectory with its names and units (``numpy.savez``; ``compress`` uses
        ``numpy.savez_compressed``: about half the size, and most of the write time of a
        ``simulate`` run)."""
        arrays = {"t": self.t, "x": self.x, "u": self.u, "y": self.y, "yd": self.yd, "e": self.e}
        for sig, key in ((self.states, "states"), (self.inputs, "inputs"), (self.outputs, "outputs")):
            arrays[f"{key}_names"] = np.array(sig.names)
            arrays[f"{key}_units"] = np.array(sig.units)
        for k, v in self.extras.items():
            arrays[f"extra_{k}"] = v
        for key in ("x_meas", "y_meas", "theta_max_abs", "theta_final"):
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        (np.savez_compressed if compress else np.savez)(path, **arrays)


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
    perturbations: Perturbations | None = None,
    track_parameters: bool = False,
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
    perturbations : Perturbations, optional
        Measurement noise (the controller sees ``x_k + n_k``) and input disturbance (the plant
        integrates ``u_k + d_k``), the same samples as the plant node's stepper.
    track_parameters : bool
        Record ``theta_max_abs`` and ``theta_final`` of an adaptive controller (one
        ``controller.parameter_peak()`` per sample).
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
    pert = perturbations if perturbations is not None and perturbations.active else None
    noisy = pert is not None and pert.state is not None
    XM = np.empty((n, plant.n_states)) if noisy else None
    params = getattr(controller, "parameters", None) if track_parameters else None
    TH = np.empty(n) if params is not None and params() is not None else None
    peak = getattr(controller, "parameter_peak", None) if TH is not None else None

    for k in range(n):
        t = float(t_grid[k])
        if TH is not None:
            TH[k] = peak()
        if noisy:
            xm = pert.measure(k, x)
            XM[k] = xm
            u = update(t, dt, xm, R[k])
        else:
            u = update(t, dt, x, R[k])
        X[k] = x
        U[k] = u
        Y[k] = output(x)
        if log is not None:
            logged.append(log())
        if k == n - 1:
            break
        ua = u if pert is None else pert.disturb(k, u)
        if reference_path:
            x = step_ivp(plant, t, float(t_grid[k + 1]), x, ua, rtol=rtol, atol=atol)
        else:
            x = step(t, x, ua, h, substeps)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    if progress is not None:
        progress(n, n)
    return SimResult(
        t=t_grid, x=X, u=U, y=Y, yd=YD, e=Y - YD,
        states=plant.states, inputs=plant.inputs, outputs=plant.outputs,
        extras={key: np.array([row[key] for row in logged], dtype=float) for key in (logged[0] if logged else ())},
        x_meas=XM, y_meas=None if XM is None else np.array([output(v) for v in XM]).reshape(n, plant.n_outputs),
        theta_max_abs=TH, theta_final=None if TH is None else np.asarray(params(), dtype=float),
    )


def replay_parameters(controller: Controller, t: ArrayLike, dt: float, x: ArrayLike,
                      r: ArrayLike) -> tuple[FloatArray | None, FloatArray | None]:
    """``(theta_max_abs, theta_final)`` as :func:`simulate` tracks them, recomputed by running
    ``controller`` offline on the states it saw ``x`` (shape (N, n_states); the measured ones
    when there is noise) and the references ``r`` (shape (N, n_outputs, order + 1)).
    ``(None, None)`` if the controller adapts nothing."""
    params = getattr(controller, "parameters", None)
    controller.reset()
    if params is None or params() is None:
        return None, None
    peak = controller.parameter_peak  # type: ignore[attr-defined]
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    r = np.asarray(r, dtype=float)
    th = np.empty(len(t))
    for k in range(len(t)):
        th[k] = peak()
        controller.update(float(t[k]), dt, x[k], r[k])
    return th, np.asarray(params(), dtype=float)
