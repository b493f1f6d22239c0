"""The ``spline-stack`` command line."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from spline_plant.scenario import ScenarioError, list_scenarios, load_scenario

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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spline-stack", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=_cmd_scenarios)
    s = sub.add_parser("simulate", help="run a scenario in-process; write metrics.json, trajectories, plots")
    s.add_argument("scenario", metavar="NAME_OR_PATH")
    s.add_argument("--out", metavar="DIR", help="output folder (default out/NAME)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_simulate)
    for register in _EXTRA_COMMANDS:
        register(sub)
    return p


_EXTRA_COMMANDS: list = []


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(f"spline-stack: scenario error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
