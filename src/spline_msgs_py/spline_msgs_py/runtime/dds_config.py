"""Cyclone DDS configuration chosen by the runtime (no DDS import here).

Unless ``CYCLONEDDS_URI`` is already set, :func:`ensure_dds_config` sets it, before
the first participant exists, to :data:`LOOPBACK_CONFIG` (the default, also
``SPLINE_STACK_DDS=loopback``) or leaves Cyclone's own default for
``SPLINE_STACK_DDS=network``.  Because it is an environment variable, processes a
node starts (launch) inherit the same choice.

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

__all__ = ["DDS_MODE_ENV", "LOOPBACK_CONFIG", "MAX_PARTICIPANTS_PER_HOST", "ensure_dds_config",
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
        return "Cyclone default (first multicast-capable interface)"
    raise ValueError(f"{DDS_MODE_ENV}={mode!r}: expected 'loopback' or 'network'")


def ensure_ros_discovery_range() -> str:
    """rclpy backend: the same choice for rmw's discovery. Unless ``ROS_AUTOMATIC_DISCOVERY_RANGE``
    is already set, loopback mode (the default) sets it to ``LOCALHOST`` before ``rclpy.init``;
    ``SPLINE_STACK_DDS=network`` leaves ROS 2's default (``SUBNET``). Fast DDS with ``LOCALHOST``
    still meets the adapter's loopback configuration, so mixed stacks discover each other.

    Raises
    ------
    ValueError
        If ``SPLINE_STACK_DDS`` is neither ``loopback`` nor ``network``.
    """
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        return f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']} from the environment"
    mode = os.environ.get(DDS_MODE_ENV, "loopback").strip().lower() or "loopback"
    if mode == "loopback":
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        return "loopback only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)"
    if mode == "network":
        return "ROS 2 default discovery range (SUBNET)"
    raise ValueError(f"{DDS_MODE_ENV}={mode!r}: expected 'loopback' or 'network'")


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
