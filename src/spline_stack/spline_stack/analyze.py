"""Offline analysis of a recording: the same ``metrics.json`` and plots as ``simulate``.

Everything comes from the bag itself: element names and units from each message's layout label,
the scenario (settle time, dt, which outputs are tracked) from the bag's run metadata, and the
counters from the last diagnostics message of each node. ``y`` comes from ``/plant/state``,
``y_d`` from the value rows of ``/reference`` (for the aircraft: ``x`` and ``x_m``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from spline_msgs_py import topics
from spline_msgs_py.bag import read_messages, summary
from spline_msgs_py.convert import SignalLayout
from spline_msgs_py.diagnostics import LEVEL_NAMES, decode_statuses
from spline_msgs_py.msg import deserialize

from . import plots
from .metrics import parameter_metrics, tracking_metrics

__all__ = ["Recording", "load_recording", "analyze"]


@dataclass
class Signal:
    """One signal topic: sample times, values, layout (names/units), receive times [ns]."""

    t: np.ndarray
    values: np.ndarray
    layout: SignalLayout
    log_time_ns: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.layout.names.index(name)]

    def select(self, prefix: str) -> tuple[np.ndarray, list[str], list[str]]:
        idx = [i for i, n in enumerate(self.layout.names) if n.startswith(prefix)]
        return (self.values[:, idx], [self.layout.names[i][len(prefix):] for i in idx],
                [self.layout.units[i] for i in idx])


@dataclass
class Recording:
    signals: dict[str, Signal]
    diagnostics: dict[str, dict[str, float]]  # node name -> its last counters on /diagnostics
    counts: dict[str, int]
    metadata: dict[str, Any]
    levels: dict[str, dict[str, Any]]  # node name -> last and worst diagnostic level, last message


def _signal(directory: Path, topic: str) -> Signal | None:
    """The topic's samples, each sample time once (the first received: the plant repeats ``x_0``
    until ``u_0`` arrives, a lockstep plant resends ``x_k``, the reference answers a repeated
    state with its sample again); :class:`~spline_msgs_py.bag.BagSchemaError` (one line naming the bag
    and the topic) when its messages do not decode or carry no signal layout of the stack."""
    from spline_msgs_py.bag import BagSchemaError

    rows, times, label = [], [], None
    seen: set[float] = set()  # sample times: a repeated sample (a retransmit) counts once, as first received
    for m in read_messages(directory, [topic]):
        try:
            msg = deserialize(m.data, m.type_name)
        except Exception as exc:  # noqa: BLE001 - each backend raises its own type on bad bytes
            raise BagSchemaError(f"{directory}: a message on {topic} does not decode as {m.type_name} "
                                 f"({type(exc).__name__})") from None
        lab = msg.layout.dim[0].label if msg.layout.dim else ""
        if label is None:
            label = lab
        if lab != label or (rows and len(msg.data) != len(rows[0])):
            continue  # a foreign or malformed message: analysis keeps the run's own layout
        if msg.data[0] in seen:
            continue
        seen.add(msg.data[0])
        rows.append(list(msg.data))
        times.append(m.log_time_ns)
    if label is None:
        return None
    from spline_msgs_py.convert import MessageRejected

    try:
        layout = SignalLayout.parse(label)
    except (ValueError, MessageRejected) as exc:
        raise BagSchemaError(f"{directory}: {topic} carries no signal layout of the stack (label {label[:60]!r}: "
                             f"{exc})") from None
    if len(rows[0]) != 1 + len(layout.names):
        raise BagSchemaError(f"{directory}: {topic}: {len(rows[0])} values per message, its layout names "
                             f"{1 + len(layout.names)}")
    A = np.array(rows, dtype=float).reshape(len(rows), -1)
    return Signal(A[:, 0], A[:, 1:], layout, np.array(times, dtype=np.int64))


def _last_diagnostics(directory: Path) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, Any]]]:
    """Each node's last counters on ``/diagnostics``, and its level: the last one and the worst
    seen (``{"plant": {"level": "OK", "worst_level": "WARN", "message": ...}}``)."""
    values: dict[str, dict[str, float]] = {}
    levels: dict[str, dict[str, Any]] = {}
    for m in read_messages(directory, [topics.DIAGNOSTICS_TOPIC.name]):
        try:
            statuses = decode_statuses(deserialize(m.data, m.type_name))
        except Exception:  # noqa: BLE001 - a foreign or malformed message: keep the run's own
            continue
        for st in statuses:
            values[st.name] = st.values
            worst = max(st.level, levels.get(st.name, {}).get("_worst", st.level))
            levels[st.name] = {"level": LEVEL_NAMES.get(st.level, str(st.level)), "message": st.message,
                               "worst_level": LEVEL_NAMES.get(worst, str(worst)), "_worst": worst}
    for v in levels.values():
        v.pop("_worst")
    return values, levels


def load_recording(directory: str | Path) -> Recording:
    """The recording in ``directory`` (a bag folder, or one of its ``.mcap`` files).

    Raises
    ------
    spline_msgs_py.bag.BagError
        One-line errors naming the bag: missing (``BagNotFoundError``), damaged (truncated, a
        CRC mismatch, broken framing: ``BagFormatError`` subclasses), without ``/plant/state``
        (``BagTopicError``, listing the topics it has) or with a signal topic of another type or
        schema (``BagSchemaError``).
    """
    from spline_msgs_py.msg import type_hash

    directory = Path(directory)
    s = summary(directory)
    for spec in (topics.PLANT_STATE, topics.REFERENCE, topics.CONTROLLER_COMMAND):
        if spec is topics.PLANT_STATE or (spec.name in s.topics and s.topics[spec.name].message_count):
            try:
                expected_hash = type_hash(spec.msg_type_name)
            except Exception:  # noqa: BLE001 - no hash known here: compare the type name only
                expected_hash = None
            s.require_topic(spec.name, spec.msg_type_name, expected_hash)
    signals = {t: sig for t in ("/plant/state", "/reference", "/controller/command")
               if (sig := _signal(directory, t)) is not None}
    diags, levels = _last_diagnostics(directory)
    counts = {name: int(info.message_count) for name, info in s.topics.items()} if hasattr(s, "topics") else {}
    return Recording(signals, diags, counts, dict(getattr(s, "metadata", {}) or {}), levels)


def _align(t_ref: np.ndarray, t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` at the sample times ``t_ref`` (exact match of sample times; NaN if absent)."""
    index = {float(tt): i for i, tt in enumerate(t)}
    out = np.full((len(t_ref), v.shape[1]), np.nan)
    for j, tt in enumerate(t_ref):
        i = index.get(float(tt))
        if i is not None:
            out[j] = v[i]
    return out


