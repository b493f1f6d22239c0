"""``spline-stack figures``: every seed figure the project reproduces, by number, with an HTML index.

:data:`REGISTRY` lists every figure of the seed (the dissertation) by number: its caption (from
the seed's text), the scenario(s) or model it is drawn from, what is plotted (signal names) and
the metrics shown next to it, or why it is not reproduced. Where the seed's printed numbers or
statements differ from what the project derives, the figure carries the short :class:`Note`
recorded in ``docs/`` (the doc and a phrase of it are part of the note, so a test can check the
doc still says so).

:func:`make_figures` runs each scenario a selection of figures needs once (in-process,
:func:`spline_stack.simulate.run_scenario` and :func:`~spline_stack.simulate.scenario_metrics`,
plus the controller's report block such as ``aircraft``), in parallel over ``jobs`` processes;
then draws the figures (:mod:`spline_stack.figure_plots`, also in parallel) into
``DIR/fig_<chapter>_<n>.png`` and writes ``DIR/index.html`` (static, relative image paths, no
external resources) and ``DIR/figures.json`` (the registry with the metrics of every run).
"""
from __future__ import annotations

import dataclasses
import html
import json
import math
import os
import re
import tempfile
import time
import traceback
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

__all__ = ["Note", "SeedFigure", "REGISTRY", "Run", "figure_by_name", "select", "make_figures",
           "render_index", "format_metric"]

NAME_RE = re.compile(r"^fig_(\d+)_(\d+)$")
MODEL_PREFIX = "model:"  #: run key of a model figure: ``model:basis``, ``model:jet``, ``model:slosh_siso``


@dataclasses.dataclass(frozen=True)
class Note:
    """A difference from the seed (or a caveat) recorded in ``doc``; ``phrase`` is a literal part
    of that doc which states it."""

    text: str
    doc: str
    phrase: str


@dataclasses.dataclass(frozen=True)
class SeedFigure:
    """One figure of the seed.

    Attributes
    ----------
    number : str
        ``"6.9"``; :attr:`name` is ``fig_6_9``.
    caption : str
        The seed's caption (as printed, LaTeX kept).
    draw : str
        Key of :data:`spline_stack.figure_plots.DRAWERS`; ``""`` if the figure is not reproduced.
    scenarios : tuple of str
        Scenarios the figure is drawn from (each run once per invocation, shared by figures).
    model : str
        For figures of a model rather than a run: the zero-dynamics model or ``jet``/``basis``.
    plotted : str
        What is drawn (signals and layout).
    signals : tuple of str
        Signal names the drawer reads (outputs, states or inputs by name; empty: all).
    labels : tuple of str
        Legend labels per scenario (overlays).
    t_max : float or None
        Draw only ``t <= t_max`` [s].
    metrics : tuple of str
        Keys of the run's metrics to show (``block.key`` for a report block such as ``aircraft``).
    reason : str
        Why the figure is not reproduced (required when ``draw`` is empty).
    notes : tuple of Note
    """

    number: str
    caption: str
    draw: str = ""
    scenarios: tuple[str, ...] = ()
    model: str = ""
    plotted: str = ""
    signals: tuple[str, ...] = ()
    labels: tuple[str, ...] = ()
    t_max: float | None = None
    metrics: tuple[str, ...] = ()
    reason: str = ""
    notes: tuple[Note, ...] = ()

    @property
    def name(self) -> str:
        return "fig_" + self.number.replace(".", "_")

    @property
    def reproduced(self) -> bool:
        return bool(self.draw)

    @property
    def png(self) -> str:
        return f"{self.name}.png"

    @property
    def sources(self) -> tuple[str, ...]:
        """Run keys: the scenarios, or the model for model figures."""
        return self.scenarios if self.scenarios else ((MODEL_PREFIX + self.model,) if self.model else ())


_TRACK = ("rms_e", "rms_e_settled", "max_abs_e_settled", "max_abs_u")
_AIR = ("aircraft.rms_state_error", "aircraft.rms_state_error_settled", "aircraft.max_state_error_settled",
        "aircraft.rms_state_error_per_state_settled", "rms_e_settled")
_ZD = ("analysis.eta", "analysis.jacobian", "analysis.eigenvalues", "analysis.verdict")
_NOT_DRAWN = "a drawing (sketch or block diagram), not a computed result"

