"""ROS 2 type hashes (REP-2011 ``RIHS01``) of the message types, from their ``.msg`` texts.

Since Iron, every ROS 2 endpoint announces the hash of its type's description in
its DDS USER_DATA QoS (``typehash=RIHS01_<64 hex digits>;``), and rmw reports it
as ``topic_type_hash`` (``ros2 topic info -v``); an endpoint without one shows as
``INVALID``.  The hash is computed here exactly as ``rosidl_generator_type_description``
does, from :data:`~spline_msgs_py.msg.schemas.MSG_DEFINITIONS`, with the standard
library only (no ROS installation needed):

1. each type becomes ``{"type_name": "pkg/msg/Type", "fields": [{"name": ..., "type":
   {"type_id": ..., "capacity": ..., "string_capacity": ..., "nested_type_name": ...}}, ...]}``
   in field order (constants are not part of it; default values are dropped for hashing);
2. the hashed document is ``{"type_description": <the type>, "referenced_type_descriptions":
   [<every type reachable through nested fields, sorted by name>]}``;
3. ``RIHS01_`` + sha256 of its JSON text (``json.dumps`` with ``separators=(", ", ": ")``,
   ASCII, keys in the order above).

ROS ``.msg`` primitives map as rosidl maps them to IDL: ``char`` is ``uint8`` and ``byte``
is ``octet`` (type id ``BYTE``).
"""

from __future__ import annotations

import hashlib
import json
import re
from functools import lru_cache
from typing import Any, Mapping

from .schemas import HUMBLE_DISCOVERY_DEFINITIONS, MSG_DEFINITIONS, normalize_type_name

__all__ = [
    "RIHS01_PREFIX", "FIELD_TYPE_IDS", "type_description", "type_hash", "type_hash_user_data",
    "parse_type_hash_user_data", "humble_type_hash",
]

#: Prefix of a version-1 ROS interface hash string.
RIHS01_PREFIX = "RIHS01_"

#: type_description_interfaces/msg/FieldType ids of the scalar element types.
FIELD_TYPE_IDS: dict[str, int] = {
    "nested": 1, "int8": 2, "uint8": 3, "char": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7,
    "int64": 8, "uint64": 9, "float32": 10, "float64": 11, "bool": 15, "byte": 16, "string": 17,
    "wstring": 18, "bounded_string": 21, "bounded_wstring": 22,
}
_ARRAY, _BOUNDED_SEQUENCE, _UNBOUNDED_SEQUENCE = 48, 96, 144  # id offsets of the container kinds

# "<type>[<=N]|[N]|[] name [default]" / "<type> NAME=value" (constant)
_TYPE = re.compile(r"^([A-Za-z][A-Za-z0-9_/]*)(?:<=(\d+))?(?:\[(<=)?(\d*)\])?$")
_CONSTANT = re.compile(r"^\S+\s+[A-Za-z][A-Za-z0-9_]*\s*=")


def _field_type(type_text: str, package: str) -> dict[str, Any]:
    match = _TYPE.match(type_text)
    if match is None:
        raise ValueError(f"cannot parse field type {type_text!r}")
    base, string_bound, seq_bounded, size = match.groups()
    is_container = "[" in type_text
    nested = ""
    if base in ("string", "wstring"):
        element = FIELD_TYPE_IDS[f"bounded_{base}" if string_bound else base]
    elif base in FIELD_TYPE_IDS and base not in ("nested", "bounded_string", "bounded_wstring"):
        element = FIELD_TYPE_IDS[base]
    else:
        element = FIELD_TYPE_IDS["nested"]
        nested = normalize_type_name(base if "/" in base else f"{package}/{base}")
    capacity = 0
    if not is_container:
        type_id = element
    elif seq_bounded:
        type_id, capacity = element + _BOUNDED_SEQUENCE, int(size)
    elif size:
        type_id, capacity = element + _ARRAY, int(size)
    else:
        type_id = element + _UNBOUNDED_SEQUENCE
    return {"type_id": type_id, "capacity": capacity,
            "string_capacity": int(string_bound) if string_bound else 0, "nested_type_name": nested}


