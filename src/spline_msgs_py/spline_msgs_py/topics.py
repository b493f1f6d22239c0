"""The one place for topic names, message types and QoS profiles.

Publishers and subscribers take their profile from the same :class:`TopicSpec`,
so a QoS mismatch (e.g. a reliable reader that never connects to a best-effort
writer) cannot be built: the runtime also refuses a ``create_publisher`` /
``create_subscription`` on a topic of :data:`TOPICS` with another message type or
another reliability/durability (history depth is endpoint-local and may differ).
Pure data: imports neither a DDS library nor ``rclpy``.

Profiles
--------
``DEFAULT``      reliable, volatile, keep-last 10 (ROS 2's default) -- signals;
``DIAGNOSTICS``  reliable, transient-local, keep-last 1 -- a late joiner (a
                 recorder, ``ros2 topic echo``) gets the latest counters at once;
``CLOCK``        reliable, volatile, keep-last 10 -- so a recorder keeps every sample;
                 rclpy's time source and ``rclcpp::ClockQoS`` subscribe best-effort, and a
                 best-effort reader matches a reliable writer, so ROS 2 nodes still connect.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = [
    "QosProfile", "DEFAULT", "DIAGNOSTICS", "CLOCK", "SENSOR_DATA", "TopicSpec", "TOPICS",
    "PLANT_STATE", "REFERENCE", "CONTROLLER_COMMAND", "CLOCK_TOPIC", "PLANT_DIAGNOSTICS",
    "CONTROLLER_DIAGNOSTICS", "REFERENCE_DIAGNOSTICS", "spec_for", "SIGNAL_TYPE", "DIAGNOSTICS_TYPE",
]

RELIABILITIES = ("reliable", "best_effort")
DURABILITIES = ("volatile", "transient_local")
HISTORIES = ("keep_last", "keep_all")


@dataclass(frozen=True)
class QosProfile:
    """A backend-neutral QoS profile (the runtime maps it to rclpy or Cyclone QoS).

    Parameters
    ----------
    reliability : {"reliable", "best_effort"}
    durability : {"volatile", "transient_local"}
    history : {"keep_last", "keep_all"}
    depth : int
        History depth (>= 1; ignored for ``keep_all``).

    Raises
    ------
    ValueError
        If a field has a value outside the choices (the message names the field).
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in RELIABILITIES:
            raise ValueError(f"reliability: {self.reliability!r} not in {RELIABILITIES}")
        if self.durability not in DURABILITIES:
            raise ValueError(f"durability: {self.durability!r} not in {DURABILITIES}")
        if self.history not in HISTORIES:
            raise ValueError(f"history: {self.history!r} not in {HISTORIES}")
        if not isinstance(self.depth, int) or isinstance(self.depth, bool) or self.depth < 1:
            raise ValueError(f"depth: must be an int >= 1, got {self.depth!r}")


#: ROS 2 default (rmw_qos_profile_default): reliable, volatile, keep-last 10.
DEFAULT = QosProfile("reliable", "volatile", "keep_last", 10)
#: Latched counters: reliable, transient-local, keep-last 1.
DIAGNOSTICS = QosProfile("reliable", "transient_local", "keep_last", 1)
#: /clock: reliable, volatile, keep-last 10. rclcpp's ClockQoS subscribers are best-effort, and a
#: best-effort reader matches a reliable writer, so ROS 2 nodes with use_sim_time still connect;
#: being reliable lets the recorder keep every sample ("every published message is recorded").
CLOCK = QosProfile("reliable", "volatile", "keep_last", 10)
#: ROS 2 sensor-data profile (best-effort, keep-last 5), for optional high-rate side channels.
SENSOR_DATA = QosProfile("best_effort", "volatile", "keep_last", 5)

SIGNAL_TYPE = "std_msgs/msg/Float64MultiArray"
DIAGNOSTICS_TYPE = "std_msgs/msg/Float64MultiArray"


@dataclass(frozen=True)
class TopicSpec:
    """Name, message type and QoS of one topic.

    Parameters
    ----------
    name : str
        Absolute ROS topic name, e.g. ``"/plant/state"``.
    msg_type_name : str
        ``"pkg/msg/Type"``.
    qos : QosProfile
        The profile every publisher and subscriber of the topic uses.
    description : str
        What is on it (for docs and ``spline-stack`` listings).
    """

    name: str
    msg_type_name: str
    qos: QosProfile
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name.startswith("/") or self.name.endswith("/") or "//" in self.name:
            raise ValueError(f"name: {self.name!r} must be an absolute ROS name like '/plant/state'")
        if self.msg_type_name.count("/") != 2:
            raise ValueError(f"msg_type_name: {self.msg_type_name!r} must be 'pkg/msg/Type'")

    @property
    def msg_type(self) -> Any:
        """The backend's message class (imports ``spline_msgs_py.msg``)."""
        from spline_msgs_py.msg import type_by_name

        return type_by_name(self.msg_type_name)

    @property
    def dds_topic_name(self) -> str:
        """Name on the DDS wire: ``rt`` + name, e.g. ``rt/plant/state``."""
        return "rt" + self.name


PLANT_STATE = TopicSpec("/plant/state", SIGNAL_TYPE, DEFAULT,
                        "plant output y and state x at t = k*dt (signal convention)")
REFERENCE = TopicSpec("/reference", SIGNAL_TYPE, DEFAULT,
                      "reference y_d and its derivatives at t = k*dt (signal convention)")
CONTROLLER_COMMAND = TopicSpec("/controller/command", SIGNAL_TYPE, DEFAULT,
                               "control input u computed for sample time t (signal convention)")
CLOCK_TOPIC = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", CLOCK, "simulation time (use_sim_time)")
PLANT_DIAGNOSTICS = TopicSpec("/plant/diagnostics", DIAGNOSTICS_TYPE, DIAGNOSTICS,
                              "plant counters (signal convention, latched)")
CONTROLLER_DIAGNOSTICS = TopicSpec("/controller/diagnostics", DIAGNOSTICS_TYPE, DIAGNOSTICS,
                                   "controller counters: rejected messages, held commands, ... (latched)")
REFERENCE_DIAGNOSTICS = TopicSpec("/reference/diagnostics", DIAGNOSTICS_TYPE, DIAGNOSTICS,
                                  "reference generator counters (latched)")

#: Every topic of the stack, by name.
TOPICS: dict[str, TopicSpec] = {s.name: s for s in (
    PLANT_STATE, REFERENCE, CONTROLLER_COMMAND, CLOCK_TOPIC, PLANT_DIAGNOSTICS,
    CONTROLLER_DIAGNOSTICS, REFERENCE_DIAGNOSTICS)}


def spec_for(name: str) -> TopicSpec:
    """The :class:`TopicSpec` of an absolute topic name.

    Raises
    ------
    KeyError
        If ``name`` is not one of :data:`TOPICS`.
    """
    try:
        return TOPICS[name]
    except KeyError:
        raise KeyError(f"topic {name!r} is not in spline_msgs_py.topics.TOPICS ({sorted(TOPICS)})") from None
