"""Crash-safe writer of rosbag2-layout MCAP bags (profile ``ros2``, ``ros2msg`` + ``cdr``).

Crash-safety mechanism (see ``docs/recording.md``)
--------------------------------------------------
* Messages go into an in-memory MCAP chunk. At least every ``flush_seconds`` of wall-clock
  time (checked on every :meth:`BagWriter.write` and by a background thread when the
  producer is idle) the chunk is closed and written to the OS with ``Writer.flush()``. A
  complete chunk carries its own CRC, so after a ``kill -9`` every message of every complete
  chunk is recoverable; only the open chunk (at most ``flush_seconds`` of data, plus the
  time the final flush was in progress) is lost.
* Every ``split_seconds`` of log time the file is finalised (summary, footer, magic, handed
  to the OS) and a new ``<stem>_<i+1>.mcap`` is started; a background thread then ``fsync``s
  the finished file and rewrites ``metadata.yaml`` atomically (temp file + ``fsync`` +
  ``os.replace``) listing only finalised files, so the bag as described by
  ``metadata.yaml`` is always readable by rosbag2 tools, even mid-recording.
* The writer holds an ``flock`` on the directory; :func:`~spline_msgs_py.bag.recover`
  refuses to touch a bag whose writer is alive and repairs the unfinished last file after a
  crash.
* A failed write (``ENOSPC``, ``EIO``, ... from a write, flush, ``fsync`` or the
  ``metadata.yaml`` rewrite, in the caller's thread or a background one) puts the writer in
  a failed state: the data file is closed as it is (every chunk completed before the failure
  stays valid, the partial record at its end is what ``bag recover`` cuts off), nothing more
  is written, and every later :meth:`BagWriter.write` / :meth:`BagWriter.flush` /
  :meth:`BagWriter.finish` raises the same :class:`BagWriteError`.
  :meth:`BagWriter.saved` tells what the bag holds up to the failure.
"""

from __future__ import annotations

import atexit
import errno as _errno
import operator
import os
import queue
import re
import threading
import time
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from .errors import BagError, BagExistsError, BagStateError
from .layout import METADATA_FILE, DirectoryLock, data_file_name, fsync_directory
from .metadata import (
    BAG_RECORD,
    ROSBAG2_RECORD,
    RUN_RECORD,
    SUPPORTED_VERSIONS,
    FileEntry,
    TopicEntry,
    build_metadata,
    custom_data_from_run,
    default_ros_distro,
    encode_run_metadata,
    rosbag2_record,
    write_metadata,
)
from .qos import QosProfile, dump_qos_string, parse_qos

__all__ = ["BagWriteError", "BagWriter", "WRITER_ID"]

WRITER_ID = "spline_msgs_py.bag/1"
_TYPE_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*/[A-Za-z][A-Za-z0-9_]*/[A-Za-z][A-Za-z0-9_]*$")
_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
_CHUNK_SIZE = 8 * 1024 * 1024  # chunks close by time (flush), this only caps huge bursts
_monotonic = time.monotonic
_U64 = 1 << 64
_DISK_FULL = (_errno.ENOSPC, _errno.EDQUOT)


class BagWriteError(BagError, OSError):
    """Writing the bag failed (disk full, I/O error); the writer wrote nothing after it.

    Also an :class:`OSError` with the cause's ``errno``, ``strerror`` and ``filename``.
    ``disk_full`` is true for ``ENOSPC`` / ``EDQUOT``. The bag holds every message of the
    chunks completed before the failure (:meth:`BagWriter.saved`); when the failure hit a
    data file, ``spline-stack bag recover DIR`` makes that file readable again.
    """

    def __init__(self, directory: object, action: str, cause: OSError) -> None:
        self.cause = cause
        self.action = action
        self.disk_full = cause.errno in _DISK_FULL
        what = "disk full" if self.disk_full else "I/O error"
        reason = cause.strerror or str(cause)
        super().__init__(
            f"bag {str(directory)!r}: {what} while {action} ({reason}); nothing written after "
            "it, run `spline-stack bag recover` on the bag"
        )
        self.errno = cause.errno
        self.strerror = cause.strerror
        self.filename = cause.filename

    def __str__(self) -> str:
        return str(self.args[0])


def _open_data_file(path: Path) -> IO[bytes]:
    """Open a new data file (module level so that tests can put a failing file in its place)."""
    return open(path, "xb")  # noqa: SIM115 - closed in _close_file / _fail


