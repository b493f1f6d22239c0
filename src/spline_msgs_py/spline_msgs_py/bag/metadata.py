"""rosbag2 ``metadata.yaml`` (versions 5, 8 and 9) and the run-metadata records in MCAP files.

Versions
--------
9 is what rosbag2 Jazzy writes; 5 what Humble writes (Humble's ``ros2 bag`` reads no newer
QoS form); 8 is the last layout before Jazzy's (QoS still a YAML string with integer enums,
with ``ros_distro``), which Iron's reader also reads (Iron itself writes 7).

What goes where
---------------
``metadata.yaml``
    rosbag2's ``rosbag2_bagfile_information``, keys in the order of rosbag2's encoder
    (``rosbag2_storage/yaml.hpp``): ``version, storage_identifier, duration, starting_time,
    message_count, topics_with_message_count, compression_format, compression_mode,
    relative_file_paths, files``, then ``custom_data`` (string to string, ``~`` when empty)
    from version 6 and ``ros_distro`` from version 8.  Topics carry ``type_description_hash``
    from version 7; ``offered_qos_profiles`` is a YAML list with enum names from version 9
    and a YAML string with integer enums before.
MCAP metadata record ``rosbag2``
    Version 9: key ``serialized_metadata`` only, the ``BagMetadata`` mapping as YAML (the
    inner mapping of ``metadata.yaml``, without the ``rosbag2_bagfile_information`` key), as
    rosbag2 Jazzy's MCAP plugin writes it (``update_metadata``) when a file is opened and
    again when it is closed; readers take the last one.  Versions 5 and 8: key
    ``ROS_DISTRO`` only, as Humble's and Iron's plugin write it.
MCAP metadata record ``spline_stack.run`` (in every split file)
    The run metadata passed to :class:`~spline_msgs_py.bag.BagWriter`, each value JSON-encoded,
    so it survives a crash and round-trips exactly (lists, numbers, nested mappings).
MCAP metadata record ``spline_stack.bag`` (in every split file)
    The writer's settings needed to rebuild ``metadata.yaml``: ``rosbag2_version``,
    ``ros_distro``, ``file_index``, ``writer``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .errors import BagFormatError
from .layout import METADATA_FILE, atomic_write_text
from .qos import QosProfile, dump_qos, parse_qos

__all__ = [
    "BAG_RECORD",
    "ROSBAG2_RECORD",
    "ROS_DISTRO_KEY",
    "SERIALIZED_METADATA_KEY",
    "RUN_RECORD",
    "SUPPORTED_VERSIONS",
    "FileEntry",
    "TopicEntry",
    "build_metadata",
    "custom_data_from_run",
    "decode_run_metadata",
    "default_ros_distro",
    "dump_metadata",
    "encode_run_metadata",
    "info_of",
    "load_metadata",
    "parse_serialized_metadata",
    "parse_yaml",
    "rosbag2_record",
    "serialize_metadata",
    "topics_from_metadata",
    "write_metadata",
]

#: rosbag2 metadata versions this package writes: 5 (Humble), 8 (pre-Jazzy), 9 (Jazzy and later).
SUPPORTED_VERSIONS = (5, 8, 9)
RUN_RECORD = "spline_stack.run"
BAG_RECORD = "spline_stack.bag"
#: Name of rosbag2's MCAP metadata record and its keys (Jazzy; Humble and Iron).
ROSBAG2_RECORD = "rosbag2"
SERIALIZED_METADATA_KEY = "serialized_metadata"
ROS_DISTRO_KEY = "ROS_DISTRO"
_TOP_KEY = "rosbag2_bagfile_information"


def default_ros_distro(version: int) -> str:
    """ROS distribution recorded for metadata ``version`` when none is given (5: humble, 8: iron)."""
    return {5: "humble", 8: "iron"}.get(version, "jazzy")


@dataclass(frozen=True)
class TopicEntry:
    """A topic of the bag as ``metadata.yaml`` lists it.

    Parameters
    ----------
    name : str
        Topic name, e.g. ``"/clock"``.
    type_name : str
        ROS 2 type, ``pkg/msg/Type``.
    qos : tuple of QosProfile
        Offered QoS profiles.
    type_hash : str
        ``RIHS01_...`` type description hash or ``""`` when unknown.
    message_count : int
        Messages on the topic in the whole bag.
    """

    name: str
    type_name: str
    qos: tuple[QosProfile, ...]
    type_hash: str
    message_count: int


@dataclass(frozen=True)
class FileEntry:
    """One split file: relative path, message count and log-time range [ns].

    ``start_ns`` and ``end_ns`` are meaningful only when ``message_count > 0``.
    """

    path: str
    message_count: int
    start_ns: int
    end_ns: int


def build_metadata(
    *,
    version: int,
    topics: Sequence[TopicEntry],
    files: Sequence[FileEntry],
    custom_data: Mapping[str, str] | None,
    ros_distro: str,
) -> dict[str, Any]:
    """The ``metadata.yaml`` document (a dict with the single key ``rosbag2_bagfile_information``).

    Bag ``starting_time`` is the earliest message log time, ``duration`` the latest minus the
    earliest (rosbag2's convention), both 0 for a bag without messages.
    """
    if version not in SUPPORTED_VERSIONS:
        raise ValueError(f"version: {version} not in {SUPPORTED_VERSIONS}")
    filled = [f for f in files if f.message_count > 0]
    start = min((f.start_ns for f in filled), default=0)
    end = max((f.end_ns for f in filled), default=0)
    topic_items = []
    for topic in topics:
        meta: dict[str, Any] = {
            "name": topic.name,
            "type": topic.type_name,
            "serialization_format": "cdr",
            "offered_qos_profiles": dump_qos(topic.qos, version),
        }
        if version >= 7:
            meta["type_description_hash"] = topic.type_hash
        topic_items.append({"topic_metadata": meta, "message_count": topic.message_count})
    info: dict[str, Any] = {
        "version": version,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": topic_items,
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns if f.message_count else 0},
                "duration": {"nanoseconds": (f.end_ns - f.start_ns) if f.message_count else 0},
                "message_count": f.message_count,
            }
            for f in files
        ],
    }
    if version >= 6:
        info["custom_data"] = dict(custom_data) if custom_data else None
    if version >= 8:
        info["ros_distro"] = ros_distro
    return {_TOP_KEY: info}


class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):  # type: ignore[misc] # libyaml: ~10x faster
    """Safe dumper writing null as ``~``, as yaml-cpp (rosbag2) does."""


_Dumper.add_representer(type(None), lambda dumper, _: dumper.represent_scalar("tag:yaml.org,2002:null", "~"))
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=10**6)


def dump_metadata(document: Mapping[str, Any]) -> str:
    """YAML text of a ``metadata.yaml`` document, keys in rosbag2's order."""
    return _dump(dict(document))


def serialize_metadata(document: Mapping[str, Any]) -> str:
    """``serialized_metadata`` of the MCAP ``rosbag2`` record: the ``BagMetadata`` mapping as YAML.

    As rosbag2 Jazzy's ``MCAPStorage::update_metadata`` (``YAML::Dump`` of the encoded
    ``BagMetadata``): the mapping under ``rosbag2_bagfile_information``, without that key.
    """
    return _dump(dict(info_of(document)))


def parse_serialized_metadata(text: str) -> dict[str, Any]:
    """Inverse of :func:`serialize_metadata`: the ``BagMetadata`` mapping.

    Raises
    ------
    BagFormatError
        The text is not YAML or not a mapping with an integer ``version``.
    """
    try:
        info = parse_yaml(text)
    except yaml.YAMLError as exc:
        raise BagFormatError(f"{SERIALIZED_METADATA_KEY}: not valid YAML: {exc}") from None
    if not isinstance(info, dict) or not isinstance(info.get("version"), int):
        raise BagFormatError(f"{SERIALIZED_METADATA_KEY}: not a rosbag2 BagMetadata mapping")
    return info


def rosbag2_record(document: Mapping[str, Any], ros_distro: str) -> dict[str, str]:
    """The MCAP ``rosbag2`` record that rosbag2 of the document's version writes.

    Version 9: ``{"serialized_metadata": <YAML>}`` (Jazzy; the distro is inside); older:
    ``{"ROS_DISTRO": ros_distro}`` (Humble, Iron).
    """
    if info_of(document)["version"] >= 9:
        return {SERIALIZED_METADATA_KEY: serialize_metadata(document)}
    return {ROS_DISTRO_KEY: ros_distro}


def parse_yaml(text: str) -> Any:
    """Safe-load YAML text (libyaml when available)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a safe loader


def write_metadata(directory: Path, document: Mapping[str, Any]) -> None:
    """Atomically replace ``directory/metadata.yaml`` by ``document``."""
    atomic_write_text(directory / METADATA_FILE, dump_metadata(document))


def load_metadata(directory: Path) -> dict[str, Any] | None:
    """The whole ``metadata.yaml`` document, or ``None`` when the file does not exist.

    Raises
    ------
    BagFormatError
        The file exists but is not a rosbag2 metadata document.
    """
    path = directory / METADATA_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except UnicodeDecodeError:
        raise BagFormatError(f"{path}: not a text file (not UTF-8)") from None
    try:
        document = parse_yaml(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise BagFormatError(f"{path}: not valid YAML{at}") from None
    if not isinstance(document, dict) or not isinstance(document.get(_TOP_KEY), dict):
        raise BagFormatError(f"{path}: no {_TOP_KEY!r} mapping (not a rosbag2 metadata.yaml)")
    info = document[_TOP_KEY]
    paths = info.get("relative_file_paths")
    if not isinstance(paths, list) or not all(isinstance(p, str) and p for p in paths):
        raise BagFormatError(f"{path}: relative_file_paths is not a list of file names")
    try:
        topics_from_metadata(document)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagFormatError(
            f"{path}: topics_with_message_count is malformed ({type(exc).__name__}: {exc})"
        ) from None
    return document


def info_of(document: Mapping[str, Any]) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a metadata document."""
    return document[_TOP_KEY]


def topics_from_metadata(document: Mapping[str, Any]) -> list[TopicEntry]:
    """Topic entries listed by a metadata document (QoS parsed from either form)."""
    entries = []
    for item in info_of(document).get("topics_with_message_count") or []:
        meta = item["topic_metadata"]
        entries.append(
            TopicEntry(
                name=meta["name"],
                type_name=meta["type"],
                qos=parse_qos(meta.get("offered_qos_profiles") or ""),
                type_hash=meta.get("type_description_hash", "") or "",
                message_count=int(item.get("message_count", 0)),
            )
        )
    return entries


def encode_run_metadata(metadata: Mapping[str, Any] | None) -> dict[str, str]:
    """MCAP ``spline_stack.run`` record: every value JSON-encoded (exact round trip).

    Raises
    ------
    ValueError
        A key is not a string or a value is not JSON-serialisable (message names ``metadata``).
    """
    encoded: dict[str, str] = {}
    for key, value in (metadata or {}).items():
        if not isinstance(key, str) or not key:
            raise ValueError(f"metadata: keys must be non-empty strings, got {key!r}")
        try:
            encoded[key] = json.dumps(value, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"metadata[{key!r}]: not JSON-serialisable ({exc})") from None
    return encoded


def decode_run_metadata(record: Mapping[str, str]) -> dict[str, Any]:
    """Inverse of :func:`encode_run_metadata`."""
    return {key: json.loads(value) for key, value in record.items()}


def custom_data_from_run(metadata: Mapping[str, Any] | None) -> dict[str, str]:
    """``metadata.yaml`` ``custom_data`` (string to string): strings as-is, others as JSON."""
    return {
        key: value if isinstance(value, str) else json.dumps(value, sort_keys=True)
        for key, value in (metadata or {}).items()
    }
