"""Metrics and plot signals of a closed-loop run of the aircraft jet controller (Chapter 6).

Reads a run's ``x``, ``u``, its tracking error ``e = x - x_m`` (the plant's outputs are the
states and the reference is the reference model's state) and the controller's logged extras
(``x_m_<state>`` where ``e`` is not the state error, ``u_d_<input>``,
``v_eta_<input>``, ``sat_<input>``, see
:meth:`spline_controller.controllers.aircraft.AircraftJetController.log`).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from spline_controller.controllers.aircraft import INPUT_NAMES, STATE_NAMES

FloatArray = NDArray[np.float64]

__all__ = ["state_tracking_error", "aircraft_metrics", "applied_deflections", "aircraft_plot_signals"]


def state_tracking_error(result: Any) -> FloatArray:
    """``x - x_m`` per sample, shape (N, 5).

    The run's own tracking error ``e = y - y_d`` when its outputs are the five states (the
    ``aircraft_linear`` plant, whose reference is the reference model: ``y = x``, ``y_d = x_m``);
    otherwise from ``x`` and the controller's logged ``x_m_*`` extras.
    """
    outputs = getattr(result, "outputs", None)
    if outputs is not None and tuple(outputs.names) == STATE_NAMES and getattr(result, "e", None) is not None:
        return np.array(result.e, dtype=float).reshape(len(result.t), 5)
    ex = result.extras
    try:
        xm = np.column_stack([np.asarray(ex[f"x_m_{n}"], dtype=float) for n in STATE_NAMES])
    except KeyError:
        raise ValueError("result: no logged x_m_* extras (not an AircraftJetController run)") from None
    return np.asarray(result.x, dtype=float) - xm


def aircraft_metrics(result: Any, settle_time: float = 0.0) -> dict[str, Any]:
    """State tracking error ``||x - x_m||`` (2-norm over the 5 states, per sample) of a run.

    Parameters
    ----------
    result : SimResult
        A run of :class:`~spline_controller.controllers.aircraft.AircraftJetController` (``x_m_*`` in
        ``result.extras``).
    settle_time : float
        Start [s] of the "settled" window (the scenario's ``settle_time``).

    Returns
    -------
    dict
        ``rms_state_error``, ``max_state_error`` (whole run), ``rms_state_error_settled``,
        ``max_state_error_settled`` (``t >= settle_time``), ``rms_state_error_per_state`` and
        ``rms_state_error_per_state_settled`` (lists over ``state_names``), ``settle_time``;
        for every channel with a logged ``sat_<input>``, ``saturated_fraction_<input>``.
        Units: the plant's state units (rad, rad/s).
    """
    E = state_tracking_error(result)
    t = np.asarray(result.t, dtype=float)
    nrm = np.sqrt(np.sum(E**2, axis=1))
    s = t >= settle_time
    settled = bool(np.any(s))  # a run shorter than settle_time has no settled window (null)
    out: dict[str, Any] = {
        "state_names": list(STATE_NAMES),
        "settle_time": float(settle_time),
        "rms_state_error": float(np.sqrt(np.mean(nrm**2))),
        "max_state_error": float(nrm.max()),
        "rms_state_error_settled": float(np.sqrt(np.mean(nrm[s] ** 2))) if settled else None,
        "max_state_error_settled": float(nrm[s].max()) if settled else None,
        "rms_state_error_per_state": [float(v) for v in np.sqrt(np.mean(E**2, axis=0))],
        "rms_state_error_per_state_settled": (
            [float(v) for v in np.sqrt(np.mean(E[s] ** 2, axis=0))] if settled else None),
    }
    for nm in INPUT_NAMES:
        key = f"sat_{nm}"
        if key in result.extras:
            out[f"saturated_fraction_{nm}"] = float(np.mean(np.asarray(result.extras[key]) != 0))
    return out


def applied_deflections(plant: Any, result: Any) -> FloatArray:
    """Deflections ``u`` [deg] the airframe received at each sample, shape (N, 3).

    ``plant.effective_input(x, v)`` per sample (the true jet map, unknown to the controller);
    the command itself for a plant without it. For plots like Fig 6.6.
    """
    X = np.asarray(result.x, dtype=float)
    U = np.asarray(result.u, dtype=float)
    eff = getattr(plant, "effective_input", None)
    if eff is None:
        return U.copy()
    return np.array([eff(X[k], U[k]) for k in range(len(X))])


def aircraft_plot_signals(result: Any, plant: Any | None = None) -> dict[str, FloatArray]:
    """Arrays for the Figs 6.2-6.10 plots of one run (numerics only; plotting is elsewhere).

    Returns
    -------
    dict
        ``t`` (N,); ``e`` (N, 5) = ``x - x_m`` [rad, rad/s] (Figs 6.2-6.5, 6.10); ``x``,
        ``x_m`` (N, 5); ``alpha``, ``alpha_m`` (N,) [rad] (Fig 6.7; ``alpha - alpha_m`` for
        Fig 6.8); ``u_d`` (N, 3) desired deflections incl. ``v_eta`` [deg]; ``command`` (N, 3)
        (jet drives [V^2] on jet channels); ``v_eta`` (N, 3) (0 off the compensated channels);
        ``u`` (N, 3) the deflections applied by the plant [deg] (Fig 6.6; only with ``plant``).
    """
    ex = result.extras
    n = len(result.t)
    e = state_tracking_error(result)
    x = np.asarray(result.x, dtype=float)
    out: dict[str, FloatArray] = {
        "t": np.asarray(result.t, dtype=float), "e": e, "x": x, "x_m": x - e,
        "alpha": x[:, 0], "alpha_m": (x - e)[:, 0],
        "u_d": np.column_stack([np.asarray(ex.get(f"u_d_{nm}", np.full(n, np.nan)), dtype=float) for nm in INPUT_NAMES]),
        "command": np.asarray(result.u, dtype=float),
        "v_eta": np.column_stack([np.asarray(ex.get(f"v_eta_{nm}", np.zeros(n)), dtype=float) for nm in INPUT_NAMES]),
    }
    if plant is not None:
        out["u"] = applied_deflections(plant, result)
    return out