_N_SLOSH_DAMPING = Note(
    "The seed's pitch equations miss the fuel's damping torque -eps psi_dot; the models include it.",
    "docs/slosh_models.md", "Pitch equation misses")
_N_SEED_LAWS = Note(
    "The seed's own SISO laws (5.45)-(5.53), run literally (slosh_siso_seed_sin, second axes), do worse "
    "than their frozen twin; the plotted design is the project's sliding controller with projection.",
    "docs/slosh_control.md", "its adaptation makes")
_N_GIMBAL = Note(
    "The gimbal input matrix of (5.104) is singular (g_delta = F_L g_FT + F_L p g_M): only v_z and theta "
    "are tracked, psi is reported, and (delta, F_T, M) are allocated in the null space.",
    "docs/slosh_models.md", "Gimbal input matrix is singular")
_N_RHO = Note(
    "rho = 0.001 instead of the printed 0.00017 (the printed boundary layer chatters at 1 kHz); Gamma and "
    "rho are read for e in degrees.", "docs/aircraft_control.md", "chattering at 1 kHz")
_N_X0 = Note(
    "The seed's x0 = [5, ...] is read in degrees (alpha = 5 deg is the trim), so x0 - x_m0 starts at "
    "alpha - alpha_m = 1 deg.", "docs/aircraft_control.md", "is in degrees")

