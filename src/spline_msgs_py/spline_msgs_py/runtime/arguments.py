"""``--ros-args`` parsing and ROS 2 parameter files (backend-neutral, pure Python).

Supported inside ``--ros-args ... [--]`` (as rcl does):

* ``-p`` / ``--param NAME:=VALUE`` -- VALUE is YAML (``2.0``, ``1e-3``, ``true``, ``[1, 2]``, ``abc``);
* ``--params-file FILE`` -- ROS 2 YAML: ``node_name: {ros__parameters: {...}}``; keys may be
  ``/**`` (every node), ``/*``, ``/ns/node``, ``ns/node``, ``/**/node``; nested mappings
  flatten to dotted names (``gains: {kp: 1}`` -> ``gains.kp``);
* ``-r`` / ``--remap FROM:=TO`` -- topic remaps and ``__node:=``/``__name:=``, ``__ns:=``;
* ``--log-level [LOGGER:=]LEVEL``;
* accepted and ignored: ``-e``/``--enclave X``, ``--enable-rosout-logs``, ``--disable-rosout-logs``,
  ``--enable-stdout-logs``, ``--disable-stdout-logs``, ``--disable-external-lib-logs``.

Precedence for one node, lowest first: wildcard entries of the files (in file order),
node-specific entries of the files (in file order), then ``-p``.  Values from ``-p`` and
node-specific entries must name declared parameters (else start-up fails); wildcard entries
for parameters a node does not declare are ignored (one file serves several nodes).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import yaml

from .errors import ArgumentError, ParamsFileError

__all__ = [
    "RosArgs", "ParamEntry", "parse_ros_args", "remove_ros_args", "parse_param_value",
    "load_params_file", "node_pattern_matches", "overrides_for_node",
]

_IGNORED_FLAGS_WITH_VALUE = {"-e", "--enclave"}
_IGNORED_FLAGS = {"--enable-rosout-logs", "--disable-rosout-logs", "--enable-stdout-logs",
                  "--disable-stdout-logs", "--disable-external-lib-logs"}
_PARAM_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*\Z")


class _RosYamlLoader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-3`` / ``-2E+4`` as floats, as ROS 2's YAML parser does."""


_RosYamlLoader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_RosYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)
                 |[-+]?\.[0-9_]+(?:[eE][-+][0-9]+)?
                 |[-+]?\.(?:inf|Inf|INF)
                 |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def parse_param_value(text: str) -> Any:
    """Parse a ``-p NAME:=VALUE`` value as ROS 2 does (YAML, ``1e-3`` is a float).

    Examples
    --------
    >>> parse_param_value("1e-3"), parse_param_value("true"), parse_param_value("[1, 2.5]")
    (0.001, True, [1, 2.5])
    """
    try:
        return yaml.load(text, Loader=_RosYamlLoader)
    except yaml.YAMLError:
        return text  # rcl falls back to the string


@dataclass(frozen=True)
class ParamEntry:
    """One parameter value from the command line or a file.

    Attributes
    ----------
    name : str
        Dotted parameter name.
    value : object
        Parsed YAML value.
    source : str
        ``"-p"`` or ``"<file>:<node key>"`` (for error messages).
    strict : bool
        True if a node must declare ``name`` (``-p`` and node-specific file entries).
    """

    name: str
    value: Any
    source: str
    strict: bool


@dataclass
class RosArgs:
    """What ``--ros-args`` sections said (see the module docstring)."""

    params: list[tuple[str, Any]] = field(default_factory=list)
    params_files: list[str] = field(default_factory=list)
    remaps: dict[str, str] = field(default_factory=dict)
    node_name: str | None = None
    namespace: str | None = None
    log_levels: dict[str, str] = field(default_factory=dict)  # "" = default level
    file_entries: list[tuple[str, str, dict[str, Any]]] = field(default_factory=list)  # (file, key, params)


def _split_assignment(flag: str, text: str) -> tuple[str, str]:
    if ":=" not in text:
        raise ArgumentError(f"{flag} {text!r}: expected NAME:=VALUE")
    name, value = text.split(":=", 1)
    if not name:
        raise ArgumentError(f"{flag} {text!r}: empty name")
    return name, value


