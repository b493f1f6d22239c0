"""A compiled (numba) closed loop for the scalar scenarios, equal to :func:`.closed_loop.simulate`.

:func:`fast_path` looks at the objects a scenario builds (``scn.build_plant()``,
``scn.build_controller()``, ``scn.build_reference()``) and, when it recognises their structure,
returns a function that runs the whole loop in one compiled kernel and returns the same
:class:`~.closed_loop.SimResult` as the generic engine. Anything else gives ``None`` and the
generic (pure Python / numpy) engine runs, which stays the reference.

Recognised structure
--------------------
- plant: :class:`spline_plant.models.scalar.ScalarAffinePlant` (exactly that class: the model
  ``scalar_affine``), RK4 with ``substeps`` steps per period and zero-order hold, no measurement
  noise and no input disturbance in the scenario's ``plant`` section;
- controller: :class:`spline_controller.controllers.ScalarTrackingController` with ``f_hat`` and
  ``g_hat`` each a constant or a 1-D :class:`~spline_controller.adaptation.AdaptiveSpline`
  (any order ``k``; the box projection; the gradient law, and sigma-modification when the
  installed :class:`AdaptiveSpline` applies it through ``adapt``); callables (``type: cosine``),
  e-modification (``nu > 0``), a dead zone (``d0 > 0``), a frozen gain (``gamma = 0`` set live),
  a non-uniform ``gamma`` with leakage, or tensor bases are not recognised;
- reference: any reference, one output, ``order >= 1``. The generic engine evaluates the
  reference on the whole sample grid before its loop (``evaluate_reference``); this path uses
  the very same array, so the reference is identical by construction.

The kernel repeats the generic engine's arithmetic operation for operation: the plant's RK4 step
(:meth:`ScalarAffinePlant.step`), the control law and the controller's finiteness checks
(:meth:`ControllerBase.update`: a non-finite state or reference holds the last command, a
non-finite command is replaced by the last one, both counted), the B-spline values
(:func:`spline_controller._kernels.locate_py`, the closed-form cubic, otherwise
:func:`~spline_controller._kernels.cox_de_boor_py`, compiled from the same source), the explicit
Euler step of the law with projection, and, with leakage, the lazy scale factor of
:class:`AdaptiveSpline`. ``math.cos``/``math.sin`` of an infinite argument raise in Python; the
kernel stops there and raises the same ``ValueError``.

After a run the controller object is left as the generic engine leaves it (estimates, counters,
last command and logged values), so ``controller.diagnostics()`` and ``controller.parameters()``
give the same answers.

Compiled once per machine: the kernel is cached on disk (``numba.njit(cache=True)``, in
``__pycache__`` next to this file), so a new process loads it instead of compiling it.
``SPLINE_STACK_NO_NUMBA=1`` (the switch of :mod:`spline_controller._kernels`), or numba not
installed, makes :func:`fast_path` return None: the generic engine runs.
"""
from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from spline_controller._kernels import cox_de_boor_py, locate_py

__all__ = ["fast_path", "numba_enabled", "FastRun"]

# kinds of an estimate
_CONST, _SPLINE = 0, 1
# how an adaptive spline's estimate is stored and stepped (as AdaptiveSpline does)
_PLAIN = 0   # theta itself (no leakage): the gradient law
_LEAKY = 1   # theta = anchor + scale * w (sigma > 0), stepped by the gradient law (no decay)
_SIGMA = 2   # theta = anchor + scale * w, sigma-modification: scale *= 1 - dt gamma sigma each step

# status codes of the kernel
_OK, _DOMAIN = 0, 1


def _numba_importable() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - optional dependency
        return False
    return True


def numba_enabled() -> bool:
    """numba is importable and ``SPLINE_STACK_NO_NUMBA`` is not set."""
    return not os.environ.get("SPLINE_STACK_NO_NUMBA") and _numba_importable()


