"""Start helper node processes and synchronise with them on their output lines (no sleeps).

A helper prints one line per event (``READY``, ``MATCHED ...``, ``MSG ...``, ``DONE``);
:meth:`NodeProcess.expect` blocks until the next line with a given prefix arrives (or the
process dies / the timeout passes, which fails with the process's stderr).

Every process gets an isolated DDS domain (``ROS_DOMAIN_ID`` random in [150, 229], so
concurrent test runs on one host do not see each other) and no ``CYCLONEDDS_URI``: the
runtime's own loopback-only default is what is exercised.
"""

from __future__ import annotations

import contextlib
import os
import queue
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

HELPERS = Path(__file__).resolve().parent
_rng = random.Random(os.getpid() ^ time.time_ns())


def isolated_env(domain_id: int | None = None, **extra: str) -> dict[str, str]:
    """Environment for a helper process: own domain, runtime's loopback default, Cyclone backend."""
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    env["SPLINE_STACK_DDS"] = "loopback"
    env.setdefault("SPLINE_STACK_BACKEND", "cyclone")
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else _rng.randint(150, 229))
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


class NodeProcess:
    """A helper script run with this interpreter (after ``prefix``, e.g. ``ip netns exec NS``);
    lines of stdout are events."""

    def __init__(self, script: str, *args: str, env: dict[str, str], prefix: Sequence[str] = ()) -> None:
        self.script = script
        self.proc = subprocess.Popen(
            [*prefix, sys.executable, "-u", str(HELPERS / script), *args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._stderr: list[str] = []
        self.seen: list[str] = []
        threading.Thread(target=self._pump_stdout, daemon=True).start()
        self._err_thread = threading.Thread(target=self._pump_stderr, daemon=True)
        self._err_thread.start()

    def _pump_stdout(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.put(line.rstrip("\n"))
        self._lines.put(None)

    def _pump_stderr(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self._stderr.append(line)

    @property
    def stderr(self) -> str:
        return "".join(self._stderr)

    def expect(self, prefix: str, timeout: float = 20.0) -> str:
        """Block until a stdout line starting with ``prefix``; return it (earlier lines go to ``seen``)."""
        end = time.monotonic() + timeout
        while True:
            remaining = end - time.monotonic()
            try:
                line = self._lines.get(timeout=max(remaining, 0.0))
            except queue.Empty:
                raise AssertionError(f"{self.script}: no line starting {prefix!r} within {timeout} s; "
                                     f"stdout so far {self.seen[-5:]}; stderr:\n{self.stderr}") from None
            if line is None:
                self.proc.wait(5)
                self._err_thread.join(5)
                raise AssertionError(f"{self.script} exited ({self.proc.returncode}) before {prefix!r}; "
                                     f"stdout {self.seen[-5:]}; stderr:\n{self.stderr}")
            if line.startswith(prefix):
                return line
            self.seen.append(line)

    def lines(self, prefix: str, count: int, timeout: float = 20.0) -> list[str]:
        """The next ``count`` lines starting with ``prefix``."""
        end = time.monotonic() + timeout
        return [self.expect(prefix, max(end - time.monotonic(), 0.0)) for _ in range(count)]

    def send(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` and wait for the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        return self.wait(timeout)

    def wait(self, timeout: float = 20.0) -> int:
        rc = self.proc.wait(timeout)
        self._err_thread.join(5)
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)

    def __enter__(self) -> "NodeProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        self.kill()


def run_helper(script: str, *args: str, env: dict[str, str], timeout: float = 30.0) -> subprocess.CompletedProcess:
    """Run a helper to completion; returns the CompletedProcess (text stdout/stderr)."""
    return subprocess.run([sys.executable, "-u", str(HELPERS / script), *args], capture_output=True, text=True,
                          env=env, timeout=timeout)


def run_code(code: str, *args: str, env: dict[str, str], timeout: float = 30.0) -> subprocess.CompletedProcess:
    """Run ``python -c code args...`` with ``env``."""
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


def args_after(argv: Sequence[str], flag: str, default: str) -> str:
    """Tiny argv lookup for helpers (they must not consume ``--ros-args``)."""
    argv = list(argv)
    if flag in argv:
        return argv[argv.index(flag) + 1]
    return default


@contextlib.contextmanager
def node_lifetime(node: Any, shutdown: Callable[[], object], *,
                  quiet: tuple[type[BaseException], ...] = ()) -> Iterator[Any]:
    """A helper's ``with`` block around the life of ``node``: afterwards (on an error too) the node
    is destroyed and ``shutdown()`` called.  An exception of a type in ``quiet`` (the
    ``KeyboardInterrupt`` of a SIGINT) ends the block as a normal stop."""
    try:
        yield node
    except quiet:
        pass
    finally:
        node.destroy_node()
        shutdown()
