"""Repair a damaged bag: a writer that died (``kill -9``, power loss, OOM), a cut copy,
flipped bits; rebuild ``metadata.yaml``.

Every data file is scanned record by record (:func:`~spline_msgs_py.bag._scan.scan`): each
chunk is decompressed and its CRC checked, the data-section and summary CRCs are checked, and
where a length field is broken the scan finds the framing again at the next intact chunk. A
file with any problem is rebuilt from every message of every intact chunk (original order,
bytes, times and sequence numbers) into a temporary file that atomically replaces it; the
original is kept beside it as ``<name>.orig`` (a hard link, so the only copy of anything is
never destroyed). What was lost is reported per chunk: log-time range and per-topic message
counts (from the chunk's message index records, else "unknown").

A folder that is not a bag of ours (no rosbag2 ``metadata.yaml`` and no MCAP file with
profile ``ros2``, or an MCAP file of another profile) is refused before anything is written,
unless ``force=True``. Clean finalised files are never rewritten, and ``metadata.yaml`` is
only replaced when its content differs, so recovering a clean bag changes nothing and
recovering twice is a no-op.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from ._inspect import FileStats, inspect_finalized
from ._scan import ChannelRec, FileScan, MessageRec, SchemaRec, scan
from .errors import BagForeignError, BagFormatError, BagNotFoundError, BagUsageError
from .layout import (
    METADATA_FILE,
    TEMP_SUFFIX,
    DirectoryLock,
    fsync_directory,
    list_data_files,
    stale_temp_files,
)
from .metadata import (
    BAG_RECORD,
    ROS_DISTRO_KEY,
    ROSBAG2_RECORD,
    RUN_RECORD,
    SERIALIZED_METADATA_KEY,
    SUPPORTED_VERSIONS,
    FileEntry,
    TopicEntry,
    build_metadata,
    custom_data_from_run,
    decode_run_metadata,
    default_ros_distro,
    dump_metadata,
    info_of,
    load_metadata,
    parse_serialized_metadata,
    parse_yaml,
    topics_from_metadata,
    write_metadata,
)
from .qos import parse_qos
from .writer import _CHUNK_SIZE, WRITER_ID

__all__ = ["FileRecovery", "LostChunk", "RecoveryReport", "recover"]

#: Suffix of the kept original of a rewritten or removed data file.
BACKUP_SUFFIX = ".orig"
_DATA_FILE_RE = re.compile(r"^(?P<stem>.+)_(?P<index>\d+)\.mcap$")


@dataclass(frozen=True)
class LostChunk:
    """Data :func:`recover` could not salvage from a file.

    Attributes
    ----------
    offset : int
        Byte offset of the lost chunk (or of the start of a lost region) in the original;
        -1 for losses that are not a chunk (messages whose channel definition was lost, a
        damaged run-metadata value).
    start_ns, end_ns : int or None
        Log-time range [ns] of its messages; ``None`` when unknown.
    counts : dict of str to int, or None
        Messages lost per topic; ``None`` when unknown (no message index survived).
    reason : str
        Why: a CRC mismatch, a failed decompression, the cut of the file, lost framing.
    """

    offset: int
    start_ns: int | None
    end_ns: int | None
    counts: dict[str, int] | None
    reason: str

    def describe(self) -> str:
        when = (
            f"log time {self.start_ns}..{self.end_ns} ns"
            if self.start_ns is not None and self.end_ns is not None
            else "log time unknown"
        )
        what = (
            ", ".join(f"{t}: {n}" for t, n in sorted(self.counts.items()))
            if self.counts is not None
            else "messages unknown"
        )
        if self.offset < 0:  # not a chunk: messages or records outside any lost chunk
            return f"lost: {what or 'no messages'} ({self.reason})"
        return f"lost at byte {self.offset}: {when}; {what} ({self.reason})"


@dataclass(frozen=True)
class FileRecovery:
    """What :func:`recover` did with one data file.

    Attributes
    ----------
    name : str
        File name in the bag directory.
    action : {"kept", "repaired", "removed"}
        ``kept``: finalised and intact, untouched. ``repaired``: rewritten with every message
        of every intact chunk. ``removed``: without a single salvageable message.
    message_count : int
        Messages in the file after recovery.
    size_before, size_after : int
        File size [bytes] before and after.
    last_log_time_ns : int or None
        Latest log time [ns] in the file after recovery.
    problems : tuple of str
        What the scan found (truncation, CRC mismatches, broken framing), in file order.
    lost : tuple of LostChunk
        What could not be salvaged.
    backup : str or None
        Name of the kept original (``<name>.orig``), ``None`` when nothing was replaced.
    """

    name: str
    action: str
    message_count: int
    size_before: int
    size_after: int
    last_log_time_ns: int | None
    problems: tuple[str, ...] = ()
    lost: tuple[LostChunk, ...] = ()
    backup: str | None = None

    @property
    def lost_messages(self) -> int | None:
        """Messages known lost; ``None`` if some lost chunk has unknown counts."""
        if any(item.counts is None for item in self.lost):
            return None
        return sum(sum(item.counts.values()) for item in self.lost if item.counts)


@dataclass(frozen=True)
class RecoveryReport:
    """Result of :func:`recover`."""

    directory: Path
    files: tuple[FileRecovery, ...]
    metadata_rewritten: bool
    removed_temp_files: tuple[str, ...]
    message_count: int
    metadata_backup: str | None = None

    @property
    def changed(self) -> bool:
        """True when anything in the directory was modified."""
        return (
            self.metadata_rewritten
            or bool(self.removed_temp_files)
            or any(f.action != "kept" for f in self.files)
        )

    @property
    def lost(self) -> bool:
        """True when data of some file could not be salvaged."""
        return any(f.lost for f in self.files)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (``--json``)."""
        return {
            "directory": str(self.directory),
            "changed": self.changed,
            "metadata_rewritten": self.metadata_rewritten,
            "metadata_backup": self.metadata_backup,
            "message_count": self.message_count,
            "files": [dataclasses.asdict(f) for f in self.files],
            "removed_temp_files": list(self.removed_temp_files),
        }

    def describe(self) -> str:
        """Human-readable multi-line report."""
        lines = [f"bag {self.directory}:"]
        for f in self.files:
            lines.append(
                f"  {f.name}: {f.action}, {f.message_count} messages"
                + (f", {f.size_before} -> {f.size_after} bytes" if f.action == "repaired" else "")
                + (f"; original kept as {f.backup}" if f.backup else "")
            )
            for problem in f.problems:
                lines.append(f"    found: {problem}")
            for item in f.lost:
                lines.append(f"    {item.describe()}")
        for name in self.removed_temp_files:
            lines.append(f"  {name}: stale temporary file removed")
        if self.metadata_backup:
            lines.append(f"  unreadable metadata.yaml kept as {self.metadata_backup}")
        lines.append(
            f"  metadata.yaml {'rewritten' if self.metadata_rewritten else 'unchanged'}; "
            f"{self.message_count} messages in total"
        )
        if not self.changed:
            lines.append("  clean bag, nothing changed")
        elif self.lost:
            lines.append("  recovered, with losses (listed above)")
        else:
            lines.append("  recovered, nothing lost")
        return "\n".join(lines)


