"""Internal: facts about one MCAP data file, read from its summary section."""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from .errors import BagFormatError

MCAP_MAGIC = b"\x89MCAP0\r\n"
# Everything the mcap readers raise on damaged input.
READ_ERRORS = (McapError, struct.error, OSError, ValueError, KeyError, EOFError, IndexError)


@dataclass(frozen=True)
class ChannelInfo:
    """A channel of a data file (topic, schema and the channel metadata)."""

    topic: str
    type_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class FileStats:
    """Per-file facts: channels in id order, per-topic counts, log-time range [ns]."""

    path: Path
    profile: str
    channels: list[ChannelInfo] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    records: dict[str, dict[str, str]] = field(default_factory=dict)


def inspect_finalized(path: Path) -> FileStats:
    """Stats of a *finalised* MCAP file (magic at both ends, summary with statistics).

    Raises
    ------
    BagFormatError
        The file is not a finalised MCAP file (e.g. the writer died before finishing it).
    """
    try:
        with open(path, "rb") as stream:
            size = os.fstat(stream.fileno()).st_size
            if size < 2 * len(MCAP_MAGIC):
                raise BagFormatError(f"{path}: {size} bytes, too short for a finalised MCAP")
            stream.seek(-len(MCAP_MAGIC), os.SEEK_END)
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagFormatError(f"{path}: no MCAP magic at the end (unfinished file)")
            stream.seek(0)
            reader = make_reader(stream)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise BagFormatError(f"{path}: no summary statistics (unfinished file)")
            for index in summary.chunk_indexes:
                if index.chunk_start_offset + index.chunk_length > size:
                    raise BagFormatError(f"{path}: chunk index points past the end of the file")
            records: dict[str, dict[str, str]] = {}
            for record in reader.iter_metadata():
                records.setdefault(record.name, {}).update(record.metadata)
    except BagFormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - the mcap readers raise many types on bad bytes
        raise BagFormatError(
            f"{path}: not a readable finalised MCAP file ({type(exc).__name__}: {exc})"
        ) from None

    stats = FileStats(path=path, profile=header.profile, records=records)
    by_id: dict[int, ChannelInfo] = {}
    for channel_id in sorted(summary.channels):
        channel = summary.channels[channel_id]
        schema = summary.schemas.get(channel.schema_id)
        info = ChannelInfo(
            topic=channel.topic,
            type_name=schema.name if schema else "",
            schema_encoding=schema.encoding if schema else "",
            schema_data=bytes(schema.data) if schema else b"",
            message_encoding=channel.message_encoding,
            metadata=dict(channel.metadata),
        )
        by_id[channel_id] = info
        stats.channels.append(info)
        stats.counts.setdefault(channel.topic, 0)
    statistics = summary.statistics
    for channel_id, count in statistics.channel_message_counts.items():
        topic = by_id[channel_id].topic if channel_id in by_id else f"<channel {channel_id}>"
        stats.counts[topic] = stats.counts.get(topic, 0) + count
    stats.message_count = statistics.message_count
    if stats.message_count:
        stats.start_ns = statistics.message_start_time
        stats.end_ns = statistics.message_end_time
    return stats
