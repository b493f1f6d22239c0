"""Parameter values, types and results for the Cyclone adapter (rclpy-compatible shapes).

Types follow ``rcl_interfaces/msg/ParameterType``.  A parameter's type is fixed by
its declared default; a given value must have that type, with one deliberate
relaxation over rclpy: an integer is accepted (and converted) for a ``DOUBLE``
parameter (``-p gain:=2`` for ``gain: 2.0``), element-wise for arrays too.
``bool`` is never accepted as an integer.  A parameter declared with ``None``
takes the type of the first value it is given.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

__all__ = ["ParameterType", "Parameter", "SetParametersResult", "infer_type", "coerce_value"]


class ParameterType(enum.IntEnum):
    """``rcl_interfaces/msg/ParameterType`` values."""

    NOT_SET = 0
    BOOL = 1
    INTEGER = 2
    DOUBLE = 3
    STRING = 4
    BYTE_ARRAY = 5
    BOOL_ARRAY = 6
    INTEGER_ARRAY = 7
    DOUBLE_ARRAY = 8
    STRING_ARRAY = 9


_TYPE_NAMES = {
    ParameterType.NOT_SET: "not set", ParameterType.BOOL: "bool", ParameterType.INTEGER: "integer",
    ParameterType.DOUBLE: "double", ParameterType.STRING: "string", ParameterType.BYTE_ARRAY: "byte array",
    ParameterType.BOOL_ARRAY: "bool array", ParameterType.INTEGER_ARRAY: "integer array",
    ParameterType.DOUBLE_ARRAY: "double array", ParameterType.STRING_ARRAY: "string array",
}
_ANY_ARRAY = "any array"  # an empty-list default: any homogeneous array


def _scalar_type(v: Any) -> ParameterType | None:
    if isinstance(v, bool):
        return ParameterType.BOOL
    if isinstance(v, int):
        return ParameterType.INTEGER
    if isinstance(v, float):
        return ParameterType.DOUBLE
    if isinstance(v, str):
        return ParameterType.STRING
    return None


_ARRAY_OF = {ParameterType.BOOL: ParameterType.BOOL_ARRAY, ParameterType.INTEGER: ParameterType.INTEGER_ARRAY,
             ParameterType.DOUBLE: ParameterType.DOUBLE_ARRAY, ParameterType.STRING: ParameterType.STRING_ARRAY}


def infer_type(value: Any) -> ParameterType | None:
    """ParameterType of a Python value, or None if it is not a valid parameter value.

    Lists must be homogeneous; a list mixing int and float is a DOUBLE_ARRAY.  ``bytes``
    is a BYTE_ARRAY.  An empty list has no element type (returns ``DOUBLE_ARRAY`` only
    via :func:`coerce_value` against a declared type).
    """
    if value is None:
        return ParameterType.NOT_SET
    scalar = _scalar_type(value)
    if scalar is not None:
        return scalar
    if isinstance(value, (bytes, bytearray)):
        return ParameterType.BYTE_ARRAY
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        kinds = {_scalar_type(v) for v in value}
        if not kinds:
            return None  # ambiguous; caller decides
        if kinds == {ParameterType.INTEGER, ParameterType.DOUBLE}:
            return ParameterType.DOUBLE_ARRAY
        if len(kinds) == 1 and None not in kinds:
            return _ARRAY_OF[kinds.pop()]
    return None


def type_name(t: ParameterType | str) -> str:
    """Human-readable name of a parameter type (for error messages)."""
    return t if isinstance(t, str) else _TYPE_NAMES[t]


def declared_type(default: Any) -> ParameterType | str | None:
    """The type a default fixes: a ParameterType, ``"any array"`` for ``[]``, None if invalid."""
    if isinstance(default, (list, tuple)) and len(default) == 0:
        return _ANY_ARRAY
    return infer_type(default)


def coerce_value(value: Any, expected: ParameterType | str) -> tuple[bool, Any]:
    """Check ``value`` against the declared type and normalise it.

    Returns
    -------
    ok : bool
        False if the value does not have (and cannot be losslessly converted to) the type.
    value : object
        The normalised value: ``float`` for DOUBLE (int accepted), lists for arrays.
    """
    actual = infer_type(value)
    if expected == ParameterType.NOT_SET:
        if actual is None and isinstance(value, (list, tuple)) and len(value) == 0:
            return True, []
        return (actual is not None), _normalise(value, actual)
    if expected == _ANY_ARRAY:
        if isinstance(value, (list, tuple)) and len(value) == 0:
            return True, []
        if actual in (ParameterType.BOOL_ARRAY, ParameterType.INTEGER_ARRAY, ParameterType.DOUBLE_ARRAY,
                      ParameterType.STRING_ARRAY):
            return True, _normalise(value, actual)
        return False, value
    if isinstance(value, (list, tuple)) and len(value) == 0 and expected in _ARRAY_OF.values():
        return True, []
    if actual == expected:
        return True, _normalise(value, actual)
    if expected == ParameterType.DOUBLE and actual == ParameterType.INTEGER:
        return True, float(value)
    if expected == ParameterType.DOUBLE_ARRAY and actual == ParameterType.INTEGER_ARRAY:
        return True, [float(v) for v in value]
    return False, value


def _normalise(value: Any, t: ParameterType | None) -> Any:
    if t == ParameterType.DOUBLE:
        return float(value)
    if t == ParameterType.DOUBLE_ARRAY:
        return [float(v) for v in value]
    if t in (ParameterType.BOOL_ARRAY, ParameterType.INTEGER_ARRAY, ParameterType.STRING_ARRAY):
        return list(value)
    if t == ParameterType.BYTE_ARRAY:
        return bytes(value)
    return value


class Parameter:
    """A named, typed parameter value (the shape of ``rclpy.parameter.Parameter``).

    Parameters
    ----------
    name : str
    type_ : ParameterType, optional
        Inferred from ``value`` when omitted.
    value : object
    """

    Type = ParameterType

    __slots__ = ("name", "type_", "value")

    def __init__(self, name: str, type_: ParameterType | None = None, value: Any = None) -> None:
        self.name = name
        self.value = value
        inferred = infer_type(value)
        if type_ is None:
            type_ = inferred if inferred is not None else ParameterType.NOT_SET
        self.type_ = ParameterType(type_)

    def get_parameter_value(self) -> Any:
        """The value (rclpy returns a ParameterValue message; here the plain value)."""
        return self.value

    def __repr__(self) -> str:
        return f"Parameter({self.name!r}, {self.type_.name}, {self.value!r})"

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Parameter) and self.name == other.name and self.type_ == other.type_
                and self.value == other.value)


@dataclass
class SetParametersResult:
    """``rcl_interfaces/msg/SetParametersResult``: return one from an on-set callback."""

    successful: bool = True
    reason: str = ""