def recover(directory: str | os.PathLike[str], *, force: bool = False) -> RecoveryReport:
    """Repair a damaged or interrupted recording in place; idempotent and safe on a clean bag.

    Parameters
    ----------
    directory : str or Path
        Bag directory written by :class:`~spline_msgs_py.bag.BagWriter` (or any rosbag2
        MCAP bag whose files are named ``<stem>_<i>.mcap``).
    force : bool, optional
        Also recover a folder that does not look like a bag of ours (see the module doc).

    Returns
    -------
    RecoveryReport

    Raises
    ------
    BagInUseError
        A live writer holds the directory (recovering it would race the writer).
    BagForeignError
        The folder is not a bag of ours and ``force`` is false; nothing was written.
    BagFormatError
        No data files and no ``metadata.yaml``, or a ``*.mcap`` file is not MCAP at all.
    BagNotFoundError
        ``directory`` does not exist (also a :class:`FileNotFoundError`).
    BagUsageError
        ``directory`` is a file.
    """
    directory = Path(directory)
    if not directory.exists():
        raise BagNotFoundError(directory)
    if not directory.is_dir():
        raise BagUsageError(f"{directory} is a file; pass its folder (recover repairs a bag folder)")
    with DirectoryLock(directory):
        # --- read only: decide before anything is written
        meta_problem = None
        try:
            existing = load_metadata(directory)
        except BagFormatError as exc:
            existing, meta_problem = None, str(exc)
        paths = list_data_files(directory)
        if not paths and existing is None:
            raise BagFormatError(
                f"{directory}: neither a rosbag2 metadata.yaml nor *.mcap files"
                + (f" ({meta_problem})" if meta_problem else "")
            )
        scans = {path: scan(path) for path in paths}
        not_mcap = [p.name for p, sc in scans.items() if not sc.is_mcap]
        if not_mcap:
            raise BagFormatError(
                f"{directory}: {', '.join(not_mcap)}: not an MCAP file (bad magic); left untouched"
            )
        if not force:
            _check_ours(directory, existing, meta_problem, scans)

        # --- now write
        removed_temps = []
        for tmp in stale_temp_files(directory):
            tmp.unlink()
            removed_temps.append(tmp.name)
        if removed_temps:
            fsync_directory(directory)

        results: list[FileRecovery] = []
        stats: list[FileStats] = []
        for path, sc in scans.items():
            size_before = sc.size
            item: FileStats | None = None
            if sc.clean:
                try:
                    item = inspect_finalized(path)
                except BagFormatError:
                    item = None
            if item is not None:
                stats.append(item)
                results.append(
                    FileRecovery(path.name, "kept", item.message_count, size_before, size_before,
                                 item.end_ns if item.message_count else None)
                )
                continue
            item, lost, backup = _rebuild(path, sc)
            if item is not None:
                stats.append(item)
            results.append(
                FileRecovery(
                    name=path.name,
                    action="repaired" if item is not None else "removed",
                    message_count=item.message_count if item else 0,
                    size_before=size_before,
                    size_after=path.stat().st_size if item else 0,
                    last_log_time_ns=item.end_ns if item and item.message_count else None,
                    problems=tuple(p.text for p in sc.problems) or ("not finalised",),
                    lost=tuple(lost),
                    backup=backup,
                )
            )

        document = _regenerate(existing, stats)
        rewritten = False
        meta_backup = None
        if existing is None or _normalised(existing) != _normalised(document):
            meta_path = directory / METADATA_FILE
            if meta_problem is not None and meta_path.exists():
                meta_backup = _keep_original(meta_path)
            write_metadata(directory, document)
            rewritten = True
        return RecoveryReport(
            directory=directory,
            files=tuple(results),
            metadata_rewritten=rewritten,
            removed_temp_files=tuple(removed_temps),
            message_count=sum(s.message_count for s in stats),
            metadata_backup=meta_backup,
        )


