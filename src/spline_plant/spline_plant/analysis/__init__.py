"""Analysis tools for plants (pure numerics): zero dynamics, phase portraits, slosh reports."""
from .zero_dynamics import (
    LieCalculator,
    ZeroDynamics,
    ZeroDynamicsError,
    ZeroDynamicsResult,
    decoupling_analysis,
    decoupling_matrix,
    invariant_zeros,
    linearize,
    plot_phase_portrait,
    relative_degree,
    resolve_outputs,
    zero_dynamics_report,
)

__all__ = [
    "LieCalculator",
    "ZeroDynamics",
    "ZeroDynamicsError",
    "ZeroDynamicsResult",
    "decoupling_analysis",
    "decoupling_matrix",
    "invariant_zeros",
    "linearize",
    "plot_phase_portrait",
    "relative_degree",
    "resolve_outputs",
    "zero_dynamics_report",
]
