"""Aircraft with synthetic-jet actuators (seed Sec. 6.3.1 and Chapter 4).

Modules: :mod:`.linear` (the linearised aircraft of (6.48), optionally behind synthetic jets) and
:mod:`.synthetic_jet` (the jet nonlinearity ``u = f(v, alpha)`` and its inverse).
"""
from . import linear, synthetic_jet
from .linear import AIRCRAFT_A, AIRCRAFT_B, SEED_X0, SEED_XM0, AircraftLinear, AircraftLinearParams, make_aircraft_linear
from .synthetic_jet import SEED_PRINTED_BLEND, JetFlag, NonInvertibleError, SyntheticJet, SyntheticJetParams

__all__ = [*linear.__all__, *synthetic_jet.__all__]
