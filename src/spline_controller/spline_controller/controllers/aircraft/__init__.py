"""Adaptive inverse compensation of synthetic-jet actuator nonlinearities (Chapter 6).

Modules: :mod:`.envelope` (the jet's known limits, :class:`JetEnvelope`), :mod:`.spline_spec`
(grids, gains and boxes of the approximators, :class:`JetSplineSpec`), :mod:`.compensator`
(one channel's adaptive inverse and its laws, :class:`JetInverseCompensator`),
:mod:`.reference_model` (:func:`zoh_reference_model`) and :mod:`.controller` (the control law,
:class:`AircraftJetController`). The B-spline kernel is :mod:`spline_controller._kernels`.
Metrics and plot signals of a run are not part of this package (the stack's ``aircraft_report``).
"""
from .compensator import HAVE_NUMBA_KERNEL, FreezeMode, JetInverseCompensator
from .compensator import _n_law, _n_law_impl  # noqa: F401  (N_hat kernel: compiled, plain-Python source)
from .controller import (
    DEG_PER_RAD,
    INPUT_NAMES,
    STATE_NAMES,
    AircraftControlParams,
    AircraftJetController,
    Compensation,
)
from .envelope import JetEnvelope
from .reference_model import zoh_reference_model
from .spline_spec import JetSplineSpec

__all__ = [
    "STATE_NAMES",
    "INPUT_NAMES",
    "DEG_PER_RAD",
    "Compensation",
    "FreezeMode",
    "JetEnvelope",
    "JetSplineSpec",
    "JetInverseCompensator",
    "AircraftControlParams",
    "AircraftJetController",
    "zoh_reference_model",
    "HAVE_NUMBA_KERNEL",
]
