#!/usr/bin/env python3
"""Cost of one slosh-controller update (µs), on the states of a real closed-loop run.

Run: ``.venv/bin/python bench/slosh_step.py [--quick] [--repeats N] [--horizon S] [SCENARIO ...]``
(default: ``slosh_siso_sin``, ``slosh_gimbal_track``, ``slosh_multimass_robust`` and the seed-law
demonstration ``slosh_siso_seed_sin``; goals 100 µs for the SISO and 250 µs for the gimbal design).

Method: the scenario is simulated once (shortened to ``--horizon`` seconds) to record the
states and references the controller really sees. One timed repeat is ``reset()`` then
``controller.update`` on every recorded sample (adaptation on, so the laws run); its wall time
divided by the number of updates is the cost per update. One untimed warm-up repeat comes first
(numba's one-off compilation, caches). Printed: median [min-max] and IQR over the repeats
(``bench/_timing.py``).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import Timing, header, measure  # noqa: E402

from spline_controller import _kernels  # noqa: E402
from spline_controller.protocols import evaluate_reference  # noqa: E402
from spline_plant.description import describe
from spline_stack.closed_loop import simulate  # noqa: E402
from spline_stack.scenario import load_scenario  # noqa: E402

GOALS_US = {"slosh_siso_adaptive": 100.0, "slosh_gimbal_adaptive": 250.0}


def bench(name: str, horizon: float, repeats: int) -> tuple[Timing, int, str]:
    """Time ``repeats`` replays of ``name``'s recorded closed loop (``horizon`` seconds).

    Returns the timing of one whole replay, the number of updates in it and the plant model.
    """
    scn = load_scenario(name)
    scn = scn.replace(duration=min(scn.duration, horizon))
    plant = scn.build_plant()
    ref = scn.build_reference()
    ctl = scn.build_controller(describe(plant))
    res = simulate(plant, ctl, ref, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant), substeps=scn.substeps)
    R = evaluate_reference(ref, res.t)
    T = [float(t) for t in res.t]
    X = list(res.x)
    rows = list(R)
    dt = scn.dt
    update = ctl.update

    def replay() -> None:
        ctl.reset()
        for k in range(len(T)):
            update(T[k], dt, X[k], rows[k])

    n = len(T)
    t = measure(replay, repeats=repeats, warmup=1, label=name,
                horizon=f"reset() + {n} updates ({scn.duration:g} s of closed loop at dt = {dt:g} s)")
    return t, n, scn.plant.model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", default=["slosh_siso_sin", "slosh_gimbal_track", "slosh_multimass_robust",
                                                       "slosh_siso_seed_sin"])
    ap.add_argument("--quick", action="store_true", help="2 repeats of a 5 s replay (a smoke test, not figures)")
    ap.add_argument("--repeats", type=int, help="timed repeats per scenario (default 9)")
    ap.add_argument("--horizon", type=float, help="seconds of closed loop to replay (default 20)")
    args = ap.parse_args()
    repeats = args.repeats or (2 if args.quick else 9)
    horizon = args.horizon or (5.0 if args.quick else 20.0)
    header("bench/slosh_step.py", f"numba kernel: {_kernels.HAVE_NUMBA}")
    print(f"\n## Controller update: µs per call, median [min-max] over {repeats} repeats")
    print(f"(one repeat = reset() then update() on every sample of a recorded {horizon:g} s closed-loop run)")
    print("| scenario | model | controller | updates per repeat | µs per update | IQR µs | CPU µs per update | goal µs |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.scenarios:
        t, n, model = bench(name, horizon, repeats)
        kind = load_scenario(name).controller.type
        goal = GOALS_US.get(kind)
        s = 1e6 / n
        print(f"| {name} | {model} | {kind} | {n} | {t.cell(s, 1)} | {t.iqr_cell(s, 1)} | {t.cpu_cell(s, 1)} | "
              f"{f'{goal:.0f}' if goal else '- (demo)'} |", flush=True)


if __name__ == "__main__":
    main()
