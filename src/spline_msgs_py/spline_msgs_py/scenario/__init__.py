"""Scenario files: the search path, the field readers, and the shared sections of a document."""

from .document import OWNED_SECTIONS, Realtime, ScenarioDocument, Timing, load_document, parse_document
from .fields import ScenarioError, check_keys, choice, flag, integer, number, numbers, section
from .files import SCENARIO_PATH_ENV, list_scenarios, read_yaml, scenario_path, search_path, shipped_dir

__all__ = [
    "OWNED_SECTIONS", "Realtime", "ScenarioDocument", "Timing", "load_document", "parse_document",
    "ScenarioError", "check_keys", "choice", "flag", "integer", "number", "numbers", "section",
    "SCENARIO_PATH_ENV", "list_scenarios", "read_yaml", "scenario_path", "search_path", "shipped_dir",
]
