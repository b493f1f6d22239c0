"""ROS 2 message types as Cyclone DDS IDL structs (the adapter's wire types).

Every struct carries the DDS type name ROS 2 uses on the wire,
``<pkg>::msg::dds_::<Type>_``, and the field names, order and defaults of the
ROS 2 ``.msg`` definition, so node code written against ``rclpy`` message
classes runs unchanged on these.  All types are ``@final`` (the default) and
are always serialized as XCDR1 (classic CDR, encapsulation ``CDR_LE`` =
``00 01 00 00``); that is byte-for-byte what ``rmw_cyclonedds`` /
``rmw_fastrtps`` put on the wire and what rosbag2 stores.  The runtime pins
XCDR1 in the DataRepresentation QoS as well (see ``runtime``), because a
reader/writer left on XCDR2 would align float64 to 4 instead of 8.

This module imports ``cyclonedds`` and is used directly only by the adapter
and the bag tools; node code imports ``spline_msgs_py.msg``, which exports
these classes or the real ``rclpy`` ones depending on the backend.

Notes
-----
``float64[]`` fields hold a Python ``list`` here (``rclpy`` uses
``array.array('d')``); cyclonedds serializes any sequence of floats but not a
``numpy.ndarray`` (its truth value is ambiguous), so convert arrays with
``ndarray.tolist()`` (``spline_msgs_py.convert`` does).
"""


# No ``from __future__ import annotations`` here: cyclonedds resolves the field
# annotations at run time and cannot resolve postponed (string) annotations.
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, bounded_str, float64, int32, int64, sequence, uint8, uint32

__all__ = [
    "Time", "Duration",
    "Header", "String", "Float64", "Bool", "Int64",
    "MultiArrayDimension", "MultiArrayLayout", "Float64MultiArray",
    "Clock",
    "Vector3", "Vector3Stamped", "Point", "Quaternion", "Pose", "PoseStamped",
    "Twist", "TwistStamped", "Wrench", "WrenchStamped",
    "KeyValue", "DiagnosticStatus", "DiagnosticArray",
    "Gid", "NodeEntitiesInfo", "ParticipantEntitiesInfo",
    "HumbleGid", "HumbleNodeEntitiesInfo", "HumbleParticipantEntitiesInfo",
    "IDL_TYPES", "HUMBLE_DISCOVERY_TYPES",
]


# --------------------------------------------------------------------------- builtin_interfaces
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """builtin_interfaces/msg/Time: ``sec`` [s] (int32) + ``nanosec`` [ns] (uint32, < 1e9)."""

    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    """builtin_interfaces/msg/Duration: ``sec`` [s] (int32) + ``nanosec`` [ns] (uint32)."""

    sec: int32 = 0
    nanosec: uint32 = 0


