"""Validation of resources and values: bad scenario fields and node parameters fail with one
error naming the field or parameter, before anything large is allocated.

- Resource limits: a run's samples (``timing.duration / timing.dt``, a ``--duration`` override),
  its RK4 steps (``timing.substeps``), a spline's coefficients (``n``, tensor products), an offline
  fit's matrices; raised by ``SPLINE_STACK_MAX_SAMPLES`` / ``SPLINE_STACK_MAX_COEFFICIENTS`` or
  ``--max-samples``.
- Node parameters: every numeric one finite and in range (:mod:`spline_msgs_py.validate`
  readers), every timeout finite; in-process through :func:`declare_run_parameters` and through
  real node processes started with ``--ros-args -p``.
- Property-based fuzzing (hypothesis) of shipped scenarios mutated at random paths, and of ``-p``
  values: every case loads, or raises ``ScenarioError`` / ``ValueError`` naming a field, and the
  memory it allocates (``tracemalloc`` peak) stays bounded under small limits.
"""
from __future__ import annotations

import contextlib
import copy
import functools
import math
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spline_msgs_py.node.config import check_run_overrides, declare_run_parameters
from spline_msgs_py.scenario import ScenarioError, load_document, number, parse_document, scenario_path
from spline_msgs_py.validate import (
    DEFAULT_MAX_SAMPLES, MAX_COEFFICIENTS_ENV, MAX_RATE_HZ, MAX_SAMPLES_ENV, MAX_TIMEOUT, MIN_RATE_HZ,
    integer_parameter, max_samples, number_parameter, timeout_parameter,
)
from spline_stack.cli import main
from spline_stack.scenario import list_scenarios, load_scenario

# derandomized: every run explores the same examples, so a CI failure reproduces;
# SPLINE_STACK_HYPOTHESIS_RANDOM=1 explores new ones
_DERANDOMIZE = not os.environ.get("SPLINE_STACK_HYPOTHESIS_RANDOM")

HELPERS = Path(__file__).parent / "helpers"
SCN = "intro_spline_adaptive"
INF, NAN = math.inf, math.nan


@contextlib.contextmanager
def limits(samples: int | None = None, coefficients: int | None = None):
    """The resource limits set through their environment variables for the block."""
    old = {k: os.environ.get(k) for k in (MAX_SAMPLES_ENV, MAX_COEFFICIENTS_ENV)}
    try:
        for key, value in ((MAX_SAMPLES_ENV, samples), (MAX_COEFFICIENTS_ENV, coefficients)):
            if value is not None:
                os.environ[key] = str(value)
        yield
    finally:
        for key, value in old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _shipped(name: str = SCN) -> dict:
    return yaml.safe_load(scenario_path(name).read_text())