def _ours(sc: FileScan) -> bool:
    return sc.profile == "ros2" or (sc.library or "").startswith(WRITER_ID)


def _check_ours(
    directory: Path,
    existing: dict[str, Any] | None,
    meta_problem: str | None,
    scans: dict[Path, FileScan],
) -> None:
    """Raise :class:`BagForeignError` unless the folder is a bag of ours (or rosbag2's)."""
    reasons = []
    foreign = [(p.name, sc) for p, sc in scans.items() if sc.profile is not None and not _ours(sc)]
    if foreign:
        name, sc = foreign[0]
        reasons.append(
            f"{name} has MCAP profile {sc.profile!r} (library {sc.library!r}), not 'ros2'"
            + (f", and {len(foreign) - 1} more such file(s)" if len(foreign) > 1 else "")
        )
    if existing is not None:
        storage = info_of(existing).get("storage_identifier")
        if storage != "mcap":
            reasons.append(f"metadata.yaml has storage {storage!r}, not 'mcap'")
    else:
        stem = directory.resolve().name
        named = bool(scans) and all(
            (m := _DATA_FILE_RE.match(p.name)) is not None and m["stem"] == stem for p in scans
        )
        if not any(_ours(sc) for sc in scans.values()) and not named:
            reasons.append(
                ("metadata.yaml unreadable" if meta_problem else "no metadata.yaml")
                + " and no MCAP file with profile 'ros2' or rosbag2's <folder>_<i>.mcap name"
            )
    if reasons:
        raise BagForeignError(directory, reasons)


def _normalised(document: dict[str, Any]) -> Any:
    return parse_yaml(dump_metadata(document))