# -- the kernel (plain Python source; compiled on first use) -----------------------------------
# The kernel's functions call each other by these module names. Until _kernel() runs they are the
# plain functions (so the source also runs, slowly, as Python); _kernel() rebinds every name to
# its compiled twin before compiling the loop. The plain sources stay under *_py names.
_locate, _cox_de_boor = locate_py, cox_de_boor_py

def _rhs(fa, fw, g0, g1, x, u):  # pragma: no cover - compiled
    """``f(x) + g(x) u`` of the scalar plant; nan and a flag if a trig argument is infinite
    (where ``math.cos`` / ``math.sin`` raise)."""
    a = fw * x
    if math.isinf(a) or math.isinf(x):
        return math.nan, True
    if g1 == 0.0:  # g0 + 0 * sin(x) == g0 for every finite x (and nan x gives nan either way)
        return fa * math.cos(a) + g0 * u, False
    return fa * math.cos(a) + (g0 + g1 * math.sin(x)) * u, False


def _plant_step(fa, fw, g0, g1, xs, us, h, substeps):  # pragma: no cover - compiled
    """:meth:`ScalarAffinePlant.step` (same operations, same order); (x, domain error)."""
    for _ in range(substeps):
        k1, bad = _rhs(fa, fw, g0, g1, xs, us)
        if bad:
            return xs, True
        x2 = xs + 0.5 * h * k1
        k2, bad = _rhs(fa, fw, g0, g1, x2, us)
        if bad:
            return xs, True
        x3 = xs + 0.5 * h * k2
        k3, bad = _rhs(fa, fw, g0, g1, x3, us)
        if bad:
            return xs, True
        x4 = xs + h * k3
        k4, bad = _rhs(fa, fw, g0, g1, x4, us)
        if bad:
            return xs, True
        xs = xs + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return xs, False


