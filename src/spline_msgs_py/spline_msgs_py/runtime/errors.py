"""Exceptions of the runtime (all below :class:`spline_msgs_py.errors.SplineMsgsError`)."""

from __future__ import annotations

from spline_msgs_py.errors import SplineMsgsError

__all__ = [
    "SplineRuntimeError", "NotInitialized", "ArgumentError", "TopicMismatch", "ParameterError",
    "ParameterNotDeclared", "ParameterAlreadyDeclared", "ParameterTypeError", "ParameterReadOnly",
    "ParameterRejected", "UnknownParameter", "ParamsFileError",
]


class SplineRuntimeError(SplineMsgsError):
    """Root of the runtime's errors."""


class NotInitialized(SplineRuntimeError):
    """``init()`` was not called (or ``shutdown()`` already was)."""

    def __init__(self, what: str) -> None:
        super().__init__(f"{what}: runtime not initialised; call spline_msgs_py.runtime.init() first")


class ArgumentError(SplineRuntimeError):
    """A ``--ros-args`` argument could not be parsed."""


class TopicMismatch(SplineRuntimeError):
    """A publisher/subscription on a table topic used another QoS or message type than its TopicSpec."""


class ParameterError(SplineRuntimeError):
    """Base of parameter errors; ``name`` is the offending parameter."""

    def __init__(self, name: str, message: str) -> None:
        self.name = name
        super().__init__(message)


class _ParameterStateError(ParameterError):
    """A call found the parameter ``name`` of node ``node`` in the wrong state, :attr:`state`."""

    state = ""

    def __init__(self, node: str, name: str) -> None:
        super().__init__(name, f"parameter '{name}' of node '{node}' is {self.state}")


class ParameterNotDeclared(_ParameterStateError):
    """get/set of a parameter that was never declared."""

    state = "not declared"


class ParameterAlreadyDeclared(_ParameterStateError):
    """declare_parameter twice with the same name."""

    state = "already declared"


class ParameterTypeError(ParameterError):
    """A value (override, file entry or set) does not have the parameter's declared type."""

    def __init__(self, node: str, name: str, expected: str, value: object, source: str) -> None:
        self.expected = expected
        self.value = value
        self.source = source
        super().__init__(name, f"parameter '{name}' of node '{node}': expected {expected}, got "
                               f"{type(value).__name__} {value!r} (from {source})")


class ParameterReadOnly(_ParameterStateError):
    """set_parameters on a read-only parameter."""

    state = "read-only"


class ParameterRejected(ParameterError):
    """An on-set-parameters callback rejected the value (at declaration: start-up fails)."""

    def __init__(self, node: str, name: str, value: object, reason: str, source: str) -> None:
        self.reason = reason
        super().__init__(name, f"parameter '{name}' of node '{node}': value {value!r} (from {source}) "
                               f"rejected: {reason}")


class UnknownParameter(ParameterError):
    """A value was given (``-p`` or a node-specific params-file entry) for a parameter the node never declared."""

    def __init__(self, node: str, names: list[str], sources: list[str], declared: list[str]) -> None:
        listed = ", ".join(f"'{n}' (from {s})" for n, s in zip(names, sources))
        super().__init__(names[0], f"node '{node}' has no parameter {listed}; declared: {sorted(declared)}")


class ParamsFileError(SplineRuntimeError):
    """A ``--params-file`` is missing or not in the ROS 2 YAML format."""