#: Every figure of the seed, in order. Captions are the seed's (its typos kept).
REGISTRY: tuple[SeedFigure, ...] = (
    SeedFigure("1.1", "Closed-loop system output tracking performance for the control law (1.2) applied to "
               "the system equation in (1.1) with no function approximator $\\hat{f}(x) = 0$.",
               draw="tracking", scenarios=("intro_no_approx",), signals=("y",),
               plotted="y_d = pi cos 0.2t (solid) and y (dashed); e = y - y_d below", metrics=_TRACK),
    SeedFigure("1.2", "Output tracking performance for (1.2) applied to (1.1) with function approximation "
               "$\\hat{f}(x) = 0.7 \\cos x$, the solid line is the desired reference trajectory $y_d(t)$ and "
               "the dashed line is the system output response $y(t)$. The tracking error is plotted on the "
               "bottom part of the figure.",
               draw="tracking", scenarios=("intro_prior_approx",), signals=("y",),
               plotted="y_d (solid) and y (dashed) with f_hat = 0.7 cos x; e = y - y_d below", metrics=_TRACK),
    SeedFigure("2.1", "Cubic B-spline basis elements for (2.2).",
               draw="cardinal_basis", model="basis",
               plotted="g_4(x - j), j = -3..4, from the closed form (2.2) (solid) and the project's "
                       "UniformBSplineBasis on [0, 5], n = 5, k = 4 (dotted, on top); their sum",
               metrics=("max_abs_difference", "partition_of_unity_error"),
               notes=(Note("The printed partition of unity (sum over j = 0..n of g_k(x - j) = 1 on (0, 1)) is "
                           "false as written: the sum over j = 1-k..n-1 is 1 on [0, n] (dashed line).",
                           "docs/adaptive_laws.md", "Seed erratum"),)),
    SeedFigure("2.2", "The solid line in the top plot shows the desired function $f(x) = \\cos 2x$ and the dashed "
               "line is the spline function approximator $\\hat{f}(x, \\theta)$. The basis functions "
               "ϕ_1, \\dots, ϕ_8 are plotted on the bottom part of the figure.",
               draw="fit", scenarios=("spline_fit_cos2x",),
               plotted="f = cos 2x (solid), least-squares spline (dashed), interpolation (2.6) (dotted); "
                       "phi_1..phi_8 below",
               metrics=("n_coefficients", "max_abs_error_interpolation", "rms_error_interpolation",
                        "max_abs_error_lstsq", "rms_error_lstsq")),
    SeedFigure("2.3", "Multivariate cubic B-spline basis elements.",
               reason="an illustration of a tensor-product basis element; no result to compare "
                      "(the 2-D bases are tested in tests/test_bspline.py)"),
    SeedFigure("2.4", "The solid line in the top plot shows the desired output $y_d(t) = \\cos t$ and the dashed "
               "line is the actual output response $y(t)$ with the spline function approximator "
               "$\\hat{f}(x; \\theta)$. The tracking error $e(t)$ is plotted on the bottom part of the figure.",
               draw="tracking", scenarios=("intro_spline_fixed", "intro_spline_adaptive", "adaptive_fg"),
               signals=("y",),
               plotted="y_d (solid) and y (dashed), e below: the fixed spline of Sec 2.1 on Sec 1.1's example "
                       "(the text), the same spline adapted online, and adaptive_fg with the caption's y_d = cos t",
               metrics=_TRACK,
               notes=(Note("The caption's y_d = cos t is not the reference of the text's example (Sec 1.1: "
                           "y_d = pi cos 0.2t); adaptive_fg uses the caption's.", "docs/results.md",
                           "Fig 2.4's caption"),)),
    SeedFigure("2.5", "Basic model reference direct adaptive feedback control.", reason=_NOT_DRAWN),
    SeedFigure("2.6", "Indirect adaptive control system.", reason=_NOT_DRAWN),
    SeedFigure("2.7", "Basic adaptive state feedback inverse compensation control scheme.", reason=_NOT_DRAWN),
    SeedFigure("3.1", "Spacecraft with fuel slosh dynamics [9].", reason=_NOT_DRAWN),
    SeedFigure("3.2", "(no caption in the seed text)",
               reason="neither the figure nor its caption is in the seed text"),
    SeedFigure("3.3", "(no caption in the seed text)",
               reason="neither the figure nor its caption is in the seed text"),
    SeedFigure("3.4", "Phase portrait $x_3 - x_4$ for the zero dynamics.",
               draw="phase_portrait", model="slosh_siso",
               plotted="zero dynamics of the SISO model (y = theta) in the (psi, theta_f_dot) plane: "
                       "streamlines and RK4 orbits (spline-stack zero-dynamics slosh_siso)",
               metrics=_ZD,
               notes=(Note("The centre is right (eigenvalues +-1.965586 j), but the seed's 'nonminimum phase' is "
                           "a misnomer: the zero dynamics are Lyapunov stable, i.e. weakly minimum phase.",
                           "docs/slosh_models.md", "is a misnomer"),)),
    SeedFigure("3.5", "Spacecraft with fuel slosh dynamics [51].", reason=_NOT_DRAWN),
    SeedFigure("3.6", "Phase portrait $x_6 - x_5$ for the zero dynamics system (3.37)-(3.39).",
               draw="phase_portrait", model="slosh_mimo_full",
               plotted="zero dynamics of the full MIMO model (y = v_z, theta) in the (psi, psi_dot) plane "
                       "(spline-stack zero-dynamics slosh_mimo_full)",
               metrics=_ZD,
               notes=(Note("The seed prints J_z with a saddle (-0.76741, 0.76499, 0); the model's own equations "
                           "give a stable focus -0.151577 +- 1.926244 j and the cyclic v_x: locally minimum "
                           "phase. The printed numbers are reproduced neither by the model nor by the seed's "
                           "cofactors.", "docs/slosh_models.md", "reproduced neither by the model"),)),
    SeedFigure("3.7", "A multi-slosh mode pendulum model for a spacecraft with a gimbaled thruster with "
               "multiple inputs. [52].", reason=_NOT_DRAWN),
    SeedFigure("4.1", "Physical structure of a synthetic jet actuator.", reason=_NOT_DRAWN),
    SeedFigure("4.2", "Clean airfoil around an aircraft wing.", reason=_NOT_DRAWN),
    SeedFigure("4.3", "Pressure bubble disturbing surface and airfoil around an aircraft wing.", reason=_NOT_DRAWN),
    SeedFigure("4.4", "Separation of airflow resulting in stall.", reason=_NOT_DRAWN),
    SeedFigure("4.5", "Reattached airflow with synthetic jets at the leading edge.", reason=_NOT_DRAWN),
    SeedFigure("4.6", "Nonlinear profile $f(v, \\alpha)$ for varying α and v .",
               draw="jet_profile", model="jet",
               plotted="f(v, alpha) = a(alpha) f_l(v) + b(alpha) f_h(v) over v in [v_min, v_max] for "
                       "alpha = 3, 8, 13, 18, 24 deg (spline_plant SyntheticJet, exact blend)",
               metrics=("v_min", "v_max", "u_range_alpha_3", "u_range_alpha_24"),
               notes=(Note("The printed blend slope 0.0479 is a slip for 1/21 = 0.047619 (from (4.8)); the "
                           "exact value is drawn.", "docs/aircraft.md", "0.0479 is a slip"),)),
    SeedFigure("5.1", "Tracking error $y(t) - y_d(t)$ for $y_d(t) = \\frac{2\\pi}{180} \\sin t$: SISO spacecraft "
               "model with fuel slosh.",
               draw="error", scenarios=("slosh_siso_sin", "slosh_siso_seed_sin"), signals=("theta",),
               plotted="theta - theta_d: the project's adaptive sliding design (top) and the seed's laws run "
                       "literally (bottom)", metrics=_TRACK, notes=(_N_SEED_LAWS, _N_SLOSH_DAMPING)),
    SeedFigure("5.2", "Tracking error $y(t) - y_d(t)$ for $y_d(t) = \\frac{2\\pi}{180} \\sin t + "
               "\\frac{4\\pi}{180} \\cos t$: SISO spacecraft model with fuel slosh.",
               draw="error", scenarios=("slosh_siso_sincos",), signals=("theta",),
               plotted="theta - theta_d", metrics=_TRACK,
               notes=(Note("The seed's text says this case 'is shown in Figure 5.1'; it is Figure 5.2.",
                           "docs/figures.md", "is shown in Figure 5.1"),)),
    SeedFigure("5.3", "Input $u(t)$ for the tracking error $y(t) - y_d(t)$ shown in Figure 5.2.",
               draw="inputs", scenarios=("slosh_siso_sincos",), signals=("F_T",),
               plotted="the command F_T [N]", metrics=("max_abs_u", "rms_e_settled")),
    SeedFigure("5.4", "Output response for $y(t) = \\theta(t)$ and $y_d(t) = \\frac{2\\pi}{180} \\sin t$: SISO "
               "spacecraft model with fuel slosh.",
               draw="tracking", scenarios=("slosh_siso_sin",), signals=("theta",),
               plotted="theta_d (solid) and theta (dashed); e below", metrics=_TRACK),
    SeedFigure("5.5", "Slosh angle response $\\psi(t)$, for $y_d(t) = \\frac{2\\pi}{180} \\sin t$: SISO spacecraft "
               "model with fuel slosh.",
               draw="states", scenarios=("slosh_siso_sin",), signals=("psi",),
               plotted="the slosh angle psi [rad]", metrics=("max_abs_x",)),
    SeedFigure("5.6", "Modified MIMO Spacecraft with fuel slosh dynamics [53].", reason=_NOT_DRAWN),
    SeedFigure("5.7", "Tracking error $y(t) - y_d(t)$ for the reduced order MIMO spacecraft model with fuel slosh.",
               draw="error", scenarios=("slosh_gimbal_track",), signals=("v_z", "theta"),
               plotted="v_z - v_z_d and theta - theta_d (psi is not tracked)", metrics=_TRACK,
               notes=(_N_GIMBAL,)),
    SeedFigure("5.8", "Slosh Angle ψ Time Response.",
               draw="states", scenarios=("slosh_gimbal_track",), signals=("psi",),
               plotted="the slosh angle psi [rad]", metrics=("max_abs_x",), notes=(_N_GIMBAL,)),
    SeedFigure("5.9", "Attitude Angle θ : Output Time Response.",
               draw="tracking", scenarios=("slosh_gimbal_track",), signals=("theta",),
               plotted="theta_d = 0 (solid) and theta (dashed); e below", metrics=_TRACK),
    SeedFigure("5.10", "Transverse Velocity v_z : Output Time Response.",
               draw="tracking", scenarios=("slosh_gimbal_track",), signals=("v_z",),
               plotted="v_z_d = 0.3 sin 0.2t (solid) and v_z (dashed); e below", metrics=_TRACK),
    SeedFigure("5.11", "Transverse Control Force F_T , Pitching Moment M , and Gimbal Deflection Angle δ .",
               draw="inputs", scenarios=("slosh_gimbal_track",), signals=("F_T", "M", "delta"),
               plotted="F_T [N], M [N m] and delta [rad] after the null-space allocation",
               metrics=("max_abs_u",), notes=(_N_GIMBAL,)),
    SeedFigure("6.1", "(no caption in the seed text; the text: 'Such a control system is that shown in "
               "Figure 6.1')", reason="a block diagram of the adaptive inverse compensation scheme, "
               "not a computed result; its caption is missing from the seed text"),
    SeedFigure("6.2", "System state tracking errors with input nonlinearities.",
               draw="state_errors", scenarios=("aircraft_nl_all_uncomp", "aircraft_nl_all_comp"),
               signals=("alpha", "q", "beta", "p", "r"),
               plotted="x - x_m of the five states: all three inputs through jets, uncompensated (top, the "
                       "seed's case) and with one adaptive inverse per channel (bottom)",
               metrics=_AIR, notes=(_N_X0,)),
    SeedFigure("6.3", "System state tracking errors without input nonlinearities.",
               draw="state_errors", scenarios=("aircraft_nominal",), signals=("alpha", "q", "beta", "p", "r"),
               plotted="x - x_m of the five states, linear actuators", metrics=_AIR, notes=(_N_X0,)),
    SeedFigure("6.4", "System state tracking errors with partial input nonlinearities.",
               draw="state_errors", scenarios=("aircraft_nl_one_uncomp",), signals=("alpha", "q", "beta", "p", "r"),
               plotted="x - x_m of the five states, elevator through a jet driven with v = u_d", metrics=_AIR),
    SeedFigure("6.5", "System state tracking errors with partial input nonlinearities and adaptive compensation.",
               draw="state_errors", scenarios=("aircraft_nl_one_comp",), signals=("alpha", "q", "beta", "p", "r"),
               plotted="x - x_m of the five states, elevator jet with the adaptive spline inverse and v_eta",
               metrics=_AIR, notes=(_N_RHO,)),
    SeedFigure("6.6", "Control signal $u(t)$.",
               draw="controls", scenarios=("aircraft_nl_one_comp",),
               plotted="per channel: the deflection applied (solid) and u_d (dashed) [deg]; the command "
                       "(jet drive v [V^2] on the elevator)",
               metrics=("max_abs_u", "aircraft.saturated_fraction_delta_e"), notes=(_N_RHO,)),
    SeedFigure("6.7", "System output (solid) and reference signal (dotted): angle of attack (rad).",
               draw="model_tracking", scenarios=("aircraft_nl_one_comp",), signals=("alpha",),
               plotted="alpha (solid) and the reference model's alpha_m (dotted) [rad]",
               metrics=_AIR[:3]),
    SeedFigure("6.8", "Tracking error during the first 8 s (the dashed lines indicate the required error bound).",
               draw="model_error", scenarios=("aircraft_nl_one_comp",), signals=("alpha",), t_max=8.0,
               plotted="alpha - alpha_m over 0-8 s",
               metrics=_AIR[:3],
               notes=(Note("The seed does not give the value of the 'required error bound'; no bound is drawn.",
                           "docs/figures.md", "required error bound"),)),
    SeedFigure("6.9", "System output with robustifying signal (solid), without (dotted): angle of attack (rad).",
               draw="overlay", scenarios=("aircraft_nl_one_comp", "aircraft_nl_one_comp_no_veta"),
               signals=("alpha",), labels=("with v_eta", "without v_eta"),
               plotted="alpha with the robustifying term v_eta (solid) and without it (dotted) on one axes, "
                       "the reference model alpha_m in grey",
               metrics=_AIR[:3],
               notes=(Note("v_eta cuts the settled state error about 5x.", "docs/aircraft_control.md",
                           "cuts the settled error 5x"), _N_RHO)),
    SeedFigure("6.10", "System response of regulation: $r(t) = 0$.",
               draw="states", scenarios=("aircraft_regulation",), signals=("alpha", "q", "beta", "p", "r"),
               plotted="the five states with r = 0, elevator jet with adaptive compensation",
               metrics=_AIR + ("max_abs_x",),
               notes=(Note("Regulation keeps a small steady state error (about 0.0008).",
                           "docs/aircraft_control.md", "Regulation keeps a small steady error"),)),
)