def _regressor(x, a, scale, n, k, vals, tmp):  # pragma: no cover - compiled
    """:meth:`UniformBSplineBasis.sparse` (``nu = 0``): the first index; values into ``vals``."""
    j, u = _locate(x, a, scale, n)
    if k == 4:  # bspline._cubic_local
        v = 1.0 - u
        u2 = u * u
        u3 = u2 * u
        vals[0] = v * v * v / 6.0
        vals[1] = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0
        vals[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0
        vals[3] = u3 / 6.0
    else:
        _cox_de_boor(u, k, 0, vals, tmp)
    return j


def _value(mode, start, k, vals, w, anchor, sc):  # pragma: no cover - compiled
    """``theta^T phi`` as :meth:`AdaptiveSpline.__call__` forms it."""
    if mode == _PLAIN:
        acc = 0.0
        for r in range(k):
            acc += w[start + r] * vals[r]
        return acc
    da = 0.0
    dw = 0.0
    for r in range(k):
        da += anchor[start + r] * vals[r]
        dw += w[start + r] * vals[r]
    return da + sc[0] * dw


def _step(mode, start, k, vals, gain, w, anchor, gam, g0, lo, hi, bounded, sc):  # pragma: no cover - compiled
    """:meth:`AdaptiveSpline._step`: ``theta[idx] += gain Gamma phi``, projected on the box."""
    if mode == _PLAIN:
        for r in range(k):
            i = start + r
            wi = w[i] + gain * gam[i] * vals[r]
            w[i] = lo[i] if wi < lo[i] else (hi[i] if wi > hi[i] else wi)
        return
    s = sc[0]
    for r in range(k):
        i = start + r
        delta = (gain * g0) * vals[r] if g0 != 0.0 else gain * gam[i] * vals[r]
        if bounded:
            th = anchor[i] + s * w[i] + delta
            th = max(th, lo[i])  # np.maximum then np.minimum, as the numpy path
            th = min(th, hi[i])
            w[i] = (th - anchor[i]) / s
        else:
            w[i] += delta / s


def _adapt(mode, start, k, vals, dt, signal, w, anchor, gam, g0, lo, hi, bounded, decay, sc):  # pragma: no cover
    """One update of the law (``adapt_gradient`` / ``adapt_sigma``)."""
    if mode == _SIGMA:
        sc[0] *= decay
        if sc[0] < 1e-150:
            for i in range(w.shape[0]):
                w[i] *= sc[0]
            sc[0] = 1.0
    _step(mode, start, k, vals, dt * signal, w, anchor, gam, g0, lo, hi, bounded, sc)


def _peak(mode, w, anchor, sc, acc):  # pragma: no cover - compiled
    """``max(acc, max_j |theta_j|)``."""
    for i in range(w.shape[0]):
        th = w[i] if mode == _PLAIN else anchor[i] + sc[0] * w[i]
        a = abs(th)
        if a > acc or a != a:
            acc = a
    return acc


def _loop(x0, yd, yd_dot, rfin, dt, h, substeps, fa, fw, g0, g1, lam, adapt, track,
          f_kind, f_const, f_a, f_scale, f_n, f_k, f_mode, f_g0, f_bounded, f_decay,
          f_w, f_anchor, f_gam, f_lo, f_hi, f_sc,
          g_kind, g_const, g_a, g_scale, g_n, g_k, g_mode, g_g0, g_bounded, g_decay,
          g_w, g_anchor, g_gam, g_lo, g_hi, g_sc,
          X, U, FH, GH, TH, state):  # pragma: no cover - compiled
    """The closed loop of :func:`.closed_loop.simulate` for the scalar tracking controller.

    ``state`` (in/out): ``[u_last, f_last, g_last, rejected, nonfinite]``. Returns
    ``(status, samples done)``.
    """
    n = X.shape[0]
    f_vals = np.zeros(max(f_k, 1))
    f_tmp = np.zeros(max(f_k, 1))
    g_vals = np.zeros(max(g_k, 1))
    g_tmp = np.zeros(max(g_k, 1))
    u_last = state[0]
    f_last = state[1]
    g_last = state[2]
    rejected = 0
    nonfinite = 0
    xs = x0
    for k in range(n):
        if track:
            acc = 0.0
            if f_kind == _SPLINE:
                acc = _peak(f_mode, f_w, f_anchor, f_sc, acc)
            if g_kind == _SPLINE:
                acc = _peak(g_mode, g_w, g_anchor, g_sc, acc)
            TH[k] = acc
        if not (math.isfinite(xs) and rfin[k]):
            rejected += 1
            u = u_last
        else:
            e = xs - yd[k]
            f_start = 0
            g_start = 0
            if f_kind == _SPLINE:
                f_start = _regressor(xs, f_a, f_scale, f_n, f_k, f_vals, f_tmp)
                fh = _value(f_mode, f_start, f_k, f_vals, f_w, f_anchor, f_sc)
            else:
                fh = f_const
            if g_kind == _SPLINE:
                g_start = _regressor(xs, g_a, g_scale, g_n, g_k, g_vals, g_tmp)
                gh = _value(g_mode, g_start, g_k, g_vals, g_w, g_anchor, g_sc)
            else:
                gh = g_const
            u = (-lam * e - fh + yd_dot[k]) / gh
            if adapt:
                if f_kind == _SPLINE:
                    _adapt(f_mode, f_start, f_k, f_vals, dt, e, f_w, f_anchor, f_gam, f_g0, f_lo, f_hi,
                           f_bounded, f_decay, f_sc)
                if g_kind == _SPLINE:
                    _adapt(g_mode, g_start, g_k, g_vals, dt, e * u, g_w, g_anchor, g_gam, g_g0, g_lo, g_hi,
                           g_bounded, g_decay, g_sc)
            f_last = fh
            g_last = gh
            if not math.isfinite(u):
                nonfinite += 1
                u = u_last
            else:
                u_last = u
        X[k] = xs
        U[k] = u
        FH[k] = f_last
        GH[k] = g_last
        if k == n - 1:
            break
        xs, bad = _plant_step(fa, fw, g0, g1, xs, u, h, substeps)
        if bad:
            _store(state, u_last, f_last, g_last, rejected, nonfinite)
            return _DOMAIN, k + 1
    _store(state, u_last, f_last, g_last, rejected, nonfinite)
    return _OK, n


def _store(state, u_last, f_last, g_last, rejected, nonfinite):  # pragma: no cover - compiled
    state[0] = u_last
    state[1] = f_last
    state[2] = g_last
    state[3] = rejected
    state[4] = nonfinite


_COMPILED: dict[str, Any] = {}


def _kernel() -> Callable[..., tuple[int, int]]:
    """The compiled loop (compiled, or loaded from numba's cache, on the first call)."""
    fn = _COMPILED.get("loop")
    if fn is None:
        try:
            import numba
        except ImportError as exc:  # fast_path answers None without numba: reaching here is a bug
            raise RuntimeError("the compiled loop needs numba") from exc

        jit = numba.njit(cache=True, nogil=True)
        g = globals()
        # the B-spline helpers compiled from the same source as the pure-Python engine's
        g["_locate"] = jit(locate_py)
        g["_cox_de_boor"] = jit(cox_de_boor_py)
        for name in ("_rhs", "_plant_step", "_regressor", "_value", "_step", "_adapt", "_peak", "_store"):
            g[name] = jit(g[name + "_py"])
        fn = _COMPILED["loop"] = jit(_loop_py)
    return fn


# the plain sources, kept when _kernel() binds the compiled twins to the names above
_rhs_py, _plant_step_py, _regressor_py, _value_py = _rhs, _plant_step, _regressor, _value
_step_py, _adapt_py, _peak_py, _store_py, _loop_py = _step, _adapt, _peak, _store, _loop


# -- recognising a scenario --------------------------------------------------------------------
@dataclasses.dataclass
class _Estimate:
    """One estimate of the scalar law as kernel arguments."""

    approx: Any  # the AdaptiveSpline, or None for a constant
    kind: int
    const: float = 0.0
    a: float = 0.0
    scale: float = 1.0
    n: int = 1
    k: int = 0
    mode: int = _PLAIN
    g0: float = 0.0
    bounded: bool = False
    decay: float = 1.0
    w: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    anchor: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    gam: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    lo: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    hi: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    sc: np.ndarray = dataclasses.field(default_factory=lambda: np.ones(1))

    def args(self) -> tuple:
        return (self.kind, self.const, self.a, self.scale, self.n, self.k, self.mode, self.g0, self.bounded,
                self.decay, self.w, self.anchor, self.gam, self.lo, self.hi, self.sc)

    def theta(self) -> np.ndarray:
        return self.w.copy() if self.mode == _PLAIN else self.anchor + self.sc[0] * self.w


def _estimate(approx: Any, adapt: bool, dt: float) -> _Estimate | None:
    """The kernel form of ``f_hat`` / ``g_hat``; None if it is not a recognised form."""
    from spline_controller.adaptation import AdaptiveSpline

    if isinstance(approx, bool):
        return None
    if isinstance(approx, (int, float, np.integer, np.floating)):
        return _Estimate(None, _CONST, const=float(approx))
    if type(approx) is not AdaptiveSpline or approx.basis.d != 1:
        return None
    # the laws the kernel repeats: gradient, sigma-modification; not e-modification, dead zone
    if getattr(approx, "nu", 0.0) != 0.0 or getattr(approx, "d0", 0.0) != 0.0:
        return None
    if getattr(approx, "_frozen", False):
        return None
    b = approx.basis.bases[0]
    sigma = float(approx.sigma)
    est = _Estimate(approx, _SPLINE, a=float(b.a), scale=float(b.scale), n=int(b.n), k=int(b.k),
                    gam=np.array(approx.gamma, dtype=float), lo=np.array(approx.lower, dtype=float),
                    hi=np.array(approx.upper, dtype=float), anchor=np.array(approx.anchor, dtype=float))
    theta = np.array(approx.theta, dtype=float)
    if sigma == 0.0:
        est.mode = _PLAIN
        est.w = theta
        return est
    # leaky representation w = theta - anchor, scale 1 (AdaptiveSpline.reset)
    uniform = bool(np.all(est.gam == est.gam[0]))
    est.g0 = float(est.gam[0]) if uniform else 0.0
    est.bounded = bool(np.any(np.isfinite(est.lo)) or np.any(np.isfinite(est.hi)))
    est.w = theta - est.anchor
    if not adapt:
        est.mode = _LEAKY
        return est
    if callable(getattr(approx, "adapt", None)):
        # the controller calls adapt(), which applies sigma-modification
        if not uniform:
            return None  # AdaptiveSpline's dense fallback: not repeated here
        decay = 1.0 - dt * est.g0 * sigma
        if decay <= 0.0:
            return None  # the generic engine raises its error
        est.mode, est.decay = _SIGMA, decay
    else:
        est.mode = _LEAKY  # a controller that calls adapt_gradient: sigma only changes the storage
    return est


@dataclasses.dataclass
class FastRun:
    """A recognised scenario, ready to run: ``run()`` (or calling it) gives the
    :class:`~.closed_loop.SimResult` of :func:`.closed_loop.simulate`."""

    plant: Any
    controller: Any
    reference: Any
    duration: float
    dt: float
    substeps: int
    x0: np.ndarray
    est_f: _Estimate
    est_g: _Estimate

    def __call__(self, progress: Callable[[int, int], None] | None = None, *,
                 track_parameters: bool | None = None) -> Any:
        return self.run(progress, track_parameters=track_parameters)

    def run(self, progress: Callable[[int, int], None] | None = None, *,
            track_parameters: bool | None = None) -> Any:
        """The run; ``progress(n, n)`` is called at the end. ``track_parameters`` as in
        :func:`.closed_loop.simulate` (None: its default), the estimate's peak per sample and
        its final value in the result, for an adaptive controller."""
        from spline_controller.protocols import evaluate_reference
        from spline_plant.engine import sample_times

        from .closed_loop import SimResult

        plant, ctl = self.plant, self.controller
        t_grid = sample_times(self.duration, self.dt)
        n = len(t_grid)
        x = _check_x0(self.x0)
        ctl.reset()  # as simulate(): counters and estimates back to their start
        est_f, est_g = self.est_f, self.est_g
        for est in (est_f, est_g):
            if est.kind == _SPLINE:  # the kernel starts from the reset estimate, scale 1
                theta = np.array(est.approx.theta, dtype=float)
                est.w = theta.copy() if est.mode == _PLAIN else theta - est.anchor
                est.sc = np.ones(1)
        R = evaluate_reference(self.reference, t_grid)
        yd = np.ascontiguousarray(R[:, 0, 0])
        yd_dot = np.ascontiguousarray(R[:, 0, 1])
        rfin = np.all(np.isfinite(R.reshape(n, -1)), axis=1)
        params = getattr(ctl, "parameters", None)
        if track_parameters is None:
            track_parameters = _tracks_by_default()
        track = (bool(track_parameters) and params is not None and params() is not None
                 and _has_field(SimResult, "theta_max_abs"))
        X = np.empty(n)
        U = np.empty(n)
        FH = np.empty(n)
        GH = np.empty(n)
        TH = np.empty(n if track else 1)
        safe = np.asarray(ctl.safe_command, dtype=float).reshape(-1)
        state = np.array([float(safe[0]), float(getattr(ctl, "_last_f", 0.0)), float(getattr(ctl, "_last_g", 1.0)),
                          0.0, 0.0])
        p = plant.params
        status, done = _kernel()(
            float(x[0]), yd, yd_dot, rfin, float(self.dt), self.dt / self.substeps, int(self.substeps),
            float(p.f_amp), float(p.f_freq), float(p.g0), float(p.g1), float(ctl.lam), bool(ctl.adapt), track,
            *est_f.args(), *est_g.args(), X, U, FH, GH, TH, state)
        # leave the controller as the generic engine leaves it
        ctl.counters["updates"] += done
        ctl.counters["rejected_inputs"] += int(state[3])
        ctl.counters["nonfinite_commands"] += int(state[4])
        ctl._u = np.array([state[0]])
        ctl._last_f, ctl._last_g = float(state[1]), float(state[2])
        for est in (est_f, est_g):
            if est.kind == _SPLINE and ctl.adapt:
                est.approx.theta = est.theta()
        if status == _DOMAIN:
            raise ValueError("math domain error")
        if progress is not None:
            progress(n, n)
        Xc = X.reshape(n, 1)
        Y = Xc.copy()
        YD = R[:, :, 0].copy()
        kw: dict[str, Any] = {}
        if track:
            kw["theta_max_abs"] = TH
            kw["theta_final"] = np.asarray(params(), dtype=float)
        return SimResult(
            t=t_grid, x=Xc, u=U.reshape(n, 1), y=Y, yd=YD, e=Y - YD,
            states=plant.states, inputs=plant.inputs, outputs=plant.outputs,
            extras={"f_hat": FH, "g_hat": GH}, **kw)


def _check_x0(x0: Any) -> np.ndarray:
    a = np.asarray(x0, dtype=float)
    if a.shape != (1,):
        raise ValueError(f"x0: expected shape (1,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"x0: not finite: {a}")
    return a


def _tracks_by_default() -> bool:
    """Whether :func:`.closed_loop.simulate` tracks the estimates when not told."""
    import inspect

    from .closed_loop import simulate

    p = inspect.signature(simulate).parameters.get("track_parameters")
    return True if p is None else bool(p.default)


def _has_field(cls: type, name: str) -> bool:
    return any(f.name == name for f in dataclasses.fields(cls))


def _perturbed(scn: Any) -> bool:
    """The scenario's plant section has measurement noise or an input disturbance."""
    cfg = getattr(scn, "plant", None)
    return cfg is not None and (getattr(cfg, "noise", None) is not None
                                or getattr(cfg, "disturbance", None) is not None)


def fast_path(scn: Any, *, plant: Any = None, controller: Any = None, reference: Any = None,
              use_numba: bool | None = None) -> FastRun | None:
    """The compiled run of ``scn`` if its structure is recognised (module docstring), else None.

    ``plant``, ``controller``, ``reference``: the objects built from ``scn`` (``scn.build_*()``),
    when the caller has already built them; the missing ones are built here. The returned
    :class:`FastRun` reads its parameters from them and updates ``controller`` as the generic
    engine does. ``use_numba=False`` (or ``SPLINE_STACK_NO_NUMBA=1``, or numba missing): None.
    """
    if not (numba_enabled() if use_numba is None else use_numba and _numba_importable()):
        return None
    if getattr(scn, "kind", "closed_loop") != "closed_loop" or _perturbed(scn):
        return None
    from spline_controller.controllers import ScalarTrackingController
    from spline_plant.models.scalar import ScalarAffinePlant

    plant = scn.build_plant() if plant is None else plant
    if type(plant) is not ScalarAffinePlant:
        return None
    controller = scn.build_controller() if controller is None else controller
    if type(controller) is not ScalarTrackingController or controller.n_inputs != 1:
        return None
    reference = scn.build_reference() if reference is None else reference
    if getattr(reference, "n_outputs", None) != 1 or getattr(reference, "order", 0) < 1:
        return None
    dt, substeps = float(scn.dt), int(scn.substeps)
    if not (math.isfinite(dt) and dt > 0) or substeps < 1:
        return None
    est_f = _estimate(controller.f_hat, controller.adapt, dt)
    est_g = _estimate(controller.g_hat, controller.adapt, dt)
    if est_f is None or est_g is None:
        return None
    if est_f.approx is not None and est_f.approx is est_g.approx:
        return None  # one object for both estimates: not the structure the kernel keeps
    return FastRun(plant, controller, reference, float(scn.duration), dt, substeps,
                   np.asarray(scn.x0(plant), dtype=float), est_f, est_g)