def _write(tmp_path: Path, data: dict, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def _f_hat(data: dict, **changes) -> dict:
    data["controller"]["params"]["f_hat"].update(changes)
    return data


def _tensor(data: dict, *ns: int) -> dict:
    spec = data["controller"]["params"]["f_hat"]
    del spec["domain"], spec["n"], spec["k"]
    spec["axes"] = [{"domain": [-4, 4], "n": n} for n in ns]
    return data


# ----------------------------------------------------------------------------- resource limits
@pytest.mark.parametrize("mutate, field", [
    (lambda d: _f_hat(d, n=100_000_000), "controller.params.f_hat: n:"),
    (lambda d: _f_hat(d, k=40), "controller.params.f_hat: k:"),
    (lambda d: _tensor(d, 2000, 2000), "controller.params.f_hat: axes:"),  # 2003^2 = 4e6 coefficients
    (lambda d: _f_hat(d, fit={"samples": 10**9}), "controller.params.f_hat.fit.samples:"),
    (lambda d: {**d, "timing": {"dt": 0.001, "duration": "1e12"}}, "timing.duration:"),
    (lambda d: {**d, "timing": {"dt": 1e-90, "duration": 1e90}}, "timing.duration:"),
    (lambda d: {**d, "timing": {"dt": 0.001, "duration": 100, "substeps": 100_000}}, "timing.substeps:"),
    (lambda d: {**d, "timing": {"dt": 0.001, "duration": 1000, "substeps": 5000}}, "timing.substeps:"),
    (lambda d: {**d, "reference": {**d["reference"], "order": 10**8}}, "reference.order:"),
    (lambda d: {**d, "realtime": {"rate_hz": 1e-300}}, "realtime.rate_hz:"),
    (lambda d: {**d, "realtime": {"rate_hz": 1000, "command_timeout": 1e9}}, "realtime.command_timeout:"),
    (lambda d: _f_hat(d, gamma=10**400), "controller.params.f_hat.gamma:"),
    (lambda d: _f_hat(d, gamma="(" * 500 + "1" + ")" * 500), "controller.params.f_hat.gamma:"),
])
def test_simulate_refuses_what_is_past_a_limit_naming_the_field(tmp_path, capsys, mutate, field):
    path = _write(tmp_path, mutate(_shipped()))
    tracemalloc.start()
    try:
        code = main(["simulate", str(path), "--quiet", "--out", str(tmp_path / "out")])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and line.startswith(f"spline-stack: scenario error: {field}"), line
    assert peak < 50e6  # refused before the basis, the fit or the trajectories were allocated
    assert not (tmp_path / "out").exists()


def test_the_sample_message_estimates_the_memory_and_names_the_way_to_raise_the_limit():
    with pytest.raises(ScenarioError, match=r"timing.duration: needs 1e\+15 samples .*8 PB per float64 column.*"
                                            rf"{MAX_SAMPLES_ENV} or --max-samples") as exc:
        parse_document({**_shipped(), "timing": {"dt": 0.001, "duration": 1e12}})
    assert exc.value.field == "timing.duration"


def test_the_limits_are_raised_and_lowered_by_their_environment_variables():
    long_run = {**_shipped(), "timing": {"dt": 0.001, "duration": 20_000}, "settle_time": 0}  # 2e7 + 1 samples
    assert max_samples() == DEFAULT_MAX_SAMPLES
    with pytest.raises(ScenarioError, match="timing.duration"):
        parse_document(long_run)
    with limits(samples=30_000_000):
        assert parse_document(long_run).timing.n_steps == 20_000_000  # parsing allocates nothing per sample
    with limits(samples=1000):
        with pytest.raises(ScenarioError, match="timing.duration: needs 1.000e?\\+?0?5|timing.duration: needs 1e\\+05"):
            load_document(SCN)
    with limits(coefficients=7):  # the shipped spline has 5 + 4 - 1 = 8 coefficients
        with pytest.raises(ScenarioError, match="controller.params.f_hat: n: needs 8 coefficients"):
            load_scenario(SCN).build_controller()
    with limits(samples="lots"):
        with pytest.raises(ScenarioError, match=f"{MAX_SAMPLES_ENV}: must be a positive integer"):
            load_document(SCN)


def test_max_samples_option_sets_the_limit_for_the_run(tmp_path, capsys):
    with limits():
        assert main(["simulate", SCN, "--quiet", "--max-samples", "1000", "--out", str(tmp_path / "o")]) == 2
        assert os.environ[MAX_SAMPLES_ENV] == "1000"
    assert "more than the limit of 1000" in _one_line(capsys.readouterr().err)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", SCN, "--max-samples", "0"])
    assert exc.value.code == 2


def test_scenario_numbers_are_finite_and_of_sane_magnitude():
    assert number("2*pi/180", "f") == pytest.approx(math.pi / 90)
    assert number(0, "f") == 0.0 and number(1e-99, "f") == 1e-99 and number(-1e99, "f") == -1e99
    for bad in (10**400, 1e300, -1e101, 1e-300, "1e400", "9" * 500, "10**10**10", "1/0", ".nan", float("nan"),
                "(" * 300 + "1" + ")" * 300, "1j", []):
        with pytest.raises(ScenarioError) as exc:
            number(bad, "a.b")
        assert exc.value.field == "a.b" and "Traceback" not in str(exc.value)


@pytest.mark.parametrize("args, word", [
    (["--duration", "1e12"], "duration: needs 1e+15 samples"),
    (["--duration", "inf"], "duration: must be a finite number"),
    (["--duration", "1.0005"], "duration: must be a multiple"),
    (["--rate", "nan"], "rate_hz: must be a finite number"),
    (["--rate", "1e-300"], "rate_hz: must be >="),
])
def test_launch_refuses_bad_overrides_before_starting_any_process(tmp_path, args, word):
    bag = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "spline_stack.cli", "launch", SCN, "--bag", str(bag), *args],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    line = _one_line(p.stderr)
    assert p.returncode == 2 and word in line, line
    assert sorted(x.name for x in tmp_path.iterdir()) == []  # no bag, no log folder: no node was started