def figure_by_name(name: str) -> SeedFigure:
    """The registry entry ``fig_<chapter>_<n>`` (``ValueError`` naming it if unknown)."""
    for fig in REGISTRY:
        if fig.name == name:
            return fig
    raise ValueError(f"--only: unknown figure {name!r} (known: {', '.join(f.name for f in REGISTRY)})")


def select(only: Iterable[str] | None) -> tuple[SeedFigure, ...]:
    """The whole registry, or the named figures in registry order."""
    if only is None:
        return REGISTRY
    names = [n.strip() for n in only if n.strip()]
    if not names:
        raise ValueError("--only: no figure names given")
    wanted = {figure_by_name(n).name for n in names}
    return tuple(f for f in REGISTRY if f.name in wanted)


# -- runs --------------------------------------------------------------------------------------
@dataclasses.dataclass
class Run:
    """What one scenario (or model) run hands to the drawers: the closed-loop result, its
    metrics, and arrays for fit and model figures."""

    key: str
    kind: str  # "closed_loop", "fit", "zero_dynamics", "model"
    metrics: dict[str, Any]
    result: Any = None
    arrays: dict[str, Any] = dataclasses.field(default_factory=dict)
    seconds: float = 0.0

    def build_plant(self) -> Any:
        from .scenario import load_scenario  # noqa: PLC0415

        return load_scenario(self.key).build_plant()