# --------------------------------------------------------------------------- std_msgs
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """std_msgs/msg/Header: ``stamp`` (Time) and ``frame_id``."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    """std_msgs/msg/String."""

    data: str = ""


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    """std_msgs/msg/Float64."""

    data: float64 = 0.0


@dataclass
class Bool(IdlStruct, typename="std_msgs::msg::dds_::Bool_"):
    """std_msgs/msg/Bool."""

    data: bool = False


@dataclass
class Int64(IdlStruct, typename="std_msgs::msg::dds_::Int64_"):
    """std_msgs/msg/Int64."""

    data: int64 = 0


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    """std_msgs/msg/MultiArrayDimension: ``label``, ``size``, ``stride`` (uint32)."""

    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    """std_msgs/msg/MultiArrayLayout: ``dim`` (sequence of dimensions), ``data_offset``."""

    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    """std_msgs/msg/Float64MultiArray: ``layout`` and ``data`` (float64[])."""

    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)


# --------------------------------------------------------------------------- rosgraph_msgs
@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    """rosgraph_msgs/msg/Clock: ``clock`` (Time)."""

    clock: Time = field(default_factory=Time)


# --------------------------------------------------------------------------- geometry_msgs
@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    """geometry_msgs/msg/Vector3."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Vector3Stamped(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3Stamped_"):
    """geometry_msgs/msg/Vector3Stamped."""

    header: Header = field(default_factory=Header)
    vector: Vector3 = field(default_factory=Vector3)


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    """geometry_msgs/msg/Point."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    """geometry_msgs/msg/Quaternion (default is the identity, ``w = 1`` as in ROS 2)."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    """geometry_msgs/msg/Pose."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    """geometry_msgs/msg/PoseStamped."""

    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    """geometry_msgs/msg/Twist."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    """geometry_msgs/msg/TwistStamped."""

    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    """geometry_msgs/msg/Wrench: ``force`` [N], ``torque`` [N m]."""

    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    """geometry_msgs/msg/WrenchStamped."""

    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


# --------------------------------------------------------------------------- diagnostic_msgs
@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    """diagnostic_msgs/msg/KeyValue: ``key`` and ``value`` (both strings)."""

    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    """diagnostic_msgs/msg/DiagnosticStatus: ``level`` (ROS ``byte``), ``name``, ``message``,
    ``hardware_id``, ``values`` (KeyValue[]).

    ``level`` is a ``bytes`` object of length 1, as in ``rclpy`` (``b"\\x01"``), and the level
    constants are too: ``DiagnosticStatus.OK``, ``WARN``, ``ERROR``, ``STALE`` =
    ``b"\\x00"`` ... ``b"\\x03"``.  On the wire a ROS ``byte`` is one octet; it is declared here
    as ``uint8[1]``, which has the same CDR bytes (size 1, alignment 1) and holds ``bytes``.
    """

    OK = b"\x00"
    WARN = b"\x01"
    ERROR = b"\x02"
    STALE = b"\x03"

    level: array[uint8, 1] = b"\x00"
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    """diagnostic_msgs/msg/DiagnosticArray: ``header`` and ``status`` (DiagnosticStatus[])."""

    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


# --------------------------------------------------------------------------- rmw_dds_common
# ``ros_discovery_info`` (what ``ros2 node list`` reads).  Jazzy's layout is the default; Humble's
# Gid is 24 bytes (a 16-byte DDS GUID, zero padded).  Both keep readers before writers.
def _zero_gid() -> bytes:
    return bytes(16)


def _zero_humble_gid() -> bytes:
    return bytes(24)


@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    """rmw_dds_common/msg/Gid (Jazzy): ``uint8[16] data``, the DDS GUID of an entity."""

    data: array[uint8, 16] = field(default_factory=_zero_gid)


@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    """rmw_dds_common/msg/NodeEntitiesInfo (Jazzy): a node's name and its readers' and writers' gids."""

    node_namespace: bounded_str[256] = ""
    node_name: bounded_str[256] = ""
    reader_gid_seq: sequence[Gid] = field(default_factory=list)
    writer_gid_seq: sequence[Gid] = field(default_factory=list)


@dataclass
class ParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    """rmw_dds_common/msg/ParticipantEntitiesInfo (Jazzy): one sample per participant on ``ros_discovery_info``."""

    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: sequence[NodeEntitiesInfo] = field(default_factory=list)


@dataclass
class HumbleGid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    """rmw_dds_common/msg/Gid as in Humble: ``char[24] data`` (a 16-byte DDS GUID, zero padded)."""

    data: array[uint8, 24] = field(default_factory=_zero_humble_gid)


@dataclass
class HumbleNodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    """rmw_dds_common/msg/NodeEntitiesInfo as in Humble (24-byte gids)."""

    node_namespace: bounded_str[256] = ""
    node_name: bounded_str[256] = ""
    reader_gid_seq: sequence[HumbleGid] = field(default_factory=list)
    writer_gid_seq: sequence[HumbleGid] = field(default_factory=list)


@dataclass
class HumbleParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    """rmw_dds_common/msg/ParticipantEntitiesInfo as in Humble (24-byte gids)."""

    gid: HumbleGid = field(default_factory=HumbleGid)
    node_entities_info_seq: sequence[HumbleNodeEntitiesInfo] = field(default_factory=list)


def _ros_name(cls: type) -> str:
    pkg, _msg, _dds, name = cls.__idl_typename__.split("::")
    return f"{pkg}/{_msg}/{name[:-1]}"


#: ROS 2 type name ("pkg/msg/Type") -> IDL class, for every type defined here (rmw_dds_common: Jazzy).
IDL_TYPES: dict[str, type] = {_ros_name(_cls): _cls for _cls in (
    Time, Duration, Header, String, Float64, Bool, Int64, MultiArrayDimension, MultiArrayLayout,
    Float64MultiArray, Clock, Vector3, Vector3Stamped, Point, Quaternion, Pose, PoseStamped, Twist,
    TwistStamped, Wrench, WrenchStamped, KeyValue, DiagnosticStatus, DiagnosticArray,
    Gid, NodeEntitiesInfo, ParticipantEntitiesInfo)}

#: The rmw_dds_common types in Humble's layout, by ROS 2 type name (same DDS type names).
HUMBLE_DISCOVERY_TYPES: dict[str, type] = {_ros_name(_cls): _cls for _cls in (
    HumbleGid, HumbleNodeEntitiesInfo, HumbleParticipantEntitiesInfo)}
