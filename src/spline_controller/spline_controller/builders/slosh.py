"""Scenario builders for the fuel-slosh controllers (seed Chapter 5).

Rows of :data:`spline_controller.builders.CONTROLLER_BUILDERS`:

- ``slosh_siso_adaptive``: Sec. 5.1 design, one channel ``theta`` (relative degree 2), input ``F_T``;
- ``slosh_gimbal_adaptive``: Sec. 5.2 design, channels ``v_z`` (and ``theta``, optionally ``psi``),
  inputs ``delta, F_T, M`` with weighted minimum-norm allocation;
- ``slosh_siso_seed``: the seed's (5.45)/(5.52)/(5.53) run literally (a demonstration).

and of :data:`spline_controller.builders.PLANT_REFERENCE_BUILDERS`:

- ``slosh_tilt_free``: the gimbal scenarios' v_z manoeuvre made by pitching
  (:class:`~..references_slosh.TiltFreeReference`, ``docs/slosh_control.md`` section 4.8).

The first two build the same :class:`~.controllers.slosh.SlidingSplineController`; they differ
only in their defaults. Both run on any slosh model whose states provide the features they use
(so the single-slosh controllers also run on ``slosh_multimass``, which has unmodelled modes).

Features (controller signals) are named; a name is resolved against the plant's states (from
its description):
a state name; ``psi``/``psi_dot`` -> ``psi_1``/``psi_dot_1`` on the multi-mass model (only the
first mode is "measured"); ``psi_dot = theta_f_dot - theta_dot`` on the SISO model;
``theta_f_dot = theta_dot + psi_dot`` on the body-frame models.

Spline specs are :func:`~.common.build_approximator` specs plus ``inputs: [feature, ...]``::

    {type: spline, inputs: [psi, psi_dot], axes: [{domain: [-0.3, 0.3], n: 4}, {...}],
     theta0: 0.0, gamma: 1.0, lower: -1, upper: 1, sigma: 0.0, nu: 0.0, d0: 0.0, deadzone: smooth}

(validated there; errors name the field). ``nu`` (e-modification) and the dead zone ``d0`` look at
the channel's sliding variable ``s``, also for a ``g_hat`` whose gradient signal is ``s v``: the
controller's bank runs :meth:`~..adaptation.AdaptiveSpline.adapt`'s discrete law
(``docs/slosh_control.md`` section 4.9).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py.description import PlantDescription
from spline_msgs_py.scenario import ScenarioError, check_keys, number, numbers, section

from ..adaptation import AdaptiveBound, AdaptiveSpline
from ..config import BuildContext
from ..controllers.slosh import Feature, SeedSISOController, SlidingChannel, SlidingSplineController
from ..errors import ControllerConfigError
from ..nominal import require
from ..references import SinusoidSum
from ..references_slosh import TiltFreeReference
from .common import build_approximator
from .references import sinusoid_output

__all__ = ["resolve_feature", "build_slosh_spline", "build_sliding_controller", "build_siso_adaptive",
           "build_gimbal_adaptive", "build_seed_siso", "gimbal_null_space_map",
           "build_tilt_free_reference", "reference_v_x_law"]

#: rate feature of each relative-degree-2 output
_RATE = {"theta": "theta_dot", "psi": "psi_dot", "psi_1": "psi_dot_1"}


def resolve_feature(plant: PlantDescription, name: str, field: str) -> Feature:
    """The :class:`Feature` called ``name`` on ``plant`` (``ScenarioError`` naming ``field``)."""
    st = plant.states.names
    if not isinstance(name, str):
        raise ControllerConfigError(field, f"expected a signal name, got {name!r}")
    if name in st:
        return Feature(name, st.index(name))
    if name in ("psi", "psi_dot") and f"{name}_1" in st:
        return Feature(name, st.index(f"{name}_1"))
    if name == "psi_dot" and "theta_f_dot" in st and "theta_dot" in st:
        return Feature(name, st.index("theta_f_dot"), st.index("theta_dot"), -1.0)
    if name == "theta_f_dot" and "theta_dot" in st:
        pd = "psi_dot" if "psi_dot" in st else ("psi_dot_1" if "psi_dot_1" in st else None)
        if pd is not None:
            return Feature(name, st.index("theta_dot"), st.index(pd), 1.0)
    raise ControllerConfigError(field, f"unknown signal {name!r} for this plant (states: {list(st)})")


class _Features:
    """Collects the features a controller uses, by name, without duplicates."""

    def __init__(self, plant: PlantDescription) -> None:
        self.plant = plant
        self.items: list[Feature] = []
        self.index: dict[str, int] = {}

    def get(self, name: str, field: str) -> int:
        if not isinstance(name, str):
            raise ControllerConfigError(field, f"expected a feature name, got {name!r}")
        if name not in self.index:
            self.items.append(resolve_feature(self.plant, name, field))
            self.index[name] = len(self.items) - 1
        return self.index[name]


def build_slosh_spline(spec: Any, field: str, feats: _Features) -> tuple[AdaptiveSpline | float, tuple[int, ...]]:
    """A fixed number or an :class:`AdaptiveSpline` with its feature inputs."""
    if not isinstance(spec, Mapping):
        return build_approximator(spec, field), (0,)  # a fixed number reads no feature
    spec = dict(spec)
    inputs = spec.pop("inputs", None)
    spec.setdefault("type", "spline")
    if spec["type"] == "constant":
        return build_approximator(spec, field), (0,)
    if inputs is None:
        raise ControllerConfigError(f"{field}.inputs", "missing (the features the spline reads)")
    if not isinstance(inputs, list) or not inputs:
        raise ControllerConfigError(f"{field}.inputs", "expected a non-empty list of signal names")
    if "fit" in spec:
        raise ControllerConfigError(f"{field}.fit", "offline fitting is not available for slosh splines")
    idx = tuple(feats.get(n, f"{field}.inputs[{i}]") for i, n in enumerate(inputs))
    approx = build_approximator(spec, field)
    if not isinstance(approx, AdaptiveSpline):
        raise ControllerConfigError(f"{field}.type", "expected a spline or a constant")
    if approx.basis.d != len(idx):
        raise ControllerConfigError(f"{field}.inputs", f"{len(idx)} inputs for a {approx.basis.d}-D basis")
    return approx, idx


def _bound(spec: Any, field: str) -> AdaptiveBound | None:
    if spec is None:
        return None
    check_keys(spec, {"gamma", "epsilon", "sigma", "eta0", "upper"}, field)
    try:
        return AdaptiveBound(
            number(section(spec, "gamma", field), f"{field}.gamma", positive=True),
            number(section(spec, "epsilon", field), f"{field}.epsilon", positive=True),
            sigma=number(spec.get("sigma", 0.0), f"{field}.sigma", nonneg=True),
            eta0=number(spec.get("eta0", 0.0), f"{field}.eta0", nonneg=True),
            upper=number(spec.get("upper", math.inf), f"{field}.upper", positive=True)
            if "upper" in spec else math.inf,
        )
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ControllerConfigError(field, str(exc)) from None


def _v_x_source(plant: PlantDescription, field: str):
    law = plant.get("v_x_law")
    if law is not None:  # prescribed axial velocity v_x(t) = v_x0 + a t of the reduced models
        v0, a = float(law[0]), float(law[1])
        return lambda t, xl: v0 + a * t
    if "v_x" in plant.states.names:
        i = plant.states.index("v_x")
        return lambda t, xl: xl[i]
    raise ControllerConfigError(field, "kinematic: this plant has no axial velocity v_x")


def gimbal_null_space_map(F_L: float, p: float, scale: tuple[float, float, float]) -> np.ndarray:
    """Input map ``u = (delta, F_T, M) = P v`` of the gimbal null-space rule, shape (3, 2).

    ``v = (F_z, M_c)``: the lateral force ``F_T + F_L delta`` [N] and the moment about the vehicle's
    centre of mass ``M + F_L p delta`` [N m]; every slosh model's input matrix satisfies
    ``g_delta = F_L g_FT + F_L p g_M`` exactly, so ``g(x) u = g_FT F_z + g_M M_c`` for every ``u``
    with these two values. Of all such ``u``, ``P v`` minimises
    ``(delta/scale_0)^2 + (F_T/scale_1)^2 + (M/scale_2)^2``:
    ``delta = c_1 F_z + c_2 M_c`` with ``c_1 = (F_L/scale_1^2)/den``, ``c_2 = (F_L p/scale_2^2)/den``,
    ``den = 1/scale_0^2 + F_L^2/scale_1^2 + (F_L p)^2/scale_2^2``; then ``F_T = F_z - F_L delta``,
    ``M = M_c - F_L p delta``.
    """
    sd, sf, sm = (float(v) for v in scale)
    if min(sd, sf, sm) <= 0 or not all(map(math.isfinite, (sd, sf, sm))):
        raise ValueError(f"scale: actuator scales must be finite and > 0, got {scale}")
    den = 1.0 / sd**2 + F_L**2 / sf**2 + (F_L * p) ** 2 / sm**2
    c1 = F_L / sf**2 / den
    c2 = F_L * p / sm**2 / den
    return np.array([[c1, c2], [1.0 - F_L * c1, -F_L * c2], [-F_L * p * c1, 1.0 - F_L * p * c2]])


def _named_input_map(spec: Mapping[str, Any], plant: PlantDescription, nv: int, field: str) -> np.ndarray:
    rule = section(spec, "rule", field)
    names = list(plant.inputs.names)
    if rule == "gimbal_null_space":
        check_keys(spec, {"rule", "actuator_scale"}, field)
        if names != ["delta", "F_T", "M"]:
            raise ControllerConfigError(f"{field}.rule", "gimbal_null_space needs a gimbal plant (inputs delta, F_T, M)")
        why = "gimbal_null_space needs the gimbal plant's F_L and p"
        F_L, p = (float(require(plant, k, f"{field}.rule", why)) for k in ("F_L", "p"))
        if nv != 2:
            raise ControllerConfigError(f"{field}.rule", "gimbal_null_space has two controller inputs (F_z, M_c)")
        scale = numbers(section(spec, "actuator_scale", field), f"{field}.actuator_scale", 3)
        try:
            return gimbal_null_space_map(F_L, p, tuple(scale))
        except (ValueError, ArithmeticError) as exc:  # ArithmeticError: scales too far from 1 to square
            raise ControllerConfigError(f"{field}.actuator_scale", f"out of range ({exc})") from None
    if rule == "siso_jet":
        check_keys(spec, {"rule"}, field)
        if names[-2:] != ["F_T", "M"] or nv != 1:
            raise ControllerConfigError(f"{field}.rule", "siso_jet maps one F_T onto a body-frame plant's (F_T, M)")
        d = float(require(plant, "d", f"{field}.rule", "siso_jet needs the jet's lever arm d"))
        # The SISO model's jet acts d aft of the vehicle CM: on a body-frame model that is F_T at
        # the CM plus M = d F_T (slosh_models.md: SISO(damped) == mimo_full with M = d F_T).
        col = [0.0] * (len(names) - 2) + [1.0, d]
        return np.array(col).reshape(-1, 1)
    raise ControllerConfigError(f"{field}.rule", f"unknown {rule!r} (gimbal_null_space, siso_jet)")


_CHANNEL_KEYS = {"output", "rate", "lam", "c_int", "k", "accel_scale", "kinematic", "robust_gain",
                 "epsilon", "f_hat", "g_hat", "bound", "slosh_damping"}

#: signals a slosh-damping term may read: relative degree 2 in every slosh model (their rates see
#: no input), so s' = ... + a chi' stays input-free
_DAMPABLE = ("psi", "psi_1")


def _slosh_damping(spec: Any, feats: _Features, out_name: str, ref_order: int, field: str) -> dict[str, Any]:
    """``SlidingChannel`` keyword arguments of a channel's ``slosh_damping`` section.

    ``{signal: psi, gain: a, tilt: c_q}`` adds ``a chi`` to the channel's sliding variable,
    ``chi = psi - c_q y_d'`` (``docs/slosh_control.md`` section 4.7)."""
    if spec is None:
        return {}
    if not isinstance(spec, Mapping):
        raise ControllerConfigError(field, "expected a mapping {signal, gain, tilt}")
    check_keys(spec, {"signal", "gain", "tilt"}, field)
    sig = spec.get("signal", "psi")
    if sig not in _DAMPABLE:
        raise ControllerConfigError(f"{field}.signal", f"expected one of {list(_DAMPABLE)} (a relative-degree-2 "
                                    f"slosh angle), got {sig!r}")
    if sig == out_name:
        raise ControllerConfigError(f"{field}.signal", "must differ from the channel's own output")
    tilt = number(spec.get("tilt", 0.0), f"{field}.tilt")
    if tilt != 0.0 and ref_order < 2:
        raise ControllerConfigError("reference.order", f"{field}.tilt needs the reference's 2nd derivative (order: 2)")
    return {
        "damp_signal": feats.get(sig, f"{field}.signal"),
        "damp_rate": feats.get(_RATE[sig], f"{field}.signal"),
        "damp_gain": number(section(spec, "gain", field), f"{field}.gain"),
        "damp_tilt": tilt,
    }


