"""The controller-update benchmarks still run against today's API (smoke runs: their figures are
printed for reading, never asserted; speed targets live in ``bench/``)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"


@pytest.mark.parametrize("script, args, rows", [
    ("slosh_step.py", ["--quick"], ["slosh_siso_sin", "slosh_gimbal_track", "slosh_multimass_robust"]),
    ("aircraft_step.py", ["--duration", "1", "--repeats", "1"], ["aircraft_nl_all_comp", "aircraft_nl_one_exact"]),
])
def test_benchmark_script_runs_and_prints_a_row_per_scenario(script, args, rows):
    r = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    table = [ln for ln in r.stdout.splitlines() if ln.startswith("| ")]
    for name in rows:
        assert any(ln.startswith(f"| {name} |") for ln in table), (name, r.stdout[-2000:])
