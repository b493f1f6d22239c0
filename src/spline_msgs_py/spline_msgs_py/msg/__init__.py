"""ROS 2 message classes for node code, whatever the backend.

On the ``rclpy`` backend these names are the real generated classes
(``std_msgs.msg.Float64MultiArray`` ...); on the Cyclone adapter they are the
IDL structs of :mod:`spline_msgs_py.msg.idl`.  Field names and defaults are the
same; the one visible difference is that ``float64[]`` is an ``array.array('d')``
under rclpy and a ``list`` under the adapter (``spline_msgs_py.convert`` accepts
both).  A ROS ``byte`` (``DiagnosticStatus.level``) is a 1-byte ``bytes`` under both,
as are its constants (``DiagnosticStatus.WARN == b"\\x01"``).

Helpers (backend-agnostic, used by the bag tools):

* :func:`ros_type_name` -- ``"std_msgs/msg/Float64MultiArray"`` of a class or instance;
* :func:`schema_text` -- the concatenated ``ros2msg`` schema for MCAP;
* :func:`serialize` / :func:`deserialize` -- CDR bytes incl. the 4-byte encapsulation header;
* :func:`type_by_name` -- the backend's class for a type name; :func:`idl_type` -- the IDL class;
* :func:`type_hash` -- the REP-2011 ``RIHS01_...`` hash of a type name (what ROS 2 endpoints announce).
"""

from __future__ import annotations

from typing import Any

from ._backend import selected_backend
from .schemas import (
    DELIMITER,
    MESSAGE_ENCODING,
    MSG_DEFINITIONS,
    SCHEMA_ENCODING,
    dds_type_name,
    normalize_type_name,
    ros_type_name_from_dds,
    schema_text,
)
from .type_hashes import type_hash

__all__ = [
    "BACKEND",
    "Time", "Duration", "Header", "String", "Float64", "Bool", "Int64",
    "MultiArrayDimension", "MultiArrayLayout", "Float64MultiArray", "Clock",
    "Vector3", "Vector3Stamped", "Point", "Quaternion", "Pose", "PoseStamped",
    "Twist", "TwistStamped", "Wrench", "WrenchStamped", "KeyValue", "DiagnosticStatus", "DiagnosticArray",
    "TYPE_NAMES", "ros_type_name", "schema_text", "dds_type_name", "normalize_type_name",
    "ros_type_name_from_dds", "type_by_name", "idl_type", "serialize", "deserialize", "type_hash",
    "SCHEMA_ENCODING", "MESSAGE_ENCODING", "MSG_DEFINITIONS", "DELIMITER",
]

#: Backend whose classes this module exports: ``"rclpy"`` or ``"cyclone"``.
BACKEND: str = selected_backend()

#: The message types node code may use (rmw_dds_common types are adapter-internal).
TYPE_NAMES: tuple[str, ...] = (
    "builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration",
    "std_msgs/msg/Header", "std_msgs/msg/String", "std_msgs/msg/Float64", "std_msgs/msg/Bool",
    "std_msgs/msg/Int64", "std_msgs/msg/MultiArrayDimension", "std_msgs/msg/MultiArrayLayout",
    "std_msgs/msg/Float64MultiArray", "rosgraph_msgs/msg/Clock",
    "geometry_msgs/msg/Vector3", "geometry_msgs/msg/Vector3Stamped", "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Pose", "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Wrench",
    "geometry_msgs/msg/WrenchStamped",
    "diagnostic_msgs/msg/KeyValue", "diagnostic_msgs/msg/DiagnosticStatus", "diagnostic_msgs/msg/DiagnosticArray",
)

if BACKEND == "rclpy":
    from builtin_interfaces.msg import Duration, Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import (
        Point, Pose, PoseStamped, Quaternion, Twist, TwistStamped, Vector3, Vector3Stamped, Wrench,
        WrenchStamped,
    )
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import (
        Bool, Float64, Float64MultiArray, Header, Int64, MultiArrayDimension, MultiArrayLayout, String,
    )
else:
    from .idl import (  # noqa: F401  (re-exported)
        Bool, Clock, DiagnosticArray, DiagnosticStatus, Duration, Float64, Float64MultiArray, Header, Int64,
        KeyValue, MultiArrayDimension, MultiArrayLayout, Point, Pose, PoseStamped, Quaternion, String, Time,
        Twist, TwistStamped, Vector3, Vector3Stamped, Wrench, WrenchStamped,
    )

_BY_NAME: dict[str, type] = {name: globals()[name.rsplit("/", 1)[1]] for name in TYPE_NAMES}


def ros_type_name(msg_or_cls: Any) -> str:
    """ROS 2 type name ``"pkg/msg/Type"`` of a message class or instance (either backend).

    Examples
    --------
    >>> ros_type_name(Float64MultiArray)
    'std_msgs/msg/Float64MultiArray'
    """
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    dds = getattr(cls, "__idl_typename__", None)
    if dds is not None:
        return ros_type_name_from_dds(dds)
    module = getattr(cls, "__module__", "")
    parts = module.split(".")
    if len(parts) >= 2 and parts[1] in ("msg", "srv", "action"):
        return f"{parts[0]}/{parts[1]}/{cls.__name__}"
    raise TypeError(f"{cls!r} is neither an IDL struct nor a ROS 2 generated message class")


def type_by_name(type_name: str) -> type:
    """The backend's message class for ``"pkg/msg/Type"`` (or ``pkg/Type`` / a DDS name).

    Raises
    ------
    KeyError
        If the type is not one of :data:`TYPE_NAMES`.
    """
    return _lookup(_BY_NAME, type_name, "is not one of spline_msgs_py.msg.TYPE_NAMES")


def idl_type(type_name: str) -> type:
    """The Cyclone IDL class for ``type_name`` (imports cyclonedds), whatever the backend."""
    from .idl import IDL_TYPES

    return _lookup(IDL_TYPES, type_name, "has no IDL struct in spline_msgs_py.msg.idl")


def _lookup(classes: dict[str, type], type_name: str, missing: str) -> type:
    """The class of ``classes`` for the normalised ``type_name``, else a KeyError whose text
    ends in ``missing``."""
    full = normalize_type_name(type_name)
    try:
        return classes[full]
    except KeyError:
        raise KeyError(f"type_name {type_name!r} {missing}") from None


def serialize(msg: Any) -> bytes:
    """CDR bytes of ``msg`` including the 4-byte encapsulation header (``00 01 00 00``).

    Exactly what ROS 2 puts on the wire and rosbag2 stores (before the DDS layer
    pads the payload to a multiple of 4 bytes).
    """
    if hasattr(type(msg), "__idl_typename__"):
        return msg.serialize(use_version_2=False)
    from rclpy.serialization import serialize_message  # pragma: no cover

    return serialize_message(msg)  # pragma: no cover


def deserialize(data: bytes, msg_type: type | str) -> Any:
    """Inverse of :func:`serialize`; ``msg_type`` is a backend class or a type name.

    Trailing zero padding (up to 3 bytes, as received from DDS) is accepted.
    """
    cls = type_by_name(msg_type) if isinstance(msg_type, str) else msg_type
    if hasattr(cls, "__idl_typename__"):
        return cls.deserialize(bytes(data))
    from rclpy.serialization import deserialize_message  # pragma: no cover

    return deserialize_message(bytes(data), cls)  # pragma: no cover
