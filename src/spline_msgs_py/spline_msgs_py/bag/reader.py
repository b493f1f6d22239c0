"""Read rosbag2 MCAP bag directories: messages in log-time order across split files, summary."""

from __future__ import annotations

import heapq
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path, PurePath
from typing import Any, NamedTuple

from mcap.reader import make_reader

from ._inspect import FileStats, inspect_finalized
from ._scan import verify
from .errors import (
    BagCorruptError,
    BagFormatError,
    BagNotFoundError,
    BagSchemaError,
    BagTopicError,
    BagUsageError,
)
from .layout import list_data_files
from .metadata import (
    RUN_RECORD,
    FileEntry,
    decode_run_metadata,
    info_of,
    load_metadata,
    topics_from_metadata,
)
from .qos import QosProfile, parse_qos

__all__ = [
    "BagMessage",
    "BagReader",
    "BagSummary",
    "TopicSummary",
    "read_messages",
    "summary",
]

_RECOVER_HINT = "run `python -m spline_msgs_py.bag recover DIR` (spline-stack bag recover DIR)"


def resolve_bag(path: str | os.PathLike[str]) -> tuple[Path, Path | None]:
    """``(directory, file)``: a bag folder gives ``(folder, None)``; an ``.mcap`` file
    ``(its folder, the file)`` (read alone, as ``ros2 bag info FILE -s mcap`` does).

    Raises
    ------
    BagNotFoundError
        Nothing at ``path``.
    BagUsageError
        ``path`` is a file that is not an ``.mcap`` file.
    """
    path = Path(path)
    if path.is_dir():
        return path, None
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagUsageError(f"{path}: a file but not an .mcap file; pass a bag folder or an .mcap file")
        return path.parent, path
    raise BagNotFoundError(path)


