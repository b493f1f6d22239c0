"""File layout of a rosbag2 MCAP bag directory, the directory lock and atomic writes.

A bag directory ``<dir>/`` named ``<stem>`` holds ``metadata.yaml`` and the data files
``<stem>_0.mcap``, ``<stem>_1.mcap``, ... (rosbag2's naming for split bags).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
from pathlib import Path

from .errors import BagInUseError

try:  # POSIX only; on other systems the lock is a no-op.
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "METADATA_FILE",
    "TEMP_SUFFIX",
    "DirectoryLock",
    "atomic_write_text",
    "data_file_name",
    "fsync_directory",
    "list_data_files",
    "stale_temp_files",
]

METADATA_FILE = "metadata.yaml"
#: Suffix of every temporary file this package writes before an ``os.replace``.
TEMP_SUFFIX = ".spline-tmp"

_DATA_FILE_RE = re.compile(r"^(?P<stem>.+)_(?P<index>\d+)\.mcap$")


def data_file_name(stem: str, index: int) -> str:
    """Name of split file ``index`` of the bag ``stem`` (rosbag2: ``<stem>_<index>.mcap``)."""
    return f"{stem}_{index}.mcap"


def list_data_files(directory: Path) -> list[Path]:
    """All ``*.mcap`` files of a bag directory, ordered by split index, then name.

    Files not following the ``<stem>_<index>.mcap`` pattern sort after the indexed ones.
    """
    found: list[tuple[int, int, str, Path]] = []
    for path in directory.iterdir():
        if not path.is_file() or path.suffix != ".mcap":
            continue
        match = _DATA_FILE_RE.match(path.name)
        if match is None:
            found.append((1, 0, path.name, path))
        else:
            found.append((0, int(match["index"]), path.name, path))
    found.sort(key=lambda item: item[:3])
    return [item[3] for item in found]


def stale_temp_files(directory: Path) -> list[Path]:
    """Temporary files left by an interrupted atomic write in ``directory``."""
    return sorted(p for p in directory.iterdir() if p.is_file() and p.name.endswith(TEMP_SUFFIX))


def fsync_directory(directory: Path) -> None:
    """``fsync`` a directory so that renames and creations in it are durable."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_text(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` atomically: write a temp file, fsync, ``os.replace``.

    A reader (or a crash) sees either the old complete file or the new complete file.
    """
    tmp = path.with_name(f".{path.name}{TEMP_SUFFIX}")
    with open(tmp, "w", encoding="utf-8") as stream:
        stream.write(text)
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(tmp, path)
    fsync_directory(path.parent)


class DirectoryLock:
    """Exclusive, non-blocking ``flock`` on a bag directory.

    The writer holds it for its whole life; :func:`~spline_msgs_py.bag.recover` takes it
    briefly, so recovery refuses to touch a bag that a live process is still writing. The
    kernel drops the lock when the holder dies (also on ``kill -9``).

    Parameters
    ----------
    directory : Path
        Existing bag directory.
    """

    def __init__(self, directory: Path) -> None:
        self._directory = directory
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock; raise :class:`BagInUseError` when another holder has it."""
        if self._fd is not None or fcntl is None:
            return
        fd = os.open(self._directory, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise BagInUseError(self._directory) from None
            raise
        self._fd = fd

    def release(self) -> None:
        """Drop the lock (idempotent)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)

    def __enter__(self) -> DirectoryLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