def _model_run(key: str) -> Run:
    import numpy as np  # noqa: PLC0415

    if key == "basis":
        from spline_controller.bspline import UniformBSplineBasis  # noqa: PLC0415

        from .figure_plots import g4  # noqa: PLC0415

        n, k = 5, 4
        x = np.linspace(0.0, float(n), 1001)
        j = np.arange(1 - k, n)
        closed = np.column_stack([g4(x - jj) for jj in j])
        basis = UniformBSplineBasis(0.0, float(n), n, k).design_matrix(x)
        basis = np.asarray(basis.toarray() if hasattr(basis, "toarray") else basis, dtype=float)
        metrics = {"n_basis": int(len(j)), "max_abs_difference": float(np.max(np.abs(closed - basis))),
                   "partition_of_unity_error": float(np.max(np.abs(closed.sum(axis=1) - 1.0)))}
        return Run(MODEL_PREFIX + key, "model", metrics, arrays={"x": x, "j": j, "closed_form": closed, "basis": basis})
    if key == "jet":
        from spline_plant.models.aircraft import SyntheticJet  # noqa: PLC0415

        jet = SyntheticJet()
        v = np.linspace(jet.v_min, jet.v_max, 400)
        alpha = np.array([3.0, 8.0, 13.0, 18.0, 24.0])
        f = np.column_stack([np.asarray(jet.f(v, a), dtype=float) for a in alpha])
        metrics = {"v_min": float(jet.v_min), "v_max": float(jet.v_max),
                   "u_range_alpha_3": [float(f[0, 0]), float(f[-1, 0])],
                   "u_range_alpha_24": [float(f[0, -1]), float(f[-1, -1])]}
        return Run(MODEL_PREFIX + key, "model", metrics, arrays={"v": v, "alpha": alpha, "f": f})
    from spline_plant.analysis import zero_dynamics_report  # noqa: PLC0415

    rep = zero_dynamics_report(key)
    return Run(MODEL_PREFIX + key, "zero_dynamics", json.loads(json.dumps(rep, default=str)))


