"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``).

rosbag2 up to metadata version 8 (Humble writes 5, Iron 8) stores the profiles as a YAML
*string* with integer enum values; version 9 (Jazzy) stores a YAML *list* with lower-case
enum names. Both forms, and the MCAP channel metadata key ``offered_qos_profiles`` (always a
string), are produced and parsed here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

__all__ = ["DEFAULT_QOS", "QosProfile", "dump_qos", "dump_qos_string", "parse_qos"]

# rmw enum values (rmw/types.h); rosbags.interfaces uses the same numbers.
_HISTORY = {"system_default": 0, "keep_last": 1, "keep_all": 2, "unknown": 3}
_RELIABILITY = {
    "system_default": 0,
    "reliable": 1,
    "best_effort": 2,
    "unknown": 3,
    "best_available": 4,
}
_DURABILITY = {
    "system_default": 0,
    "transient_local": 1,
    "volatile": 2,
    "unknown": 3,
    "best_available": 4,
}
_LIVELINESS = {
    "system_default": 0,
    "automatic": 1,
    "manual_by_node": 2,
    "manual_by_topic": 3,
    "unknown": 4,
    "best_available": 5,
}
_ENUMS = {
    "history": _HISTORY,
    "reliability": _RELIABILITY,
    "durability": _DURABILITY,
    "liveliness": _LIVELINESS,
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


def _enum_name(field: str, value: object) -> str:
    table = _ENUMS[field]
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


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile of a topic.

    Enum fields hold rmw's lower-case names (``"keep_last"``, ``"reliable"``, ...);
    durations are ``(sec, nsec)``, where ``(0, 0)`` means the rmw default (unset).
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = (0, 0)
    lifespan: tuple[int, int] = (0, 0)
    liveliness: str = "system_default"
    liveliness_lease_duration: tuple[int, int] = (0, 0)
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for field in _ENUMS:
            if getattr(self, field) not in _ENUMS[field]:
                raise ValueError(f"qos {field}: {getattr(self, field)!r} is not a known name")
        if not isinstance(self.depth, int) or isinstance(self.depth, bool) or self.depth < 0:
            raise ValueError(f"qos depth: must be a non-negative integer, got {self.depth!r}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> QosProfile:
        """Build from a rosbag2-style mapping (enum names or numbers); missing keys default."""
        if not isinstance(data, Mapping):
            raise ValueError(f"qos profile must be a mapping, got {type(data).__name__}")
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"qos profile: unknown keys {sorted(unknown)}")
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key in _ENUMS:
                kwargs[key] = _enum_name(key, value)
            elif key in _DURATIONS:
                kwargs[key] = _duration(key, value)
            elif key == "avoid_ros_namespace_conventions":
                kwargs[key] = bool(value)
            else:  # depth
                kwargs[key] = value
        return cls(**kwargs)

    def to_mapping(self, version: int) -> dict[str, Any]:
        """rosbag2 mapping: integer enums for ``version < 9``, names from version 9 on."""
        as_name = version >= 9

        def enum(field: str) -> int | str:
            name = getattr(self, field)
            return name if as_name else _ENUMS[field][name]

        def dur(value: tuple[int, int]) -> dict[str, int]:
            return {"sec": value[0], "nsec": value[1]}

        return {
            "history": enum("history"),
            "depth": self.depth,
            "reliability": enum("reliability"),
            "durability": enum("durability"),
            "deadline": dur(self.deadline),
            "lifespan": dur(self.lifespan),
            "liveliness": enum("liveliness"),
            "liveliness_lease_duration": dur(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }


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
        return (QosProfile.from_mapping(qos),)
    if isinstance(qos, Sequence) and not isinstance(qos, str):
        return tuple(p if isinstance(p, QosProfile) else QosProfile.from_mapping(p) for p in qos)
    raise ValueError(f"qos_yaml: cannot interpret {type(qos).__name__} as QoS profiles")


def dump_qos(profiles: Sequence[QosProfile], version: int) -> str | list[dict[str, Any]]:
    """``offered_qos_profiles`` value of ``metadata.yaml`` for rosbag2 ``version``."""
    items = [p.to_mapping(version) for p in profiles]
    if version >= 9:
        return items
    return _dump_yaml_list(items)


def dump_qos_string(profiles: Sequence[QosProfile], version: int) -> str:
    """``offered_qos_profiles`` value of the MCAP channel metadata (always a YAML string)."""
    return _dump_yaml_list([p.to_mapping(version) for p in profiles])


def _dump_yaml_list(items: list[dict[str, Any]]) -> str:
    if not items:
        return ""
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).strip()