def build_sliding_controller(params: Mapping[str, Any], plant: PlantDescription, ctx: BuildContext, field: str, *,
                             default_inputs: list[str] | None = None) -> SlidingSplineController:
    """:class:`SlidingSplineController` from a scenario's ``controller.params``."""
    check_keys(params, {"channels", "inputs", "input_map", "input_scale", "u_max", "g_floor", "adapt"}, field)
    adapt = params.get("adapt", True)
    if not isinstance(adapt, bool):
        raise ControllerConfigError(f"{field}.adapt", f"expected true or false, got {adapt!r}")
    inputs = params.get("inputs", default_inputs or list(plant.inputs.names))
    if not isinstance(inputs, list) or not inputs or not all(isinstance(n, str) for n in inputs):
        raise ControllerConfigError(f"{field}.inputs", "expected a non-empty list of input names")
    nv = len(inputs)
    if "input_map" in params:
        rows = params["input_map"]
        if isinstance(rows, Mapping):
            input_map = _named_input_map(rows, plant, nv, f"{field}.input_map")
        else:
            if not isinstance(rows, list) or len(rows) != plant.n_inputs:
                raise ControllerConfigError(f"{field}.input_map", f"expected {plant.n_inputs} rows (one per plant input) "
                                    "or a rule {rule: gimbal_null_space | siso_jet, ...}")
            input_map = np.array([numbers(r, f"{field}.input_map[{i}]", nv) for i, r in enumerate(rows)])
    else:
        if inputs != list(plant.inputs.names):
            raise ControllerConfigError(f"{field}.inputs", f"{inputs} are not the plant's inputs "
                                f"{list(plant.inputs.names)}; give input_map")
        input_map = None
    scale = numbers(params.get("input_scale", [1.0] * nv), f"{field}.input_scale", nv)
    u_max_spec = params.get("u_max")
    u_max = None if u_max_spec is None else numbers(u_max_spec, f"{field}.u_max")
    g_floor = number(params.get("g_floor", 0.05), f"{field}.g_floor", positive=True)

    feats = _Features(plant)
    chans_spec = section(params, "channels", field)
    if not isinstance(chans_spec, list) or not chans_spec:
        raise ControllerConfigError(f"{field}.channels", "expected a non-empty list")
    channels, f_hat, f_in, g_hat, g_in, bounds = [], [], [], [], [], []
    kinematic = False
    ref_order = ctx.reference_order
    for ci, cs in enumerate(chans_spec):
        f = f"{field}.channels[{ci}]"
        check_keys(cs, _CHANNEL_KEYS, f)
        out = section(cs, "output", f)
        oi = feats.get(out, f"{f}.output")
        out_state = plant.states.names[feats.items[oi].plus]
        if out_state not in plant.outputs.names:
            raise ControllerConfigError(f"{f}.output", f"{out!r} is not an output of the plant {list(plant.outputs.names)}")
        ref_row = plant.outputs.names.index(out_state)
        rate_name = cs.get("rate", _RATE.get(out, _RATE.get(out_state)))
        rate = None if rate_name is None else feats.get(rate_name, f"{f}.rate")
        rd = 1 if rate is None else 2
        if ref_order < rd:
            raise ControllerConfigError("reference.order", f"channel {out} has relative degree {rd}; the reference gives "
                                f"only {ref_order} derivatives")
        kin = bool(cs.get("kinematic", False))
        kinematic |= kin
        damping = _slosh_damping(cs.get("slosh_damping"), feats, out, ref_order, f"{f}.slosh_damping")
        try:
            channels.append(SlidingChannel(
                name=str(out), output=oi, ref_row=ref_row, rate=rate,
                lam=number(cs.get("lam", 0.0), f"{f}.lam", nonneg=True),
                c_int=number(cs.get("c_int", 0.0), f"{f}.c_int", nonneg=True),
                k=number(section(cs, "k", f), f"{f}.k", positive=True),
                accel_scale=number(cs.get("accel_scale", 1.0), f"{f}.accel_scale", positive=True),
                kinematic=kin,
                robust_gain=number(cs.get("robust_gain", 0.0), f"{f}.robust_gain", nonneg=True),
                epsilon=number(cs.get("epsilon", 0.01), f"{f}.epsilon", positive=True),
                **damping,
            ))
        except ValueError as exc:
            if isinstance(exc, ScenarioError):
                raise
            raise ControllerConfigError(f, str(exc)) from None
        fa, fi = build_slosh_spline(cs.get("f_hat", 0.0), f"{f}.f_hat", feats)
        f_hat.append(fa)
        f_in.append(fi)
        gs = section(cs, "g_hat", f)
        if not isinstance(gs, list) or len(gs) != nv:
            raise ControllerConfigError(f"{f}.g_hat", f"expected a list of {nv} specs (one per input {inputs})")
        row, rin = [], []
        for j, gj in enumerate(gs):
            ga, gi = build_slosh_spline(gj, f"{f}.g_hat[{j}]", feats)
            row.append(ga)
            rin.append(gi)
        g_hat.append(row)
        g_in.append(rin)
        bounds.append(_bound(cs.get("bound"), f"{f}.bound"))
    v_x = _v_x_source(plant, f"{field}.channels") if kinematic else None
    theta_dot = feats.get("theta_dot", f"{field}.channels") if kinematic else None
    try:
        return SlidingSplineController(
            feats.items, channels, f_hat, f_in, g_hat, g_in, bounds=bounds, input_scale=scale,
            input_map=input_map, u_max=u_max, g_floor=g_floor, v_x=v_x, theta_dot=theta_dot, adapt=adapt)
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ControllerConfigError(field, str(exc)) from None


