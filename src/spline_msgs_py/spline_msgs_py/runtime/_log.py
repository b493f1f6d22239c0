"""rclpy-shaped logger and clock for the Cyclone adapter.

Log lines go to stderr in rcutils' default format
``[INFO] [1700000000.123456789] [node_name]: message``.  ``throttle_duration_sec``
(per call site, steady clock), ``once`` and ``skip_first`` behave as in rclpy.

A log write that fails (disk full under a redirected stderr, a closed pipe) never reaches the
caller: the record is dropped and counted (:func:`dropped_records`), and one note naming the
error goes to the process's original stderr, once. :func:`protect_std_streams` gives
``print()`` on ``sys.stdout`` / ``sys.stderr`` the same behaviour (:func:`dropped_writes`), so
that a node's control loop and final report never die of a full log disk.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, Callable

__all__ = [
    "LoggingSeverity", "Logger", "Time", "Duration", "Clock", "ClockType", "set_default_level",
    "dropped_records", "dropped_writes", "protect_std_streams",
]


class LoggingSeverity:
    """Severity levels (values as rcutils)."""

    UNSET = 0
    DEBUG = 10
    INFO = 20
    WARN = 30
    ERROR = 40
    FATAL = 50


_LEVELS = {"debug": 10, "info": 20, "warn": 30, "warning": 30, "error": 40, "fatal": 50}
_NAMES = {10: "DEBUG", 20: "INFO", 30: "WARN", 40: "ERROR", 50: "FATAL"}
_default_level = [LoggingSeverity.INFO]
_named_levels: dict[str, int] = {}
_lock = threading.Lock()
_dropped = {"records": 0, "writes": 0}
_noted = [False]


def dropped_records() -> int:
    """Log records of this process dropped because writing them failed."""
    return _dropped["records"]


def dropped_writes() -> int:
    """Failed ``write``/``flush`` calls on streams wrapped by :func:`protect_std_streams`."""
    return _dropped["writes"]


def _note_failure(what: str, exc: BaseException) -> None:
    """Count a failed write; the first one is reported on the original stderr (once: if that
    fails too there is nowhere left to say it)."""
    _dropped[what] += 1
    if _noted[0]:
        return
    _noted[0] = True
    target = sys.__stderr__
    if target is None:
        return
    try:
        target.write(f"[WARN] logging: a write failed ({exc}); dropping log output while it fails, "
                     "the program goes on\n")
        target.flush()
    except (OSError, ValueError):
        pass


class _SafeStream:
    """A text stream whose ``write``/``flush`` never raise ``OSError`` (the data is dropped and
    counted); everything else is the wrapped stream's."""

    def __init__(self, stream: Any) -> None:
        object.__setattr__(self, "_stream", stream)

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except (OSError, ValueError) as exc:  # ValueError: the stream was closed
            _note_failure("writes", exc)
            return len(text)

    def writelines(self, lines: Any) -> None:
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except (OSError, ValueError) as exc:
            _note_failure("writes", exc)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._stream, name, value)


def protect_std_streams() -> None:
    """Wrap ``sys.stdout`` and ``sys.stderr`` so that a failing write (``ENOSPC`` on a log file,
    a closed pipe) drops the text instead of raising in the caller. Idempotent."""
    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is not None and not isinstance(stream, _SafeStream):
            setattr(sys, name, _SafeStream(stream))


def parse_level(text: str | int) -> int:
    """``"debug"``/``"INFO"``/20 -> 20.  Raises ValueError naming the level."""
    if isinstance(text, int):
        return text
    try:
        return _LEVELS[text.lower()]
    except KeyError:
        raise ValueError(f"log level {text!r}: expected one of {sorted(set(_LEVELS))}") from None


def set_default_level(level: str | int, logger: str = "") -> None:
    """Set the level of every logger (``logger=""``) or of one named logger."""
    if logger:
        _named_levels[logger] = parse_level(level)
    else:
        _default_level[0] = parse_level(level)


