"""Recording library: crash-safe rosbag2-layout MCAP bags without rclpy.

A bag is a directory ``<stem>/`` with ``metadata.yaml`` (rosbag2 format, storage ``mcap``)
and split files ``<stem>_<i>.mcap`` (MCAP profile ``ros2``, schemas ``ros2msg`` named
``pkg/msg/Type``, messages ``cdr``), readable by ``ros2 bag``, rosbags and the mcap tools.

Public API
----------
:class:`BagWriter`
    ``BagWriter(directory, *, split_seconds=60.0, flush_seconds=0.5, metadata=None, ...)``,
    ``add_topic(name, type_name, schema_text, qos_yaml=None)``,
    ``write(topic, log_time_ns, data, publish_time_ns=None)``, ``finish()``.
:func:`recover`
    Repair an interrupted recording (CLI: ``python -m spline_msgs_py.bag recover DIR``).
:class:`BagReader`, :func:`read_messages`, :func:`summary`
    Messages in log-time order across split files, and per-topic counts / time range /
    metadata.
:mod:`spline_msgs_py.bag.schemas`
    ``ros2msg`` schema texts from rosbags' type stores (for tests and ROS-less callers).

See ``docs/recording.md`` for the layout and the crash-safety guarantee.
"""

from .errors import BagError, BagExistsError, BagFormatError, BagInUseError, BagStateError
from .metadata import FileEntry
from .qos import DEFAULT_QOS, QosProfile
from .reader import BagMessage, BagReader, BagSummary, TopicSummary, read_messages, summary
from .recover import FileRecovery, RecoveryReport, recover
from .writer import BagWriter

__all__ = [
    "DEFAULT_QOS",
    "BagError",
    "BagExistsError",
    "BagFormatError",
    "BagInUseError",
    "BagMessage",
    "BagReader",
    "BagStateError",
    "BagSummary",
    "BagWriter",
    "FileEntry",
    "FileRecovery",
    "QosProfile",
    "RecoveryReport",
    "TopicSummary",
    "read_messages",
    "recover",
    "summary",
]
