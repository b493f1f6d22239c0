"""Offline control design: LQR gains, reference models, Lyapunov matrices."""
from __future__ import annotations

from .lqr import (
    LQRDesign,
    are_residual,
    design_lqr,
    lqr_gain,
    lqr_report,
    lyapunov_633,
    lyapunov_lyap_convention,
)

__all__ = [
    "LQRDesign",
    "are_residual",
    "design_lqr",
    "lqr_gain",
    "lqr_report",
    "lyapunov_633",
    "lyapunov_lyap_convention",
]
