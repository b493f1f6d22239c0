"""The ``spline-stack`` command line."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from spline_msgs_py.bag.errors import BagError
from spline_msgs_py.validate import DEFAULT_MAX_SAMPLES, MAX_SAMPLES_ENV

from .scenario import ScenarioError, list_scenarios, load_scenario
from .errors import StackError
from .sweep.spec import SweepSpecError

__all__ = ["main"]


def _cmd_scenarios(args: argparse.Namespace) -> int:
    for name in list_scenarios():
        scn = load_scenario(name)
        print(f"{name:34s} {', '.join(scn.figures):18s} {scn.description}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .simulate import simulate_to

    scn = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("out") / scn.name
    metrics = simulate_to(scn, out, progress=not args.quiet)
    print(json.dumps({k: v for k, v in metrics.items() if not isinstance(v, dict)}, indent=None))
    print(f"wrote {out}/", file=sys.stderr)
    return 0


def _cmd_launch(args: argparse.Namespace) -> int:
    from .launch import describe_exit, launch

    res = launch(args.scenario, mode=args.mode, duration=args.duration, rate_hz=args.rate,
                 bag=Path(args.bag) if args.bag else None, realtime_priority=args.realtime_priority,
                 backend=args.backend)
    print(json.dumps(res, indent=2))
    codes = ", ".join(f"{name} {describe_exit(rc)}" for name, rc in res["returncodes"].items())
    if res["failed"]:  # every node that failed or was killed, and why (its own error line, if any)
        why = "; ".join(f"{name}: {reason}" for name, reason in res["failed"].items())
        print(f"spline-stack: launch failed: {why} ({codes})", file=sys.stderr)
        return 1
    if res["plant"] is None or res["recorder"] is None:
        if res["interrupted"]:
            print(f"spline-stack: interrupted: {codes}", file=sys.stderr)
            return 0
        print(f"spline-stack: launch failed: no final report from "
              f"{' and '.join(n for n in ('plant', 'recorder') if res[n] is None)} ({codes})", file=sys.stderr)
        return 1
    print(f"spline-stack: done: {codes}", file=sys.stderr)
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .analyze import analyze

    m = analyze(args.bag, args.out or Path("out") / (Path(args.bag).name + "_analysis"))
    print(json.dumps({k: v for k, v in m.items() if k not in ("diagnostics",)}))
    return 0


def _cmd_zero_dynamics(args: argparse.Namespace) -> int:
    from .zero_dynamics_plots import write_zero_dynamics_artifacts

    point = [float(v) for v in args.point.split(",")] if args.point else None
    out = Path(args.out or Path("out") / f"{args.model}_zero_dynamics")
    report = write_zero_dynamics_artifacts(args.model, out, point=point)
    print(json.dumps(report, indent=2, default=str))
    return 0


def lqr_report_for_model(model: str) -> dict:
    """:func:`spline_controller.design.lqr.lqr_report` for a plant model with ``A`` and ``B``."""
    from spline_controller.design.lqr import lqr_report
    from spline_plant.description import describe
    from spline_plant.models import make_model

    desc = describe(make_model(model), model)
    if "A" not in desc.nominal or "B" not in desc.nominal:
        raise ValueError(f"model: {model!r} is not a linear model (no A, B) for the LQR design")
    return lqr_report(desc.get("A"), desc.get("B"), model)


def _cmd_lqr(args: argparse.Namespace) -> int:
    print(json.dumps(lqr_report_for_model(args.model), indent=2))
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from .replay import replay_bag, replay_controller

    if args.controller:
        res = replay_controller(args.bag, args.scenario)
        print(json.dumps(res))
        ok = res["compared"] > 0 and res["max_abs_diff"] <= args.tolerance
        if not ok:
            print(f"spline-stack: controller replay differs (max |du| = {res['max_abs_diff']})", file=sys.stderr)
        return 0 if ok else 1
    print(json.dumps(replay_bag(args.bag, rate=args.rate, wait_subscribers=args.wait_subscribers)))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import SweepEngineError, SweepResultsError, dask_available, load_spec, run_sweep

    if args.workers is not None and args.workers < 0:
        print("spline-stack: sweep: --workers must be >= 0", file=sys.stderr)
        return 2
    spec = load_spec(args.spec)
    if args.workers != 0 and not args.scheduler and not dask_available():
        print("spline-stack: sweep: Dask is not installed; running in this process", file=sys.stderr)
    try:
        summary = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                            progress=not args.quiet, plots=not args.no_plots)
    except (SweepEngineError, SweepResultsError) as exc:
        print(f"spline-stack: sweep: {exc}", file=sys.stderr)
        return 1
    print(json.dumps({"runs": summary["runs"], "status": summary["status"], "engine": summary["engine"]}))
    print(f"wrote {args.out}/", file=sys.stderr)
    return 0


def _cmd_figures(args: argparse.Namespace) -> int:
    from .figures import make_figures

    only = args.only.split(",") if args.only is not None else None
    out = Path(args.out)
    try:
        summary = make_figures(out, only=only, jobs=args.jobs,
                               log=None if args.quiet else (lambda msg: print(msg, file=sys.stderr)))
    except ValueError as exc:
        print(f"spline-stack: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(summary))
    for name, err in summary["failed"].items():
        print(f"spline-stack: figures: {name} failed: {err}", file=sys.stderr)
    print(f"wrote {out / 'index.html'}", file=sys.stderr)
    return 1 if summary["failed"] else 0


def _positive_int(text: str) -> int:
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return int(text)


def _add_max_samples(s: argparse.ArgumentParser) -> None:
    s.add_argument("--max-samples", type=_positive_int, default=None, metavar="N",
                   help=f"refuse runs of more than N samples (default {DEFAULT_MAX_SAMPLES}, or ${MAX_SAMPLES_ENV}; "
                   "passed on to the nodes and workers)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spline-stack", description=__doc__)
    p.add_argument("--debug", action="store_true",
                   help="show the traceback of an expected error (bad input, a failed run) instead of one line")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=_cmd_scenarios)
    s = sub.add_parser("simulate", help="run a scenario in-process; write metrics.json, trajectories, plots")
    s.add_argument("scenario", metavar="NAME_OR_PATH")
    s.add_argument("--out", metavar="DIR", help="output folder (default out/NAME)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_max_samples(s)
    s.set_defaults(func=_cmd_simulate)
    s = sub.add_parser("launch", help="run a scenario as plant/controller/reference processes + recorder")
    s.add_argument("scenario", metavar="NAME_OR_PATH")
    s.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    s.add_argument("--duration", type=float, default=0.0, help="run length [s] (default: the scenario's)")
    s.add_argument("--rate", type=float, default=0.0, help="realtime rate [Hz] (default: the scenario's)")
    s.add_argument("--bag", metavar="DIR", help="recording folder (default bags/NAME_MODE_TIME)")
    s.add_argument("--realtime-priority", type=int, default=0, metavar="P",
                   help="SCHED_FIFO priority for the loop nodes (root or CAP_SYS_NICE; 0 = normal scheduling)")
    s.add_argument("--backend", choices=("rclpy", "cyclone"), default=None,
                   help="middleware of every node (default: rclpy where importable, else the Cyclone adapter)")
    _add_max_samples(s)
    s.set_defaults(func=_cmd_launch)
    s = sub.add_parser("analyze", help="metrics.json and plots from a recording (same fields as simulate)")
    s.add_argument("bag", metavar="BAG")
    s.add_argument("--out", metavar="DIR")
    s.set_defaults(func=_cmd_analyze)
    from spline_msgs_py.bag.cli import add_bag_commands

    b = sub.add_parser("bag", help="bag tools: info, recover")
    add_bag_commands(b.add_subparsers(dest="bag_command", required=True))
    s = sub.add_parser("zero-dynamics", help="relative degree, zero dynamics, Jacobian, eigenvalues, phase portrait")
    s.add_argument("model")
    s.add_argument("--point", help="comma-separated state at which to linearise (default: the model's)")
    s.add_argument("--out", metavar="DIR")
    s.set_defaults(func=_cmd_zero_dynamics)
    s = sub.add_parser("lqr", help="LQR gain, closed-loop poles and the Lyapunov matrix P as JSON")
    s.add_argument("model", nargs="?", default="aircraft_linear")
    s.set_defaults(func=_cmd_lqr)
    s = sub.add_parser("replay", help="publish a recording with its timing, or re-run its controller offline")
    s.add_argument("bag", metavar="BAG")
    s.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    s.add_argument("--wait-subscribers", type=int, default=0, help="wait for this many subscribers per topic")
    s.add_argument("--controller", action="store_true",
                   help="offline: feed recorded states/references to the controller, compare commands")
    s.add_argument("--scenario", help="with --controller: use this scenario instead of the bag's")
    s.add_argument("--tolerance", type=float, default=1e-9, help="with --controller: allowed max |du|")
    s.set_defaults(func=_cmd_replay)
    s = sub.add_parser("sweep", help="Monte Carlo or grid sweep of a scenario, on Dask or in-process (docs/sweeps.md)")
    s.add_argument("spec", metavar="SPEC.yaml")
    s.add_argument("--out", metavar="DIR", required=True, help="results folder (runs.csv, summary.json, plots)")
    s.add_argument("--workers", type=int, default=None, metavar="N",
                   help="embedded Dask LocalCluster of N processes (default: the core count); 0 = in this process")
    s.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:port)")
    s.add_argument("--resume", action="store_true", help="skip the runs already in DIR/runs.csv")
    s.add_argument("--no-plots", action="store_true", help="write runs.csv and summary.json only")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_max_samples(s)
    s.set_defaults(func=_cmd_sweep)
    s = sub.add_parser("figures", help="regenerate the seed's figures by number (fig_6_9.png, ...) and index.html")
    s.add_argument("--out", metavar="DIR", required=True, help="output folder")
    s.add_argument("--only", metavar="NAMES", help="comma-separated figure names, e.g. fig_6_9,fig_2_2")
    s.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: core count)")
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.set_defaults(func=_cmd_figures)
    for register in _EXTRA_COMMANDS:
        register(sub)
    return p


_EXTRA_COMMANDS: list = []


def main(argv: list[str] | None = None) -> int:
    """Run one command. Expected errors (bad input: exit 2; a failed run or read: exit 1) are one
    line on stderr, or their traceback with ``--debug``; anything else is a bug and shows its
    traceback."""
    args = build_parser().parse_args(argv)
    if getattr(args, "max_samples", None) is not None:  # the environment reaches the nodes and workers
        os.environ[MAX_SAMPLES_ENV] = str(args.max_samples)
    try:
        return int(args.func(args) or 0)
    except (ScenarioError, BagError, StackError) as exc:
        if args.debug:
            raise
        if isinstance(exc, SweepSpecError):
            line, code = f"sweep spec error: {exc}", 2
        elif isinstance(exc, ScenarioError):
            line, code = f"scenario error: {exc}", 2
        elif isinstance(exc, BagError):  # a missing, damaged or foreign bag
            from spline_msgs_py.bag.cli import error_line

            line, code = error_line(exc), exc.exit_code
        else:
            line, code = str(exc), 2 if isinstance(exc, ValueError) else 1
        print(f"spline-stack: {line}", file=sys.stderr)
        return code
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
