"""Offline control design: LQR gains, reference models, Lyapunov matrices."""
from __future__ import annotations

from . import lqr
from .lqr import *  # noqa: F403  (the public names of lqr, listed once in lqr.__all__)

__all__ = list(lqr.__all__)
