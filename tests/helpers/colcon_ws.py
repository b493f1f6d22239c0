"""A colcon workspace of the four packages, and node processes started as ``ros2 run`` starts them.

``ros2 run <pkg> <exe>`` executes ``<install>/<pkg>/lib/<pkg>/<exe>`` in the environment of a
sourced ``install/setup.sh``; :func:`sourced` builds exactly that command line, so a test runs
the installed entry points, with the installed modules, without ``ros2cli``.
"""

from __future__ import annotations

import os
import queue
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("spline_msgs_py", "spline_plant", "spline_controller", "spline_stack")
#: Lines of Python's import trace (``PYTHONVERBOSE=1``), left out of error messages.
_VERBOSE = re.compile(r"^(# |import |Processing |Adding directory|Skipping line|\s*$)")


def colcon_executable() -> str | None:
    """``colcon`` next to this interpreter (the project's venv), else the one on ``PATH``."""
    here = Path(sys.executable).parent / "colcon"
    return str(here) if here.exists() else shutil.which("colcon")


@dataclass
class Workspace:
    root: Path

    @property
    def install(self) -> Path:
        return self.root / "install"

    def executable(self, package: str, name: str) -> Path:
        """What ``ros2 run package name`` executes."""
        return self.install / package / "lib" / package / name


def clean_env(**extra: str) -> dict[str, str]:
    """This process's environment without any sourced ROS 2 / colcon workspace or backend choice."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH", "PYTHONPATH",
                        "SPLINE_STACK_BACKEND", "CYCLONEDDS_URI", "RMW_IMPLEMENTATION")}
    env.update(extra)
    return env


def build(root: Path, timeout: float = 600.0) -> tuple[Workspace, subprocess.CompletedProcess]:
    """``colcon build`` of ``src/`` into ``root/build`` and ``root/install`` (logs in ``root/log``)."""
    colcon = colcon_executable()
    if colcon is None:
        raise FileNotFoundError("colcon is not installed (colcon-core and colcon-ros)")
    root.mkdir(parents=True, exist_ok=True)
    cmd = [colcon, "--log-base", str(root / "log"), "build", "--base-paths", str(REPO / "src"),
           "--build-base", str(root / "build"), "--install-base", str(root / "install"),
           "--event-handlers", "console_direct-"]
    # an own COLCON_HOME: no user defaults.yaml (e.g. symlink-install) changes what is built
    env = clean_env(COLCON_HOME=str(root / "colcon_home"))
    env.pop("COLCON_DEFAULTS_FILE", None)
    res = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=timeout, env=env)
    return Workspace(root), res


def sourced(ws: Workspace, *argv: str | os.PathLike) -> list[str]:
    """``sh -c '. install/setup.sh && exec argv...'``."""
    return ["sh", "-c", '. "$0/setup.sh" && exec "$@"', str(ws.install), *map(str, argv)]


def ros_env(domain_id: int | None = None, **extra: str) -> dict[str, str]:
    """Fast DDS on loopback only, an own random domain in [150, 229], unbuffered output."""
    return clean_env(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                     ROS_DOMAIN_ID=str(domain_id if domain_id is not None else random.randint(150, 229)),
                     PYTHONUNBUFFERED="1", **extra)


def ros_args(params: dict[str, object]) -> list[str]:
    out = ["--ros-args"]
    for k, v in params.items():
        out += ["-p", f"{k}:={v}"]
    return out


class Node:
    """An installed node executable, started in a sourced shell; stdout lines are events."""

    def __init__(self, ws: Workspace, package: str, exe: str, params: dict[str, object], env: dict[str, str],
                 log: Path) -> None:
        self.name = exe
        self.log = log
        self._err = open(log, "w")  # noqa: SIM115 - closed in wait()
        self.proc = subprocess.Popen(sourced(ws, ws.executable(package, exe), *ros_args(params)),
                                     stdout=subprocess.PIPE, stderr=self._err, text=True, env=env,
                                     start_new_session=True)
        self.output: list[str] = []
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.output.append(line)
            self._lines.put(line)
        self._lines.put(None)

    def stderr(self, limit: int = 3000) -> str:
        """The end of stderr, without the ``PYTHONVERBOSE`` import trace."""
        if not self._err.closed:
            self._err.flush()
        lines = [line for line in self.log.read_text().splitlines(keepends=True) if not _VERBOSE.match(line)]
        return "".join(lines)[-limit:]

    def expect(self, prefix: str, timeout: float) -> str:
        """The next stdout line starting with ``prefix`` (fails on exit or timeout, with stderr)."""
        end = time.monotonic() + timeout
        while True:
            try:
                line = self._lines.get(timeout=max(end - time.monotonic(), 0.0))
            except queue.Empty:
                raise AssertionError(f"{self.name}: no {prefix!r} line within {timeout} s; stdout {self.output[-5:]}; "
                                     f"stderr:\n{self.stderr()}") from None
            if line is None:
                self.proc.wait(10)
                raise AssertionError(f"{self.name} exited ({self.proc.returncode}) before {prefix!r}; "
                                     f"stdout {self.output[-5:]}; stderr:\n{self.stderr()}")
            if line.startswith(prefix):
                return line

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            if self.proc.poll() is not None:
                self._err.close()

    def stop(self, timeout: float = 20.0) -> int:
        """SIGINT (what Ctrl-C in ``ros2 run`` sends) and the exit code; kill -9 after ``timeout``."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"{self.name} did not exit within {timeout} s of SIGINT; "
                                 f"stderr:\n{self.stderr()}") from None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        self._err.close()
