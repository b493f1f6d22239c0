"""The adapter's part of the ROS 2 graph: ``ros_discovery_info``, type hashes, node and endpoint queries.

What rmw adds on top of DDS discovery, done the same way here:

* every participant publishes one ``rmw_dds_common/msg/ParticipantEntitiesInfo`` sample on
  the DDS topic ``ros_discovery_info`` (reliable, transient-local, keep-last 1) whenever its
  nodes or their readers/writers change: node names, namespaces and the GUIDs of each node's
  readers and writers.  That is how ``ros2 node list`` and ``get_node_names_and_namespaces``
  know about nodes, and how endpoints are attributed to nodes.  The layout is Jazzy's
  (16-byte ``Gid``) unless :data:`DISTRO_ENV` (or ``ROS_DISTRO``) says ``humble`` (24 bytes);
* every reader and writer carries ``typehash=RIHS01_<hex>;`` in its USER_DATA QoS, the
  REP-2011 hash of its type (:func:`spline_msgs_py.msg.type_hash`), which rmw reports as the
  endpoint's ``topic_type_hash``.

The other participants' samples are read from the same topic, so the adapter lists the
nodes of real ROS 2 processes as well as its own.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from cyclonedds.core import Policy
from cyclonedds.topic import Topic

from spline_msgs_py import msg as _msg
from spline_msgs_py.msg import idl as _idl
from spline_msgs_py.msg.type_hashes import (
    humble_type_hash, parse_type_hash_user_data, type_hash, type_hash_user_data,
)
from spline_msgs_py.qos import QosProfile

__all__ = [
    "DISTRO_ENV", "DISCOVERY_LAYOUTS", "DISCOVERY_TOPIC", "DISCOVERY_QOS", "INVALID_TYPE_HASH",
    "DiscoveryLayout", "TopicEndpointInfo", "discovery_layout", "discovery_topic", "endpoint_user_data",
    "profile_of",
]

#: Environment variable choosing the ``ros_discovery_info`` layout: ``jazzy`` (default) or ``humble``.
DISTRO_ENV = "SPLINE_STACK_ROS_DISTRO"
#: The layouts :data:`DISTRO_ENV` accepts.
DISCOVERY_LAYOUTS = ("jazzy", "humble")
#: DDS topic of the graph samples (no ``rt/`` prefix: it is not a ROS topic).
DISCOVERY_TOPIC = "ros_discovery_info"
#: QoS rmw uses for ``ros_discovery_info`` writers and readers.
DISCOVERY_QOS = QosProfile("reliable", "transient_local", "keep_last", 1)
#: What rmw reports for an endpoint that announces no type hash.
INVALID_TYPE_HASH = "INVALID"


@dataclass(frozen=True)
class DiscoveryLayout:
    """The rmw_dds_common IDL classes of one ROS 2 distribution's ``ros_discovery_info``.

    Attributes
    ----------
    name : {"jazzy", "humble"}
    participant_info, node_info, gid : type
        ``ParticipantEntitiesInfo``, ``NodeEntitiesInfo`` and ``Gid`` IDL classes.
    gid_size : int
        Bytes of ``Gid.data`` (16 or 24); the 16-byte DDS GUID, zero padded.
    type_hash : str
        ``RIHS01_...`` of ``ParticipantEntitiesInfo`` in this layout.
    """

    name: str
    participant_info: type
    node_info: type
    gid: type
    gid_size: int
    type_hash: str

    def make_gid(self, guid: bytes) -> Any:
        """A ``Gid`` holding the 16-byte DDS GUID ``guid``."""
        return self.gid(data=bytes(guid) + bytes(self.gid_size - len(guid)))


def discovery_layout() -> DiscoveryLayout:
    """The layout this process uses: :data:`DISTRO_ENV`, else ``humble`` if ``ROS_DISTRO=humble``, else Jazzy's.

    Raises
    ------
    ValueError
        If :data:`DISTRO_ENV` is set to something other than ``jazzy`` or ``humble``.
    """
    chosen = os.environ.get(DISTRO_ENV, "").strip().lower()
    if chosen and chosen not in DISCOVERY_LAYOUTS:
        raise ValueError(f"{DISTRO_ENV}={chosen!r}: expected one of {DISCOVERY_LAYOUTS}")
    if not chosen:
        chosen = "humble" if os.environ.get("ROS_DISTRO", "").strip().lower() == "humble" else "jazzy"
    name = "rmw_dds_common/msg/ParticipantEntitiesInfo"
    if chosen == "humble":
        return DiscoveryLayout("humble", _idl.HumbleParticipantEntitiesInfo, _idl.HumbleNodeEntitiesInfo,
                               _idl.HumbleGid, 24, humble_type_hash(name))
    return DiscoveryLayout("jazzy", _idl.ParticipantEntitiesInfo, _idl.NodeEntitiesInfo, _idl.Gid, 16,
                           type_hash(name))


def endpoint_user_data(msg_type: type) -> bytes | None:
    """USER_DATA of a reader/writer of ``msg_type``: ``b"typehash=RIHS01_...;"``.

    None for an IDL type without a ``.msg`` definition in
    :data:`~spline_msgs_py.msg.schemas.MSG_DEFINITIONS` (its endpoints then announce no hash,
    which rmw reports as ``INVALID``; they still match by type name).
    """
    try:
        return type_hash_user_data(type_hash(_msg.ros_type_name(msg_type)))
    except (KeyError, TypeError):
        return None


def discovery_topic(participant: Any, layout: DiscoveryLayout) -> Topic:
    """The ``ros_discovery_info`` topic of ``participant`` in ``layout``."""
    return Topic(participant, DISCOVERY_TOPIC, layout.participant_info)


def profile_of(qos: Any) -> QosProfile | None:
    """The :class:`~spline_msgs_py.qos.QosProfile` of a discovered endpoint's Cyclone QoS (None if unmappable)."""
    try:
        policies = (qos[Policy.Reliability], qos[Policy.Durability], qos[Policy.History])
    except (KeyError, TypeError):
        return None
    if any(p is None for p in policies):
        return None
    reliability = "reliable" if isinstance(policies[0], Policy.Reliability.Reliable) else "best_effort"
    durability = "volatile" if policies[1] == Policy.Durability.Volatile else "transient_local"
    history = policies[2]
    if isinstance(history, Policy.History.KeepLast):
        return QosProfile(reliability, durability, "keep_last", max(int(history.depth), 1))
    return QosProfile(reliability, durability, "keep_all", 1)


