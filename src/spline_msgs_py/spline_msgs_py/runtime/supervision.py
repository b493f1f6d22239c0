"""A node started by a supervisor (``spline-stack launch``) stops when the supervisor is gone.

The supervisor puts its pid in ``SPLINE_STACK_SUPERVISOR_PID`` of each node's environment. A
node that finds it (:func:`attach`, called by :func:`spline_msgs_py.runtime.run` once the
runtime's SIGINT/SIGTERM handlers are installed):

* asks the kernel for SIGTERM when its parent exits (``prctl(PR_SET_PDEATHSIG)``, Linux), which
  the runtime's handler turns into the same orderly stop as SIGINT (final diagnostics, final
  report, the recorder's bag finalised);
* checks that its parent is still that pid (a supervisor that died between the fork and the
  ``prctl`` call sent no signal), and keeps checking every ``POLL_S`` from a daemon thread (the
  fallback where ``prctl`` is not available);
* once the parent is gone, points its stdout at ``/dev/null`` before it stops: the pipe the
  supervisor read is broken, and the final report line would otherwise raise
  ``BrokenPipeError`` in the middle of the shutdown.

Without the variable (a node started by hand, ``ros2 run``) nothing changes. The nodes run in
their own session (``start_new_session``), so a Ctrl-C in the launcher's terminal reaches only the
launcher, which then stops the nodes in order; the parent-death signal does not depend on the
session.
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
from typing import Callable

__all__ = ["SUPERVISOR_ENV", "POLL_S", "attach", "supervisor_pid", "parent_gone"]

#: Environment variable holding the supervising launcher's pid.
SUPERVISOR_ENV = "SPLINE_STACK_SUPERVISOR_PID"
#: Period [s] of the parent check (the fallback to the parent-death signal).
POLL_S = 0.2
_PR_SET_PDEATHSIG = 1


def supervisor_pid(environ: "dict[str, str] | os._Environ[str] | None" = None) -> int | None:
    """The supervisor's pid from the environment, or None (no supervisor, or not a pid)."""
    raw = (os.environ if environ is None else environ).get(SUPERVISOR_ENV, "").strip()
    try:
        pid = int(raw)
    except ValueError:
        return None
    return pid if pid > 1 else None


def parent_gone(expected: int) -> bool:
    """True once this process's parent is no longer ``expected`` (it exited: we were re-parented)."""
    return os.getppid() != expected


def _set_pdeathsig(sig: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _prog() -> str:
    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "node"


def _silence_stdout() -> None:
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, 1)
        os.close(fd)
    except OSError:
        pass


def attach(request_shutdown: Callable[[], None]) -> bool:
    """Tie this process to its supervisor, if it has one; True if it has.

    ``request_shutdown`` is called (from the signal handler or the watch thread) once the
    supervisor is gone; it must be thread- and signal-safe (the runtime's is).
    """
    expected = supervisor_pid()
    if expected is None:
        return False
    stopped = threading.Event()

    def stop() -> None:
        if not stopped.is_set():
            stopped.set()
            _silence_stdout()
            try:  # a plain write: safe inside a signal handler (no buffered stream re-entered)
                os.write(2, f"{_prog()}: supervisor (pid {expected}) is gone: stopping\n".encode())
            except OSError:
                pass
            request_shutdown()

    if threading.current_thread() is threading.main_thread():
        previous = signal.getsignal(signal.SIGTERM)

        def on_sigterm(signum, frame):  # noqa: ANN001
            if parent_gone(expected):  # the death signal (the kernel re-parents before it sends it)
                stop()
            elif callable(previous):
                previous(signum, frame)
            else:
                request_shutdown()

        signal.signal(signal.SIGTERM, on_sigterm)
        _set_pdeathsig(signal.SIGTERM)
    if parent_gone(expected):
        stop()
        return True

    def watch() -> None:
        while not stopped.wait(POLL_S):
            if parent_gone(expected):
                stop()

    threading.Thread(target=watch, name="supervisor-watch", daemon=True).start()
    return True
