"""A whole scenario: the shared document and the typed sections of the plant and the controller.

The nodes each read only their part (the plant node the ``plant`` section, the controller node
``reference`` and ``controller``); in-process tools (``spline-stack simulate``, replay, reports,
tests, benchmarks) use :class:`Scenario`, which joins them. Loading validates every section
once, with errors that name the field; the builders validate the type-specific contents when
they run.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from spline_controller.builders import build_controller, build_reference
from spline_controller.config import BuildContext, ControllerConfig, ReferenceConfig
from spline_msgs_py.description import PlantDescription
from spline_msgs_py.scenario import (
    ScenarioDocument, ScenarioError, list_scenarios, parse_document, read_yaml, scenario_path,
)
from spline_plant.config import PlantConfig
from spline_plant.engine import ControlAffinePlant

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "parse_document_sections",
           "list_scenarios", "scenario_path"]


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario (``plant``, ``reference``, ``controller`` are None for ``kind: fit``)."""

    doc: ScenarioDocument
    plant: PlantConfig | None
    reference: ReferenceConfig | None
    controller: ControllerConfig | None

    # -- the shared fields (read-only views of the document) ------------------------------------
    name = property(lambda self: self.doc.name, doc="``name``")
    description = property(lambda self: self.doc.description, doc="``description``")
    figures = property(lambda self: self.doc.figures, doc="``figures``")
    kind = property(lambda self: self.doc.kind, doc="``kind``: closed_loop or fit")
    source = property(lambda self: self.doc.source, doc="where the file was read from")
    settle_time = property(lambda self: self.doc.settle_time, doc="``settle_time`` [s]")
    dt = property(lambda self: self.doc.timing.dt if self.doc.timing else 0.0, doc="``timing.dt`` [s]")
    duration = property(lambda self: self.doc.timing.duration if self.doc.timing else 0.0,
                        doc="``timing.duration`` [s]")
    substeps = property(lambda self: self.doc.timing.substeps if self.doc.timing else 1, doc="``timing.substeps``")
    rate_hz = property(lambda self: self.doc.realtime.rate_hz if self.doc.realtime else 0.0,
                       doc="``realtime.rate_hz`` [Hz]")

    def replace(self, **changes: Any) -> Scenario:
        """The same scenario with ``dt``, ``duration``, ``substeps`` or ``settle_time`` changed
        (validated again, see :meth:`ScenarioDocument.replace`)."""
        return parse_document_sections(self.doc.replace(**changes))

    # -- building ------------------------------------------------------------------------------
    def build_plant(self) -> ControlAffinePlant:
        """A new instance of the simulator's plant model."""
        return self._closed_loop_part(self.plant, "plant").build()

    def x0(self, plant: ControlAffinePlant) -> np.ndarray:
        """The initial state (the scenario's ``plant.x0`` or the model's default)."""
        return self._closed_loop_part(self.plant, "plant").initial_state(plant)

    @functools.cached_property
    def plant_description(self) -> PlantDescription:
        """What the plant node publishes on ``/plant/description``."""
        return self._closed_loop_part(self.plant, "plant").describe()

    def build_reference(self, plant: PlantDescription | None = None) -> Any:
        """The reference, for the described plant (default: this scenario's) at ``timing.dt``."""
        return build_reference(self._closed_loop_part(self.reference, "reference"),
                               plant or self.plant_description, self.dt)

    def build_controller(self, plant: PlantDescription | None = None) -> Any:
        """The controller, designed from the plant's description (default: this scenario's)."""
        ref = self._closed_loop_part(self.reference, "reference")
        return build_controller(self._closed_loop_part(self.controller, "controller"),
                                plant or self.plant_description, BuildContext(ref.order, ref.type))

    def _closed_loop_part(self, part: Any, name: str) -> Any:
        if part is None:
            raise ScenarioError("kind", f"a {self.kind!r} scenario has no {name} section")
        return part


def parse_scenario(data: Any, source: str = "<memory>") -> Scenario:
    """Validate parsed YAML (raises :class:`ScenarioError` naming the field)."""
    return parse_document_sections(parse_document(data, source))


def parse_document_sections(doc: ScenarioDocument) -> Scenario:
    """The :class:`Scenario` of a validated document (its owned sections parsed)."""
    if doc.kind != "closed_loop":
        return Scenario(doc, None, None, None)
    return Scenario(doc, PlantConfig.parse(doc.section("plant")), ReferenceConfig.parse(doc.section("reference")),
                    ControllerConfig.parse(doc.section("controller")))


def load_scenario(name_or_path: str) -> Scenario:
    """Load a shipped scenario by name, or a YAML file by path (see
    :mod:`spline_msgs_py.scenario.files` for the search path)."""
    path = scenario_path(name_or_path)
    return parse_scenario(read_yaml(path), str(path))
