"""Repair a bag whose writer died (``kill -9``, power loss, OOM) and rebuild ``metadata.yaml``.

For every data file that is not a finalised MCAP file, the file is read with the mcap
:class:`~mcap.stream_reader.StreamReader` (chunk CRCs checked) until the point where it was
cut; every message of every complete chunk is written, in the original order and with the
original bytes, times and sequence numbers, to a temporary file that then atomically
replaces the damaged one. ``metadata.yaml`` is regenerated from the data files' summaries.
Finalised files are never rewritten, and ``metadata.yaml`` is only replaced when its content
differs, so recovering a clean bag changes nothing and recovering twice is a no-op.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.records import Channel, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from ._inspect import MCAP_MAGIC, READ_ERRORS, FileStats, inspect_finalized
from .errors import BagFormatError
from .layout import (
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

__all__ = ["FileRecovery", "RecoveryReport", "recover"]


@dataclass(frozen=True)
class FileRecovery:
    """What :func:`recover` did with one data file.

    Attributes
    ----------
    name : str
        File name in the bag directory.
    action : {"kept", "repaired", "removed"}
        ``kept``: finalised, untouched. ``repaired``: rewritten with every complete message.
        ``removed``: unfinished and without a single complete message.
    message_count : int
        Messages in the file after recovery.
    size_before, size_after : int
        File size [bytes] before and after.
    last_log_time_ns : int or None
        Latest log time [ns] in the file after recovery.
    """

    name: str
    action: str
    message_count: int
    size_before: int
    size_after: int
    last_log_time_ns: int | None


@dataclass(frozen=True)
class RecoveryReport:
    """Result of :func:`recover`."""

    directory: Path
    files: tuple[FileRecovery, ...]
    metadata_rewritten: bool
    removed_temp_files: tuple[str, ...]
    message_count: int

    @property
    def changed(self) -> bool:
        """True when anything in the directory was modified."""
        return (
            self.metadata_rewritten
            or bool(self.removed_temp_files)
            or any(f.action != "kept" for f in self.files)
        )

    def describe(self) -> str:
        """Human-readable multi-line report."""
        lines = [f"bag {self.directory}:"]
        for f in self.files:
            lines.append(
                f"  {f.name}: {f.action}, {f.message_count} messages"
                + (f", {f.size_before} -> {f.size_after} bytes" if f.action == "repaired" else "")
            )
        for name in self.removed_temp_files:
            lines.append(f"  {name}: stale temporary file removed")
        lines.append(
            f"  metadata.yaml {'rewritten' if self.metadata_rewritten else 'unchanged'}; "
            f"{self.message_count} messages in total"
        )
        lines.append("  clean bag, nothing changed" if not self.changed else "  recovered")
        return "\n".join(lines)


def recover(directory: str | os.PathLike[str]) -> RecoveryReport:
    """Repair an interrupted recording in place; idempotent and safe on a clean bag.

    Parameters
    ----------
    directory : str or Path
        Bag directory written by :class:`~spline_msgs_py.bag.BagWriter` (or any rosbag2
        MCAP bag whose files are named ``<stem>_<i>.mcap``).

    Returns
    -------
    RecoveryReport

    Raises
    ------
    BagInUseError
        A live writer holds the directory (recovering it would race the writer).
    BagFormatError
        No data files and no ``metadata.yaml``, or a ``*.mcap`` file is not MCAP at all.
    FileNotFoundError
        ``directory`` does not exist.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"bag directory {str(directory)!r} does not exist")
    with DirectoryLock(directory):
        removed_temps = []
        for tmp in stale_temp_files(directory):
            tmp.unlink()
            removed_temps.append(tmp.name)
        if removed_temps:
            fsync_directory(directory)

        try:
            existing = load_metadata(directory)
        except BagFormatError:
            existing = None
        paths = list_data_files(directory)
        if not paths and existing is None:
            raise BagFormatError(f"{directory}: neither metadata.yaml nor *.mcap files")

        results: list[FileRecovery] = []
        stats: list[FileStats] = []
        for path in paths:
            size_before = path.stat().st_size
            try:
                item = inspect_finalized(path)
                action = "kept"
            except BagFormatError:
                item = _repair(path)
                action = "repaired" if item is not None else "removed"
            if item is not None:
                stats.append(item)
            results.append(
                FileRecovery(
                    name=path.name,
                    action=action,
                    message_count=item.message_count if item else 0,
                    size_before=size_before,
                    size_after=path.stat().st_size if item else 0,
                    last_log_time_ns=item.end_ns if item and item.message_count else None,
                )
            )

        document = _regenerate(existing, stats)
        rewritten = False
        if existing is None or _normalised(existing) != _normalised(document):
            write_metadata(directory, document)
            rewritten = True
        return RecoveryReport(
            directory=directory,
            files=tuple(results),
            metadata_rewritten=rewritten,
            removed_temp_files=tuple(removed_temps),
            message_count=sum(s.message_count for s in stats),
        )


