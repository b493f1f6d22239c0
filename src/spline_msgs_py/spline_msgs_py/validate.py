"""Checks of numeric parameters, shared by the parameter classes of the plant and the controllers.

Pure Python (no ROS, no numpy import). A failed check raises :class:`ValueError` whose message
starts with the parameter's name: ``"<name>: must be a finite number, got <value>"``.

Also the resource limits checked *before* anything is allocated (samples of a run, coefficients
of a spline; both can be raised through an environment variable) and the readers of numeric node
parameters (:func:`number_parameter`, :func:`integer_parameter`, :func:`timeout_parameter`).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import os
from collections.abc import Collection, Iterable
from typing import Any

__all__ = ["finite_number", "finite_fields", "MAX_SAMPLES_ENV", "MAX_COEFFICIENTS_ENV", "DEFAULT_MAX_SAMPLES",
           "DEFAULT_MAX_COEFFICIENTS", "MAX_SUBSTEPS", "MAX_ORDER", "MAX_TIMEOUT", "MIN_RATE_HZ", "MAX_RATE_HZ",
           "max_samples",
           "max_coefficients", "check_samples", "check_coefficients", "number_parameter", "integer_parameter",
           "timeout_parameter"]


def finite_number(name: str, value: Any) -> float:
    """``value`` as a ``float``, if it is a finite real number (``bool`` is not one).

    Python and numpy integers and floats are accepted; anything else, NaN and +-inf raise
    :class:`ValueError` naming ``name``.
    """
    try:
        ok = not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)
    except OverflowError:  # an int beyond the float range
        ok = False
    if not ok:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise ValueError(f"{name}: must be a finite number, got {shown}")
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


# -- resource limits -------------------------------------------------------------------------------

#: Environment variable raising (or lowering) the largest number of samples a run may record.
MAX_SAMPLES_ENV = "SPLINE_STACK_MAX_SAMPLES"
#: Environment variable raising (or lowering) the largest number of coefficients of one spline.
MAX_COEFFICIENTS_ENV = "SPLINE_STACK_MAX_COEFFICIENTS"
#: Default limit of samples per run (``timing.duration / timing.dt + 1``); 100 times the longest
#: shipped scenario. A recorded column of that many float64 values takes 80 MB.
DEFAULT_MAX_SAMPLES = 10_000_000
#: Default limit of coefficients per spline (the tensor product of all its axes).
DEFAULT_MAX_COEFFICIENTS = 1_000_000
#: Largest RK4 ``substeps`` per sample.
MAX_SUBSTEPS = 10_000
#: Largest spline order ``k``, and largest number of reference derivatives (``reference.order``).
MAX_ORDER = 16
#: Largest value of any timeout parameter [s] (a day): every timeout is finite.
MAX_TIMEOUT = 86_400.0
#: Range of a loop rate [Hz]: a period of at most a day (:data:`MAX_TIMEOUT`), at least 10 us.
MIN_RATE_HZ = 1.0 / MAX_TIMEOUT
MAX_RATE_HZ = 100_000.0
BYTES_PER_VALUE = 8


def _limit(env: str, default: int) -> int:
    """The limit set by the environment variable ``env``; a bad value is a
    :class:`~spline_msgs_py.scenario.ScenarioError` naming the variable (the run's input is bad)."""
    raw = os.environ.get(env, "").strip()
    if not raw:
        return default
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1:
        from .scenario.fields import ScenarioError  # here: the scenario package imports this module

        raise ScenarioError(env, f"must be a positive integer, got {raw!r}")
    return value


def max_samples() -> int:
    """The sample limit: :data:`MAX_SAMPLES_ENV` if set, else :data:`DEFAULT_MAX_SAMPLES`."""
    return _limit(MAX_SAMPLES_ENV, DEFAULT_MAX_SAMPLES)


def max_coefficients() -> int:
    """The coefficient limit: :data:`MAX_COEFFICIENTS_ENV` if set, else :data:`DEFAULT_MAX_COEFFICIENTS`."""
    return _limit(MAX_COEFFICIENTS_ENV, DEFAULT_MAX_COEFFICIENTS)


def _size_text(count: float) -> str:
    b = count * BYTES_PER_VALUE
    if not math.isfinite(b):
        return "beyond any memory"
    for unit in ("B", "kB", "MB", "GB", "TB", "PB", "EB"):
        if b < 1000:
            return f"{b:.3g} {unit}"
        b /= 1000
    return f"{b:.3g} ZB"


def _check_count(name: str, count: float, what: str, per: str, limit: int, how: str) -> int:
    if not math.isfinite(count) or count > limit:
        shown = f"{count:.4g}" if math.isfinite(count) else "too many"
        raise ValueError(f"{name}: needs {shown} {what} ({_size_text(count)} per {per}), more than "
                         f"the limit of {limit} (raise it with {how})")
    return int(count)


def check_samples(name: str, count: float, what: str = "samples") -> int:
    """``count`` (the samples a field asks for) as an ``int`` if within :func:`max_samples`; else a
    :class:`ValueError` naming ``name``, the estimated memory and how to raise the limit. Call it
    *before* allocating."""
    return _check_count(name, count, what, "float64 column", max_samples(), f"{MAX_SAMPLES_ENV} or --max-samples")


def check_coefficients(name: str, count: float) -> int:
    """Like :func:`check_samples`, for the coefficients of one spline (:func:`max_coefficients`)."""
    return _check_count(name, count, "coefficients", "vector", max_coefficients(), MAX_COEFFICIENTS_ENV)


# -- node parameters -------------------------------------------------------------------------------

def number_parameter(param: Any, *, minimum: float | None = None, maximum: float | None = None,
                     above: float | None = None, zero_ok: bool = False) -> float:
    """The value of a declared numeric parameter (anything with ``.name`` and ``.value``, e.g. what
    ``node.declare_parameter`` returns), checked: finite, ``>= minimum``, ``> above``,
    ``<= maximum`` (``zero_ok``: 0, meaning "the default", is accepted too). A failed check raises
    :class:`ValueError` whose message starts with the parameter's name."""
    name, value = str(param.name), param.value
    v = finite_number(name, value)
    if zero_ok and v == 0:
        return v
    if minimum is not None and v < minimum:
        raise ValueError(f"{name}: must be >= {minimum:g}{' (or 0)' if zero_ok else ''}, got {value!r}")
    if above is not None and v <= above:
        raise ValueError(f"{name}: must be > {above:g}{' (or 0)' if zero_ok else ''}, got {value!r}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{name}: must be <= {maximum:g}, got {value!r}")
    return v


def integer_parameter(param: Any, *, minimum: int | None = 0, maximum: int | None = None) -> int:
    """:func:`number_parameter` for an integer parameter (default range ``>= 0``)."""
    v = number_parameter(param, minimum=minimum, maximum=maximum)
    if v != int(v):
        raise ValueError(f"{param.name}: must be an integer, got {param.value!r}")
    return int(v)


def timeout_parameter(param: Any, *, zero_ok: bool = False) -> float:
    """A timeout parameter [s]: finite, > 0 (or 0 with ``zero_ok``) and at most :data:`MAX_TIMEOUT`."""
    return number_parameter(param, above=0.0, maximum=MAX_TIMEOUT, zero_ok=zero_ok)
