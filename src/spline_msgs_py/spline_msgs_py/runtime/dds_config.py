"""Cyclone DDS configuration chosen by the runtime (no DDS import here).

Unless ``CYCLONEDDS_URI`` is already set, :func:`ensure_dds_config` sets it, before
the first participant exists, to :data:`LOOPBACK_CONFIG` (the default, also
``SPLINE_STACK_DDS=loopback``) or, for ``SPLINE_STACK_DDS=network``, to
:data:`LOSSY_LINK_CONFIG`: Cyclone's own interface choice and discovery, with the reliable
protocol's timing made fit for a control loop over a link that loses datagrams.  Because it
is an environment variable, processes a node starts (launch) inherit the same choice.

Loopback configuration, as measured on the dev machine (``lo`` has no MULTICAST flag,
but Cyclone multicasts on it when told to):

* the only interface is 127.0.0.1, marked multicast-capable;
* multicast only for participant discovery (SPDP); all other traffic unicast;
* unicast discovery as well: ``ParticipantIndex=auto`` and peer 127.0.0.1, so discovery
  still works where multicast on loopback does not (containers).  Up to
  ``MAX_PARTICIPANTS_PER_HOST`` processes per domain and host.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["DDS_MODE_ENV", "LOOPBACK_CONFIG", "LOSSY_LINK_CONFIG", "FASTDDS_LOSSY_LINK_PROFILE", "FASTDDS_PROFILE_ENVS",
           "MAX_PARTICIPANTS_PER_HOST", "ensure_dds_config",
           "ensure_ros_discovery_range", "domain_id"]

DDS_MODE_ENV = "SPLINE_STACK_DDS"
MAX_PARTICIPANTS_PER_HOST = 100

LOOPBACK_CONFIG = (
    '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">'
    '<General><Interfaces><NetworkInterface address="127.0.0.1" multicast="true"/></Interfaces>'
    '<AllowMulticast>spdp</AllowMulticast></General>'
    '<Discovery><ParticipantIndex>auto</ParticipantIndex>'
    f'<MaxAutoParticipantIndex>{MAX_PARTICIPANTS_PER_HOST - 1}</MaxAutoParticipantIndex>'
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
    '</Domain></CycloneDDS>'
)

#: Reliable-protocol timing for a loop that crosses a lossy link (append it to a site
#: configuration: ``CYCLONEDDS_URI="<site config>,<this>"``; Cyclone merges the parts in order).
#: A lost datagram is only noticed by the reader when the writer's next heartbeat arrives and
#: only resent after the reader's NACK; with Cyclone's defaults (heartbeats every 100 ms, NACKs
#: 100 ms after a heartbeat that shows a gap) a lost state or command comes back 10-20 control
#: periods late at 100 Hz. Here a writer with unacknowledged data heartbeats every 1-2 ms and
#: the reader NACKs at once, so a loss costs about one round trip plus 2 ms (docs/node_stack.md, "Faults across hosts").
LOSSY_LINK_CONFIG = (
    '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any"><Internal>'
    '<HeartbeatInterval min="1ms" minsched="1ms" max="100ms">2ms</HeartbeatInterval>'
    '<NackDelay>0ms</NackDelay><AutoReschedNackDelay>5ms</AutoReschedNackDelay>'
    '</Internal></Domain></CycloneDDS>'
)

#: The same for Fast DDS (the rclpy backend): an XML profiles file whose default writer and
#: reader profiles heartbeat every 2 ms and answer without delay.
FASTDDS_LOSSY_LINK_PROFILE = Path(__file__).with_name("fastdds_lossy_link.xml")
#: Environment variables Fast DDS reads its profiles file from (2.x, 3.x).
FASTDDS_PROFILE_ENVS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def ensure_dds_config() -> str:
    """Set ``CYCLONEDDS_URI`` if the user did not; return a one-line description of the choice.

    Raises
    ------
    ValueError
        If ``SPLINE_STACK_DDS`` is neither ``loopback`` nor ``network``.
    """
    if os.environ.get("CYCLONEDDS_URI"):
        return "CYCLONEDDS_URI from the environment"
    mode = os.environ.get(DDS_MODE_ENV, "loopback").strip().lower() or "loopback"
    if mode == "loopback":
        os.environ["CYCLONEDDS_URI"] = LOOPBACK_CONFIG
        return "loopback only (127.0.0.1)"
    if mode == "network":
        os.environ["CYCLONEDDS_URI"] = LOSSY_LINK_CONFIG
        return "Cyclone default interfaces (first multicast-capable one), lossy-link timing"
    raise ValueError(f"{DDS_MODE_ENV}={mode!r}: expected 'loopback' or 'network'")


def ensure_ros_discovery_range() -> str:
    """rclpy backend: the same choice for rmw's discovery. Unless ``ROS_AUTOMATIC_DISCOVERY_RANGE``
    is already set, loopback mode (the default) sets it to ``LOCALHOST`` before ``rclpy.init``;
    ``SPLINE_STACK_DDS=network`` leaves ROS 2's default (``SUBNET``). In both modes, unless a Fast
    DDS profiles file is named already, Fast DDS is pointed at :data:`FASTDDS_LOSSY_LINK_PROFILE`.
    Fast DDS with ``LOCALHOST`` still meets the adapter's loopback configuration, so mixed stacks
    discover each other.

    Raises
    ------
    ValueError
        If ``SPLINE_STACK_DDS`` is neither ``loopback`` nor ``network``.
    """
    mode = os.environ.get(DDS_MODE_ENV, "loopback").strip().lower() or "loopback"
    if mode not in ("loopback", "network"):
        raise ValueError(f"{DDS_MODE_ENV}={mode!r}: expected 'loopback' or 'network'")
    timing = ""
    if not any(os.environ.get(v) for v in FASTDDS_PROFILE_ENVS):
        # both modes: on loopback too a reader that stalls (a busy recorder in a lockstep run at
        # thousands of samples a second) loses datagrams to its full socket buffer, and with
        # Fast DDS's 3 s heartbeat the writer's 1000-sample history has moved on before the
        # reader learns of the gap: those samples never reach the bag
        for v in FASTDDS_PROFILE_ENVS:
            os.environ[v] = str(FASTDDS_LOSSY_LINK_PROFILE)
        timing = ", fast-recovery timing"
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        given = os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        return f"ROS_AUTOMATIC_DISCOVERY_RANGE={given} from the environment{timing}"
    if mode == "loopback":
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        return f"loopback only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST){timing}"
    return f"ROS 2 default discovery range (SUBNET){timing}"


def domain_id() -> int:
    """``ROS_DOMAIN_ID`` (default 0).

    Raises
    ------
    ValueError
        If it is not an integer in [0, 232] (the range whose ports fit the RTPS mapping).
    """
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"ROS_DOMAIN_ID={text!r} is not an integer") from None
    if not 0 <= value <= 232:
        raise ValueError(f"ROS_DOMAIN_ID={value} outside [0, 232]")
    return value