class Logger:
    """Named logger with rclpy's call signature (``info(msg, throttle_duration_sec=1.0)``)."""

    def __init__(self, name: str, sink: Callable[[str], Any] | None = None) -> None:
        self.name = name
        self._level = LoggingSeverity.UNSET
        self._sink = sink
        self._throttle: dict[Any, int] = {}
        self._once: set[Any] = set()
        self._first: set[Any] = set()

    def get_child(self, name: str) -> "Logger":
        return Logger(f"{self.name}.{name}" if self.name else name, self._sink)

    def set_level(self, level: str | int) -> None:
        self._level = parse_level(level)

    def get_effective_level(self) -> int:
        if self._level != LoggingSeverity.UNSET:
            return self._level
        return _named_levels.get(self.name, _default_level[0])

    def is_enabled_for(self, severity: int) -> bool:
        return severity >= self.get_effective_level()

    def log(self, message: Any, severity: int, *, throttle_duration_sec: float | None = None,
            once: bool = False, skip_first: bool = False, **_ignored: Any) -> bool:
        """Emit ``message`` at ``severity``; returns True if it was printed."""
        if severity < self.get_effective_level():
            return False
        if once or throttle_duration_sec or skip_first:
            frame = sys._getframe(2)
            site = (frame.f_code.co_filename, frame.f_lineno)
            if once:
                if site in self._once:
                    return False
                self._once.add(site)
            if skip_first and site not in self._first:
                self._first.add(site)
                return False
            if throttle_duration_sec:
                now = time.monotonic_ns()
                last = self._throttle.get(site)
                if last is not None and now - last < throttle_duration_sec * 1e9:
                    return False
                self._throttle[site] = now
        stamp = time.time_ns()
        line = f"[{_NAMES.get(severity, severity)}] [{stamp // 10**9}.{stamp % 10**9:09d}] [{self.name}]: {message}"
        try:
            if self._sink is not None:
                self._sink(line)
            else:
                with _lock:
                    stream = sys.stderr
                    if isinstance(stream, _SafeStream):  # count records, not writes
                        stream = stream._stream
                    print(line, file=stream, flush=True)
        except (OSError, ValueError) as exc:  # disk full, closed stream: drop it, go on
            _note_failure("records", exc)
            return False
        return True

    def debug(self, message: Any, **kw: Any) -> bool:
        return self.log(message, LoggingSeverity.DEBUG, **kw)

    def info(self, message: Any, **kw: Any) -> bool:
        return self.log(message, LoggingSeverity.INFO, **kw)

    def warning(self, message: Any, **kw: Any) -> bool:
        return self.log(message, LoggingSeverity.WARN, **kw)

    warn = warning

    def error(self, message: Any, **kw: Any) -> bool:
        return self.log(message, LoggingSeverity.ERROR, **kw)

    def fatal(self, message: Any, **kw: Any) -> bool:
        return self.log(message, LoggingSeverity.FATAL, **kw)


class ClockType:
    """Clock kinds (as ``rclpy.clock.ClockType``)."""

    ROS_TIME = 1
    SYSTEM_TIME = 2
    STEADY_TIME = 3


class Duration:
    """A signed duration in nanoseconds (``rclpy.duration.Duration`` shape)."""

    __slots__ = ("nanoseconds",)

    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0) -> None:
        self.nanoseconds = int(round(seconds * 1e9)) + int(nanoseconds)

    def to_msg(self) -> Any:
        from spline_msgs_py.msg import Duration as DurationMsg

        sec, nsec = divmod(self.nanoseconds, 10**9)
        return DurationMsg(sec=sec, nanosec=nsec)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Duration) and other.nanoseconds == self.nanoseconds

    def __lt__(self, other: "Duration") -> bool:
        return self.nanoseconds < other.nanoseconds

    def __repr__(self) -> str:
        return f"Duration(nanoseconds={self.nanoseconds})"


class Time:
    """A point in time in nanoseconds of a clock (``rclpy.time.Time`` shape)."""

    __slots__ = ("nanoseconds", "clock_type")

    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0, clock_type: int = ClockType.ROS_TIME) -> None:
        self.nanoseconds = int(round(seconds * 1e9)) + int(nanoseconds)
        self.clock_type = clock_type

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return divmod(self.nanoseconds, 10**9)

    def to_msg(self) -> Any:
        from spline_msgs_py.msg import Time as TimeMsg

        sec, nsec = divmod(self.nanoseconds, 10**9)
        return TimeMsg(sec=sec, nanosec=nsec)

    @classmethod
    def from_msg(cls, msg: Any, clock_type: int = ClockType.ROS_TIME) -> "Time":
        return cls(nanoseconds=msg.sec * 10**9 + msg.nanosec, clock_type=clock_type)

    def __sub__(self, other: Any) -> Any:
        if isinstance(other, Time):
            return Duration(nanoseconds=self.nanoseconds - other.nanoseconds)
        return Time(nanoseconds=self.nanoseconds - other.nanoseconds, clock_type=self.clock_type)

    def __add__(self, other: Duration) -> "Time":
        return Time(nanoseconds=self.nanoseconds + other.nanoseconds, clock_type=self.clock_type)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Time) and other.nanoseconds == self.nanoseconds

    def __lt__(self, other: "Time") -> bool:
        return self.nanoseconds < other.nanoseconds

    def __le__(self, other: "Time") -> bool:
        return self.nanoseconds <= other.nanoseconds

    def __repr__(self) -> str:
        return f"Time(nanoseconds={self.nanoseconds}, clock_type={self.clock_type})"


class Clock:
    """ROS time: the system clock, or the latest ``/clock`` sample when ``use_sim_time`` is true."""

    def __init__(self, clock_type: int = ClockType.ROS_TIME) -> None:
        self.clock_type = clock_type
        self._sim_ns: int | None = None  # set by the node's /clock subscription

    @property
    def ros_time_is_active(self) -> bool:
        return self._sim_ns is not None

    def now(self) -> Time:
        if self._sim_ns is not None:
            return Time(nanoseconds=self._sim_ns, clock_type=self.clock_type)
        if self.clock_type == ClockType.STEADY_TIME:
            return Time(nanoseconds=time.monotonic_ns(), clock_type=self.clock_type)
        return Time(nanoseconds=time.time_ns(), clock_type=self.clock_type)