def _keep_original(path: Path) -> str:
    """Hard-link ``path`` to a fresh ``<name>.orig[.N]`` (copy where links fail); its name."""
    backup = path.with_name(path.name + BACKUP_SUFFIX)
    n = 1
    while backup.exists():
        backup = path.with_name(f"{path.name}{BACKUP_SUFFIX}.{n}")
        n += 1
    try:
        os.link(path, backup)
    except OSError:
        shutil.copy2(path, backup)
    fsync_directory(path.parent)
    return backup.name


def _lost_chunks(sc: FileScan) -> list[LostChunk]:
    """What the scan could not salvage, with times and per-topic counts where they survive."""

    def topic(cid: int) -> str:
        channel = sc.channel(cid)
        return channel.topic if channel is not None else f"<channel {cid}>"

    indexed = {ic.offset: ic for ic in sc.indexed_chunks} if sc.summary_ok else {}
    good = {c.offset for c in sc.chunks if c.ok}
    lost: list[LostChunk] = []
    for chunk in sc.chunks:
        if chunk.ok:
            continue
        index = indexed.get(chunk.offset)
        start, end = (index.start_ns, index.end_ns) if index else (chunk.start_ns, chunk.end_ns)
        if start is not None and end is not None and start > end:
            start = end = None  # the header's times are damaged too
        counts = None
        if chunk.index_counts is not None:
            counts = {}
            for cid, n in chunk.index_counts.items():
                counts[topic(cid)] = counts.get(topic(cid), 0) + n
        lost.append(LostChunk(chunk.offset, start, end, counts, chunk.problem))
    for a, b in sc.lost_regions:
        inside = [ic for ic in indexed.values() if a <= ic.offset < b and ic.offset not in good]
        if not inside and not indexed:  # no intact summary to tell what the region held
            lost.append(LostChunk(a, None, None, None, f"framing lost between bytes {a} and {b}"))
        for ic in inside:
            if any(c.offset == ic.offset for c in sc.chunks):
                continue  # already listed above
            lost.append(
                LostChunk(ic.offset, ic.start_ns, ic.end_ns, None,
                          f"in the region between bytes {a} and {b} whose framing was lost")
            )
    lost.sort(key=lambda item: item.offset)
    return lost


def _rebuild(path: Path, sc: FileScan) -> tuple[FileStats | None, list[LostChunk], str | None]:
    """Rewrite ``path`` with every message of every intact chunk; keep the original.

    Returns the new file's stats (``None`` when nothing was salvageable and the file was
    removed), what was lost, and the name of the kept original.
    """
    lost = _lost_chunks(sc)
    tmp = path.with_name(f".{path.name}{TEMP_SUFFIX}")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    unknown: dict[int, int] = {}
    messages = 0
    with open(tmp, "wb") as target:
        writer = Writer(
            target, chunk_size=_CHUNK_SIZE, compression=CompressionType.ZSTD, enable_data_crcs=True
        )
        writer.start(profile=sc.profile or "ros2", library=sc.library or WRITER_ID)
        for name, values in sc.metadata:
            values = dict(values)
            if name == RUN_RECORD:  # JSON values: a damaged one shows; drop it, say so
                for key in list(values):
                    try:
                        decode_run_metadata({key: values[key]})
                    except ValueError:
                        del values[key]
                        lost.append(LostChunk(-1, None, None, {}, f"run metadata {key!r} damaged, dropped"))
            writer.add_metadata(name, values)

        def schema_id(sid: int) -> int:
            if sid == 0:
                return 0
            if sid not in schema_ids:
                rec = sc.schemas.get(sid) or (sc.summary_schemas.get(sid) if sc.summary_ok else None)
                if rec is None:
                    return 0
                schema_ids[sid] = writer.register_schema(rec.name, rec.encoding, rec.data)
            return schema_ids[sid]

        def channel_id(cid: int) -> int | None:
            if cid not in channel_ids:
                rec = sc.channels.get(cid) or (
                    sc.summary_channels.get(cid) if sc.summary_ok else None
                )
                if rec is None:
                    return None
                channel_ids[cid] = writer.register_channel(
                    rec.topic, rec.message_encoding, schema_id(rec.schema_id), dict(rec.metadata)
                )
            return channel_ids[cid]

        def put(record: MessageRec) -> None:
            nonlocal messages
            new_id = channel_id(record.channel_id)
            if new_id is None:
                unknown[record.channel_id] = unknown.get(record.channel_id, 0) + 1
                return
            writer.add_message(new_id, record.log_time, record.data, record.publish_time,
                               record.sequence)
            messages += 1

        for chunk in sc.chunks:
            if not chunk.ok:
                continue
            for record in chunk.records:
                if isinstance(record, MessageRec):
                    put(record)
                elif isinstance(record, ChannelRec):
                    sc.channels.setdefault(record.id, record)
                elif isinstance(record, SchemaRec):
                    sc.schemas.setdefault(record.id, record)
        for record in sc.messages_outside_chunks:
            put(record)
        writer.finish()
        target.flush()
        os.fsync(target.fileno())
    for cid, n in sorted(unknown.items()):
        lost.append(LostChunk(-1, None, None, {f"<channel {cid}>": n},
                              "their channel definition was in a lost chunk"))
    if messages == 0:
        tmp.unlink()
        backup = _keep_original(path) if sc.size > 8 else None
        path.unlink()
        fsync_directory(path.parent)
        return None, lost, backup
    backup = _keep_original(path) if sc.size > 8 else None
    os.replace(tmp, path)
    fsync_directory(path.parent)
    return inspect_finalized(path), lost, backup