def _normalised(document: dict[str, Any]) -> Any:
    return parse_yaml(dump_metadata(document))


def _repair(path: Path) -> FileStats | None:
    """Rewrite an unfinished file with all its complete messages; ``None`` if it had none."""
    with open(path, "rb") as source:
        head = source.read(len(MCAP_MAGIC))
        if not MCAP_MAGIC.startswith(head):
            raise BagFormatError(f"{path}: not an MCAP file (bad magic); left untouched")
        if len(head) < len(MCAP_MAGIC):
            path.unlink()  # cut inside the magic: nothing written yet
            fsync_directory(path.parent)
            return None
        source.seek(0)
        tmp = path.with_name(f".{path.name}{TEMP_SUFFIX}")
        with open(tmp, "wb") as target:
            writer = Writer(target, chunk_size=_CHUNK_SIZE, compression=CompressionType.ZSTD)
            started = False
            schema_ids: dict[int, int] = {}
            channel_ids: dict[int, int] = {}
            messages = 0

            def ensure_started(profile: str = "ros2", library: str = WRITER_ID) -> None:
                nonlocal started
                if not started:
                    writer.start(profile=profile, library=library)
                    started = True

            try:
                for record in StreamReader(source, validate_crcs=True).records:
                    if isinstance(record, Header):
                        ensure_started(record.profile or "ros2", record.library or WRITER_ID)
                    elif isinstance(record, Schema):
                        ensure_started()
                        if record.id not in schema_ids:
                            schema_ids[record.id] = writer.register_schema(
                                record.name, record.encoding, record.data
                            )
                    elif isinstance(record, Channel):
                        ensure_started()
                        if record.id not in channel_ids:
                            channel_ids[record.id] = writer.register_channel(
                                record.topic,
                                record.message_encoding,
                                schema_ids.get(record.schema_id, 0),
                                dict(record.metadata),
                            )
                    elif isinstance(record, Message):
                        new_id = channel_ids.get(record.channel_id)
                        if new_id is not None:
                            writer.add_message(
                                new_id,
                                record.log_time,
                                record.data,
                                record.publish_time,
                                record.sequence,
                            )
                            messages += 1
                    elif isinstance(record, Metadata):
                        ensure_started()
                        writer.add_metadata(record.name, dict(record.metadata))
                    elif isinstance(record, (DataEnd, Footer)):
                        break  # only summary records follow; the data section is complete
            except READ_ERRORS:
                pass  # the cut: everything before it has been copied
            ensure_started()
            writer.finish()
            target.flush()
            os.fsync(target.fileno())
    if messages == 0:
        tmp.unlink()
        path.unlink()
        fsync_directory(path.parent)
        return None
    os.replace(tmp, path)
    fsync_directory(path.parent)
    return inspect_finalized(path)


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
