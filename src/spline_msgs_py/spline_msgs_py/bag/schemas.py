"""``ros2msg`` schema texts and type hashes, generated from rosbags' type stores.

The writer takes the schema text as an argument, so any source works; this helper exists for
tests and for callers without ``.msg`` files (no ROS install). It needs ``rosbags``.

The text has rosbag2's layout (``docs/message_definition_encoding.md`` of rosbag2): the root
definition first, then every dependency after a line of 80 ``=`` and a line
``MSG: pkg/Type``. rosbags' generator drops comments and blank lines, which the format allows.

For the project's own types, :func:`type_description_hash` uses the hashes of
``spline_msgs_py.msg`` (computed from the project's ``.msg`` texts).
"""

from __future__ import annotations

import functools

__all__ = ["SEPARATOR", "ros2msg_schema", "split_schema", "type_description_hash"]

#: Line that separates definitions in a ``ros2msg`` schema (followed by ``MSG: pkg/Type``).
SEPARATOR = "=" * 80


@functools.lru_cache(maxsize=8)
def _typestore(distro: str):  # noqa: ANN202 - rosbags type
    from rosbags.typesys import Stores, get_typestore

    stores = {
        "humble": Stores.ROS2_HUMBLE,
        "iron": Stores.ROS2_IRON,
        "jazzy": Stores.ROS2_JAZZY,
    }
    if distro not in stores:
        raise ValueError(f"distro: must be one of {sorted(stores)}, got {distro!r}")
    return get_typestore(stores[distro])


def ros2msg_schema(type_name: str, distro: str = "humble") -> str:
    """Complete ``ros2msg`` definition of a type known to rosbags' ``distro`` type store.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``, e.g. ``"std_msgs/msg/Float64MultiArray"``.
    distro : {"humble", "iron", "jazzy"}, optional

    Returns
    -------
    str
        Definition text with dependencies concatenated.

    Raises
    ------
    ValueError
        Unknown type or distro.
    """
    store = _typestore(distro)
    if type_name not in store.types:
        raise ValueError(f"type_name: {type_name!r} not in the {distro} type store")
    text, _ = store.generate_msgdef(type_name, ros_version=2)
    return text


def split_schema(type_name: str, schema_text: str) -> dict[str, str]:
    """Split a ``ros2msg`` schema into ``{"pkg/msg/Type": definition}`` (root first)."""
    parts: dict[str, str] = {}
    blocks = schema_text.split(f"{SEPARATOR}\n")
    parts[type_name] = blocks[0]
    for block in blocks[1:]:
        head, _, body = block.partition("\n")
        if not head.startswith("MSG:"):
            raise ValueError(f"schema_text: expected 'MSG: pkg/Type' after separator, got {head!r}")
        name = head[4:].strip()
        pkg, _, rest = name.partition("/")
        if "/" not in rest:
            name = f"{pkg}/msg/{rest}"
        parts[name] = body
    return parts


def _project_type_hash(type_name: str, schema_text: str) -> str | None:
    """:func:`spline_msgs_py.msg.type_hash` if ``schema_text`` is the project's own schema of the type."""
    try:
        from spline_msgs_py import msg

        if msg.schema_text(type_name) == schema_text:
            return str(msg.type_hash(type_name))
    except Exception:  # noqa: BLE001 - not a project type, or no message backend here
        pass
    return None


def type_description_hash(type_name: str, schema_text: str) -> str:
    """REP-2011 ``RIHS01_...`` hash of a type from its ``ros2msg`` schema; ``""`` if unknown.

    A type of the project whose ``schema_text`` is the project's schema
    (:func:`spline_msgs_py.msg.schema_text`) gets :func:`spline_msgs_py.msg.type_hash`;
    any other schema is parsed with rosbags and hashed, so it works for types neither
    ships. Returns ``""`` when rosbags is missing or parsing fails (rosbag2 also writes an
    empty hash when it has none).
    """
    project = _project_type_hash(type_name, schema_text)
    if project is not None:
        return project
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        store = get_typestore(Stores.EMPTY)
        types = {}
        for name, body in split_schema(type_name, schema_text).items():
            types.update(get_types_from_msg(body, name))
        store.register(types)
        return str(store.hash_rihs01(type_name))
    except Exception:  # noqa: BLE001 - optional metadata, never fatal
        return ""