@dataclass
class _Topic:
    name: str
    type_name: str
    schema_text: str
    qos: tuple[QosProfile, ...]
    type_hash: str
    channel_metadata: dict[str, str]
    channel_id: int = 0
    sequence: int = 0
    file_count: int = 0
    completed_count: int = 0
    last: Any = None  # data of the last message handed over
    saved_count: int = 0  # messages in chunks handed to the OS
    saved_last: Any = None  # data of the last of those


class BagWriter:
    """Write a rosbag2 bag directory with MCAP storage, crash-safe and split by time.

    Parameters
    ----------
    directory : str or Path
        Bag directory; created if missing, must not already hold a bag. Its name ``<stem>``
        names the data files ``<stem>_<i>.mcap``.
    split_seconds : float or None, optional
        Start a new data file when a message's log time is ``split_seconds`` [s] or more
        after the first message of the current file (rosbag2's ``--max-bag-duration``).
        ``None`` never splits. Default 60 s.
    flush_seconds : float, optional
        Longest wall-clock time [s] a handed-over message stays in memory before it is in a
        complete chunk in the OS. Must be in (0, 10]. Default 0.5 s, which bounds the loss
        on ``kill -9`` well below 1 s.
    metadata : mapping, optional
        Run metadata (scenario name, signal names and units, mode, ...), JSON-serialisable
        values. Stored in each file's MCAP metadata record ``spline_stack.run`` and in
        ``metadata.yaml`` ``custom_data`` (rosbag2 version >= 6).
    rosbag2_version : {9, 8, 5}, optional
        ``metadata.yaml`` format and MCAP ``rosbag2`` record: 9 as Jazzy writes them (QoS as
        a list, ``serialized_metadata`` record), 8 the layout before Jazzy (QoS as a YAML
        string, ``custom_data`` and ``ros_distro``; Iron reads it), 5 as Humble (QoS as a YAML
        string, no ``type_description_hash``/``custom_data``/``ros_distro``). Humble's
        ``ros2 bag`` reads 5 only. Default 9.
    compression : {"zstd", "lz4", "none"}, optional
        MCAP chunk compression. Default ``"zstd"``.
    fsync : bool, optional
        Also ``fsync`` the data file at every periodic flush (protects against power loss,
        not needed for process crashes). Finalised files and ``metadata.yaml`` are always
        fsynced. Default False.
    ros_distro : str, optional
        Recorded as ``ros_distro`` / ``ROS_DISTRO``; default matches ``rosbag2_version``.
    background : bool, optional
        Run two daemon threads: one flushes when the producer stops writing (so the bound
        holds for idle periods too), one does the ``fsync``/close/``metadata.yaml`` rewrite
        of a split off the caller's thread. Default True; False does all of it inline in
        :meth:`write` (the bound then holds only while messages keep coming).

    Examples
    --------
    >>> with BagWriter("bags/run1", metadata={"scenario": "pendulum"}) as bag:  # doctest: +SKIP
    ...     bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", clock_schema)
    ...     bag.write("/clock", t_ns, cdr_bytes)
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        *,
        split_seconds: float | None = 60.0,
        flush_seconds: float = 0.5,
        metadata: Mapping[str, Any] | None = None,
        rosbag2_version: int = 9,
        compression: str = "zstd",
        fsync: bool = False,
        ros_distro: str | None = None,
        background: bool = True,
    ) -> None:
        if split_seconds is not None and not (float(split_seconds) > 0.0):
            raise ValueError(f"split_seconds: must be > 0 or None, got {split_seconds!r}")
        if not (0.0 < float(flush_seconds) <= 10.0):
            raise ValueError(f"flush_seconds: must be in (0, 10], got {flush_seconds!r}")
        if isinstance(rosbag2_version, bool) or rosbag2_version not in SUPPORTED_VERSIONS:
            raise ValueError(
                f"rosbag2_version: must be one of {SUPPORTED_VERSIONS}, got {rosbag2_version!r}"
            )
        if compression not in _COMPRESSION:
            raise ValueError(f"compression: must be one of {sorted(_COMPRESSION)}")
        if metadata is not None and not isinstance(metadata, Mapping):
            raise ValueError("metadata: must be a mapping or None")
        self._run_record = encode_run_metadata(metadata)  # validates (ValueError)
        self._custom_data = custom_data_from_run(metadata)

        self._directory = Path(directory)
        if self._directory.exists():
            if not self._directory.is_dir():
                raise ValueError(f"directory: {str(self._directory)!r} is not a directory")
            if (self._directory / METADATA_FILE).exists() or any(
                self._directory.glob("*.mcap")
            ):
                raise BagExistsError(self._directory)
        self._directory.mkdir(parents=True, exist_ok=True)
        self._stem = self._directory.resolve().name

        self._split_ns = None if split_seconds is None else round(float(split_seconds) * 1e9)
        self._flush_s = float(flush_seconds)
        self._version = int(rosbag2_version)
        self._compression = _COMPRESSION[compression]
        self._fsync = bool(fsync)
        self._ros_distro = ros_distro or default_ros_distro(self._version)

        self._lock = threading.Lock()
        self._dir_lock = DirectoryLock(self._directory)
        self._dir_lock.acquire()
        self._topics: dict[str, _Topic] = {}
        self._completed: list[FileEntry] = []
        self._closed = False
        self._error: BaseException | None = None
        self._total = 0

        self._index = -1
        self._stream: IO[bytes] | None = None
        self._mcap: Writer | None = None
        self._schema_ids: dict[str, int] = {}
        self._file_messages = 0
        self._file_first = 0
        self._file_start = 0
        self._file_end = 0
        self._pending = 0
        self._last_flush = _monotonic()
        try:
            self._write_metadata()
            self._open_file()
        except OSError as exc:
            self._dir_lock.release()
            raise BagWriteError(self._directory, "creating the bag", exc) from exc
        except BaseException:
            self._dir_lock.release()
            raise

        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._jobs: queue.SimpleQueue[Callable[[], None] | None] | None = None
        self._finalizer: threading.Thread | None = None
        if background:
            self._thread = threading.Thread(
                target=self._flush_loop, name=f"BagWriter-flush:{self._stem}", daemon=True
            )
            self._thread.start()
            self._jobs = queue.SimpleQueue()
            self._finalizer = threading.Thread(
                target=self._finalize_loop, name=f"BagWriter-split:{self._stem}", daemon=True
            )
            self._finalizer.start()
        _LIVE.add(self)

    # ------------------------------------------------------------------ public API
    @property
    def directory(self) -> Path:
        """The bag directory."""
        return self._directory

    @property
    def files(self) -> tuple[FileEntry, ...]:
        """Finalised data files (those ``metadata.yaml`` lists)."""
        return tuple(self._completed)

    @property
    def current_file(self) -> Path | None:
        """Data file being written, ``None`` after :meth:`finish`."""
        if self._closed:
            return None
        return self._directory / data_file_name(self._stem, self._index)

    @property
    def message_count(self) -> int:
        """Messages handed to :meth:`write` so far."""
        return self._total

    @property
    def finished(self) -> bool:
        """True once :meth:`finish` ran."""
        return self._closed

    @property
    def failure(self) -> BagWriteError | None:
        """The write failure that stopped this writer, ``None`` while all is well."""
        err = self._error
        return err if isinstance(err, BagWriteError) else None

    def saved(self, topic: str) -> tuple[int, Any]:
        """``(count, data)``: messages of ``topic`` in chunks handed to the OS (those survive
        a crash or a later write failure) and the data of the last of them as it was passed
        to :meth:`write` (``None`` if none).

        Raises
        ------
        BagStateError
            Unknown topic.
        """
        entry = self._topics.get(topic)
        if entry is None:
            raise BagStateError(f"topic {topic!r} was not added")
        return entry.saved_count, entry.saved_last

    def add_topic(
        self,
        name: str,
        type_name: str,
        schema_text: str,
        qos_yaml: object = None,
        *,
        type_hash: str | None = None,
    ) -> None:
        """Declare a topic before writing to it.

        Parameters
        ----------
        name : str
            Absolute topic name, e.g. ``"/plant/state"``.
        type_name : str
            ROS 2 type ``pkg/msg/Type``; also the MCAP schema name.
        schema_text : str
            Complete ``ros2msg`` definition (dependencies appended after
            ``"=" * 80 + "\\nMSG: pkg/Type"`` separators), as rosbag2 stores it.
        qos_yaml : str, mapping, QosProfile or list, optional
            Offered QoS profiles (rosbag2 ``offered_qos_profiles`` YAML or mappings; missing
            keys default). ``None``: reliable, volatile, keep_last 10.
        type_hash : str, optional
            ``RIHS01_...`` hash for ``type_description_hash`` and the channel's
            ``topic_type_hash``; when omitted and the metadata version has the field (7 and
            later), :func:`~spline_msgs_py.bag.schemas.type_description_hash` computes it from
            ``schema_text`` (``""`` if it cannot).

        Raises
        ------
        ValueError
            Bad name, type name, schema text or QoS, or the topic exists with another type.
        """
        if not isinstance(name, str) or not name.startswith("/") or len(name) < 2:
            raise ValueError(f"name: topic names must be absolute ('/x'), got {name!r}")
        if not isinstance(type_name, str) or not _TYPE_RE.match(type_name):
            raise ValueError(f"type_name: expected 'pkg/msg/Type', got {type_name!r}")
        if not isinstance(schema_text, str):
            raise ValueError("schema_text: must be the ros2msg definition text (str)")
        qos = parse_qos(qos_yaml)
        if type_hash is None:
            type_hash = ""
            if self._version >= 7:
                from .schemas import type_description_hash

                type_hash = type_description_hash(type_name, schema_text)
        # as rosbag2's MCAP plugin: Humble writes no hash, Iron and Jazzy always one ("" if unknown)
        channel_metadata = {"offered_qos_profiles": dump_qos_string(qos, self._version)}
        if self._version >= 7:
            channel_metadata["topic_type_hash"] = type_hash
        topic = _Topic(name, type_name, schema_text, qos, type_hash, channel_metadata)
        with self._lock:
            self._check_open()
            existing = self._topics.get(name)
            if existing is not None:
                if (existing.type_name, existing.schema_text, existing.qos) == (
                    type_name,
                    schema_text,
                    qos,
                ):
                    return
                raise ValueError(f"name: topic {name!r} already added with another type/QoS")
            for other in self._topics.values():
                if other.type_name == type_name and other.schema_text != schema_text:
                    raise ValueError(
                        f"schema_text: differs from the one of {other.name!r} for {type_name}"
                    )
            self._topics[name] = topic
            self._register(topic)

    def write(
        self,
        topic: str,
        log_time_ns: int,
        data: bytes | bytearray | memoryview,
        publish_time_ns: int | None = None,
    ) -> None:
        """Record one message.

        Parameters
        ----------
        topic : str
            A topic declared with :meth:`add_topic`.
        log_time_ns : int
            Log (receive or sample) time [ns], e.g. since the Unix epoch or sim start.
        data : bytes-like
            The CDR-serialised message (with the 4-byte encapsulation header).
        publish_time_ns : int, optional
            Publish time [ns]; defaults to ``log_time_ns``.

        Raises
        ------
        BagStateError
            Unknown topic, or the writer is finished.
        ValueError
            Time outside [0, 2**64) ns.
        TypeError
            ``data`` is not bytes-like, or a time is not an integer.
        """
        entry = self._topics.get(topic)
        if entry is None:
            raise BagStateError(f"topic {topic!r} was not added; call add_topic() first")
        # Validate everything before mcap starts encoding: a failure half-way through a
        # record would corrupt the whole open chunk.
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise TypeError(f"data: expected CDR bytes, got {type(data).__name__}")
        log_time_ns = operator.index(log_time_ns)
        publish_time_ns = (
            log_time_ns if publish_time_ns is None else operator.index(publish_time_ns)
        )
        if not (0 <= log_time_ns < _U64 and 0 <= publish_time_ns < _U64):
            raise ValueError("log_time_ns/publish_time_ns: must be in [0, 2**64) ns")
        with self._lock:
            if self._closed or self._error is not None:
                self._check_open()
            try:
                if (
                    self._split_ns is not None
                    and self._file_messages
                    and log_time_ns - self._file_first >= self._split_ns
                ):
                    self._rotate()
                self._mcap.add_message(  # type: ignore[union-attr]
                    entry.channel_id, log_time_ns, data, publish_time_ns, entry.sequence
                )
            except OSError as exc:
                raise self._fail(exc, "writing a data file") from exc
            entry.last = data
            entry.sequence = (entry.sequence + 1) & 0xFFFFFFFF
            entry.file_count += 1
            if self._file_messages:
                if log_time_ns < self._file_start:
                    self._file_start = log_time_ns
                elif log_time_ns > self._file_end:
                    self._file_end = log_time_ns
            else:
                self._file_first = self._file_start = self._file_end = log_time_ns
            self._file_messages += 1
            self._pending += 1
            self._total += 1
            now = _monotonic()
            if now - self._last_flush >= self._flush_s:
                try:
                    self._flush_locked(now)
                except OSError as exc:
                    raise self._fail(exc, "flushing a data file") from exc

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS now.

        Raises
        ------
        BagWriteError
            The write failed, now or before.
        """
        with self._lock:
            self._check_open()
            try:
                self._flush_locked(_monotonic())
            except OSError as exc:
                raise self._fail(exc, "flushing a data file") from exc

    def finish(self) -> None:
        """Finalise the last file and ``metadata.yaml``; release the directory. Idempotent.

        After a write failure it only stops the threads and releases the directory (the
        broken file is left for ``bag recover``).

        Raises
        ------
        BagWriteError
            The write failed, now or before (raised by the first call only).
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        try:
            stream = None
            with self._lock:
                if self._error is None:
                    try:
                        stream = self._close_file()
                    except OSError as exc:
                        self._fail(exc, "finalising the last data file")
                document = self._metadata_document()
            if self._jobs is not None and self._finalizer is not None:
                self._jobs.put(None)
                self._finalizer.join()
            if stream is not None:
                try:
                    self._finalize_file(stream, document)
                except OSError as exc:
                    with self._lock:
                        self._fail(exc, "finalising the last data file")
            if self._error is not None:
                if isinstance(self._error, BagWriteError):
                    raise self._error
                raise BagStateError(f"finalising a split file failed: {self._error!r}")
        finally:
            self._dir_lock.release()
            _LIVE.discard(self)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.finish()

    def __repr__(self) -> str:
        state = "finished" if self._closed else f"writing file {self._index}"
        return f"BagWriter({str(self._directory)!r}, {state}, {self._total} messages)"

    # ------------------------------------------------------------------ internals
    def _fail(self, exc: OSError, action: str) -> BagWriteError:
        """Enter the failed state (with ``self._lock`` held): keep the first error, close the
        open data file as it is, write nothing more. Returns the error to raise."""
        if isinstance(self._error, BagWriteError):
            return self._error
        err = exc if isinstance(exc, BagWriteError) else BagWriteError(self._directory, action, exc)
        self._error = err
        self._stop.set()
        stream, self._stream, self._mcap = self._stream, None, None
        if stream is not None:
            try:
                stream.close()  # retries the buffered bytes (the file stays a prefix), then closes
            except OSError:
                pass
        return err

    def _check_open(self) -> None:
        if isinstance(self._error, BagWriteError):
            raise self._error
        if self._error is not None:
            raise BagStateError(f"background I/O failed: {self._error!r}") from self._error
        if self._closed:
            raise BagStateError("the writer is finished")

    def _open_file(self) -> None:
        self._index += 1
        path = self._directory / data_file_name(self._stem, self._index)
        stream = _open_data_file(path)
        try:
            self._start_file(stream)
        except BaseException:
            try:
                stream.close()
            except OSError:
                pass
            raise

    def _start_file(self, stream: IO[bytes]) -> None:
        fsync_directory(self._directory)
        # data-section CRC on: every byte of the file is then covered by a CRC (chunks, data
        # section, summary), so any damage is detected before a message is used
        writer = Writer(
            stream, chunk_size=_CHUNK_SIZE, compression=self._compression, enable_data_crcs=True
        )
        writer.start(profile="ros2", library=f"{WRITER_ID} ({LIBRARY_IDENTIFIER})")
        opened = FileEntry(data_file_name(self._stem, self._index), 0, 0, 0)
        writer.add_metadata(
            ROSBAG2_RECORD,
            rosbag2_record(self._metadata_document(opened, with_open_counts=False), self._ros_distro),
        )
        writer.add_metadata(
            BAG_RECORD,
            {
                "writer": WRITER_ID,
                "rosbag2_version": str(self._version),
                "ros_distro": self._ros_distro,
                "file_index": str(self._index),
            },
        )
        writer.add_metadata(RUN_RECORD, self._run_record)
        self._stream, self._mcap = stream, writer
        self._schema_ids = {}
        self._file_messages = 0
        for topic in self._topics.values():
            topic.file_count = 0
            self._register(topic)
        self._flush_locked(_monotonic())

    def _register(self, topic: _Topic) -> None:
        assert self._mcap is not None
        schema_id = self._schema_ids.get(topic.type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                name=topic.type_name, encoding="ros2msg", data=topic.schema_text.encode()
            )
            self._schema_ids[topic.type_name] = schema_id
        topic.channel_id = self._mcap.register_channel(
            topic=topic.name,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata=topic.channel_metadata,
        )

    def _flush_locked(self, now: float | None = None) -> None:
        assert self._mcap is not None and self._stream is not None
        self._mcap.flush()
        if self._fsync:
            os.fsync(self._stream.fileno())
        self._pending = 0
        self._last_flush = _monotonic() if now is None else now
        self._mark_saved()

    def _mark_saved(self) -> None:
        """Every message handed over so far is in a chunk in the OS."""
        for topic in self._topics.values():
            topic.saved_count = topic.completed_count + topic.file_count
            topic.saved_last = topic.last

    def _close_file(self) -> IO[bytes]:
        """Finish the MCAP file and hand it to the OS; return the still open stream."""
        assert self._mcap is not None and self._stream is not None
        entry = FileEntry(
            data_file_name(self._stem, self._index),
            self._file_messages,
            self._file_start,
            self._file_end,
        )
        if self._version >= 9:  # Jazzy updates the record when a file is closed (split or end)
            self._mcap.add_metadata(
                ROSBAG2_RECORD,
                rosbag2_record(self._metadata_document(entry, with_open_counts=True), self._ros_distro),
            )
        self._mcap.finish()
        self._stream.flush()  # complete file in the OS: valid after a process crash
        stream = self._stream
        self._completed.append(entry)
        for topic in self._topics.values():
            topic.completed_count += topic.file_count
            topic.file_count = 0
        self._mark_saved()
        self._mcap = None
        self._stream = None
        self._pending = 0
        return stream

    def _finalize_file(self, stream: IO[bytes], document: dict[str, Any]) -> None:
        """Make a finished file durable, close it, then list it in ``metadata.yaml``."""
        try:
            os.fsync(stream.fileno())
        finally:
            stream.close()
        write_metadata(self._directory, document)

    def _rotate(self) -> None:
        stream = self._close_file()
        document = self._metadata_document()
        try:
            self._open_file()
        except BaseException:
            try:
                stream.close()  # complete in the OS; recover lists it in metadata.yaml
            except OSError:
                pass
            raise
        if self._jobs is None:
            self._finalize_file(stream, document)
        else:
            self._jobs.put(lambda: self._finalize_file(stream, document))

    def _metadata_document(
        self, open_file: FileEntry | None = None, *, with_open_counts: bool = False
    ) -> dict[str, Any]:
        """``metadata.yaml`` of the finalised files, plus ``open_file`` (and its counts) if given."""
        topics = [
            TopicEntry(
                t.name,
                t.type_name,
                t.qos,
                t.type_hash,
                t.completed_count + (t.file_count if with_open_counts else 0),
            )
            for t in self._topics.values()
        ]
        return build_metadata(
            version=self._version,
            topics=topics,
            files=[*self._completed, open_file] if open_file is not None else self._completed,
            custom_data=self._custom_data,
            ros_distro=self._ros_distro,
        )

    def _write_metadata(self) -> None:
        write_metadata(self._directory, self._metadata_document())

    def _finalize_loop(self) -> None:
        assert self._jobs is not None
        while True:
            job = self._jobs.get()
            if job is None:
                return
            try:
                job()
            except OSError as exc:  # surfaced on the next write() / finish()
                with self._lock:
                    self._fail(exc, "finalising a split data file or metadata.yaml")
            except BaseException as exc:  # surfaced on the next write() / finish()
                self._error = exc

    def _flush_loop(self) -> None:
        period = self._flush_s / 4.0
        while not self._stop.wait(period):
            with self._lock:
                if self._closed:
                    return
                if self._pending and _monotonic() - self._last_flush >= self._flush_s:
                    try:
                        self._flush_locked()
                    except OSError as exc:  # surfaced on the next write()
                        self._fail(exc, "flushing a data file")
                        return
                    except BaseException as exc:  # surfaced on the next write()
                        self._error = exc
                        return


_LIVE: weakref.WeakSet[BagWriter] = weakref.WeakSet()


@atexit.register
def _finish_live_writers() -> None:
    """Finalise writers still open at normal interpreter exit (not on kill -9)."""
    for writer in list(_LIVE):
        try:
            writer.finish()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass
