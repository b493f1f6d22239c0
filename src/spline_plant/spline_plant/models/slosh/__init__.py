"""Spacecraft fuel-slosh plants (seed Chapter 3 and Section 5.2).

Modules: :mod:`.params` (physical parameters and slosh modes), :mod:`.siso` (the SISO model of
Sec. 3.1), :mod:`.body` (the body-frame Lagrange-Euler models), :mod:`.factories` (their
registry factories) and :mod:`.seed` (the seed's printed formulas, for comparison only).

Scenario-facing names (``spline_plant.models.make_model(name, **params)``):

=====================  ==========================================  =====================  ====================
name                   seed                                        inputs                 outputs
=====================  ==========================================  =====================  ====================
``slosh_siso``         Sec. 3.1, (3.4)-(3.17)                      ``F_T``                ``theta``
``slosh_mimo_full``    Sec. 3.2, (3.18)-(3.29)                     ``F_T, M``             ``v_z, theta``
``slosh_mimo_reduced`` (3.30)-(3.36), ``v_x(t)`` exogenous         ``F_T, M``             ``v_z, theta``
``slosh_gimbal``       Sec. 5.2, (5.62)-(5.69) (reduced order)     ``delta, F_T, M``      ``v_z, theta, psi``
``slosh_gimbal_full``  Sec. 5.2, (5.54)-(5.60)                     ``delta, F_T, M``      ``v_z, theta, psi``
``slosh_multimass``    Sec. 3.3, (3.42)-(3.47), ``N`` modes        ``delta, F_T, M``      ``v_z, theta, psi_1``
=====================  ==========================================  =====================  ====================

Keyword parameters: any field of :class:`SloshParams` (``m, I, m_f, I_f, b, d, a, F_L, eps``)
plus the model's options (``damped``; ``v_x, v_x0``; ``p``; ``n_modes, modes, m0, h0, I0, order``).
"""
from . import body, factories, params, siso
from .body import DEFAULT_GIMBAL_P, SloshBodyModel, SloshGimbal, SloshMIMOFull, SloshMIMOReduced, SloshMultiMass
from .factories import MODEL_OPTIONS, make_slosh_gimbal, make_slosh_gimbal_full, make_slosh_mimo_full
from .factories import make_slosh_mimo_reduced, make_slosh_multimass, make_slosh_siso
from .params import CYLINDER_XI, MultiMassParams, SloshMode, SloshParams, default_modes, modes_from_dicts
from .siso import SloshSISO, closed_forms

__all__ = [*params.__all__, *siso.__all__, *body.__all__, *factories.__all__]