def build_siso_adaptive(params: Mapping[str, Any], plant: PlantDescription, ctx: BuildContext,
                        field: str) -> SlidingSplineController:
    """Sec. 5.1's design: the sliding controller with input ``F_T`` by default."""
    return build_sliding_controller(params, plant, ctx, field, default_inputs=["F_T"])


def build_gimbal_adaptive(params: Mapping[str, Any], plant: PlantDescription, ctx: BuildContext,
                          field: str) -> SlidingSplineController:
    """Sec. 5.2's design: the sliding controller on all the plant's inputs by default."""
    return build_sliding_controller(params, plant, ctx, field)


def build_seed_siso(params: Mapping[str, Any], plant: PlantDescription, ctx: BuildContext,
                    field: str) -> SeedSISOController:
    """:class:`SeedSISOController` (the seed's SISO laws, literally) from ``controller.params``."""
    check_keys(params, {"lam", "kappa", "d_min", "u_max", "inputs", "f2", "f3", "g2", "g3", "adapt"}, field)
    if plant.n_inputs != 1:
        raise ControllerConfigError(field, "slosh_siso_seed drives the single-input SISO model")
    adapt = params.get("adapt", True)
    if not isinstance(adapt, bool):
        raise ControllerConfigError(f"{field}.adapt", f"expected true or false, got {adapt!r}")
    if ctx.reference_order < 4:
        raise ControllerConfigError("reference.order", "the seed's (5.45) needs y_d up to its 4th derivative (order: 4)")
    feats = _Features(plant)
    for n in ("theta", "theta_dot", "theta_f_dot", "psi"):
        feats.get(n, field)
    names = params.get("inputs", ["theta", "theta_dot", "theta_f_dot", "psi"])
    if not isinstance(names, list) or not names:
        raise ControllerConfigError(f"{field}.inputs", "expected a non-empty list of signal names")
    idx = [feats.get(n, f"{field}.inputs[{i}]") for i, n in enumerate(names)]
    if len(feats.items) != 4:
        raise ControllerConfigError(f"{field}.inputs", "the seed's splines read (theta, theta_dot, theta_f_dot, psi) only")
    est = []
    for key in ("f2", "f3", "g2", "g3"):
        spec = params.get(key, 0.0)
        a = build_approximator({k: v for k, v in spec.items() if k != "inputs"} if isinstance(spec, Mapping) else spec,
                               f"{field}.{key}")
        if isinstance(a, AdaptiveSpline) and a.basis.d != len(idx):
            raise ControllerConfigError(f"{field}.{key}", f"a {a.basis.d}-D basis for {len(idx)} inputs")
        est.append(a)
    lam = params.get("lam", 1.0)
    lam_v = numbers(lam, f"{field}.lam")
    try:
        return SeedSISOController(
            feats.items, *est, idx, lam=lam_v[0] if len(lam_v) == 1 else lam_v,
            kappa=number(params.get("kappa", 1.0), f"{field}.kappa", nonneg=True),
            d_min=number(params.get("d_min", 1e-6), f"{field}.d_min", positive=True),
            u_max=number(params.get("u_max", 1000.0), f"{field}.u_max", positive=True), adapt=adapt)
    except ValueError as exc:
        raise ControllerConfigError(field, str(exc)) from None


