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
    Repair an interrupted or damaged recording, salvaging every intact chunk and reporting
    what was lost (CLI: ``python -m spline_msgs_py.bag recover DIR [--force]``).
:class:`BagReader`, :func:`read_messages`, :func:`summary`
    Messages in log-time order across split files, and per-topic counts / time range /
    metadata.
:mod:`spline_msgs_py.bag.schemas`
    ``ros2msg`` schema texts from rosbags' type stores (for tests and ROS-less callers).

Errors are :class:`BagError` subclasses (``errors.py``) with one-line messages naming the
file and the problem. See ``docs/recording.md`` for the layout, the crash-safety guarantee
and damaged bags.
"""

from .errors import (
    BagCorruptError,
    BagCrcError,
    BagError,
    BagExistsError,
    BagForeignError,
    BagFormatError,
    BagInUseError,
    BagNotFoundError,
    BagSchemaError,
    BagStateError,
    BagTopicError,
    BagTruncatedError,
    BagUsageError,
)
from .metadata import FileEntry
from .qos import DEFAULT_QOS, QosProfile
from .reader import BagMessage, BagReader, BagSummary, TopicSummary, read_messages, summary
from .recover import FileRecovery, LostChunk, RecoveryReport, recover
from .writer import BagWriter

__all__ = [
    "DEFAULT_QOS",
    "BagCorruptError",
    "BagCrcError",
    "BagError",
    "BagExistsError",
    "BagForeignError",
    "BagFormatError",
    "BagInUseError",
    "BagMessage",
    "BagNotFoundError",
    "BagReader",
    "BagSchemaError",
    "BagStateError",
    "BagTopicError",
    "BagTruncatedError",
    "BagUsageError",
    "BagSummary",
    "BagWriter",
    "FileEntry",
    "FileRecovery",
    "LostChunk",
    "QosProfile",
    "RecoveryReport",
    "TopicSummary",
    "read_messages",
    "recover",
    "summary",
]
