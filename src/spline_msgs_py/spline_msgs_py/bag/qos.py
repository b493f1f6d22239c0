"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``).

rosbag2 up to metadata version 8 (Humble writes 5, Iron 8) stores the profiles as a YAML
*string* with integer enum values; version 9 (Jazzy) stores a YAML *list* with lower-case
enum names. Both forms, and the MCAP channel metadata key ``offered_qos_profiles`` (always a
string), are produced and parsed here.  The profiles are :class:`spline_msgs_py.qos.QosProfile`
(re-exported here).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import Any

import yaml

from ..qos import DURATIONS, POLICIES, QosProfile

__all__ = [
    "DEFAULT_QOS", "QosProfile", "dump_qos", "dump_qos_string", "parse_qos", "profile_from_mapping",
    "profile_to_mapping",
]

#: Keys of a rosbag2 profile mapping, in the order rosbag2 writes them.
_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
         "liveliness_lease_duration", "avoid_ros_namespace_conventions")


def _enum_name(field: str, value: object) -> str:
    table = POLICIES[field]
    if isinstance(value, bool):
        raise ValueError(f"qos {field}: {value!r} is not an enum name or number")
    if isinstance(value, int):
        for name, number in table.items():
            if number == value:
                return name
        raise ValueError(f"qos {field}: unknown enum number {value}")
    if isinstance(value, str):
        name = value.strip().lower()
        if name in table:
            return name
    raise ValueError(f"qos {field}: {value!r} is not one of {sorted(table)}")


def _duration(field: str, value: object) -> tuple[int, int]:
    if isinstance(value, Mapping):
        sec, nsec = value.get("sec", 0), value.get("nsec", 0)
    elif isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        sec, nsec = value
    else:
        raise ValueError(f"qos {field}: expected {{sec, nsec}}, got {value!r}")
    if not isinstance(sec, int) or not isinstance(nsec, int) or sec < 0 or nsec < 0:
        raise ValueError(f"qos {field}: sec and nsec must be non-negative integers")
    return (sec, nsec)


def profile_from_mapping(data: Mapping[str, Any]) -> QosProfile:
    """Build a profile from a rosbag2-style mapping (enum names or numbers); missing keys default."""
    if not isinstance(data, Mapping):
        raise ValueError(f"qos profile must be a mapping, got {type(data).__name__}")
    unknown = set(data) - {f.name for f in fields(QosProfile)}
    if unknown:
        raise ValueError(f"qos profile: unknown keys {sorted(unknown)}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in POLICIES:
            kwargs[key] = _enum_name(key, value)
        elif key in DURATIONS:
            kwargs[key] = _duration(key, value)
        elif key == "avoid_ros_namespace_conventions":
            kwargs[key] = bool(value)
        else:  # depth
            kwargs[key] = value
    return QosProfile(**kwargs)


def profile_to_mapping(profile: QosProfile, version: int) -> dict[str, Any]:
    """rosbag2 mapping of ``profile``: integer enums for ``version < 9``, names from version 9 on."""
    as_name = version >= 9
    out: dict[str, Any] = {}
    for key in _KEYS:
        value = getattr(profile, key)
        if key in POLICIES:
            out[key] = value if as_name else POLICIES[key][value]
        elif key in DURATIONS:
            out[key] = {"sec": value[0], "nsec": value[1]}
        else:
            out[key] = value
    return out


#: Profile used when :meth:`BagWriter.add_topic` gets no QoS: reliable, volatile, keep_last 10.
DEFAULT_QOS = QosProfile()


def parse_qos(qos: object) -> tuple[QosProfile, ...]:
    """Normalise a QoS description into profiles.

    Parameters
    ----------
    qos : None, str, mapping, QosProfile or sequence of those
        ``None`` gives ``(DEFAULT_QOS,)``; a string is parsed as YAML (rosbag2's
        ``offered_qos_profiles`` text, a list of profiles or a single profile mapping).
        An empty string or list gives ``()`` (rosbag2 writes that for unknown QoS).

    Returns
    -------
    tuple of QosProfile
    """
    if qos is None:
        return (DEFAULT_QOS,)
    if isinstance(qos, QosProfile):
        return (qos,)
    if isinstance(qos, str):
        try:
            qos = yaml.safe_load(qos) if qos.strip() else []
        except yaml.YAMLError as exc:
            raise ValueError(f"qos_yaml: not valid YAML: {exc}") from None
        if qos is None:
            return ()
    if isinstance(qos, Mapping):
        return (profile_from_mapping(qos),)
    if isinstance(qos, Sequence) and not isinstance(qos, str):
        return tuple(p if isinstance(p, QosProfile) else profile_from_mapping(p) for p in qos)
    raise ValueError(f"qos_yaml: cannot interpret {type(qos).__name__} as QoS profiles")


def dump_qos(profiles: Sequence[QosProfile], version: int) -> str | list[dict[str, Any]]:
    """``offered_qos_profiles`` value of ``metadata.yaml`` for rosbag2 ``version``."""
    items = [profile_to_mapping(p, version) for p in profiles]
    if version >= 9:
        return items
    return _dump_yaml_list(items)


def dump_qos_string(profiles: Sequence[QosProfile], version: int) -> str:
    """``offered_qos_profiles`` value of the MCAP channel metadata (always a YAML string)."""
    return _dump_yaml_list([profile_to_mapping(p, version) for p in profiles])


def _dump_yaml_list(items: list[dict[str, Any]]) -> str:
    if not items:
        return ""
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).strip()
