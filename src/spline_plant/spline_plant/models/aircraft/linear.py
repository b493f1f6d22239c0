"""Linearised commercial-transport aircraft of Sec 6.3.1, (6.48), optionally with synthetic jets.

``xdot = A x + B u`` with the states ``x = (alpha, q, beta, p, r)`` (angle of attack, pitch rate,
side-slip, roll rate, yaw rate) and the inputs ``u = (delta_e, delta_a, delta_r)`` (elevator,
aileron, rudder). ``A`` and ``B`` are the seed's printed matrices (:data:`AIRCRAFT_A`,
:data:`AIRCRAFT_B`).

Units (the seed gives none; this is our reading, see ``docs/aircraft.md``)
-------------------------------------------------------------------------
- States are perturbations about a trim: ``alpha, beta`` [rad], ``q, p, r`` [rad/s] (Fig 6.7
  plots alpha in rad). ``alpha_state_unit="deg"`` relabels the angles [deg] and rates [deg/s]
  (``A`` is unit-homogeneous, so only the meaning of ``B`` changes); it is the literal reading of
  the seed's ``x0 = [5, ...]``.
- Outputs: the five states themselves (``y = x``, same names and units): the design of
  Sec 6.3.2 makes the whole state follow the reference model's, ``x -> x_m``.
- Inputs ``delta_e, delta_a, delta_r`` [deg]: inferred from ``B``, whose entries are ~1/57.3 of
  typical per-radian control derivatives (``M_delta_e = -0.0161`` vs about ``-0.92`` per rad),
  and consistent with the synthetic jet's deflection range ``u in [0, 25]``.

Angle of attack seen by the jets
--------------------------------
The nonlinearity takes the **absolute** angle of attack in degrees::

    alpha_deg(x) = alpha_trim_deg + s * x[0],   s = 180/pi ("rad") or 1 ("deg")

and clamps it to ``[3, 24]`` deg (see :mod:`spline_plant.models.aircraft.synthetic_jet`). Default
``alpha_trim_deg = 5``: we read the seed's ``x0 = [5, 0.01, 0.01, 0.01, 0.001]`` as "alpha = 5 deg
absolute, the other entries perturbations in rad, rad/s", and its ``x_m0 = [4, ...]`` likewise
(alpha = 4 deg). :meth:`AircraftLinear.seed_initial_states` converts both to this plant's state
convention; :meth:`AircraftLinear.default_x0` is the converted ``x0`` (``alpha`` perturbation 0 for
the default trim).

Synthetic jets
--------------
With ``jet_channels`` (indices or names of inputs, e.g. ``(0,)`` for the elevator as in Sec 6.3,
or all three as in Fig 6.2) the plant input on those channels is the jet drive ``v`` [V^2]
(named ``v_delta_e`` etc.) and the applied deflection is ``u_i = f(v_i, alpha_deg(x))``. The plant
is then not control-affine in ``v``: :meth:`AircraftLinear.f` and :meth:`AircraftLinear.g` keep
describing the **linear part** (``A x`` and ``B``, the map from the effective deflection ``u``),
and :meth:`AircraftLinear.rhs` is overridden so that
``rhs(t, x, v) == f(t, x) + g(t, x) @ effective_input(x, v)``. ``control_affine`` is ``False``
for such a plant (the generic check ``rhs == f + g @ u`` applies only when it is ``True``).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spline_msgs_py.validate import finite_fields

from ...engine import ControlAffinePlant, Signals
from .synthetic_jet import SyntheticJet, SyntheticJetParams

FloatArray = NDArray[np.float64]

__all__ = [
    "AIRCRAFT_A",
    "AIRCRAFT_B",
    "SEED_X0",
    "SEED_XM0",
    "AircraftLinearParams",
    "AircraftLinear",
    "make_aircraft_linear",
]


def _frozen(a: ArrayLike) -> FloatArray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


#: State matrix of (6.48), Sec 6.3.1 (as printed), shape (5, 5) [1/s].
AIRCRAFT_A: FloatArray = _frozen([
    [-0.5656, 0.9730, 0.0, 0.0, 0.0],
    [-0.8985, -0.4755, 0.0, 0.0, 0.0],
    [0.0, 0.0, -0.1178, 0.0501, -0.9881],
    [0.0, 0.0, -1.4828, -1.0674, 0.6121],
    [0.0, 0.0, 0.5364, -0.0644, -0.3057],
])

#: Input matrix of (6.48), Sec 6.3.1 (as printed), shape (5, 3).
AIRCRAFT_B: FloatArray = _frozen([
    [-0.0009, 0.0, 0.0],
    [-0.0161, 0.0, 0.0],
    [0.0, 0.0, 0.0007],
    [0.0, 0.0136, 0.0063],
    [0.0, 0.0003, -0.0079],
])

#: The seed's initial states as printed in Sec 6.3.3 (alpha entry: absolute deg, our reading).
SEED_X0: tuple[float, ...] = (5.0, 0.01, 0.01, 0.01, 0.001)
#: The seed's reference-model initial states as printed in Sec 6.3.3.
SEED_XM0: tuple[float, ...] = (4.0, 0.06, 0.05, 0.08, 0.009)

_STATE_NAMES = ("alpha", "q", "beta", "p", "r")
_INPUT_NAMES = ("delta_e", "delta_a", "delta_r")


@dataclasses.dataclass(frozen=True)
class AircraftLinearParams:
    """Configuration of :class:`AircraftLinear`.

    Parameters
    ----------
    jet_channels : sequence of int or str
        Input channels implemented by synthetic jets (indices 0..2 or names ``delta_e``,
        ``delta_a``, ``delta_r``); stored as a sorted tuple of indices. Empty: pure linear model.
    alpha_trim_deg : float
        Absolute angle of attack [deg] at ``x[0] = 0`` (default 5, see module notes).
    alpha_state_unit : {"rad", "deg"}
        Unit of the angle states (and ``deg/s`` or ``rad/s`` for the rates).
    jet : SyntheticJetParams or mapping
        Coefficients of the nonlinearity (shared by every jet channel, (4.6)); a mapping is
        passed to :class:`SyntheticJetParams`.
    jet_u_trim : float
        Absolute jet deflection [deg] that corresponds to the linear model's ``u_i = 0`` (the
        trim): a jet channel applies ``u_i = f(v_i, alpha_deg) - jet_u_trim``. Default 0 (the
        jet's absolute deflection is the model input). Added for the Ch 6 controller
        (``docs/aircraft_control.md``): with 0, ``u_i = 0`` is unreachable for ``alpha > 3`` deg.
    """

    jet_channels: tuple[int, ...] = ()
    alpha_trim_deg: float = 5.0
    alpha_state_unit: Literal["rad", "deg"] = "rad"
    jet: SyntheticJetParams = dataclasses.field(default_factory=SyntheticJetParams)
    jet_u_trim: float = 0.0

    def __post_init__(self) -> None:
        chans = self.jet_channels
        if isinstance(chans, (str, int)):
            chans = (chans,)
        idx: list[int] = []
        for c in chans:
            if isinstance(c, str):
                if c not in _INPUT_NAMES:
                    raise ValueError(f"jet_channels: unknown input {c!r}; have {_INPUT_NAMES}")
                idx.append(_INPUT_NAMES.index(c))
            elif isinstance(c, (int, np.integer)) and not isinstance(c, bool) and 0 <= int(c) < 3:
                idx.append(int(c))
            else:
                raise ValueError(f"jet_channels: {c!r} is not an input index 0..2 or name")
        if len(set(idx)) != len(idx):
            raise ValueError(f"jet_channels: duplicates in {self.jet_channels!r}")
        object.__setattr__(self, "jet_channels", tuple(sorted(idx)))
        finite_fields(self, ("alpha_trim_deg", "jet_u_trim"))
        if self.alpha_state_unit not in ("rad", "deg"):
            raise ValueError(f"alpha_state_unit: must be 'rad' or 'deg', got {self.alpha_state_unit!r}")
        if isinstance(self.jet, Mapping):
            object.__setattr__(self, "jet", SyntheticJetParams(**dict(self.jet)))
        elif not isinstance(self.jet, SyntheticJetParams):
            raise ValueError(f"jet: must be SyntheticJetParams or a mapping, got {type(self.jet).__name__}")


class AircraftLinear(ControlAffinePlant):
    """(6.48) ``xdot = A x + B u`` with optional synthetic-jet channels ``u_i = f(v_i, alpha_deg)``.

    Parameters
    ----------
    params : AircraftLinearParams, optional
        Configuration (pure linear model by default).

    Attributes
    ----------
    A : ndarray, shape (5, 5)
    B : ndarray, shape (5, 3)
    jet : SyntheticJet or None
        The nonlinearity, present when ``jet_channels`` is non-empty.
    control_affine : bool
        ``True`` without jets (then ``rhs = f + g @ u``); ``False`` with jets.
    """

    name = "aircraft_linear"

    def __init__(self, params: AircraftLinearParams | None = None) -> None:
        self.params = p = params or AircraftLinearParams()
        self.A = AIRCRAFT_A
        self.B = AIRCRAFT_B
        self.jet_channels = p.jet_channels
        self.jet = SyntheticJet(p.jet) if p.jet_channels else None
        self.control_affine = not p.jet_channels
        self._scale = 180.0 / math.pi if p.alpha_state_unit == "rad" else 1.0
        ang, rate = ("rad", "rad/s") if p.alpha_state_unit == "rad" else ("deg", "deg/s")
        self.states = Signals(_STATE_NAMES, (ang, rate, ang, rate, rate))
        names = tuple(f"v_{n}" if i in p.jet_channels else n for i, n in enumerate(_INPUT_NAMES))
        units = tuple("V^2" if i in p.jet_channels else "deg" for i in range(3))
        self.inputs = Signals(names, units)
        self.outputs = Signals(_STATE_NAMES, (ang, rate, ang, rate, rate))
        self._At = np.ascontiguousarray(self.A.T)
        self._Bt = np.ascontiguousarray(self.B.T)

    # ---------------------------------------------------------------- angle of attack
    def alpha_deg(self, x: ArrayLike) -> float:
        """Absolute angle of attack [deg] fed to the nonlinearity (not clamped here)."""
        return self.params.alpha_trim_deg + self._scale * float(np.asarray(x, dtype=float)[0])

    def seed_initial_states(self) -> tuple[FloatArray, FloatArray]:
        """The seed's ``x0`` and ``x_m0`` (Sec 6.3.3) in this plant's state convention.

        The alpha entries (5 and 4) are read as absolute angles of attack in degrees:
        ``x[0] = (alpha_abs_deg - alpha_trim_deg) / s``; the others are kept as printed.
        """
        out = []
        for vec in (SEED_X0, SEED_XM0):
            x = np.array(vec, dtype=float)
            x[0] = (vec[0] - self.params.alpha_trim_deg) / self._scale
            out.append(x)
        return out[0], out[1]

    def default_x0(self) -> FloatArray:
        """The seed's ``x0`` under the reading of :meth:`seed_initial_states`."""
        return self.seed_initial_states()[0]

    # ---------------------------------------------------------------- dynamics
    def effective_input(self, x: FloatArray, v: FloatArray) -> FloatArray:
        """Deflections ``u`` [deg] applied to the airframe for plant input ``v``, shape (3,).

        Jet channels map through ``f(v_i, alpha_deg(x)) - jet_u_trim`` (clamped, never NaN); the
        other channels pass through unchanged.
        """
        u = np.array(v, dtype=float)
        if self.jet is not None:
            al = self.params.alpha_trim_deg + self._scale * float(x[0])
            fs = self.jet.f_scalar
            ut = self.params.jet_u_trim
            for i in self.jet_channels:
                u[i] = fs(float(u[i]), al) - ut
        return u

    def f(self, t: float, x: FloatArray) -> FloatArray:
        """Linear drift ``A x``, shape (5,)."""
        return self.A @ np.asarray(x, dtype=float)

    def g(self, t: float, x: FloatArray) -> FloatArray:
        """``B``, shape (5, 3): the map from the *effective* deflection ``u`` (see class notes)."""
        return np.array(self.B)

    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        """``A x + B @ effective_input(x, u)``, shape (5,) (``A x + B u`` without jets)."""
        if self.jet is not None:
            u = self.effective_input(x, u)
        return x @ self._At + u @ self._Bt

    def output(self, x: FloatArray) -> FloatArray:
        """``y = x``: the five states, the signals the Ch 6 design tracks (``x -> x_m``), shape (5,)."""
        return np.array(x, dtype=float)


def make_aircraft_linear(**params: Any) -> AircraftLinear:
    """Factory for the model registry: keyword parameters of :class:`AircraftLinearParams`."""
    if "jet_channels" in params and isinstance(params["jet_channels"], Sequence) and not isinstance(
        params["jet_channels"], str
    ):
        params["jet_channels"] = tuple(params["jet_channels"])
    return AircraftLinear(AircraftLinearParams(**params))

