"""Test helper process: publishes a scenario's plant description, as the plant node does.

usage: plant_description.py SCENARIO

Publishes ``Scenario.plant_description`` once on ``/plant/description`` (latched), prints
``READY``, and spins until SIGINT/SIGTERM; for tests of the controller or reference node alone.
"""
from __future__ import annotations

import sys

from spline_msgs_py import runtime
from spline_msgs_py.node import publish_description
from spline_stack.scenario import load_scenario


class DescriptionNode(runtime.Node):
    def __init__(self, scenario: str) -> None:
        super().__init__("plant")
        self.pub = publish_description(self, load_scenario(scenario).plant_description)
        print("READY", flush=True)


if __name__ == "__main__":
    sys.exit(runtime.run(lambda: DescriptionNode(sys.argv[1]), sys.argv[:1]))
