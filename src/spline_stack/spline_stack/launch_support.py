"""Decisions of ``launch/stack.launch.py`` that need no ROS 2 ``launch`` install (tested here).

``ros2 bag record -o DIR`` refuses a folder that exists, and the nodes would then wait for a
recorder that never comes. The launch file therefore settles the bag folder before it starts
anything: :func:`resolve_bag_path` returns a fresh folder name, or raises :class:`BagPathError`
with a message naming the folder when an explicitly requested one already exists.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from .errors import StackError

__all__ = ["BAG_ROOT", "BagPathError", "default_bag_name", "resolve_bag_path"]

#: Folder of generated bag names (relative to the launch's working directory).
BAG_ROOT = Path("bags")


class BagPathError(StackError, ValueError):
    """The requested bag folder cannot be recorded to (it exists, or is not a usable path)."""


def default_bag_name(scenario: str, mode: str, when: float | None = None) -> str:
    """``<scenario>_<mode>_<YYYYmmdd_HHMMSS>`` (local time), as ``spline-stack launch`` names bags.

    ``scenario`` may be a shipped name or a path to a scenario YAML (its stem is used).
    """
    stem = Path(scenario).stem if scenario.endswith((".yaml", ".yml")) else Path(scenario).name
    stamp = time.strftime("%Y%m%d_%H%M%S", time.localtime(when))
    return f"{stem or 'scenario'}_{mode or 'run'}_{stamp}"


def resolve_bag_path(requested: str, scenario: str, mode: str, *, root: Path | str = BAG_ROOT,
                     when: float | None = None) -> Path:
    """The folder ``ros2 bag record -o`` will create.

    Parameters
    ----------
    requested : str
        The ``bag`` launch argument. Empty: a fresh generated name under ``root``
        (``_2``, ``_3``, ... appended if two launches fall in the same second). Otherwise the
        folder itself, which must not exist yet.
    scenario, mode : str
        Used for the generated name.

    Raises
    ------
    BagPathError
        ``requested`` exists, or its parent exists and is not a directory.
    """
    requested = requested.strip()
    if requested:
        path = Path(os.path.expanduser(requested))
        if path.exists() or path.is_symlink():
            raise BagPathError(
                f"bag: {path} already exists; ros2 bag record will not overwrite it. Pass a new "
                f"folder with bag:=PATH, or omit bag:= for a fresh name under {Path(root)}/")
        parent = path.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise BagPathError(f"bag: {path} cannot be created: {parent} is not a directory")
        return path
    root = Path(root)
    if root.exists() and not root.is_dir():
        raise BagPathError(f"bag: {root} is not a directory; pass bag:=PATH")
    base = default_bag_name(scenario, mode, when)
    path = root / base
    n = 1
    while path.exists() or path.is_symlink():
        n += 1
        path = root / f"{base}_{n}"
    return path
