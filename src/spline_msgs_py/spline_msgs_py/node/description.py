"""Publishing and receiving the plant description (``/plant/description``, latched)."""
from __future__ import annotations

from typing import Any

from .. import msg, runtime, topics
from ..description import PlantDescription
from ..validate import timeout_parameter

__all__ = ["publish_description", "wait_for_description"]


def publish_description(node: Any, description: PlantDescription) -> Any:
    """Publish ``description`` once on the latched topic; returns the publisher (keep it alive:
    a transient-local writer serves late joiners while it exists)."""
    spec = topics.PLANT_DESCRIPTION
    pub = node.create_publisher(spec.msg_type, spec.name, spec.qos)
    pub.publish(msg.String(data=description.to_json()))
    return pub


def wait_for_description(node: Any) -> PlantDescription:
    """The plant's description, spinning ``node`` until it arrives (at most the node's read-only
    parameter ``description_timeout`` [s], declared here, default 60).

    Raises
    ------
    ValueError
        If none arrives within ``timeout_sec`` (names the topic), or it is malformed.
    SystemExit
        With status 0 if shutdown is requested (SIGINT, SIGTERM) while waiting.
    """
    timeout_sec = timeout_parameter(node.declare_parameter(
        "description_timeout", 60.0, "wait this long [s] for the plant's description on /plant/description "
        "at start-up", read_only=True))
    spec = topics.PLANT_DESCRIPTION
    received: list[str] = []
    node.create_subscription(spec.msg_type, spec.name, lambda m: received.append(m.data), spec.qos)
    if not runtime.spin_during_startup(node, lambda: bool(received), timeout_sec):
        if not runtime.ok():
            raise SystemExit(0)
        raise ValueError(f"{spec.name}: no plant description within description_timeout={timeout_sec} s "
                         "(is the plant node running?)")
    return PlantDescription.from_json(received[-1])