def analyze(directory: str | Path, out: str | Path) -> dict[str, Any]:
    """Write ``metrics.json`` and plots for the recording in ``directory``."""
    rec = load_recording(directory)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    st = rec.signals["/plant/state"]
    x, xnames, xunits = st.select("x.")
    y, ynames, yunits = st.select("y.")
    t = st.t
    x_seen = x  # what the controller saw (measured, when the scenario has measurement noise)
    x, y = _true_state(directory, t, x, y)
    ref = rec.signals.get("/reference")
    cmd = rec.signals.get("/controller/command")
    yd = np.full_like(y, np.nan)
    if ref is not None:
        r_all = _align(t, ref.t, ref.values)
        yd = r_all[:, [ref.layout.names.index(f"r.{n}") for n in ynames]]
    if cmd is not None:
        u, unames, uunits = cmd.select("u.")
        u = _align(t, cmd.t, u)
    else:
        u, unames, uunits = np.zeros((len(t), 0)), [], []
    ok = np.all(np.isfinite(yd), axis=1) & np.all(np.isfinite(u), axis=1)
    meta = rec.metadata
    settle = float(meta.get("settle_time", 0.0))
    m = tracking_metrics(t[ok], (y - yd)[ok], u[ok], settle, output_names=ynames, input_names=unames,
                         states=x[ok], state_names=xnames, tracked=_tracked(directory, len(ynames)))
    m.update(_parameter_report(directory, t[ok], x_seen[ok], ref))
    m["scenario"] = meta.get("scenario")
    m["mode"] = meta.get("mode")
    m["samples_with_command_and_reference"] = int(ok.sum())
    m["message_counts"] = rec.counts
    plant_diag = rec.diagnostics.get("plant", {})
    m["deadline_misses"] = int(plant_diag.get("deadline_misses", 0))
    m["safe_steps"] = int(plant_diag.get("safe_steps", 0))
    m["diagnostics"] = rec.diagnostics
    m["diagnostic_levels"] = rec.levels
    if len(st.log_time_ns) > 1:
        period = np.diff(st.log_time_ns) / 1e9
        m["state_period_s"] = {"median": float(np.median(period)), "p99": float(np.percentile(period, 99)),
                               "max": float(period.max())}
    if cmd is not None and len(cmd.t):
        # state-to-command latency: receive time of the command minus receive time of its state
        st_time = {float(tt): ln for tt, ln in zip(st.t, st.log_time_ns)}
        lat = [(ln - st_time[float(tt)]) / 1e9 for tt, ln in zip(cmd.t, cmd.log_time_ns) if float(tt) in st_time]
        if lat:
            m["state_to_command_latency_s"] = {"p50": float(np.percentile(lat, 50)),
                                               "p99": float(np.percentile(lat, 99)), "max": float(np.max(lat))}
    name = f"{m['scenario']} (recorded, {m['mode']})"
    m.update(_controller_report(directory, t[ok], x[ok], u[ok], y[ok], yd[ok], ref, out, name))
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    plots.plot_tracking(out / "tracking.png", t, y, yd, ynames, yunits, name)
    if u.shape[1]:
        plots.plot_inputs(out / "inputs.png", t, u, unames, uunits, f"{name}: inputs")
    plots.plot_states(out / "states.png", t, x, xnames, xunits, f"{name}: states")
    return m


