"""Analysis tools for plants (pure numerics): Lie derivatives, relative degree, zero dynamics.

:mod:`.zero_dynamics` is the generic tool for any control-affine plant; :mod:`.slosh_zero_dynamics`
applies it to the fuel-slosh models and compares with the seed's printed results.
"""
from .slosh_zero_dynamics import siso_zero_dynamics_energy, zero_dynamics_report
from .zero_dynamics import (
    LieCalculator,
    OutputMap,
    ZeroDynamics,
    ZeroDynamicsError,
    ZeroDynamicsResult,
    decoupling_analysis,
    decoupling_matrix,
    invariant_zeros,
    linearize,
    relative_degree,
    resolve_outputs,
)

__all__ = [
    "LieCalculator",
    "OutputMap",
    "ZeroDynamics",
    "ZeroDynamicsError",
    "ZeroDynamicsResult",
    "decoupling_analysis",
    "decoupling_matrix",
    "invariant_zeros",
    "linearize",
    "relative_degree",
    "resolve_outputs",
    "siso_zero_dynamics_energy",
    "zero_dynamics_report",
]
