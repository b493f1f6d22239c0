"""Known limits of a synthetic jet: drive range and reachable deflection range (actuator data)."""
from __future__ import annotations

import dataclasses
from typing import Any

from spline_msgs_py.validate import finite_fields

from ._util import _clamp

__all__ = ["JetEnvelope"]


@dataclasses.dataclass(frozen=True)
class JetEnvelope:
    """Known limits of one synthetic jet: drive range and reachable deflection range.

    The reachable range is ``[u_min(alpha), u_max(alpha)] = [f(v_min, alpha), f(v_max, alpha)]``
    (absolute deflection [deg]). For the Chapter 4 model ``f`` is affine in ``alpha`` at fixed
    ``v`` ((4.7) with linear ``a``, ``b``), so the envelope is fixed by its values at the two
    characterised angles of attack: four numbers of actuator data (the ends of the two measured
    characteristics). The shape of ``f`` between them is what the controller does not know.

    Parameters
    ----------
    v_min, v_max : float
        Drive range [V^2], ``v_min < v_max``.
    alpha_min, alpha_max : float
        Angle-of-attack range of the characterisation [deg], ``alpha_min < alpha_max``.
    u_min_lo, u_min_hi : float
        ``u_min`` at ``alpha_min`` and at ``alpha_max`` [deg].
    u_max_lo, u_max_hi : float
        ``u_max`` at ``alpha_min`` and at ``alpha_max`` [deg]; ``u_max > u_min`` at both ends.
    """

    v_min: float
    v_max: float
    alpha_min: float
    alpha_max: float
    u_min_lo: float
    u_min_hi: float
    u_max_lo: float
    u_max_hi: float

    def __post_init__(self) -> None:
        finite_fields(self)
        if not self.v_min < self.v_max:
            raise ValueError(f"v_min, v_max: need v_min < v_max, got {self.v_min}, {self.v_max}")
        if not self.alpha_min < self.alpha_max:
            raise ValueError(f"alpha_min, alpha_max: need alpha_min < alpha_max, got {self.alpha_min}, {self.alpha_max}")
        if not (self.u_min_lo < self.u_max_lo and self.u_min_hi < self.u_max_hi):
            raise ValueError("u_min_lo, u_max_lo, u_min_hi, u_max_hi: need u_min < u_max at both ends")

    @classmethod
    def from_jet(cls, jet: Any) -> JetEnvelope:
        """Envelope of a :class:`spline_plant.models.aircraft.synthetic_jet.SyntheticJet` (duck-typed:
        ``v_min``, ``v_max``, ``alpha_l``, ``alpha_h``, ``u_range(alpha)``)."""
        lo_l, hi_l = jet.u_range(jet.alpha_l)
        lo_h, hi_h = jet.u_range(jet.alpha_h)
        return cls(float(jet.v_min), float(jet.v_max), float(jet.alpha_l), float(jet.alpha_h),
                   float(lo_l), float(lo_h), float(hi_l), float(hi_h))

    def clamp_alpha(self, alpha: float) -> float:
        """``alpha`` [deg] clamped to ``[alpha_min, alpha_max]`` (NaN -> ``alpha_min``)."""
        return _clamp(alpha, self.alpha_min, self.alpha_max)

    def u_range(self, alpha: float) -> tuple[float, float]:
        """``(u_min, u_max)`` [deg] at the clamped ``alpha`` (always finite)."""
        a = self.clamp_alpha(alpha)
        w = (a - self.alpha_min) / (self.alpha_max - self.alpha_min)
        return (self.u_min_lo + w * (self.u_min_hi - self.u_min_lo),
                self.u_max_lo + w * (self.u_max_hi - self.u_max_lo))