# ----------------------------------------------------------------------------- node parameters
class FakeNode:
    """What :func:`declare_run_parameters` uses of a node, with ``-p`` overrides."""

    def __init__(self, **overrides):
        self.overrides = overrides

    def declare_parameter(self, name, value=None, description="", read_only=False):
        return SimpleNamespace(name=name, value=self.overrides.get(name, value))


@pytest.mark.parametrize("name, value, words", [
    ("duration", INF, "must be a finite number"),
    ("duration", NAN, "must be a finite number"),
    ("duration", -1.0, "must be > 0"),
    ("duration", 1e12, "needs 1e+15 samples"),
    ("rate_hz", 1e-300, "must be >="),
    ("rate_hz", NAN, "must be a finite number"),
    ("rate_hz", INF, "must be a finite number"),
    ("rate_hz", 1e9, "must be <="),
    ("command_timeout", NAN, "must be a finite number"),
    ("command_timeout", INF, "must be a finite number"),
    ("command_timeout", 1e7, "must be <="),
    ("command_timeout", -0.5, "must be > 0"),
])
def test_run_parameters_name_themselves(name, value, words):
    with pytest.raises(ValueError) as exc:
        declare_run_parameters(FakeNode(**{name: value}))
    assert str(exc.value).startswith(f"{name}: ") and words in str(exc.value), str(exc.value)


def test_run_parameters_defaults_and_overrides():
    cfg = declare_run_parameters(FakeNode())
    assert (cfg.duration, cfg.rate_hz, cfg.command_timeout) == (100.0, 1000.0, 0.02)
    cfg = declare_run_parameters(FakeNode(duration=2.0, rate_hz=100.0, realtime_priority=0))
    assert (cfg.duration, cfg.rate_hz) == (2.0, 100.0)
    assert check_run_overrides(load_document(SCN), 0.0, 50.0)[2] == pytest.approx(20 / 50)  # 20 periods


@pytest.mark.parametrize("value, ok", [(NAN, False), (INF, False), (-INF, False), (0.0, False), (-1.0, False),
                                       (MAX_TIMEOUT * 2, False), (1e-3, True), (MAX_TIMEOUT, True)])
def test_every_timeout_is_finite_positive_and_at_most_a_day(value, ok):
    param = SimpleNamespace(name="startup_timeout", value=value)
    if ok:
        assert timeout_parameter(param) == value
    else:
        with pytest.raises(ValueError, match="^startup_timeout: "):
            timeout_parameter(param)


def test_integer_parameters_are_checked_for_range():
    assert integer_parameter(SimpleNamespace(name="lockstep_retries", value=5)) == 5
    with pytest.raises(ValueError, match="^lockstep_retries: must be >= 0"):
        integer_parameter(SimpleNamespace(name="lockstep_retries", value=-1))
    with pytest.raises(ValueError, match="^wait_for_subscribers: must be a finite number"):
        integer_parameter(SimpleNamespace(name="wait_for_subscribers", value=True))


@pytest.mark.parametrize("arg, name", [("duration:=.inf", "duration"), ("startup_timeout:=.nan", "startup_timeout")])
def test_a_node_process_exits_non_zero_with_one_line_naming_the_parameter(tmp_path, arg, name):
    sys.path.insert(0, str(HELPERS))
    from procs import isolated_env

    p = subprocess.run([sys.executable, "-m", "spline_plant.nodes.plant_node", "--ros-args", "-p", arg],
                       capture_output=True, text=True, timeout=120, env=isolated_env(), cwd=tmp_path)
    line = _one_line(p.stderr)
    assert p.returncode != 0 and f"{name}: must be a finite number" in line, (p.returncode, line)


# ----------------------------------------------------------------------------- fuzzing
SPECIAL = ["nan", ".nan", "inf", "-.inf", "1e400", "1e12", "1e-300", "10**10**10", "2*pi", "1e8", "-1", "0", "1/0",
           "(" * 300 + "1" + ")" * 300, "9" * 400, "pi**pi**pi", "", "spline", "axes", "closed_loop"]
