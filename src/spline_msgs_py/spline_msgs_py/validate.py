"""Checks of numeric parameters, shared by the parameter classes of the plant and the controllers.

Pure Python (no ROS, no numpy import). A failed check raises :class:`ValueError` whose message
starts with the parameter's name: ``"<name>: must be a finite number, got <value>"``.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Collection, Iterable
from typing import Any

__all__ = ["finite_number", "finite_fields"]


def finite_number(name: str, value: Any) -> float:
    """``value`` as a ``float``, if it is a finite real number (``bool`` is not one).

    Python and numpy integers and floats are accepted; anything else, NaN and +-inf raise
    :class:`ValueError` naming ``name``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")
    return float(value)


def finite_fields(obj: Any, names: Iterable[str] | None = None, *, exclude: Collection[str] = (),
                  prefix: str = "") -> None:
    """Check that the dataclass fields ``names`` of ``obj`` are finite numbers; store them as floats.

    Parameters
    ----------
    obj : dataclass instance
        Checked in place (frozen dataclasses too: meant for ``__post_init__``).
    names : iterable of str, optional
        Fields to check, in order; default every field of ``obj`` not in ``exclude``.
    exclude : collection of str
        Fields left alone when ``names`` is not given.
    prefix : str
        Put before the field name in the error message (``"modes."`` gives ``modes.m: ...``).
    """
    if names is None:
        names = [f.name for f in dataclasses.fields(obj) if f.name not in exclude]
    for name in names:
        object.__setattr__(obj, name, finite_number(prefix + name, getattr(obj, name)))