def _individual(type_name: str, definitions: Mapping[str, str]) -> dict[str, Any]:
    package = type_name.split("/")[0]
    fields = []
    for line in definitions[type_name].splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or _CONSTANT.match(line):
            continue
        type_text, name = line.split()[:2]
        fields.append({"name": name, "type": _field_type(type_text, package)})
    if not fields:  # rosidl gives an empty message one placeholder member
        fields.append({"name": "structure_needs_at_least_one_member",
                       "type": {"type_id": FIELD_TYPE_IDS["uint8"], "capacity": 0, "string_capacity": 0,
                                "nested_type_name": ""}})
    return {"type_name": type_name, "fields": fields}


def type_description(type_name: str, definitions: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The hashed form of a type's description (``TypeDescription`` without default values).

    Parameters
    ----------
    type_name : str
        ``"std_msgs/msg/Float64MultiArray"`` (also ``pkg/Type`` or the DDS name).
    definitions : mapping of str to str, optional
        ``.msg`` texts by type name (default :data:`~spline_msgs_py.msg.schemas.MSG_DEFINITIONS`).

    Returns
    -------
    dict
        ``{"type_description": {...}, "referenced_type_descriptions": [...]}``, as in the
        ``type_description_msg`` of rosidl's ``share/<pkg>/msg/<Type>.json`` minus the
        ``default_value`` entries.

    Raises
    ------
    KeyError
        If the type or a type it references has no definition.
    """
    defs = MSG_DEFINITIONS if definitions is None else definitions
    root = normalize_type_name(type_name)
    described: dict[str, dict[str, Any]] = {}
    pending = [root]
    while pending:
        name = pending.pop()
        if name in described:
            continue
        if name not in defs:
            raise KeyError(f"no .msg definition for {name!r} (needed for the type hash of {root})")
        described[name] = _individual(name, defs)
        pending.extend(f["type"]["nested_type_name"] for f in described[name]["fields"]
                       if f["type"]["nested_type_name"])
    return {"type_description": described.pop(root),
            "referenced_type_descriptions": [described[n] for n in sorted(described)]}


def _hash_of(description: dict[str, Any]) -> str:
    text = json.dumps(description, skipkeys=False, ensure_ascii=True, check_circular=True, allow_nan=False,
                      indent=None, separators=(", ", ": "), sort_keys=False)
    return RIHS01_PREFIX + hashlib.sha256(text.encode("utf-8")).hexdigest()


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """``RIHS01_<sha256 hex>`` of a type of :data:`~spline_msgs_py.msg.schemas.MSG_DEFINITIONS`.

    Examples
    --------
    >>> type_hash("std_msgs/msg/Float64")[:7]
    'RIHS01_'
    """
    return _hash_of(type_description(type_name))


@lru_cache(maxsize=None)
def humble_type_hash(type_name: str) -> str:
    """Like :func:`type_hash`, with the rmw_dds_common definitions in Humble's layout."""
    return _hash_of(type_description(type_name, {**MSG_DEFINITIONS, **HUMBLE_DISCOVERY_DEFINITIONS}))


def type_hash_user_data(hash_string: str) -> bytes:
    """The USER_DATA text rmw puts on a reader/writer: ``b"typehash=RIHS01_...;"``.

    Raises
    ------
    ValueError
        If ``hash_string`` is not ``RIHS01_`` followed by 64 lowercase hex digits.
    """
    if not re.fullmatch(RIHS01_PREFIX + "[0-9a-f]{64}", hash_string):
        raise ValueError(f"hash_string {hash_string!r} is not 'RIHS01_' + 64 hex digits")
    return f"typehash={hash_string};".encode("ascii")


def parse_type_hash_user_data(user_data: bytes | None) -> str | None:
    """The ``RIHS01_...`` hash in an endpoint's USER_DATA (``key=value;`` pairs), or None."""
    if not user_data:
        return None
    for item in bytes(user_data).decode("utf-8", "replace").split(";"):
        key, sep, value = item.partition("=")
        if sep and key.strip() == "typehash" and re.fullmatch(RIHS01_PREFIX + "[0-9a-f]{64}", value.strip()):
            return value.strip()
    return None
