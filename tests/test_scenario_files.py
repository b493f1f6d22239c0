"""Scenario files: the search path, the typed shared sections, and the owners' typed sections."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from spline_controller.config import ControllerConfig, ReferenceConfig
from spline_msgs_py.scenario import (
    SCENARIO_PATH_ENV, ScenarioError, load_document, parse_document, scenario_path, shipped_dir,
)
from spline_plant.config import PlantConfig
from spline_stack.scenario import load_scenario, parse_scenario

MINIMAL = {
    "name": "tiny",
    "plant": {"model": "scalar_affine"},
    "reference": {"type": "constant", "order": 1, "values": [0.5]},
    "controller": {"type": "scalar_tracking", "params": {"lam": 2.0}},
    "timing": {"dt": 0.01, "duration": 1.0},
}


def _write(d: Path, name: str, data: dict) -> Path:
    p = d / f"{name}.yaml"
    p.write_text(yaml.safe_dump({**data, "name": name}))
    return p


def test_a_name_is_found_in_the_parameter_dirs_then_the_environment_then_cwd_then_shipped(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    a, b, cwd = tmp_path / "a", tmp_path / "b", tmp_path / "cwd"
    for d in (a, b, cwd):
        d.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv(SCENARIO_PATH_ENV, str(b))
    shipped = scenario_path("intro_spline_adaptive")
    assert shipped.parent == shipped_dir()
    _write(cwd, "intro_spline_adaptive", MINIMAL)
    assert scenario_path("intro_spline_adaptive") == cwd / "intro_spline_adaptive.yaml"
    _write(b, "intro_spline_adaptive", MINIMAL)
    assert scenario_path("intro_spline_adaptive") == b / "intro_spline_adaptive.yaml"
    _write(a, "intro_spline_adaptive", MINIMAL)
    assert scenario_path("intro_spline_adaptive", [a]) == a / "intro_spline_adaptive.yaml"


def test_an_unknown_name_lists_the_directories_searched(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"<name>: no scenario 'nope' in .*" + str(tmp_path)):
        scenario_path("nope", [tmp_path])


def test_a_missing_path_and_bad_yaml_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="no such scenario file"):
        scenario_path(str(tmp_path / "missing.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_document(str(bad))


def test_a_non_utf8_or_deeply_nested_file_is_one_line_and_exit_code_2(tmp_path: Path) -> None:
    import subprocess
    import sys

    latin = tmp_path / "latin.yaml"
    latin.write_bytes(yaml.safe_dump({**MINIMAL, "description": "x"}).encode().replace(b"x", b"\xe9", 1))
    deep = tmp_path / "deep.yaml"
    deep.write_text("name: deep\ndescription: " + "[" * 50_000 + "]" * 50_000 + "\n")
    for path, problem in ((latin, "not UTF-8 text"), (deep, "nested too deeply")):
        with pytest.raises(ScenarioError, match=problem) as err:
            load_document(str(path))
        assert err.value.field == "<file>" and str(path) in str(err.value)
        p = subprocess.run([sys.executable, "-m", "spline_stack.cli", "simulate", str(path), "--quiet",
                            "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        assert p.stderr.count("\n") == 1 and problem in p.stderr and "Traceback" not in p.stderr


def test_shared_sections_are_typed_and_owned_sections_are_copies() -> None:
    doc = parse_document(copy.deepcopy(MINIMAL))
    assert doc.timing is not None and doc.realtime is not None
    assert (doc.timing.dt, doc.timing.duration, doc.timing.substeps, doc.timing.n_steps) == (0.01, 1.0, 1, 100)
    assert doc.realtime.rate_hz == pytest.approx(100.0)
    assert doc.realtime.command_timeout is None and doc.realtime.safe_command is None
    plant = doc.section("plant")
    plant["model"] = "changed"
    assert doc.section("plant")["model"] == "scalar_affine"  # the document does not change
    with pytest.raises(KeyError):
        doc.section("timing")  # shared sections are typed fields, not raw mappings


@pytest.mark.parametrize("patch, field", [
    ({"timing": {"dt": -1.0, "duration": 1.0}}, "timing.dt"),
    ({"timing": {"dt": 0.3, "duration": 1.0}}, "timing.duration"),
    ({"timing": {"duration": 1.0}}, "timing.dt"),
    ({"realtime": {"rate_hz": 0}}, "realtime.rate_hz"),
    ({"realtime": {"safe_command": ["x"]}}, "realtime.safe_command[0]"),
    ({"realtime": {"speed": 1}}, "realtime.speed"),
    ({"settle_time": 5.0}, "settle_time"),
    ({"colour": "red"}, "colour"),
    ({"name": "two words"}, "name"),
])
def test_bad_shared_fields_are_named(patch: dict, field: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        parse_document({**copy.deepcopy(MINIMAL), **patch})
    assert exc.value.field == field


@pytest.mark.parametrize("section, value, field", [
    ("plant", {"params": {}}, "plant.model"),
    ("plant", {"model": "scalar_affine", "x0": "a"}, "plant.x0[0]"),
    ("plant", {"model": "scalar_affine", "mass": 1}, "plant.mass"),
    ("reference", {"order": 1}, "reference.type"),
    ("reference", {"type": "constant", "order": -1}, "reference.order"),
    ("controller", {"params": {}}, "controller.type"),
    ("controller", {"type": "scalar_tracking", "params": [1]}, "controller.params"),
    ("controller", {"type": "scalar_tracking", "gains": {}}, "controller.gains"),
])
def test_bad_owned_fields_are_named_by_their_owners(section: str, value: dict, field: str) -> None:
    parser = {"plant": PlantConfig, "reference": ReferenceConfig, "controller": ControllerConfig}[section]
    with pytest.raises(ScenarioError) as exc:
        parser.parse(value)
    assert exc.value.field == field
    with pytest.raises(ScenarioError) as exc:  # and through the whole file
        parse_scenario({**copy.deepcopy(MINIMAL), section: value})
    assert exc.value.field == field


def test_the_reference_order_is_read_in_one_place() -> None:
    scn = load_scenario("slosh_siso_seed_sin")
    assert scn.reference.order == scn.build_reference().order == 4
    assert parse_scenario(copy.deepcopy(MINIMAL)).reference.order == 1
    no_order = copy.deepcopy(MINIMAL)
    del no_order["reference"]["order"]
    assert parse_scenario(no_order).reference.order == parse_scenario(no_order).build_reference().order == 2


def test_realtime_defaults_reach_the_node_config(tmp_path: Path) -> None:
    """``realtime.command_timeout`` and ``safe_command`` are typed, not only key-checked."""
    data = {**copy.deepcopy(MINIMAL), "realtime": {"rate_hz": 50, "command_timeout": 0.1, "safe_command": [0.25]}}
    doc = load_document(str(_write(tmp_path, "rt", data)))
    assert doc.realtime.rate_hz == 50 and doc.realtime.command_timeout == 0.1
    assert doc.realtime.safe_command == (0.25,)


def test_every_shipped_scenario_loads_typed() -> None:
    from spline_msgs_py.scenario import list_scenarios

    names = list_scenarios()
    assert len(names) > 30
    for name in names:
        scn = load_scenario(name)
        if scn.kind == "closed_loop":
            assert scn.plant.model and scn.controller.type and scn.reference.type
            assert scn.dt > 0 and scn.duration > 0


def test_a_shorter_run_of_a_scenario_is_validated_again() -> None:
    scn = load_scenario("intro_spline_adaptive")
    short = scn.replace(duration=1.0)
    assert (short.duration, short.dt, short.name) == (1.0, scn.dt, scn.name)
    assert short.settle_time == 0.5  # the scenario's 50 s no longer fits: half the run
    assert scn.replace(duration=2.0, settle_time=0.25).settle_time == 0.25
    assert scn.duration == 100.0  # the original is unchanged
    with pytest.raises(ScenarioError, match="timing.duration: must be a multiple"):
        scn.replace(duration=1.0005)
    with pytest.raises(TypeError, match="unknown field"):
        scn.replace(rate=3)