_TILT_FREE_KEYS = {"type", "order", "outputs"}
_PITCH_KEYS = {"weight", "pitch_from"}


def reference_v_x_law(plant: PlantDescription, field: str) -> tuple[float, float]:
    """``(v_x0, a_x)`` of the axial velocity ``v_x(t) = v_x0 + a_x t`` a reference may assume.

    The reduced models prescribe it (``v_x_law`` of the description); on a full-order model
    (``v_x`` a state) it is the burn's ``a_x = F_L / (m + m_f)`` (the models' constraint
    ``v_x' + theta' v_z = F_L / m_tot``, whose ``theta' v_z`` part is second order) from the
    described initial state's ``v_x``."""
    law = plant.get("v_x_law")
    if law is not None:
        return float(law[0]), float(law[1])
    if "v_x" in plant.states.names:
        why = "the axial acceleration F_L / (m + m_f) of a full-order slosh model"
        F_L, m, m_f = (float(require(plant, k, field, why)) for k in ("F_L", "m", "m_f"))
        return float(plant.x0[plant.states.index("v_x")]), F_L / (m + m_f)
    raise ControllerConfigError(field, "this plant has no axial velocity v_x (no v_x_law, no v_x state)")


def build_tilt_free_reference(spec: Mapping[str, Any], plant: PlantDescription, dt: float,
                              field: str) -> TiltFreeReference:
    """``reference.type: slosh_tilt_free``: v_z's manoeuvre made by pitching (docs/slosh_control.md 4.8).

    ::

        reference:
          type: slosh_tilt_free
          order: 2                                   # theta has relative degree 2: order 1 or 2
          outputs:                                   # one row per plant output, in the plant's order
            - terms: [{amplitude: 0.3, omega: 0.2}]  # v_z_d: one sinusoid (a sinusoids output)
            - pitch: {weight: 1.0, pitch_from: 0.0}  # theta_d: the pitch program theta_d' v_x = w v_z_d'
            - {terms: [], tracked: false}            # psi: any sinusoids output (here: reported only)

    ``weight`` ``w`` in [0, 1] (default 1) is the share of ``v_z_d'`` made by pitching once it
    starts; pitching starts at ``t0``, the first zero of ``cos(omega t + phase)`` at or after
    ``pitch_from`` [s] (default 0). ``v_x(t)`` is :func:`reference_v_x_law`'s. ``dt`` is not used
    (the reference is a function of ``t``). Each row may carry ``tracked`` (default true).
    """
    check_keys(spec, _TILT_FREE_KEYS, field)
    order = int(number(spec.get("order", 2), f"{field}.order", nonneg=True, integer=True))
    if order not in (1, 2):
        raise ControllerConfigError(f"{field}.order", f"must be 1 or 2 (theta_d, theta_d', theta_d''), got {order}")
    names = list(plant.outputs.names)
    try:
        vz_row, th_row = TiltFreeReference.rows_of(names)
    except ValueError as exc:
        raise ControllerConfigError(f"{field}.type", f"slosh_tilt_free needs a plant with v_z and theta outputs: {exc}") from None
    outs = section(spec, "outputs", field)
    if not isinstance(outs, list) or len(outs) != len(names):
        raise ControllerConfigError(f"{field}.outputs", f"expected a list of {len(names)} rows, one per plant output {names}")
    tracked: list[bool] = []
    others: dict[int, SinusoidSum] = {}
    vz_part: SinusoidSum | None = None
    pitch: Mapping[str, Any] = {}
    for i, o in enumerate(outs):
        f = f"{field}.outputs[{i}]"
        if not isinstance(o, Mapping):
            raise ControllerConfigError(f, "expected a mapping")
        if i == th_row:
            check_keys(o, {"pitch", "tracked"}, f)
            flag = o.get("tracked", True)
            if not isinstance(flag, bool):
                raise ControllerConfigError(f"{f}.tracked", f"expected true or false, got {flag!r}")
            pitch = section(o, "pitch", f) or {}
            if not isinstance(pitch, Mapping):
                raise ControllerConfigError(f"{f}.pitch", "expected a mapping {weight, pitch_from}")
            check_keys(pitch, _PITCH_KEYS, f"{f}.pitch")
            tracked.append(flag)
            continue
        part = sinusoid_output(o, order, f, allow_tracked=True)
        tracked.append(part.tracked[0])
        if i == vz_row:
            if len(part.terms) != 1:
                raise ControllerConfigError(f"{f}.terms", f"the v_z manoeuvre is one sinusoid, got {len(part.terms)} terms")
            vz_part = part
        else:
            others[i] = part
    if not any(tracked):
        raise ControllerConfigError(f"{field}.outputs", "every output is marked tracked: false; track at least one")
    assert vz_part is not None
    term = vz_part.terms[0]
    fv = f"{field}.outputs[{vz_row}].terms[0]"
    if term.omega <= 0:
        raise ControllerConfigError(f"{fv}.omega", f"must be > 0 (write a negative frequency as a phase), got {term.omega}")
    fp = f"{field}.outputs[{th_row}].pitch"
    weight = number(pitch.get("weight", 1.0), f"{fp}.weight", nonneg=True)
    if weight > 1.0:
        raise ControllerConfigError(f"{fp}.weight", f"must be in [0, 1], got {weight}")
    pitch_from = number(pitch.get("pitch_from", 0.0), f"{fp}.pitch_from", nonneg=True)
    v_x0, a_x = reference_v_x_law(plant, f"{field}.type")
    if a_x < 0:
        raise ControllerConfigError(f"{field}.type", f"the plant's axial velocity decreases (a_x = {a_x}); "
                                    "slosh_tilt_free needs a_x >= 0")
    try:
        return TiltFreeReference(len(names), vz_row, th_row, amplitude=term.amplitude, omega=term.omega,
                                 phase=term.phase, offset=vz_part.offset, v_x0=v_x0, a_x=a_x, weight=weight,
                                 pitch_from=pitch_from, order=order, others=others, tracked=tracked)
    except ValueError as exc:  # v_x(t0) <= 0: pitching must start later
        raise ControllerConfigError(f"{fp}.pitch_from", str(exc)) from None