def parse_ros_args(argv: Sequence[str] | None) -> RosArgs:
    """Parse every ``--ros-args`` section of ``argv`` (other arguments are ignored).

    Parameters files are loaded here, so a missing or malformed file fails at start-up.

    Raises
    ------
    ArgumentError
        For an unknown flag inside ``--ros-args``, a flag without its value, or a
        malformed ``NAME:=VALUE``.
    ParamsFileError
        If a ``--params-file`` cannot be read or is not ROS 2 parameter YAML.
    """
    out = RosArgs()
    args = list(argv or [])
    i = 0
    in_ros = False
    while i < len(args):
        arg = args[i]
        if arg == "--ros-args":
            in_ros = True
            i += 1
            continue
        if not in_ros:
            i += 1
            continue
        if arg == "--":
            in_ros = False
            i += 1
            continue

        def value() -> str:
            if i + 1 >= len(args):
                raise ArgumentError(f"--ros-args: {arg} needs a value")
            return args[i + 1]

        if arg in ("-p", "--param"):
            name, text = _split_assignment(arg, value())
            if not _PARAM_NAME.match(name):
                raise ArgumentError(f"{arg} {name!r}: not a valid parameter name")
            out.params.append((name, parse_param_value(text)))
            i += 2
        elif arg == "--params-file":
            path = value()
            out.params_files.append(path)
            out.file_entries.extend(load_params_file(path))
            i += 2
        elif arg in ("-r", "--remap"):
            src, dst = _split_assignment(arg, value())
            if src in ("__node", "__name"):
                out.node_name = dst
            elif src == "__ns":
                out.namespace = dst
            else:
                out.remaps[src] = dst
            i += 2
        elif arg == "--log-level":
            text = value()
            name, level = text.split(":=", 1) if ":=" in text else ("", text)
            out.log_levels[name] = level.lower()
            i += 2
        elif arg in _IGNORED_FLAGS_WITH_VALUE:
            value()
            i += 2
        elif arg in _IGNORED_FLAGS:
            i += 1
        else:
            raise ArgumentError(f"--ros-args: unknown or unsupported argument {arg!r}")
    return out


def remove_ros_args(argv: Sequence[str]) -> list[str]:
    """``argv`` without its ``--ros-args ... [--]`` sections (like ``rclpy.utilities.remove_ros_args``)."""
    out: list[str] = []
    in_ros = False
    for arg in argv:
        if arg == "--ros-args":
            in_ros = True
        elif in_ros and arg == "--":
            in_ros = False
        elif not in_ros:
            out.append(arg)
    return out


def _flatten(prefix: str, mapping: dict[str, Any], out: dict[str, Any], where: str) -> None:
    for key, value in mapping.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            _flatten(name, value, out, where)
        else:
            if value is None:
                raise ParamsFileError(f"{where}: parameter '{name}' has no value")
            out[name] = value


def load_params_file(path: str | Path) -> list[tuple[str, str, dict[str, Any]]]:
    """Read a ROS 2 parameters YAML file.

    Returns
    -------
    list of (file, node_key, {dotted_name: value})
        In file order.

    Raises
    ------
    ParamsFileError
        If the file is missing, is not YAML, or an entry is not ``key: {ros__parameters: {...}}``.
    """
    path = str(path)
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.load(f, Loader=_RosYamlLoader)
    except OSError as exc:
        raise ParamsFileError(f"--params-file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ParamsFileError(f"--params-file {path}: not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ParamsFileError(f"--params-file {path}: top level must map node names to "
                              f"{{ros__parameters: ...}}")
    entries = []
    for key, body in doc.items():
        where = f"{path}:{key}"
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParamsFileError(f"--params-file {where}: expected a 'ros__parameters' mapping")
        extra = set(body) - {"ros__parameters"}
        if extra:
            raise ParamsFileError(f"--params-file {where}: unexpected keys {sorted(extra)}")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ParamsFileError(f"--params-file {where}: 'ros__parameters' must be a mapping")
        flat: dict[str, Any] = {}
        _flatten("", params, flat, f"--params-file {where}")
        entries.append((path, str(key), flat))
    return entries


def _pattern_regex(pattern: str) -> re.Pattern[str]:
    if not pattern.startswith("/"):
        pattern = "/" + pattern
    parts = []
    for seg in pattern.strip("/").split("/"):
        if seg == "**":
            parts.append("(?:/[^/]+)*")
        else:
            parts.append("/" + re.escape(seg).replace(r"\*", "[^/]*"))
    return re.compile("".join(parts) + r"\Z")


def node_pattern_matches(pattern: str, node_fqn: str) -> bool:
    """True if a params-file key matches a node's fully qualified name (``/ns/name``)."""
    return _pattern_regex(pattern).match(node_fqn) is not None


def _is_wildcard(key: str) -> bool:
    return "*" in key


def overrides_for_node(ros_args: RosArgs, node_fqn: str) -> dict[str, ParamEntry]:
    """All parameter values that apply to ``node_fqn``, by name, with the precedence above."""
    result: dict[str, ParamEntry] = {}
    matching = [(f, k, p) for f, k, p in ros_args.file_entries if node_pattern_matches(k, node_fqn)]
    for wildcard_pass in (True, False):
        for f, k, params in matching:
            if _is_wildcard(k) != wildcard_pass:
                continue
            for name, value in params.items():
                result[name] = ParamEntry(name, value, f"{f}:{k}", strict=not wildcard_pass)
    for name, value in ros_args.params:
        result[name] = ParamEntry(name, value, f"-p {name}:=...", strict=True)
    return result
