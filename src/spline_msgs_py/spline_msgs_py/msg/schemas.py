"""ROS 2 ``.msg`` definitions and the concatenated ``ros2msg`` schema text.

No dependency beyond the standard library: the bag tools can use this without
any DDS library or ``rclpy``.

The concatenation follows rosbag2's ``LocalMessageDefinitionSource`` exactly:
the top-level definition first, then each dependency, depth first, in sorted
order of the dependency names as written in the field types (a bare type such as
``Pose`` is qualified with the current package: ``geometry_msgs/Pose``), each
one once, preceded by ``"\\n" + "=" * 80 + "\\nMSG: <pkg>/<Type>\\n"``.  The
``.msg`` texts below carry the constants, fields, types and defaults of the ROS 2
files (comments left out: they are not part of the type); they are the same in
Humble and Jazzy except ``rmw_dds_common/msg/Gid`` (Jazzy's here, Humble's in
:data:`HUMBLE_DISCOVERY_DEFINITIONS`).  They are also the input of the type hashes
(:mod:`spline_msgs_py.msg.type_hash`).
"""

from __future__ import annotations

import re
from typing import Mapping

__all__ = [
    "MSG_DEFINITIONS", "HUMBLE_DISCOVERY_DEFINITIONS", "SCHEMA_ENCODING", "MESSAGE_ENCODING", "DELIMITER",
    "normalize_type_name", "schema_text", "dds_type_name", "ros_type_name_from_dds",
]

#: MCAP schema encoding of :func:`schema_text`.
SCHEMA_ENCODING = "ros2msg"
#: MCAP message encoding of the serialized payloads.
MESSAGE_ENCODING = "cdr"
#: The 80 '=' line rosbag2 puts before each dependency.
DELIMITER = "=" * 80

#: "pkg/msg/Type" -> .msg text (one field per line, trailing newline).
MSG_DEFINITIONS: dict[str, str] = {
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/msg/Duration": "int32 sec\nuint32 nanosec\n",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/msg/String": "string data\n",
    "std_msgs/msg/Float64": "float64 data\n",
    "std_msgs/msg/Bool": "bool data\n",
    "std_msgs/msg/Int64": "int64 data\n",
    "std_msgs/msg/MultiArrayDimension": "string label\nuint32 size\nuint32 stride\n",
    "std_msgs/msg/MultiArrayLayout": "MultiArrayDimension[] dim\nuint32 data_offset\n",
    "std_msgs/msg/Float64MultiArray": "MultiArrayLayout layout\nfloat64[] data\n",
    "rosgraph_msgs/msg/Clock": "builtin_interfaces/Time clock\n",
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Vector3Stamped": "std_msgs/Header header\nVector3 vector\n",
    "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/msg/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/msg/PoseStamped": "std_msgs/Header header\nPose pose\n",
    "geometry_msgs/msg/Twist": "Vector3 linear\nVector3 angular\n",
    "geometry_msgs/msg/TwistStamped": "std_msgs/Header header\nTwist twist\n",
    "geometry_msgs/msg/Wrench": "Vector3 force\nVector3 torque\n",
    "geometry_msgs/msg/WrenchStamped": "std_msgs/Header header\nWrench wrench\n",
    "diagnostic_msgs/msg/KeyValue": "string key\nstring value\n",
    "diagnostic_msgs/msg/DiagnosticStatus": (
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n"
        "byte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n"
    ),
    "diagnostic_msgs/msg/DiagnosticArray": "std_msgs/Header header\nDiagnosticStatus[] status\n",
    # rmw_dds_common as in Jazzy (ros_discovery_info); Humble's Gid is char[24]: HUMBLE_DISCOVERY_DEFINITIONS
    "rmw_dds_common/msg/Gid": "char[16] data\n",
    "rmw_dds_common/msg/NodeEntitiesInfo": (
        "string<=256 node_namespace\nstring<=256 node_name\n"
        "Gid[] reader_gid_seq\nGid[] writer_gid_seq\n"
    ),
    "rmw_dds_common/msg/ParticipantEntitiesInfo": "Gid gid\nNodeEntitiesInfo[] node_entities_info_seq\n",
}

