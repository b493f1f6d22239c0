"""Command line: ``python -m spline_msgs_py.bag {recover,info} DIR``.

Expected failures (a damaged, foreign or missing bag: every :class:`~.errors.BagError`) print
one line on stderr and exit with :attr:`~.errors.BagError.exit_code` (1, or 2 for bad input);
anything else is a bug and keeps its traceback.

The stack's CLI reuses it: ``add_bag_commands(subparsers)`` adds the same sub-commands to an
existing :mod:`argparse` parser (``spline-stack bag recover DIR``), or call ``main(argv)``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from .errors import BagError
from .reader import summary
from .recover import recover

__all__ = ["add_bag_commands", "build_parser", "error_line", "main"]


def _cmd_recover(args: argparse.Namespace) -> int:
    report = recover(args.directory, force=args.force)
    if args.json:
        print(json.dumps(report.as_dict(), indent=2))
    else:
        print(report.describe())
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    info = summary(args.directory)
    data: dict[str, Any] = {
        "directory": str(info.directory),
        "rosbag2_version": info.rosbag2_version,
        "ros_distro": info.ros_distro,
        "message_count": info.message_count,
        "start_ns": info.start_ns,
        "end_ns": info.end_ns,
        "duration_s": info.duration_ns * 1e-9,
        "files": [vars(f) for f in info.files],
        "topics": {
            n: {"type": t.type_name, "count": t.message_count} for n, t in info.topics.items()
        },
        "metadata": info.metadata,
        "unlisted_files": list(info.unlisted_files),
        "needs_recovery": info.needs_recovery,
    }
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"bag {info.directory} (rosbag2 v{info.rosbag2_version}, {info.ros_distro})")
    print(f"  messages: {info.message_count}, duration {info.duration_ns * 1e-9:.3f} s")
    for f in info.files:
        print(f"  file {f.path}: {f.message_count} messages")
    for name, t in info.topics.items():
        print(f"  topic {name} [{t.type_name}]: {t.message_count}")
    for key, value in info.metadata.items():
        print(f"  metadata {key} = {value!r}")
    if info.needs_recovery:
        print(f"  NEEDS RECOVERY: unlisted files {list(info.unlisted_files)}; run `recover`")
    return 0


def add_bag_commands(subparsers: Any) -> None:
    """Add ``recover`` and ``info`` to an ``argparse`` sub-parser group."""
    p = subparsers.add_parser(
        "recover",
        help="repair a bag whose writer was killed or whose files are damaged; idempotent",
        description="Rewrite every unfinished or damaged MCAP file with every message of every "
        "intact chunk (the original is kept as NAME.orig), report what was lost, and "
        "regenerate metadata.yaml. Refuses a bag whose writer is still running, and a folder "
        "that is not a bag of ours unless --force.",
    )
    p.add_argument("directory", help="bag directory")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument(
        "--force",
        action="store_true",
        help="also recover a folder that is not a bag of ours (no rosbag2 metadata.yaml, "
        "MCAP files of another profile)",
    )
    p.set_defaults(func=_cmd_recover)
    p = subparsers.add_parser("info", help="per-topic counts, time range and run metadata")
    p.add_argument("directory", help="bag directory, or one .mcap file")
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.set_defaults(func=_cmd_info)


def build_parser(prog: str = "python -m spline_msgs_py.bag") -> argparse.ArgumentParser:
    """The stand-alone parser."""
    parser = argparse.ArgumentParser(prog=prog, description="rosbag2 MCAP bag tools")
    add_bag_commands(parser.add_subparsers(dest="command", required=True))
    return parser


def error_line(exc: BagError) -> str:
    """The one line a command line prints for a bag error (newlines folded)."""
    return " ".join(str(exc).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 bag unreadable or unrepairable, 2 bad input)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except BagError as exc:
        print(f"error: {error_line(exc)}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
