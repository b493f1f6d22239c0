"""The glue every node shares: parameters into a frozen config, QoS, diagnostics, start-up.

Only this glue and the node files import the runtime; the numerics stay ROS-free.
"""

from ..convert import clock_cdr, decode, encode, encode_cdr
from ..signals import Layouts, layouts_for
from .config import MODES, NodeConfig, apply_scheduling, declare_run_parameters, reader_qos, writer_qos
from .description import publish_description, wait_for_description
from .glue import DiagnosticsPublisher, ReadyReporter, Rejections, ReportingNode, Throttle

__all__ = ["MODES", "NodeConfig", "apply_scheduling", "declare_run_parameters", "reader_qos", "writer_qos",
           "publish_description", "wait_for_description", "DiagnosticsPublisher", "ReadyReporter", "Rejections",
           "ReportingNode", "Throttle", "Layouts", "layouts_for", "clock_cdr", "decode", "encode", "encode_cdr"]
