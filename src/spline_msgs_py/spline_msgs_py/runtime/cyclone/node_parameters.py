"""Parameter handling of the adapter's ``Node`` (declare, get, set, on-set callbacks, overrides)."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

from ..arguments import ParamEntry
from ..errors import (
    ParameterAlreadyDeclared, ParameterError, ParameterNotDeclared, ParameterReadOnly, ParameterRejected,
    ParameterTypeError, UnknownParameter,
)
from ..parameters import Parameter, ParameterType, SetParametersResult, coerce_value, declared_type, type_name

__all__ = ["ParametersMixin"]


class ParametersMixin:
    """Mixed into :class:`~spline_msgs_py.runtime.cyclone.node.Node`; state is set up by its ``__init__``."""

    _rt_fqn: str
    _rt_overrides: dict[str, ParamEntry]
    _rt_params: dict[str, Parameter]
    _rt_descriptors: dict[str, tuple[Any, str, bool]]
    _rt_on_set: list[Callable[[list[Parameter]], SetParametersResult]]
    _rt_overrides_checked: bool

    # -- parameters
    def declare_parameter(self, name: str, value: Any = None, description: str = "",
                          read_only: bool = False, *, descriptor: Any = None,
                          ignore_override: bool = False) -> Parameter:
        """Declare a parameter; a ``-p``/params-file value for it replaces ``value``.

        Parameters
        ----------
        name : str
            Dotted name.
        value : object
            Default; fixes the type (int is accepted for a float default).  ``None``:
            the type of whatever value is given.
        description : str
        read_only : bool
            Reject later :meth:`set_parameters`.

        Raises
        ------
        ParameterTypeError
            If the given value has another type than the default (names the parameter and
            where the value came from).
        ParameterRejected
            If an on-set-parameters callback rejects the initial value.
        ParameterAlreadyDeclared
        """
        if descriptor is not None:  # rclpy-style ParameterDescriptor
            description = getattr(descriptor, "description", description)
            read_only = getattr(descriptor, "read_only", read_only)
        if name in self._rt_params:
            raise ParameterAlreadyDeclared(self._rt_fqn, name)
        expected = declared_type(value)
        if expected is None:
            raise ParameterTypeError(self._rt_fqn, name, "bool, int, float, str or a homogeneous list",
                                     value, "declare_parameter default")
        ok_, value = coerce_value(value, expected)
        source = "default"
        entry = None if ignore_override else self._rt_overrides.get(name)
        if entry is not None:
            ok_, coerced = coerce_value(entry.value, expected)
            if not ok_:
                raise ParameterTypeError(self._rt_fqn, name, self._type_text(expected, value), entry.value, entry.source)
            value, source = coerced, entry.source
        param = Parameter(name, value=value)
        result = self._run_callbacks([param])
        if not result.successful:
            raise ParameterRejected(self._rt_fqn, name, value, result.reason, source)
        self._rt_params[name] = param
        self._rt_descriptors[name] = (expected if expected != ParameterType.NOT_SET else param.type_,
                                   description, bool(read_only))
        return param

    @staticmethod
    def _type_text(expected: Any, default: Any) -> str:
        return f"{type_name(expected)} (like the default {default!r})"

    def declare_parameters(self, namespace: str, parameters: Sequence[tuple[Any, ...]]) -> list[Parameter]:
        """``[(name, value[, description]), ...]`` -> declared parameters (names prefixed ``namespace.``)."""
        out = []
        for item in parameters:
            full = f"{namespace}.{item[0]}" if namespace else item[0]
            out.append(self.declare_parameter(full, *item[1:]))
        return out

    def has_parameter(self, name: str) -> bool:
        return name in self._rt_params

    def get_parameter(self, name: str) -> Parameter:
        try:
            return self._rt_params[name]
        except KeyError:
            raise ParameterNotDeclared(self._rt_fqn, name) from None

    def get_parameters(self, names: Iterable[str]) -> list[Parameter]:
        return [self.get_parameter(n) for n in names]

    def get_parameter_or(self, name: str, alternative_value: Parameter | None = None) -> Parameter | None:
        return self._rt_params.get(name, alternative_value)

    def describe_parameter(self, name: str) -> dict[str, Any]:
        """``{"type": ..., "description": ..., "read_only": ...}``."""
        if name not in self._rt_descriptors:
            raise ParameterNotDeclared(self._rt_fqn, name)
        t, description, read_only = self._rt_descriptors[name]
        return {"type": t, "description": description, "read_only": read_only}

    def add_on_set_parameters_callback(self, callback: Callable[[list[Parameter]], SetParametersResult]) -> None:
        """Register ``callback(params) -> SetParametersResult``; it vets declarations and sets."""
        self._rt_on_set.insert(0, callback)  # rclpy calls the most recently added first

    def remove_on_set_parameters_callback(self, callback: Callable[..., Any]) -> None:
        self._rt_on_set.remove(callback)

    def _run_callbacks(self, params: list[Parameter]) -> SetParametersResult:
        for cb in self._rt_on_set:
            result = cb(params)
            if result is None or not getattr(result, "successful", False):
                reason = getattr(result, "reason", "") if result is not None else "callback returned None"
                return SetParametersResult(successful=False, reason=reason or "rejected")
        return SetParametersResult(successful=True)

    def set_parameters(self, parameters: Sequence[Parameter]) -> list[SetParametersResult]:
        """Set declared parameters one by one (type-checked, read-only respected, callbacks run)."""
        return [self._set_one(p) for p in parameters]

    def set_parameters_atomically(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        checked = []
        for p in parameters:
            try:
                checked.append(self._check_set(p))
            except ParameterError as exc:
                return SetParametersResult(False, str(exc))
        result = self._run_callbacks(checked)
        if result.successful:
            for p in checked:
                self._rt_params[p.name] = p
        return result

    def _check_set(self, p: Parameter) -> Parameter:
        if p.name not in self._rt_params:
            raise ParameterNotDeclared(self._rt_fqn, p.name)
        expected, _, read_only = self._rt_descriptors[p.name]
        if read_only:
            raise ParameterReadOnly(self._rt_fqn, p.name)
        ok_, value = coerce_value(p.value, expected)
        if not ok_:
            raise ParameterTypeError(self._rt_fqn, p.name, type_name(expected), p.value, "set_parameters")
        return Parameter(p.name, value=value)

    def _set_one(self, p: Parameter) -> SetParametersResult:
        try:
            checked = self._check_set(p)
        except ParameterError as exc:
            return SetParametersResult(False, str(exc))
        result = self._run_callbacks([checked])
        if result.successful:
            self._rt_params[p.name] = checked
        return result

    def check_parameter_overrides(self) -> None:
        """Fail if ``-p`` or a node-specific params-file entry names an undeclared parameter.

        Called automatically when the node is first spun.

        Raises
        ------
        UnknownParameter
        """
        self._rt_overrides_checked = True
        unknown = [e for n, e in self._rt_overrides.items() if e.strict and n not in self._rt_params]
        if unknown:
            raise UnknownParameter(self._rt_fqn, [e.name for e in unknown], [e.source for e in unknown],
                                   list(self._rt_params))