def _regenerate(existing: dict[str, Any] | None, stats: list[FileStats]) -> dict[str, Any]:
    """``metadata.yaml`` from the files: settings from the old one, else rosbag2's record
    (Jazzy's ``serialized_metadata`` / ``ROS_DISTRO``), else ``spline_stack.bag``, else defaults."""
    info = info_of(existing) if existing else {}
    bag_record: dict[str, str] = {}
    run_record: dict[str, str] | None = None
    rosbag2_info: dict[str, Any] = {}  # the last readable serialized_metadata
    rosbag2_distro: str | None = None
    for item in stats:
        bag_record = bag_record or item.records.get(BAG_RECORD, {})
        if run_record is None:
            run_record = item.records.get(RUN_RECORD)
        record = item.records.get(ROSBAG2_RECORD, {})
        if SERIALIZED_METADATA_KEY in record:
            try:
                rosbag2_info = parse_serialized_metadata(record[SERIALIZED_METADATA_KEY])
            except BagFormatError:
                pass
        rosbag2_distro = rosbag2_distro or record.get(ROS_DISTRO_KEY) or None

    version = info.get("version")
    if version not in SUPPORTED_VERSIONS:
        version = rosbag2_info.get("version")
    if version not in SUPPORTED_VERSIONS:
        try:
            version = int(bag_record.get("rosbag2_version", "9"))
        except ValueError:
            version = 9
        if version not in SUPPORTED_VERSIONS:
            version = 9
    ros_distro = (
        info.get("ros_distro")
        or rosbag2_info.get("ros_distro")
        or rosbag2_distro
        or bag_record.get("ros_distro")
        or default_ros_distro(version)
    )
    if "custom_data" in info:
        custom_data = info.get("custom_data") or None
    elif "custom_data" in rosbag2_info:
        custom_data = rosbag2_info.get("custom_data") or None
    else:
        custom_data = custom_data_from_run(decode_run_metadata(run_record or {})) or None

    declared = {t.name: t for t in topics_from_metadata(existing)} if existing else {}
    order = list(declared)
    types: dict[str, str] = {n: t.type_name for n, t in declared.items()}
    qos = {n: t.qos for n, t in declared.items()}
    hashes = {n: t.type_hash for n, t in declared.items()}
    counts = dict.fromkeys(order, 0)
    for item in stats:
        for channel in item.channels:
            if channel.topic not in counts:
                order.append(channel.topic)
                counts[channel.topic] = 0
                types[channel.topic] = channel.type_name
                qos[channel.topic] = parse_qos(channel.metadata.get("offered_qos_profiles", ""))
                hashes[channel.topic] = channel.metadata.get("topic_type_hash", "")
        for topic, count in item.counts.items():
            counts[topic] = counts.get(topic, 0) + count
    topics = [TopicEntry(n, types[n], qos[n], hashes[n], counts[n]) for n in order]
    files = [FileEntry(s.path.name, s.message_count, s.start_ns, s.end_ns) for s in stats]
    return build_metadata(
        version=version,
        topics=topics,
        files=files,
        custom_data=custom_data,
        ros_distro=ros_distro,
    )
