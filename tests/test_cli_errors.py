"""The command line's contract for expected errors: one line on stderr and exit code 2 (bad
input) or 1 (a failed run or read); ``--debug`` shows the traceback instead; the input is left
as it was."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "spline_stack.cli"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)


@pytest.fixture
def existing_bag(tmp_path: Path) -> Path:
    bag = tmp_path / "taken"
    bag.mkdir()
    (bag / "keep.txt").write_text("mine")
    return bag


def test_launch_into_an_existing_bag_is_one_line_exit_2_and_overwrites_nothing(existing_bag: Path) -> None:
    p = _run("launch", "intro_spline_adaptive", "--bag", str(existing_bag), "--duration", "1")
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "already exists" in p.stderr and "Traceback" not in p.stderr
    assert sorted(x.name for x in existing_bag.iterdir()) == ["keep.txt"]
    assert (existing_bag / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize("args, code, words", [
    (("simulate", "no_such_scenario"), 2, "no scenario 'no_such_scenario'"),
    (("analyze", "/nonexistent/bag"), 2, "no such bag folder"),
])
def test_expected_errors_are_one_line_and_debug_shows_the_traceback(args, code, words) -> None:
    p = _run(*args)
    assert p.returncode == code, p.stderr
    assert p.stderr.count("\n") == 1 and words in p.stderr and "Traceback" not in p.stderr
    d = _run("--debug", *args)
    assert d.returncode != 0
    assert "Traceback" in d.stderr and words in d.stderr
