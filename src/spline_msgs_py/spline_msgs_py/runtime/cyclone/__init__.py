"""The Cyclone DDS adapter: the subset of the rclpy API the stack uses, on ``cyclonedds``.

Wire conventions are ROS 2's, so these nodes talk to real ROS 2 nodes (rmw_cyclonedds or
rmw_fastrtps) on the same domain: DDS topic ``rt/<name>``, type ``<pkg>::msg::dds_::<Type>_``,
XCDR1 data representation, ROS 2 default QoS unless :mod:`spline_msgs_py.topics` says
otherwise, domain ``ROS_DOMAIN_ID``, a ``ros_discovery_info`` sample per participant in
Jazzy's layout (or Humble's: ``SPLINE_STACK_ROS_DISTRO=humble``), so ``ros2 node list``
shows the nodes, and the REP-2011 type hash in every reader's and writer's USER_DATA
(see :mod:`.graph`).

One ``DomainParticipant`` per process (the context), as rmw does.  The executor is
single-threaded: it blocks on a WaitSet of the subscriptions' read conditions and a guard
condition until shortly before the next timer deadline, then busy-waits until the deadline
(``time.sleep`` and WaitSet waits overshoot by ~0.1 ms with the default timer slack; the
executor sets the thread's timer slack to 1 ns and learns the remaining wake-up overshoot
online, so the busy-wait is typically ~0.1 ms per period).
"""

from ._dds import cyclone_qos
from .context import Context, get_default_context, init, ok, shutdown, try_shutdown
from .entities import Publisher, Subscription, Timer
from .executor import SingleThreadedExecutor, get_global_executor, spin, spin_once, spin_until
from .graph import TopicEndpointInfo
from .node import Node

__all__ = [
    "Context", "Node", "Publisher", "Subscription", "Timer", "SingleThreadedExecutor",
    "init", "ok", "shutdown", "try_shutdown", "spin", "spin_once", "spin_until", "get_global_executor",
    "get_default_context", "cyclone_qos", "TopicEndpointInfo",
]