def _tracked(directory, n_outputs: int) -> list[bool] | None:
    """The recorded scenario's ``tracked`` flags (``None``, all tracked, when the bag's run
    metadata holds no scenario or its flags do not match the recorded outputs)."""
    from .replay import scenario_from_bag
    from .reports import tracked_outputs

    try:
        flags = tracked_outputs(scenario_from_bag(directory))
    except ValueError:
        return None
    return flags if flags is not None and len(flags) == n_outputs else None


def _true_state(directory, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The true ``(x, y)`` from the recorded measured ones: ``/plant/state`` carries
    ``x_k + n_k``, and the measurement noise ``n_k`` is a known function of the scenario's seed
    and ``k`` (:mod:`spline_plant.noise`), so it is subtracted again (equal to the true state to
    rounding, one ulp of ``x_k + n_k``). Unchanged without noise or without a scenario."""
    from .replay import scenario_from_bag

    try:
        scn = scenario_from_bag(directory)
    except ValueError:
        return x, y
    if scn.plant is None or scn.plant.noise is None:
        return x, y
    plant = scn.build_plant()
    pert = scn.plant.perturbations(plant, scn.dt)
    ks = np.rint(np.asarray(t) / scn.dt).astype(np.int64)
    xt = np.array([x[i] - pert.state.sample(int(k), scn.dt) for i, k in enumerate(ks)]).reshape(x.shape)
    yt = np.array([plant.output(v) for v in xt]).reshape(y.shape)
    return xt, yt


def _parameter_report(directory, t: np.ndarray, x_seen: np.ndarray, ref) -> dict[str, Any]:
    """``max_abs_theta`` / ``theta_norm_final`` (:func:`~.metrics.parameter_metrics`): the
    estimates are not on the wire, so the controller is replayed offline on the states it saw and
    the recorded references (null for a controller that adapts nothing)."""
    from .closed_loop import replay_parameters
    from .replay import scenario_from_bag

    try:
        scn = scenario_from_bag(directory)
    except ValueError:
        return parameter_metrics(None, None)
    if scn.controller is None or ref is None or not len(t):
        return parameter_metrics(None, None)
    R = _align(t, ref.t, ref.values).reshape(len(t), scn.build_plant().n_outputs, -1)
    return parameter_metrics(*replay_parameters(scn.build_controller(), t, scn.dt, x_seen, R))


def _controller_report(directory, t, x, u, y, yd, ref, out: Path, title: str) -> dict[str, Any]:
    """Controller-specific metrics and figures (``spline_stack.reports``), with the controller's
    internal signals recovered by replaying it offline on the recorded states and references."""
    from .closed_loop import SimResult

    from .replay import scenario_from_bag
    from .reports import needs_extras, replay_extras, report

    try:
        scn = scenario_from_bag(directory)
    except ValueError:
        return {}
    if not needs_extras(scn) or ref is None:
        return {}
    plant = scn.build_plant()
    n_out = plant.n_outputs
    R = _align(t, ref.t, ref.values).reshape(len(t), n_out, -1)
    extras = replay_extras(scn, plant, t, x, R)
    res = SimResult(t=t, x=x, u=u, y=y, yd=yd, e=y - yd, states=plant.states, inputs=plant.inputs,
                    outputs=plant.outputs, extras=extras)
    return report(scn, res, plant, out, title)