#: What differs in ROS 2 Humble's rmw_dds_common (only the Gid: 24 bytes); the Humble set of
#: definitions is ``{**MSG_DEFINITIONS, **HUMBLE_DISCOVERY_DEFINITIONS}``.
HUMBLE_DISCOVERY_DEFINITIONS: dict[str, str] = {"rmw_dds_common/msg/Gid": "char[24] data\n"}

_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# Field type at line start, with optional array suffix, then whitespace (rosbag2's regex),
# extended to skip bounded strings "string<=256".
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:<=\d+)?(?:\[[^\]]*\])?\s+")
_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:(msg)/)?([A-Za-z][A-Za-z0-9_]*)$")


def normalize_type_name(type_name: str) -> str:
    """Return the ``pkg/msg/Type`` form of ``pkg/Type``, ``pkg/msg/Type`` or a DDS name.

    Parameters
    ----------
    type_name : str
        ``"std_msgs/Float64MultiArray"``, ``"std_msgs/msg/Float64MultiArray"`` or
        ``"std_msgs::msg::dds_::Float64MultiArray_"``.

    Raises
    ------
    KeyError
        If the name is not of one of these forms.
    """
    if "::" in type_name:
        return ros_type_name_from_dds(type_name)
    match = _NAME.match(type_name)
    if match is None:
        raise KeyError(f"type_name {type_name!r} is not of the form 'pkg/msg/Type' or 'pkg/Type'")
    return f"{match.group(1)}/msg/{match.group(3)}"


def dds_type_name(type_name: str) -> str:
    """``std_msgs/msg/Float64MultiArray`` -> ``std_msgs::msg::dds_::Float64MultiArray_``."""
    pkg, _, name = normalize_type_name(type_name).split("/")
    return f"{pkg}::msg::dds_::{name}_"


def ros_type_name_from_dds(dds_name: str) -> str:
    """``std_msgs::msg::dds_::Float64MultiArray_`` -> ``std_msgs/msg/Float64MultiArray``.

    Raises
    ------
    KeyError
        If ``dds_name`` does not follow the ROS 2 ``<pkg>::msg::dds_::<Type>_`` convention.
    """
    parts = dds_name.split("::")
    if len(parts) != 4 or parts[1] != "msg" or parts[2] != "dds_" or not parts[3].endswith("_"):
        raise KeyError(f"dds_name {dds_name!r} is not a ROS 2 DDS type name '<pkg>::msg::dds_::<Type>_'")
    return f"{parts[0]}/msg/{parts[3][:-1]}"


def _dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        type_ = match.group(1)
        if type_ in _PRIMITIVES:
            continue
        deps.add(type_ if "/" in type_ else f"{package}/{type_}")
    return sorted(deps)


def schema_text(type_name: str, definitions: Mapping[str, str] | None = None) -> str:
    """Concatenated ``ros2msg`` definition of ``type_name`` with all its dependencies.

    This is the MCAP ``Schema.data`` rosbag2 writes (encoding
    :data:`SCHEMA_ENCODING`), accepted by ``mcap_ros2`` and ``rosbags``.

    Parameters
    ----------
    type_name : str
        ``"std_msgs/msg/Float64MultiArray"`` (also ``pkg/Type`` or the DDS name).
    definitions : mapping of str to str, optional
        The ``.msg`` texts to use (default :data:`MSG_DEFINITIONS`).

    Returns
    -------
    str
        E.g. for Float64MultiArray::

            MultiArrayLayout layout
            float64[] data

            ================================================================================
            MSG: std_msgs/MultiArrayLayout
            ...

    Raises
    ------
    KeyError
        If the type (or one of its dependencies) is not defined in :data:`MSG_DEFINITIONS`.
    """
    defs = MSG_DEFINITIONS if definitions is None else definitions
    root = normalize_type_name(type_name)
    if root not in defs:
        raise KeyError(f"no .msg definition for type_name {type_name!r}; known: {sorted(defs)}")
    seen: set[str] = set()

    def append(full_name: str) -> str:
        text = defs[full_name]
        out = text
        for dep in _dependencies(text, full_name.split("/")[0]):
            if dep in seen:
                continue
            seen.add(dep)
            dep_full = normalize_type_name(dep)
            if dep_full not in defs:
                raise KeyError(f"no .msg definition for {dep!r} (needed by {full_name})")
            out += f"\n{DELIMITER}\nMSG: {dep}\n" + append(dep_full)
        return out

    return append(root)
