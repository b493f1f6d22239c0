"""Configuration of the slosh controllers: the signals computed from the plant state
(:class:`Feature`), the tracked outputs (:class:`SlidingChannel`) and the approximator type."""
from __future__ import annotations

import dataclasses

from spline_msgs_py.validate import finite_fields

from ...adaptation import AdaptiveSpline

__all__ = ["Approx", "Feature", "SlidingChannel"]

#: An adaptive approximator, or a fixed value.
Approx = AdaptiveSpline | float


@dataclasses.dataclass(frozen=True)
class Feature:
    """A controller signal computed from the plant state: ``x[plus] + sign * x[other]``.

    Parameters
    ----------
    name : str
        Signal name (``"psi"``, ``"psi_dot"``, ...), for messages and logs.
    plus : int
        Index of the state taken with sign +1.
    other : int, default -1
        Index of a second state (``-1``: none).
    sign : float, default 0
        Its sign (``+1`` or ``-1``; ignored when ``other == -1``).
    """

    name: str
    plus: int
    other: int = -1
    sign: float = 0.0

    def __post_init__(self) -> None:
        if self.plus < 0:
            raise ValueError(f"plus: state index must be >= 0, got {self.plus}")
        if self.other >= 0 and self.sign not in (1.0, -1.0):
            raise ValueError(f"sign: must be +1 or -1 for a two-state feature, got {self.sign}")


@dataclasses.dataclass(frozen=True)
class SlidingChannel:
    """One tracked output.

    Parameters
    ----------
    name : str
        Output name (logs, messages).
    output : int
        Feature index of ``y_i``.
    ref_row : int
        Row of the reference array ``r`` that holds ``y_d,i`` and its derivatives.
    rate : int or None
        Feature index of ``y_i'`` for relative degree 2; ``None`` for relative degree 1.
    lam : float
        ``s = e' + lam e + c int(e)`` (relative degree 2), ``lam > 0`` [1/s]; must be 0 for
        relative degree 1.
    c_int : float
        Integral coefficient ``c`` in ``s`` [1/s] (relative degree 1) or [1/s^2] (2); ``>= 0``.
    k : float
        Gain on ``s`` [1/s], ``> 0``.
    accel_scale : float
        Typical size of ``y^(r)`` [unit of y / s^r], ``> 0``: normalises the allocation rows.
    kinematic : bool
        Add the known kinematic drift ``theta_dot * v_x`` to ``f_hat`` (the ``v_z`` row of the
        body-frame models: ``v_z' = theta_dot v_x + a_z``).
    robust_gain : float
        ``kappa_i >= 0``: known bound on the reconstruction error of the ``g`` terms, applied as
        ``kappa_i tanh(s_i / epsilon)`` (the seed's undefined ``sum eta_ff sgn(s)`` of (5.104),
        read as ``sum_j eta_gg_ij sgn(s_i)`` and smoothed).
    epsilon : float
        tanh width of the ``robust_gain`` term [unit of s], ``> 0``.
    damp_signal : int or None
        Feature index of a damped signal ``q`` (the slosh angle ``psi``) that must have relative
        degree >= 2 (its rate ``q'`` is a measured signal that no input reaches); ``None``: off.
    damp_rate : int or None
        Feature index of ``q'`` (``psi_dot``); required with ``damp_signal``.
    damp_gain : float
        ``a`` in ``s = ... + a chi`` [unit of s per unit of q].
    damp_tilt : float
        ``c_q`` [unit of q per unit of y_d'] of the feedforward tilt: ``chi = q - c_q y_d'`` (the
        quasi-static slosh angle the reference's own rate demands, e.g. ``psi = -a_z / a_x``
        for ``y = v_z``); 0: ``chi = q``. Needs ``y_d`` to order 2 (``y_d'`` and ``y_d''``).

    With ``damp_signal`` the sliding variable gets the term ``a chi`` and the demand ``W`` the
    term ``-a chi'``, ``chi' = q' - c_q y_d''``: no input enters it, so the channel's rows
    ``f_i, g_ij`` and its Lyapunov argument are unchanged (``docs/slosh_control.md`` section 4.7).
    """

    name: str
    output: int
    ref_row: int
    rate: int | None = None
    lam: float = 0.0
    c_int: float = 0.0
    k: float = 1.0
    accel_scale: float = 1.0
    kinematic: bool = False
    robust_gain: float = 0.0
    epsilon: float = 0.01
    damp_signal: int | None = None
    damp_rate: int | None = None
    damp_gain: float = 0.0
    damp_tilt: float = 0.0

    def __post_init__(self) -> None:
        finite_fields(self, ("lam", "c_int", "k", "accel_scale", "robust_gain", "epsilon", "damp_gain",
                             "damp_tilt"))
        if self.damp_signal is not None:
            if self.damp_rate is None:
                raise ValueError("damp_rate: the damped signal needs its rate feature")
            if self.damp_signal == self.output:
                raise ValueError("damp_signal: must differ from the channel's own output")
        if self.k <= 0:
            raise ValueError(f"k: must be > 0, got {self.k}")
        if self.accel_scale <= 0:
            raise ValueError(f"accel_scale: must be > 0, got {self.accel_scale}")
        if self.epsilon <= 0:
            raise ValueError(f"epsilon: must be > 0, got {self.epsilon}")
        if self.c_int < 0 or self.robust_gain < 0:
            raise ValueError("c_int, robust_gain: must be >= 0")
        if self.rate is None:
            if self.lam != 0.0:
                raise ValueError("lam: a relative-degree-1 channel has s = e + c int(e); use c_int, not lam")
        elif self.lam <= 0:
            raise ValueError(f"lam: must be > 0 for a relative-degree-2 channel, got {self.lam}")

    @property
    def relative_degree(self) -> int:
        return 1 if self.rate is None else 2

    @property
    def damped(self) -> bool:
        """The channel carries a slosh-damping term ``a chi`` (``damp_signal`` set, ``a != 0``)."""
        return self.damp_signal is not None and self.damp_gain != 0.0