def run_source(key: str) -> Run:
    """Run one scenario (or compute one model figure's data); picklable for a process pool."""
    t0 = time.perf_counter()
    from .scenario import load_scenario  # noqa: PLC0415

    if key.startswith(MODEL_PREFIX):
        run = _model_run(key[len(MODEL_PREFIX):])
    else:
        from .reports import report  # noqa: PLC0415
        from .simulate import run_fit, run_scenario, scenario_metrics  # noqa: PLC0415

        scn = load_scenario(key)
        with tempfile.TemporaryDirectory(prefix=f"figures_{key}_") as tmp:
            if scn.kind == "fit":
                metrics = run_fit(scn, Path(tmp))
                import numpy as np  # noqa: PLC0415

                with np.load(Path(tmp) / "fit.npz") as z:
                    arrays = {k: z[k] for k in z.files}
                run = Run(key, "fit", metrics, arrays=arrays)
            else:
                res = run_scenario(scn)
                metrics = scenario_metrics(scn, res)
                res.extras = {k: v for k, v in res.extras.items() if not k.startswith("_")}
                # the controller's report block (e.g. "aircraft"); its own plots go to tmp
                metrics.update(report(scn, res, scn.build_plant(), Path(tmp), scn.name))
                run = Run(key, "closed_loop", metrics, result=res)
    run.seconds = time.perf_counter() - t0
    return run


def draw_figure(fig: SeedFigure, runs: dict[str, Run], out: Path) -> str:
    """Draw one figure into ``out / fig.png``; returns the file name."""
    from .figure_plots import DRAWERS  # noqa: PLC0415

    DRAWERS[fig.draw](fig, runs, out / fig.png)
    return fig.png


