"""Run metrics shared by ``simulate`` (in-process) and ``analyze`` (from a recording)."""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["tracking_metrics", "parameter_metrics"]


def _rms(a: FloatArray) -> list[float | None]:
    """Per column; ``None`` (JSON null) when there are no samples (e.g. a run shorter than the
    settle time)."""
    return [float(v) for v in np.sqrt(np.mean(a**2, axis=0))] if a.shape[0] else [None] * a.shape[1]


def _maxabs(a: FloatArray) -> list[float | None]:
    return [float(v) for v in np.max(np.abs(a), axis=0)] if a.shape[0] else [None] * a.shape[1]


def tracking_metrics(
    t: FloatArray, e: FloatArray, u: FloatArray, settle_time: float, *,
    output_names: Sequence[str] = (), input_names: Sequence[str] = (),
    states: FloatArray | None = None, state_names: Sequence[str] = (),
    tracked: Sequence[bool] | None = None,
) -> dict[str, Any]:
    """RMS and max |e| per output over the whole run and after ``settle_time``; max |u| per input;
    max |x| per state when ``states`` is given.

    Parameters
    ----------
    t : ndarray, shape (N,)
    e : ndarray, shape (N, n_outputs)
        Tracking error ``y - y_d``: ``y_d`` is the reference's value row (for the aircraft, the
        reference model's state ``x_m``, so ``e = x - x_m``).
    u : ndarray, shape (N, n_inputs)
    tracked : sequence of bool, optional
        One per output (default: all true). An untracked output is only reported: its
        ``y_d`` is a placeholder, so its entries of ``rms_e``, ``max_abs_e``, ``rms_e_settled``
        and ``max_abs_e_settled`` are ``None`` (JSON null); the lists stay parallel to
        ``outputs``. The result holds the list as ``tracked``.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float).reshape(len(t), -1)
    u = np.asarray(u, dtype=float).reshape(len(t), -1)
    n_out = e.shape[1]
    mask = [True] * n_out if tracked is None else [bool(b) for b in tracked]
    if len(mask) != n_out:
        raise ValueError(f"tracked: {len(mask)} flags for {n_out} outputs")
    s = t >= settle_time

    def only_tracked(vals: list[float | None]) -> list[float | None]:
        return [v if m else None for v, m in zip(vals, mask)]

    out: dict[str, Any] = {
        "outputs": list(output_names),
        "tracked": mask,
        "inputs": list(input_names),
        "samples": int(len(t)),
        "t_end": float(t[-1]) if len(t) else 0.0,
        "rms_e": only_tracked(_rms(e)),
        "max_abs_e": only_tracked(_maxabs(e)),
        "rms_e_settled": only_tracked(_rms(e[s])),
        "max_abs_e_settled": only_tracked(_maxabs(e[s])),
        "settle_time": float(settle_time),
        "max_abs_u": _maxabs(u),
    }
    if states is not None:
        out["states"] = list(state_names)
        out["max_abs_x"] = _maxabs(np.asarray(states, dtype=float).reshape(len(t), -1))
    return out


def parameter_metrics(theta_max_abs: FloatArray | None, theta_final: FloatArray | None) -> dict[str, Any]:
    """``max_abs_theta``: the largest ``|theta_hat_j|`` over the run (every sample's estimate and
    the final one); ``theta_norm_final``: the Euclidean norm of the final estimate vector. Both
    None (JSON null) for a controller that adapts nothing.

    Parameters
    ----------
    theta_max_abs : ndarray, shape (N,), or None
        ``max_j |theta_hat_k,j|`` at each sample ``k``.
    theta_final : ndarray, shape (p,), or None
        The estimate after the last update.
    """
    if theta_final is None:
        return {"max_abs_theta": None, "theta_norm_final": None}
    final = np.asarray(theta_final, dtype=float)
    peak = float(np.max(np.abs(final))) if final.size else 0.0
    if theta_max_abs is not None and len(theta_max_abs):
        peak = max(peak, float(np.max(theta_max_abs)))
    return {"max_abs_theta": peak, "theta_norm_final": float(np.linalg.norm(final))}