class BagMessage(NamedTuple):
    """One recorded message, still CDR-serialised."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicSummary:
    """A topic with its type, message count in the listed files, QoS and type hash."""

    name: str
    type_name: str
    message_count: int
    qos: tuple[QosProfile, ...]
    type_hash: str


@dataclass(frozen=True)
class BagSummary:
    """What a bag holds, counted from the data files' MCAP summaries (not from metadata.yaml).

    Attributes
    ----------
    directory : Path
    rosbag2_version : int or None
        ``metadata.yaml`` version, ``None`` without metadata.yaml.
    ros_distro : str or None
    files : tuple of FileEntry
        Files listed by ``metadata.yaml`` with their actual counts and log-time ranges [ns].
    topics : dict of str to TopicSummary
    message_count : int
    start_ns, end_ns : int or None
        Earliest and latest log time [ns]; ``None`` without messages.
    metadata : dict
        Run metadata (``BagWriter(metadata=...)``), decoded exactly.
    custom_data : dict of str to str
        ``metadata.yaml`` ``custom_data``.
    unlisted_files : tuple of str
        ``*.mcap`` files of the directory that ``metadata.yaml`` does not list: the file
        of a writer still running, or of one that crashed (then run :func:`recover`).
    """

    directory: Path
    rosbag2_version: int | None
    ros_distro: str | None
    files: tuple[FileEntry, ...]
    topics: dict[str, TopicSummary]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    metadata: dict[str, Any]
    custom_data: dict[str, str]
    unlisted_files: tuple[str, ...]

    @property
    def duration_ns(self) -> int:
        """``end_ns - start_ns`` [ns], 0 without messages."""
        if self.start_ns is None or self.end_ns is None:
            return 0
        return self.end_ns - self.start_ns

    def require_topic(
        self, name: str, type_name: str | None = None, type_hash: str | None = None
    ) -> TopicSummary:
        """The topic ``name``, checked to have messages and (if given) the expected type.

        Raises
        ------
        BagTopicError
            The bag has no such topic, or no message on it (the message lists the topics it has).
        BagSchemaError
            The topic has another type, or a type hash other than ``type_hash`` (when both
            the bag and the caller have one).
        """
        present = {n: t.type_name for n, t in self.topics.items()}
        where = self.directory
        topic = self.topics.get(name)
        if topic is None and self.needs_recovery and self.unlisted_files:
            raise BagFormatError(
                f"{where}: no {name} in the listed files; {', '.join(self.unlisted_files)} not "
                f"listed in metadata.yaml (unfinished recording?); {_RECOVER_HINT}"
            )
        if topic is None:
            raise BagTopicError(where, name, present)
        if type_name is not None and topic.type_name != type_name:
            raise BagSchemaError(
                f"{where}: {name} has type {topic.type_name or '(none)'}, expected {type_name} "
                "(a recording from another tool?)"
            )
        if type_hash and topic.type_hash and topic.type_hash != type_hash:
            raise BagSchemaError(
                f"{where}: {name} has a foreign schema (type hash {topic.type_hash}, "
                f"expected {type_hash} for {topic.type_name})"
            )
        if topic.message_count == 0:
            raise BagTopicError(where, name, present, f"no messages on {name}")
        return topic

    @property
    def needs_recovery(self) -> bool:
        """True when files exist that ``metadata.yaml`` does not list (or it is missing)."""
        return bool(self.unlisted_files) or self.rosbag2_version is None


class BagReader:
    """Reader of a bag directory written by :class:`~spline_msgs_py.bag.BagWriter` or rosbag2.

    Reads the files ``metadata.yaml`` lists. An interrupted recording is readable up to its
    last finalised split file; run :func:`~spline_msgs_py.bag.recover` to get the rest.

    Every file is checked before it is read (each CRC and length, :mod:`._scan`), so a
    damaged file fails at once with an error naming it and the problem, never half-way
    through or with wrong data.

    Parameters
    ----------
    directory : str or Path
        Bag directory holding ``metadata.yaml`` (storage ``mcap``), or one ``.mcap`` file
        (read alone).

    Raises
    ------
    BagNotFoundError
        ``directory`` does not exist (also a :class:`FileNotFoundError`).
    BagFormatError
        No ``metadata.yaml``, another storage, or listed files missing; a data file is
        truncated (:class:`BagTruncatedError`), fails a CRC (:class:`BagCrcError`) or is
        otherwise damaged (:class:`BagCorruptError`).
    """

    def __init__(self, directory: str | os.PathLike[str]) -> None:
        self._directory, single = resolve_bag(directory)
        if single is not None:
            self._document: dict[str, Any] = {}
            self._files = [single]
        else:
            document = load_metadata(self._directory)
            if document is None:
                raise BagFormatError(f"{self._directory}: no metadata.yaml; {_RECOVER_HINT}")
            self._document = document
            info = info_of(document)
            if info.get("storage_identifier") != "mcap":
                raise BagFormatError(
                    f"{self._directory}: storage {info.get('storage_identifier')!r}, expected 'mcap'"
                )
            self._files = [self._directory / PurePath(p).name for p in info["relative_file_paths"]]
            missing = [p.name for p in self._files if not p.exists()]
            if missing:
                raise BagFormatError(f"{self._directory}: listed files missing: {missing}")
        for path in self._files:
            verify(path)

    @property
    def directory(self) -> Path:
        """The bag directory."""
        return self._directory

    @property
    def files(self) -> tuple[Path, ...]:
        """Data files in split order."""
        return tuple(self._files)

    @property
    def metadata_document(self) -> dict[str, Any]:
        """The parsed ``metadata.yaml``."""
        return self._document

    def messages(
        self,
        topics: Iterable[str] | None = None,
        *,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in log-time order across all split files (ties keep file order).

        Parameters
        ----------
        topics : iterable of str, optional
            Only these topics; all when ``None``.
        start_ns, end_ns : int, optional
            Log-time window ``[start_ns, end_ns)`` [ns].

        Yields
        ------
        BagMessage
        """
        wanted = None if topics is None else sorted(set(topics))
        streams = [self._iter_file(p, wanted, start_ns, end_ns, None) for p in self._files]
        for item in heapq.merge(*streams, key=itemgetter(0)):
            yield item[1]

    def decoded_messages(
        self,
        topics: Iterable[str] | None = None,
        *,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[tuple[BagMessage, Any]]:
        """Like :meth:`messages`, each paired with the message decoded by ``mcap_ros2``.

        The decoded object has the message's fields as attributes (``msg.data``, ...).
        """
        from mcap_ros2.decoder import DecoderFactory

        wanted = None if topics is None else sorted(set(topics))
        streams = [
            self._iter_file(p, wanted, start_ns, end_ns, DecoderFactory()) for p in self._files
        ]
        for item in heapq.merge(*streams, key=itemgetter(0)):
            yield item[1], item[2]

    def summary(self) -> BagSummary:
        """:func:`summary` of this bag."""
        return summary(self._directory)

    def _iter_file(
        self,
        path: Path,
        topics: list[str] | None,
        start_ns: int | None,
        end_ns: int | None,
        factory: Any,
    ) -> Iterator[tuple[int, BagMessage, Any]]:
        try:
            with open(path, "rb") as stream:
                reader = make_reader(
                    stream, validate_crcs=True, decoder_factories=[factory] if factory else ()
                )
                decoders: dict[int, Any] = {}
                for schema, channel, message in reader.iter_messages(
                    topics=topics,
                    log_time_order=True,
                    starting_at=start_ns,
                    ending_before=end_ns,
                ):
                    item = BagMessage(
                        channel.topic,
                        schema.name if schema is not None else "",
                        message.log_time,
                        message.publish_time,
                        bytes(message.data),
                    )
                    decoded = None
                    if factory is not None:
                        decoder = decoders.get(channel.id)
                        if decoder is None:
                            decoder = factory.decoder_for(channel.message_encoding, schema)
                            if decoder is None:
                                raise BagFormatError(
                                    f"{path}: no ros2msg/cdr decoder for {channel.topic!r}"
                                )
                            decoders[channel.id] = decoder
                        decoded = decoder(item.data)
                    yield message.log_time, item, decoded
        except BagFormatError:
            raise
        except GeneratorExit:
            raise
        except Exception as exc:  # noqa: BLE001 - zstd, lz4, struct, decoders raise their own
            # only reached by files without CRCs (verify() passed): name the damage, no traceback
            raise BagCorruptError(
                f"{path}: unreadable ({type(exc).__name__}: {exc}); {_RECOVER_HINT}"
            ) from None


def read_messages(
    directory: str | os.PathLike[str], topics: Iterable[str] | None = None
) -> Iterator[BagMessage]:
    """Messages of a bag in log-time order across split files.

    Each is a :class:`BagMessage` ``(topic, type_name, log_time_ns, publish_time_ns, data)``.

    Parameters
    ----------
    directory : str or Path
        Bag directory.
    topics : iterable of str, optional
        Only these topics.
    """
    yield from BagReader(directory).messages(topics)


def _decode_run(stats: Iterable[FileStats]) -> dict[str, Any]:
    for item in stats:
        record = item.records.get(RUN_RECORD)
        if record is not None:
            try:
                return decode_run_metadata(record)
            except ValueError as exc:
                raise BagCorruptError(
                    f"{item.path}: run metadata record {RUN_RECORD!r} is damaged ({exc})"
                ) from None
    return {}


def summary(directory: str | os.PathLike[str]) -> BagSummary:
    """Per-topic counts, time range and metadata of a bag, from the data files' summaries.

    Works on a bag whose writer is running or crashed: it then covers the finalised files and
    names the others in ``unlisted_files``. ``directory`` may also be one ``.mcap`` file.

    Raises
    ------
    BagNotFoundError
        Nothing at ``directory``.
    BagFormatError
        A file ``metadata.yaml`` lists is missing, damaged (CRC, length, truncation: the
        subclasses) or not a finalised MCAP file.
    """
    directory, single = resolve_bag(directory)
    if single is not None:
        verify(single)
        stats = [inspect_finalized(single)]
        return _summary_of(single, None, stats, ())
    document = load_metadata(directory)
    if document is None and not list_data_files(directory):
        raise BagFormatError(f"{directory}: not a bag (no metadata.yaml, no .mcap files)")
    info: Mapping[str, Any] = info_of(document) if document else {}
    listed = [PurePath(p).name for p in info.get("relative_file_paths") or []]
    missing = [name for name in listed if not (directory / name).is_file()]
    if missing:
        raise BagFormatError(f"{directory}: listed files missing: {missing}")
    for name in listed:
        verify(directory / name)
    stats = [inspect_finalized(directory / name) for name in listed]
    unlisted = tuple(p.name for p in list_data_files(directory) if p.name not in set(listed))
    return _summary_of(directory, document, stats, unlisted)


def _summary_of(
    directory: Path,
    document: dict[str, Any] | None,
    stats: list[FileStats],
    unlisted: tuple[str, ...],
) -> BagSummary:
    info: Mapping[str, Any] = info_of(document) if document else {}

    declared = {t.name: t for t in topics_from_metadata(document)} if document else {}
    topics: dict[str, TopicSummary] = {}
    for name, entry in declared.items():
        topics[name] = TopicSummary(name, entry.type_name, 0, entry.qos, entry.type_hash)
    for item in stats:
        for channel in item.channels:
            if channel.topic not in topics:
                topics[channel.topic] = TopicSummary(
                    channel.topic,
                    channel.type_name,
                    0,
                    parse_qos(channel.metadata.get("offered_qos_profiles", "")),
                    channel.metadata.get("topic_type_hash", ""),
                )
        for topic, count in item.counts.items():
            old = topics.get(topic)
            if old is not None:
                topics[topic] = TopicSummary(
                    old.name, old.type_name, old.message_count + count, old.qos, old.type_hash
                )
    filled = [s for s in stats if s.message_count]
    run = _decode_run(stats)
    if not run and unlisted:
        try:
            run = _decode_run([inspect_finalized(directory / unlisted[0])])
        except BagFormatError:
            run = {}
    return BagSummary(
        directory=directory,
        rosbag2_version=info.get("version"),
        ros_distro=info.get("ros_distro"),
        files=tuple(FileEntry(s.path.name, s.message_count, s.start_ns, s.end_ns) for s in stats),
        topics=topics,
        message_count=sum(s.message_count for s in stats),
        start_ns=min(s.start_ns for s in filled) if filled else None,
        end_ns=max(s.end_ns for s in filled) if filled else None,
        metadata=run,
        custom_data=dict(info.get("custom_data") or {}),
        unlisted_files=unlisted,
    )
