"""Run metrics shared by ``simulate`` (in-process) and ``analyze`` (from a recording)."""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["tracking_metrics"]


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
) -> dict[str, Any]:
    """RMS and max |e| per output over the whole run and after ``settle_time``; max |u| per input;
    max |x| per state when ``states`` is given.

    Parameters
    ----------
    t : ndarray, shape (N,)
    e : ndarray, shape (N, n_outputs)
        Tracking error ``y - y_d``.
    u : ndarray, shape (N, n_inputs)
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float).reshape(len(t), -1)
    u = np.asarray(u, dtype=float).reshape(len(t), -1)
    s = t >= settle_time
    out: dict[str, Any] = {
        "outputs": list(output_names),
        "inputs": list(input_names),
        "samples": int(len(t)),
        "t_end": float(t[-1]) if len(t) else 0.0,
        "rms_e": _rms(e),
        "max_abs_e": _maxabs(e),
        "rms_e_settled": _rms(e[s]),
        "max_abs_e_settled": _maxabs(e[s]),
        "settle_time": float(settle_time),
        "max_abs_u": _maxabs(u),
    }
    if states is not None:
        out["states"] = list(state_names)
        out["max_abs_x"] = _maxabs(np.asarray(states, dtype=float).reshape(len(t), -1))
    return out
