"""Adaptive spline controllers for the fuel-slosh spacecraft (seed Chapter 5).

Modules: :mod:`.channels` (configuration: :class:`Feature`, :class:`SlidingChannel`,
``Approx``), :mod:`.sliding` (:class:`SlidingSplineController`, the well-defined design),
:mod:`.seed` (:class:`SeedSISOController`, the seed's SISO laws run literally) and :mod:`.bank`
(:class:`SplineBank`, the approximators' hot path). Derivations and results:
``docs/slosh_control.md``.
"""
from .bank import SplineBank
from .channels import Approx, Feature, SlidingChannel
from .seed import SeedSISOController
from .sliding import SlidingSplineController

__all__ = ["Approx", "Feature", "SlidingChannel", "SlidingSplineController", "SeedSISOController", "SplineBank"]