def _map(fn, items: Sequence[Any], jobs: int) -> list[tuple[Any, str | None]]:
    """``[(fn(*item) or None, error or None)]`` in order; in-process for ``jobs == 1``."""
    def safe(item):
        try:
            return fn(*item), None
        except Exception as exc:  # noqa: BLE001 - reported per figure on the page and on stderr
            return None, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"

    if jobs <= 1 or len(items) <= 1:
        return [safe(item) for item in items]
    with ProcessPoolExecutor(max_workers=min(jobs, len(items))) as pool:
        futures = [pool.submit(fn, *item) for item in items]
        out = []
        for fut in futures:
            try:
                out.append((fut.result(), None))
            except Exception as exc:  # noqa: BLE001
                out.append((None, f"{type(exc).__name__}: {exc}"))
        return out


def make_figures(out: Path, only: Iterable[str] | None = None, jobs: int | None = None,
                 log=None) -> dict[str, Any]:
    """Regenerate the selected figures into ``out`` and write ``index.html`` and ``figures.json``.

    Returns a summary: ``figures`` (name -> file, or None), ``failed`` (name -> error),
    ``runs`` (run key -> seconds), ``seconds`` (wall time).
    """
    t0 = time.perf_counter()
    figs = select(only)
    jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise ValueError(f"--jobs: must be >= 1, got {jobs}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    drawn = [f for f in figs if f.reproduced]
    keys = list(dict.fromkeys(k for f in drawn for k in f.sources))
    # the longest runs first, so the pool is not left waiting for one at the end
    keys.sort(key=lambda k: (not k.startswith("aircraft"), k))
    runs: dict[str, Run] = {}
    failed: dict[str, str] = {}
    for key, (run, err) in zip(keys, _map(run_source, [(k,) for k in keys], jobs)):
        if err:
            failed[key] = err
        else:
            runs[key] = run
            if log:
                log(f"ran {key} in {run.seconds:.1f} s")
    todo = []
    for f in drawn:
        missing = [k for k in f.sources if k not in runs]
        if missing:
            failed[f.name] = "run failed: " + ", ".join(f"{k}: {failed[k].splitlines()[0]}" for k in missing)
        else:
            (out / f.png).unlink(missing_ok=True)
            todo.append((f, {k: runs[k] for k in f.sources}, out))
    files: dict[str, str | None] = {f.name: None for f in figs}
    for (f, _, _), (name, err) in zip(todo, _map(draw_figure, todo, jobs)):
        if err:
            failed[f.name] = err
        else:
            files[f.name] = name
            if log:
                log(f"drew {name}")
    metrics = {k: r.metrics for k, r in runs.items()}
    subset = None if only is None else [f.name for f in figs]
    (out / "index.html").write_text(render_index(figs, metrics, files, failed, subset), encoding="utf-8")
    summary = {"figures": files, "failed": {k: v.splitlines()[0] for k, v in failed.items()},
               "runs": {k: round(r.seconds, 3) for k, r in runs.items()},
               "seconds": round(time.perf_counter() - t0, 3), "jobs": jobs}
    doc = {"registry": [_entry_json(f) for f in figs], "metrics": metrics, **summary}
    (out / "figures.json").write_text(json.dumps(doc, indent=1, default=str) + "\n", encoding="utf-8")
    return summary


def _entry_json(f: SeedFigure) -> dict[str, Any]:
    d = dataclasses.asdict(f)
    d["name"] = f.name
    d["reproduced"] = f.reproduced
    return d


# -- the page ---------------------------------------------------------------------------------
_NAMES_FOR = {"rms_e": "outputs", "max_abs_e": "outputs", "rms_e_settled": "outputs",
              "max_abs_e_settled": "outputs", "max_abs_u": "inputs", "max_abs_x": "states",
              "rms_state_error_per_state": "state_names", "rms_state_error_per_state_settled": "state_names",
              "eigenvalues": None, "jacobian": None}


def _num(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return "null" if v is None else str(v).lower()
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_num(c) for c in v) + "]"
    return str(v)


def format_metric(metrics: dict[str, Any], key: str) -> str | None:
    """The value of ``key`` (``block.key`` for a nested block) as text, list entries labelled with
    the run's signal names where their count matches; None if the run does not report it."""
    block: Any = metrics
    parts = key.split(".")
    for p in parts[:-1]:
        block = block.get(p) if isinstance(block, dict) else None
    if not isinstance(block, dict) or parts[-1] not in block:
        return None
    v = block[parts[-1]]
    names_key = _NAMES_FOR.get(parts[-1])
    names = block.get(names_key) if names_key else None
    if names_key and not names and names_key == "outputs" and isinstance(metrics.get("outputs"), list):
        names = metrics["outputs"]
    if isinstance(v, list) and isinstance(names, list) and len(names) == len(v):
        return ", ".join(f"{n}: {_num(c)}" for n, c in zip(names, v))
    return _num(v)


_CSS = """
body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}
section.figure{border-top:1px solid #ccc;padding:0.5em 0 1.5em}
section.figure img{max-width:100%;height:auto;border:1px solid #eee}
p.caption{font-style:italic}
table{border-collapse:collapse;font-size:0.9em;margin:0.5em 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
.note{background:#fff6e0;padding:4px 8px;margin:4px 0}
.failed{background:#fde0e0;padding:4px 8px}
"""


def render_index(figs: Sequence[SeedFigure], metrics: dict[str, dict[str, Any]], files: dict[str, str | None],
                 failed: dict[str, str], subset: Sequence[str] | None = None) -> str:
    """The static HTML index (every text escaped; images by relative path; no scripts)."""
    e = html.escape
    n_repr = sum(1 for f in figs if f.reproduced)
    lines = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>Seed figures reproduced by spline-stack</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>Seed figures reproduced by spline-stack</h1>",
             f"<p>{n_repr} of {len(figs)} listed figures are reproduced; each was regenerated by "
             "<code>spline-stack figures</code> from the scenarios named below (in-process runs). "
             "Metrics are those of <code>spline-stack simulate NAME</code> (<code>metrics.json</code>); "
             "units are the plants' own. Notes say where the seed's printed numbers or statements differ "
             "and which doc records it.</p>"]
    if subset is not None:
        lines.append(f"<p>Subset: {e(', '.join(subset))}</p>")
    lines.append("<h2>Contents</h2><ul>")
    for f in figs:
        state = "" if f.reproduced else " (not reproduced)"
        lines.append(f'<li><a href="#{e(f.name)}">Figure {e(f.number)}</a>{e(state)}</li>')
    lines.append("</ul>")
    for f in (f for f in figs if f.reproduced):
        lines.append(f'<section class="figure" id="{e(f.name)}"><h2>Figure {e(f.number)}</h2>')
        lines.append(f'<p class="caption">{e(f.caption)}</p>')
        src = " + ".join(f.scenarios) if f.scenarios else f"model {f.model}"
        lines.append(f"<p><b>Source:</b> {e(src)}<br><b>Plotted:</b> {e(f.plotted)}</p>")
        if files.get(f.name):
            lines.append(f'<img src="{e(files[f.name])}" alt="{e("Figure " + f.number)}">')
        else:
            lines.append(f'<p class="failed">Not drawn: {e(failed.get(f.name, "not run").splitlines()[0])}</p>')
        rows = []
        for key in f.sources:
            m = metrics.get(key)
            if m is None:
                continue
            for mk in f.metrics:
                val = format_metric(m, mk)
                rows.append(f"<tr><td>{e(key)}</td><td>{e(mk)}</td><td>"
                            f"{e(val) if val is not None else '<i>not reported</i>'}</td></tr>")
        if rows:
            lines.append("<table><tr><th>run</th><th>metric</th><th>value</th></tr>")
            lines.extend(rows)
            lines.append("</table>")
        for note in f.notes:
            lines.append(f'<p class="note">{e(note.text)} <small>({e(note.doc)})</small></p>')
        lines.append("</section>")
    rest = [f for f in figs if not f.reproduced]
    if rest:
        lines.append('<h2 id="not-reproduced">Not reproduced</h2>')
        lines.append("<table><tr><th>figure</th><th>caption</th><th>reason</th></tr>")
        for f in rest:
            lines.append(f'<tr id="{e(f.name)}"><td>Figure {e(f.number)}</td><td>{e(f.caption)}</td>'
                         f"<td>not reproduced: {e(f.reason)}</td></tr>")
        lines.append("</table>")
    lines.append("</body></html>")
    return "\n".join(lines) + "\n"