@dataclass(frozen=True)
class TopicEndpointInfo:
    """One publisher or subscription of a topic, as ``rclpy``'s ``TopicEndpointInfo``.

    Attributes
    ----------
    node_name, node_namespace : str
        The owning node (``""`` if no ``ros_discovery_info`` sample names the endpoint).
    topic_type : str
        ``"pkg/msg/Type"`` (the DDS type name if it is not a ROS one).
    topic_type_hash : str
        ``"RIHS01_..."`` from the endpoint's USER_DATA, or :data:`INVALID_TYPE_HASH`.
    endpoint_type : {"PUBLISHER", "SUBSCRIPTION"}
    endpoint_gid : bytes
        The 16-byte DDS GUID.
    qos_profile : QosProfile or None
        Reliability and durability the endpoint announced; history and depth only mean
        something for Cyclone peers (standard DDS discovery does not carry them: for other
        vendors' endpoints they are Cyclone's defaults).
    """

    node_name: str
    node_namespace: str
    topic_type: str
    topic_type_hash: str
    endpoint_type: str
    endpoint_gid: bytes
    qos_profile: QosProfile | None

    @classmethod
    def from_builtin(cls, sample: Any, endpoint_type: str, owners: dict[bytes, tuple[str, str]]) -> "TopicEndpointInfo":
        """From a DCPSPublication/DCPSSubscription sample; ``owners`` maps GUIDs to (name, namespace)."""
        gid = bytes(sample.key.bytes)
        try:
            topic_type = _msg.ros_type_name_from_dds(sample.type_name)
        except KeyError:
            topic_type = sample.type_name
        try:
            user_data = getattr(sample.qos[Policy.Userdata], "data", None)
        except (KeyError, TypeError):
            user_data = None
        name, namespace = owners.get(gid, ("", ""))
        return cls(name, namespace, topic_type, parse_type_hash_user_data(user_data) or INVALID_TYPE_HASH,
                   endpoint_type, gid, profile_of(sample.qos))