LEAVES = st.one_of(
    st.sampled_from(SPECIAL),
    st.integers(min_value=-10**400, max_value=10**400),
    st.sampled_from([10**8, 10**12, 2**63, -(2**63), 0, 1, 2]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.none(), st.booleans(), st.text(max_size=8),
)
VALUES = st.recursive(LEAVES, lambda inner: st.lists(inner, max_size=4)
                      | st.dictionaries(st.sampled_from(["n", "k", "type", "domain", "axes", "order", "x"]), inner,
                                        max_size=3), max_leaves=12)
NESTED = st.integers(min_value=5, max_value=80).map(lambda d: functools.reduce(lambda a, _: [a], range(d), 1))
SHIPPED = {name: _shipped(name) for name in list_scenarios()}


def _paths(x, pre=()):
    if isinstance(x, dict):
        for k, v in x.items():
            yield pre + (k,)
            yield from _paths(v, pre + (k,))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield pre + (i,)
            yield from _paths(v, pre + (i,))


@st.composite
def mutated_scenarios(draw):
    name = draw(st.sampled_from(sorted(SHIPPED)))
    data = copy.deepcopy(SHIPPED[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        cur = parent[path[-1]]
        how = draw(st.sampled_from(["value", "scale", "delete", "wrap", "nest"]))
        if how == "scale" and isinstance(cur, (int, float)) and not isinstance(cur, bool):
            ints = [10**8, 10**12, 10**400, -1, 0]
            scales = ints if isinstance(cur, int) else ints[:2] + [1e300, 1e-300, -1]  # float * 10**400 overflows
            parent[path[-1]] = cur * draw(st.sampled_from(scales))
        elif how == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif how == "wrap":
            parent[path[-1]] = draw(st.sampled_from([[cur], {"x": cur}]))
        elif how == "nest":
            parent[path[-1]] = draw(NESTED)
        else:
            parent[path[-1]] = draw(VALUES)
    return name, data


FUZZ_SAMPLES, FUZZ_COEFFICIENTS = 200_000, 20_000


@settings(max_examples=250, deadline=None, derandomize=_DERANDOMIZE, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(case=mutated_scenarios())
def test_fuzz_scenario_files_load_or_name_a_field(tmp_path, case):
    _, data = case
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    text = path.read_bytes()
    with limits(samples=FUZZ_SAMPLES, coefficients=FUZZ_COEFFICIENTS):
        tracemalloc.start()
        try:
            scn = load_scenario(str(path))
            if scn.kind == "closed_loop":
                plant = scn.plant_description
                scn.build_reference(plant)
                scn.build_controller(plant)
                assert scn.doc.timing.n_steps + 1 <= FUZZ_SAMPLES
        except ScenarioError as exc:
            assert exc.field and str(exc).startswith(f"{exc.field}: ")
        except ValueError as exc:  # the models' own checks: "<parameter>: <problem>"
            head = str(exc).split(": ", 1)[0]
            assert head and " " not in head.strip(), str(exc)
        finally:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
    assert peak < 100e6, peak  # the largest shipped build takes ~30 MB
    assert path.read_bytes() == text  # the input is never modified


PARAM_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**63), 2**63 - 1),
                         st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e300, 1e12, MIN_RATE_HZ, MAX_RATE_HZ,
                                          MAX_TIMEOUT, 0.001, 0.5, 1.0]))


@settings(max_examples=300, deadline=None, derandomize=_DERANDOMIZE)
@given(name=st.sampled_from(["duration", "rate_hz", "command_timeout"]), value=PARAM_VALUES)
def test_fuzz_run_parameters(name, value):
    with limits(samples=FUZZ_SAMPLES):
        try:
            cfg = declare_run_parameters(FakeNode(**{name: value}))
        except ValueError as exc:
            assert str(exc).startswith(f"{name}: "), str(exc)
            return
    assert all(math.isfinite(v) and v > 0 for v in (cfg.duration, cfg.rate_hz, cfg.command_timeout))
    assert MIN_RATE_HZ <= cfg.rate_hz <= MAX_RATE_HZ and cfg.command_timeout <= MAX_TIMEOUT
    assert round(cfg.duration / cfg.scenario.timing.dt) + 1 <= FUZZ_SAMPLES


@settings(max_examples=300, deadline=None, derandomize=_DERANDOMIZE)
@given(value=PARAM_VALUES, reader=st.sampled_from(["timeout", "integer", "number"]))
def test_fuzz_parameter_readers(value, reader):
    param = SimpleNamespace(name="some_param", value=value)
    read = {"timeout": timeout_parameter, "integer": integer_parameter,
            "number": lambda p: number_parameter(p, minimum=-1.0, maximum=1.0)}[reader]
    try:
        v = read(param)
    except ValueError as exc:
        assert str(exc).startswith("some_param: ")
        return
    assert math.isfinite(v)
    if reader == "timeout":
        assert 0 < v <= MAX_TIMEOUT
    elif reader == "integer":
        assert isinstance(v, int) and v >= 0
    else:
        assert -1.0 <= v <= 1.0
