"""Physical parameters of the spacecraft fuel-slosh models (Chapter 3 and Section 5.2 of the seed).

Units are SI throughout: kg, m, s, N, rad. The defaults are the seed's values (Sec. 5.1 and
5.2.2, taken there from its reference [53]).

Geometry shared by every slosh model (body frame, ``x`` forward along the longitudinal axis,
``z`` transverse; the origin is the centre of the tank = the pendulum pivot):

- the vehicle's centre of mass (no fuel) is ``b`` aft of the pivot, at ``(-b, 0)``;
- the fuel pendulum (mass ``m_f``, length ``a``, own inertia ``I_f``) hangs aft at ``psi = 0``:
  the fuel mass is at ``(-a cos psi, a sin psi)``; ``psi`` is measured from the body axis;
- the main thrust ``F_L`` acts forward along the longitudinal axis through the vehicle's centre of
  mass, so in the accelerating frame it is a uniform "gravity" ``F_L / (m + m_f)`` pulling the
  fuel aft: ``psi = 0`` is the stable pendulum position and ``psi = pi`` the inverted one;
- the transverse jet force ``F_T`` acts at the vehicle's centre of mass in the MIMO models
  (moment ``b F_T`` about the pivot) and ``d`` aft of it in the SISO model (moment ``(b + d) F_T``);
- the gimbaled nozzle (Sec. 5.2) is at ``l = b + p`` aft of the pivot.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from spline_msgs_py.validate import finite_fields

__all__ = [
    "SloshParams",
    "SloshMode",
    "MultiMassParams",
    "CYLINDER_XI",
    "default_modes",
    "modes_from_dicts",
]


def _check_positive(name: str, v: float) -> None:
    if v <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {v!r}")


def _check_nonneg(name: str, v: float) -> None:
    if v < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {v!r}")


@dataclasses.dataclass(frozen=True)
class SloshParams:
    """Single-pendulum spacecraft parameters (seed defaults).

    Parameters
    ----------
    m : float
        Vehicle mass without fuel [kg].
    I : float
        Vehicle moment of inertia without fuel about its centre of mass [kg m^2].
    m_f : float
        Fuel (slosh) mass [kg].
    I_f : float
        Fuel moment of inertia about the fuel mass [kg m^2].
    b : float
        Distance from the pendulum pivot (tank centre) to the vehicle's centre of mass [m].
    d : float
        Distance from the vehicle's centre of mass to the line of action of ``F_T`` in the SISO
        model [m] (unused by the MIMO models, whose ``F_T`` acts at the centre of mass).
    a : float
        Pendulum length [m].
    F_L : float
        Constant longitudinal thrust [N] (the seed's ``F``); 0 is allowed (coasting).
    eps : float
        Slosh damping coefficient of the Rayleigh function ``R = eps psi_dot^2 / 2`` [kg m^2/s].
    """

    m: float = 480.0
    I: float = 400.0  # noqa: E741 (the seed's symbol)
    m_f: float = 50.0
    I_f: float = 10.0
    b: float = 1.5
    d: float = 1.25
    a: float = 0.21
    F_L: float = 2300.0
    eps: float = 3.7

    def __post_init__(self) -> None:
        finite_fields(self)
        for name in ("m", "I", "m_f", "a"):
            _check_positive(name, getattr(self, name))
        for name in ("I_f", "b", "d", "F_L", "eps"):
            _check_nonneg(name, getattr(self, name))

    @property
    def m_total(self) -> float:
        """``m + m_f`` [kg]."""
        return self.m + self.m_f

    @property
    def k(self) -> float:
        """Fuel mass fraction ``k = m_f / (m + m_f)`` of Sec. 3.1 (the seed also calls it ``c``)."""
        return self.m_f / (self.m + self.m_f)

    @property
    def mu(self) -> float:
        """Reduced mass ``k m = m m_f / (m + m_f)`` [kg]."""
        return self.m * self.m_f / (self.m + self.m_f)

    @property
    def a_x(self) -> float:
        """Nominal axial acceleration ``F_L / (m + m_f)`` [m/s^2] (the reduced model's (3.30))."""
        return self.F_L / (self.m + self.m_f)

    def replace(self, **changes: float) -> "SloshParams":
        """Copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class SloshMode:
    """One pendulum slosh mode of the multi-mass model (3.42).

    Parameters
    ----------
    m : float
        Slosh mass ``m_i`` [kg].
    l : float
        Pendulum length ``l_i`` [m].
    I : float
        Inertia of the slosh mass about itself ``I_i`` [kg m^2].
    h : float
        Pivot position ``h_i`` forward of the origin (tank centre) along ``x`` [m]; (3.42) writes
        the transverse velocity of mass ``i`` as ``v_z - h_i theta_dot + ...``.
    eps : float
        Damping ``eps_i`` of ``R = sum eps_i psi_dot_i^2 / 2`` [kg m^2/s].
    """

    m: float
    l: float  # noqa: E741 (the seed's symbol)
    I: float = 0.0  # noqa: E741
    h: float = 0.0
    eps: float = 0.0

    def __post_init__(self) -> None:
        finite_fields(self, prefix="modes.")
        _check_positive("modes.m", self.m)
        _check_positive("modes.l", self.l)
        _check_nonneg("modes.I", self.I)
        _check_nonneg("modes.eps", self.eps)


#: Roots of J_1'(xi) = 0: the antisymmetric sloshing modes of an upright circular cylinder.
CYLINDER_XI: tuple[float, ...] = (
    1.8411837813406593,
    5.3314427735250325,
    8.536316366346286,
    11.706004902592063,
    14.863588633909034,
    18.015527862681804,
)


def default_modes(base: SloshParams, n_modes: int) -> tuple[SloshMode, ...]:
    """Plausible mode parameters for the multi-mass model (the seed gives none).

    Rules (see ``docs/slosh_models.md``):

    - all fuel sloshes (no fixed mass ``m_0``), so ``sum m_i = m_f`` and ``N = 1`` gives back the
      single-pendulum model exactly (``m_1 = m_f``, ``l_1 = a``, ``I_1 = I_f``, ``h_1 = 0``,
      ``eps_1 = eps``);
    - the mass ratios, length ratios and frequency ratios are those of the classical equivalent
      mechanical model of a deep-filled upright cylindrical tank (Abramson, NASA SP-106, 1966;
      Ibrahim, *Liquid Sloshing Dynamics*, 2005, ch. 7): ``m_n / m_1 = xi_1 (xi_1^2 - 1) /
      (xi_n (xi_n^2 - 1))``, ``l_n / l_1 = xi_1 / xi_n``, ``omega_n^2 / omega_1^2 = xi_n / xi_1``;
    - every mode keeps the single pendulum's inertia ratio ``I_i / (m_i l_i^2) = I_f / (m_f a^2)``,
      so the first mode's body-fixed frequency ``omega_1^2 = a_x m_1 l_1 / (I_1 + m_1 l_1^2)``
      equals the single pendulum's, whatever ``N``;
    - every mode keeps the single pendulum's damping ratio ``zeta = eps / (2 J omega)``, with
      ``J = I + m l^2``.

    Parameters
    ----------
    base : SloshParams
        Single-pendulum parameters (``m_f``, ``a``, ``I_f``, ``eps``, ``F_L``, ``m`` are used).
    n_modes : int
        Number of modes, ``1 <= n_modes <= len(CYLINDER_XI)``.
    """
    if isinstance(n_modes, bool) or not isinstance(n_modes, int) or not 1 <= n_modes <= len(CYLINDER_XI):
        raise ValueError(f"n_modes: must be an integer in [1, {len(CYLINDER_XI)}], got {n_modes!r}")
    xi = CYLINDER_XI[:n_modes]
    w = [1.0 / (x * (x * x - 1.0)) for x in xi]
    wsum = sum(w)
    rho = base.I_f / (base.m_f * base.a**2)
    j1 = base.I_f + base.m_f * base.a**2
    # single-pendulum damping ratio at the body-fixed frequency sqrt(a_x m_f a / J1); when F_L = 0
    # there is no restoring field and eps is scaled with J only.
    modes = []
    for x, wi in zip(xi, w):
        mi = base.m_f * wi / wsum
        li = base.a * xi[0] / x
        Ii = rho * mi * li * li
        ji = Ii + mi * li * li
        # omega_i / omega_1 = sqrt(xi_i / xi_1); eps_i = 2 zeta J_i omega_i = eps (J_i / J_1) (omega_i / omega_1)
        epsi = base.eps * (ji / j1) * math.sqrt(x / xi[0])
        modes.append(SloshMode(m=mi, l=li, I=Ii, h=0.0, eps=epsi))
    return tuple(modes)


@dataclasses.dataclass(frozen=True)
class MultiMassParams:
    """Parameters of the multi-mass model (3.42)-(3.47) beyond :class:`SloshParams`.

    Parameters
    ----------
    modes : tuple of SloshMode
        The ``N`` pendulum modes.
    m0 : float
        Fixed (non-sloshing) fuel mass ``m_0`` [kg].
    h0 : float
        Its position ``h_0`` aft of the origin [m] ((3.42): velocity ``v_z + h_0 theta_dot``).
    I0 : float
        Its moment of inertia ``I_0`` [kg m^2].
    """

    modes: tuple[SloshMode, ...]
    m0: float = 0.0
    h0: float = 0.0
    I0: float = 0.0

    def __post_init__(self) -> None:
        modes = tuple(self.modes)
        if not modes or not all(isinstance(md, SloshMode) for md in modes):
            raise ValueError(f"modes: need at least one SloshMode, got {self.modes!r}")
        object.__setattr__(self, "modes", modes)
        finite_fields(self, ("m0", "h0", "I0"))
        _check_nonneg("m0", self.m0)
        _check_nonneg("I0", self.I0)

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    @property
    def m_fuel(self) -> float:
        """``m_f = m_0 + sum m_i`` [kg] (the reading under which (3.44)-(3.45) follow from (3.42))."""
        return self.m0 + sum(md.m for md in self.modes)

    def mb_bar(self, base: SloshParams) -> float:
        """``m_bar b_bar = m b + m_0 h_0 - sum m_i h_i`` [kg m] (the seed prints ``m b - sum m_i l_i``)."""
        return base.m * base.b + self.m0 * self.h0 - sum(md.m * md.h for md in self.modes)

    def I_bar(self, base: SloshParams) -> float:
        """``I_bar = I + I_0 + m b^2 + m_0 h_0^2 + sum m_i h_i^2`` [kg m^2] (as printed)."""
        return (base.I + self.I0 + base.m * base.b**2 + self.m0 * self.h0**2
                + sum(md.m * md.h**2 for md in self.modes))


def modes_from_dicts(items: Sequence[dict[str, float]]) -> tuple[SloshMode, ...]:
    """Build modes from YAML-style dicts ``{m, l, I, h, eps}`` (``ValueError`` on bad keys)."""
    out = []
    for i, it in enumerate(items):
        if not isinstance(it, dict):
            raise ValueError(f"modes[{i}]: expected a mapping, got {it!r}")
        unknown = set(it) - {"m", "l", "I", "h", "eps"}
        if unknown:
            raise ValueError(f"modes[{i}]: unknown keys {sorted(unknown)}")
        out.append(SloshMode(**it))
    return tuple(out)
