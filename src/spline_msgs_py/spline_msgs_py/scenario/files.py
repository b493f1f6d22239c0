"""Where scenario files are found, and how they are read.

A scenario is named either by a path (``my_runs/slow.yaml``) or by a name (``intro_spline_adaptive``),
which is looked up as ``<name>.yaml`` along a search path, first match wins:

1. the directories given by the caller (a node's ``scenario_path`` parameter);
2. the directories in the environment variable ``SPLINE_SCENARIO_PATH`` (``os.pathsep``-separated);
3. the working directory;
4. the shipped scenarios: the ``scenarios`` folder of the ``spline_stack`` package, located (not
   imported) through the import system, so this module depends on no other package of the project.
"""
from __future__ import annotations

import importlib.util
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from .fields import ScenarioError

__all__ = ["SCENARIO_PATH_ENV", "shipped_dir", "search_path", "list_scenarios", "scenario_path", "read_yaml"]

#: Environment variable with extra scenario directories.
SCENARIO_PATH_ENV = "SPLINE_SCENARIO_PATH"
_SHIPPED_PACKAGE = "spline_stack"


def shipped_dir() -> Path | None:
    """The folder of shipped scenarios, or None when the package holding them is not installed."""
    spec = importlib.util.find_spec(_SHIPPED_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        return None
    for loc in spec.submodule_search_locations:
        d = Path(loc) / "scenarios"
        if d.is_dir():
            return d
    return None


def search_path(extra: Iterable[str | os.PathLike[str]] = ()) -> list[Path]:
    """The directories searched for ``<name>.yaml``, in order."""
    dirs = [Path(d) for d in extra if str(d)]
    dirs += [Path(d) for d in os.environ.get(SCENARIO_PATH_ENV, "").split(os.pathsep) if d]
    dirs.append(Path.cwd())
    shipped = shipped_dir()
    if shipped is not None:
        dirs.append(shipped)
    return dirs


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    shipped = shipped_dir()
    return sorted(p.stem for p in shipped.glob("*.yaml")) if shipped else []


def scenario_path(name_or_path: str, extra: Iterable[str | os.PathLike[str]] = ()) -> Path:
    """The file of a scenario given by path or by name (see the module docstring)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or len(p.parts) > 1:
        if not p.is_file():
            raise ScenarioError("<file>", f"no such scenario file: {p}")
        return p
    dirs = search_path(extra)
    for d in dirs:
        q = d / f"{name_or_path}.yaml"
        if q.is_file():
            return q
    raise ScenarioError("<name>", f"no scenario {name_or_path!r} in {[str(d) for d in dirs]}; "
                        "see `spline-stack scenarios`")


def read_yaml(path: Path) -> Any:
    """The parsed YAML of a scenario file; one clear error for a file that cannot be read, is not
    UTF-8, is not YAML, or nests deeper than the parser's recursion limit."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError("<file>", f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError("<file>", f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError("<file>", f"{path}: not valid YAML: {exc}") from None
    except RecursionError:
        raise ScenarioError("<file>", f"{path}: nested too deeply to be a scenario") from None
