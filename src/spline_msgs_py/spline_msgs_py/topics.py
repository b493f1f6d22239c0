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
                 recorder, ``ros2 topic echo /diagnostics``) gets every node's latest
                 status at once (one writer per node); also ``/plant/description``;
``CLOCK``        reliable, volatile, keep-last 10 -- so a recorder keeps every sample;
                 rclpy's time source and ``rclcpp::ClockQoS`` subscribe best-effort, and a
                 best-effort reader matches a reliable writer, so ROS 2 nodes still connect.
``CLOCK_READER`` best-effort, volatile, keep-last 1 -- how a time source (``use_sim_time``)
                 reads ``/clock``, so that it also hears a best-effort writer such as
                 ``ros2 bag play --clock``.

Writers always use their topic's reliability and durability; on a topic with
``best_effort_readers`` (``/clock``) a reader may also be best-effort
(:meth:`TopicSpec.accepts`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .qos import QosProfile

__all__ = [
    "QosProfile", "DEFAULT", "DIAGNOSTICS", "CLOCK", "CLOCK_READER", "SENSOR_DATA", "TopicSpec", "TOPICS",
    "PLANT_STATE", "REFERENCE", "CONTROLLER_COMMAND", "CLOCK_TOPIC", "DIAGNOSTICS_TOPIC",
    "spec_for", "SIGNAL_TYPE", "DIAGNOSTICS_TYPE",
]

#: ROS 2 default (rmw_qos_profile_default): reliable, volatile, keep-last 10.
DEFAULT = QosProfile("reliable", "volatile", "keep_last", 10)
#: Latched counters: reliable, transient-local, keep-last 1.
DIAGNOSTICS = QosProfile("reliable", "transient_local", "keep_last", 1)
#: /clock: reliable, volatile, keep-last 10. rclcpp's ClockQoS subscribers are best-effort, and a
#: best-effort reader matches a reliable writer, so ROS 2 nodes with use_sim_time still connect;
#: being reliable lets the recorder keep every sample ("every published message is recorded").
CLOCK = QosProfile("reliable", "volatile", "keep_last", 10)
#: /clock as a time source reads it (rclpy's TimeSource, rclcpp's ClockQoS): best-effort, keep-last 1.
#: A best-effort reader matches both a reliable writer and a best-effort one (``ros2 bag play --clock``).
CLOCK_READER = QosProfile("best_effort", "volatile", "keep_last", 1)
#: ROS 2 sensor-data profile (best-effort, keep-last 5), for optional high-rate side channels.
SENSOR_DATA = QosProfile("best_effort", "volatile", "keep_last", 5)

SIGNAL_TYPE = "std_msgs/msg/Float64MultiArray"
DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"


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
    best_effort_readers : bool
        Subscriptions may also be best-effort (a best-effort reader matches a reliable writer);
        publishers always use ``qos``'s reliability.
    """

    name: str
    msg_type_name: str
    qos: QosProfile
    description: str = ""
    best_effort_readers: bool = False

    def __post_init__(self) -> None:
        self.qos.check_endpoint()
        if not self.name.startswith("/") or self.name.endswith("/") or "//" in self.name:
            raise ValueError(f"name: {self.name!r} must be an absolute ROS name like '/plant/state'")
        if self.msg_type_name.count("/") != 2:
            raise ValueError(f"msg_type_name: {self.msg_type_name!r} must be 'pkg/msg/Type'")

    def accepts(self, profile: QosProfile, endpoint: str) -> bool:
        """Whether a publisher/subscription with ``profile`` may be created on this topic.

        Reliability and durability decide whether a reader and a writer match, so they must be
        the spec's; history kind and depth are endpoint-local and free.  On a topic with
        :attr:`best_effort_readers`, a ``"subscription"`` may be best-effort as well.

        Parameters
        ----------
        profile : QosProfile
        endpoint : {"publisher", "subscription"}

        Raises
        ------
        ValueError
            If ``endpoint`` is neither.
        """
        if endpoint not in ("publisher", "subscription"):
            raise ValueError(f"endpoint: {endpoint!r} not in ('publisher', 'subscription')")
        if profile.durability != self.qos.durability:
            return False
        if profile.reliability == self.qos.reliability:
            return True
        return endpoint == "subscription" and self.best_effort_readers and profile.reliability == "best_effort"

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
CLOCK_TOPIC = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", CLOCK, "simulation time (use_sim_time)",
                        best_effort_readers=True)
PLANT_DESCRIPTION = TopicSpec("/plant/description", "std_msgs/msg/String", DIAGNOSTICS,
                              "the plant's model name, signal names and units, and nominal data as JSON "
                              "(spline_msgs_py.description); latched, published once")
DIAGNOSTICS_TOPIC = TopicSpec("/diagnostics", DIAGNOSTICS_TYPE, DIAGNOSTICS,
                              "node counters as diagnostic_msgs/DiagnosticArray, one status per node "
                              "(ROS 2 convention; latched per writer)")

#: Every topic of the stack, by name.
TOPICS: dict[str, TopicSpec] = {s.name: s for s in (
    PLANT_STATE, REFERENCE, CONTROLLER_COMMAND, CLOCK_TOPIC, PLANT_DESCRIPTION, DIAGNOSTICS_TOPIC)}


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
