"""``--ros-args`` parsing and ROS 2 parameter files, as rcl does it (backend-neutral, pure Python).

Supported inside ``--ros-args ... [--]``:

* ``-p`` / ``--param [NODE:]NAME:=VALUE`` -- VALUE is YAML; ``NODE:`` limits the value to the
  node named ``NODE`` in the root namespace (``/NODE``);
* ``--params-file FILE`` -- ROS 2 YAML: ``node_key: {ros__parameters: {...}}``; node keys may be
  nested (``sim: {plant: {ros__parameters: ...}}`` is ``sim/plant``) and may use ``/*`` (one
  namespace level) and ``/**`` (any number); nested parameter mappings flatten to dotted names
  (``gains: {kp: 1}`` -> ``gains.kp``);
* ``-r`` / ``--remap FROM:=TO`` -- topic remaps and ``__node:=``/``__name:=``, ``__ns:=``;
* ``--log-level [LOGGER:=]LEVEL``;
* accepted and ignored: ``-e``/``--enclave X``, ``--enable-rosout-logs``, ``--disable-rosout-logs``,
  ``--enable-stdout-logs``, ``--disable-stdout-logs``, ``--disable-external-lib-logs``.

Values
------
The rules of ``rcl_yaml_param_parser``, not YAML 1.1 or PyYAML's.  A scalar is typed by its
text:

* quoted (``'5'``, ``"5"``) or tagged ``!!str``: a string;
* exactly ``y Y yes Yes YES true True TRUE on On ON``: true; exactly
  ``n N no No NO false False FALSE off Off OFF``: false (``tRue`` is a string);
* text that C ``strtoll(text, 0)`` reads whole, within 64 bits: an integer (``+5``, ``0x1F``
  is 31, ``010`` is 8: a leading 0 means octal);
* text that C ``strtod`` reads whole without overflow or underflow, or one of
  ``.inf .Inf .INF +.inf +.Inf +.INF -.inf -.Inf -.INF .nan .NaN .NAN``: a double (``1e-3``,
  ``1.``, ``08`` is 8.0, ``inf``, ``-Infinity``, ``nan``, ``0x1p3``, 2**63 is a double);
* anything else: a string (``1_000``, ``null``, ``~``, ``-.nan``, ``1e999``, ``4e-320``).

A sequence of scalars of one type is an array (``[1, 2]``, ``[y, n]``); ``[]`` gives a value of
type NOT_SET (``None``).  A sequence mixing types (``[1, 2.5]``, ``[1, a]``), a mapping or an
alias in a ``-p`` value, an alias in a file, an unquoted empty value (``-p a:=``, ``a:`` in a
file) and invalid YAML are errors.

Precedence
----------
As in rcl, every ``-p`` and ``--params-file`` lands in one table of *node sections*, in
command-line order: ``-p NAME:=V`` in the section ``/**``, ``-p NODE:NAME:=V`` in the section
``NODE``, and each file section under its key.  A section is created where its key first
appears; a later value for a name replaces the earlier one in the same section.  A node takes
the values of every section whose key matches its fully qualified name, in the order the
sections were created, so a later-created section wins.  Example: with a file that has ``/**``
then ``plant`` sections, ``--params-file f -p a:=1`` leaves ``plant``'s ``a`` from the file
(``-p a:=1`` went into the earlier ``/**`` section), and ``-p plant:a:=1`` would win.

rcl keeps one value per type for each name and reports the first set in the order bool,
integer, double, string, bool array, integer array, double array, string array; so a later
value of a type that comes after the earlier value's type does not replace it
(``-p a:=true -p a:=5`` gives ``true``; ``-p a:=x -p a:=1.5`` gives ``1.5``).  This parser
does the same.

Declared parameters
-------------------
A value from ``-p`` or from a file section whose key has no ``*`` must name a declared
parameter (else start-up fails, see :class:`ParamEntry`); a value from a wildcard section
that a node does not declare is ignored (one file serves several nodes).
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml

from .errors import ArgumentError, ParamsFileError, SplineRuntimeError
from .parameters import ParameterType, infer_type

__all__ = [
    "RosArgs", "ParamEntry", "ParamTable", "parse_ros_args", "remove_ros_args", "parse_param_value",
    "parse_param_rule", "load_params_file", "node_pattern_matches", "overrides_for_node", "c_strtoll",
    "c_strtod",
]

_IGNORED_FLAGS_WITH_VALUE = {"-e", "--enclave"}
_IGNORED_FLAGS = {"--enable-rosout-logs", "--disable-rosout-logs", "--enable-stdout-logs",
                  "--disable-stdout-logs", "--disable-external-lib-logs"}
_PARAMS_KEY = "ros__parameters"
_STR_TAG = "tag:yaml.org,2002:str"
_YamlLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's events, as rcl reads them


# ============================================================================ scalars
_TRUE = frozenset("Y y yes Yes YES true True TRUE on On ON".split())
_FALSE = frozenset("N n no No NO false False FALSE off Off OFF".split())
_YAML_SPECIAL_DOUBLES = {
    **{s: math.nan for s in (".nan", ".NaN", ".NAN")},
    **{p + s: math.inf for p in ("", "+") for s in (".inf", ".Inf", ".INF")},
    **{"-" + s: -math.inf for s in (".inf", ".Inf", ".INF")},
}
_C_SPACE = r"[ \t\n\v\f\r]*"
_STRTOLL = re.compile(_C_SPACE + r"([+-]?)(?:0[xX]([0-9A-Fa-f]+)|(0[0-7]*)|([1-9][0-9]*))\Z")
_STRTOD = re.compile(_C_SPACE + r"""(?P<sign>[+-]?)(?:
      (?P<dec>(?P<dmant>[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
    | 0[xX](?P<hmant>[0-9A-Fa-f]+\.?[0-9A-Fa-f]*|\.[0-9A-Fa-f]+)(?:[pP](?P<hexp>[+-]?[0-9]+))?
    | (?P<inf>[iI][nN][fF](?:[iI][nN][iI][tT][yY])?)
    | (?P<nan>[nN][aA][nN](?:\([0-9A-Za-z_]*\))?)
    )\Z""", re.X)
_INT64_MIN, _INT64_MAX = -(2 ** 63), 2 ** 63 - 1


def c_strtoll(text: str) -> int | None:
    """``strtoll(text, &end, 0)`` if it reads all of ``text`` without overflow, else None.

    Examples
    --------
    >>> c_strtoll("0x1F"), c_strtoll("010"), c_strtoll("08"), c_strtoll("1_000")
    (31, 8, None, None)
    """
    m = _STRTOLL.match(text)
    if m is None:
        return None
    sign, hexa, octal, decimal = m.groups()
    value = int(hexa, 16) if hexa is not None else int(octal, 8) if octal is not None else int(decimal)
    value = -value if sign == "-" else value
    return value if _INT64_MIN <= value <= _INT64_MAX else None


def c_strtod(text: str) -> float | None:
    """``strtod(text, &end)`` (C locale) if it reads all of ``text`` and sets no ERANGE, else None.

    ERANGE: a finite text that overflows, or one that rounds inexactly to zero or to a
    subnormal (glibc's rule).

    Examples
    --------
    >>> c_strtod("1e-3"), c_strtod("08"), c_strtod("0x1p3"), c_strtod("1e999"), c_strtod("1e")
    (0.001, 8.0, 8.0, None, None)
    """
    m = _STRTOD.match(text)
    if m is None:
        return None
    negative = m["sign"] == "-"
    if m["inf"] is not None:
        return -math.inf if negative else math.inf
    if m["nan"] is not None:
        return math.nan
    if m["dec"] is not None:
        value = float(m["dec"])
        nonzero = any(c in "123456789" for c in m["dmant"])
        exact = (lambda: Fraction(m["dec"]))  # noqa: E731 - only evaluated for tiny results
    else:
        mant = m["hmant"]
        digits = mant.replace(".", "")
        frac_len = len(mant) - mant.index(".") - 1 if "." in mant else 0
        exponent = int(m["hexp"] or 0) - 4 * frac_len
        nonzero = int(digits, 16) != 0
        try:
            value = float.fromhex(f"0x{digits}p{exponent}")
        except OverflowError:
            return None
        exact = (lambda: Fraction(int(digits, 16)) * Fraction(2) ** exponent)  # noqa: E731
    if math.isinf(value) or (nonzero and value == 0.0):
        return None  # overflow, or underflow to zero
    if 0.0 < value < sys.float_info.min and Fraction(value) != exact():
        return None  # inexact subnormal
    return -value if negative else value


def _scalar(value: str, quoted: bool, tag: str | None) -> tuple[ParameterType, Any]:
    """Type and value of one YAML scalar (``get_value`` of rcl_yaml_param_parser)."""
    value = value.split("\0", 1)[0]  # rcl keeps C strings
    if tag == _STR_TAG or quoted:
        return ParameterType.STRING, value
    if value in _TRUE:
        return ParameterType.BOOL, True
    if value in _FALSE:
        return ParameterType.BOOL, False
    integer = c_strtoll(value)
    if integer is not None:
        return ParameterType.INTEGER, integer
    double = _YAML_SPECIAL_DOUBLES.get(value)
    if double is None:
        double = c_strtod(value)
    if double is not None:
        return ParameterType.DOUBLE, double
    return ParameterType.STRING, value


_ARRAY_OF = {ParameterType.BOOL: ParameterType.BOOL_ARRAY, ParameterType.INTEGER: ParameterType.INTEGER_ARRAY,
             ParameterType.DOUBLE: ParameterType.DOUBLE_ARRAY, ParameterType.STRING: ParameterType.STRING_ARRAY}
_SLOT_ORDER = (ParameterType.BOOL, ParameterType.INTEGER, ParameterType.DOUBLE, ParameterType.STRING,
               ParameterType.BYTE_ARRAY, ParameterType.BOOL_ARRAY, ParameterType.INTEGER_ARRAY,
               ParameterType.DOUBLE_ARRAY, ParameterType.STRING_ARRAY)


# ============================================================================ the table
@dataclass(frozen=True)
class ParamEntry:
    """One parameter value that applies to a node.

    Attributes
    ----------
    name : str
        Dotted parameter name.
    value : object
        ``bool``, ``int``, ``float``, ``str``, a non-empty homogeneous list of one of them, or
        ``None`` (type NOT_SET: ``-p a:=[]``).
    source : str
        ``"-p ..."`` or ``"<file>:<node key>"`` (for error messages).
    strict : bool
        True if a node must declare ``name`` (``-p`` and file sections without ``*``).
    """

    name: str
    value: Any
    source: str
    strict: bool

    @property
    def type_(self) -> ParameterType:
        """The value's ``ParameterType`` (NOT_SET for ``None``)."""
        inferred = infer_type(self.value)
        return inferred if inferred is not None else ParameterType.NOT_SET


class _Variant:
    """The value slots of one parameter (rcl's ``rcl_variant_t``): one per type, first set one counts."""

    __slots__ = ("slots", "origin")

    def __init__(self) -> None:
        self.slots: dict[ParameterType, tuple[Any, str, bool]] = {}
        self.origin: tuple[str, bool] = ("", True)  # (source, strict) of the latest rule or file entry

    def effective(self) -> tuple[Any, str, bool]:
        """(value, source, strict) of the first set slot; ``None`` (NOT_SET) and the origin if none."""
        for t in _SLOT_ORDER:
            if t in self.slots:
                value, source, strict = self.slots[t]
                return (list(value) if isinstance(value, list) else value), source, strict
        return None, *self.origin


class ParamTable:
    """Node sections of parameter values in creation order (rcl's ``rcl_params_t``).

    ``sections`` is a list of ``(node_key, [[name, _Variant], ...])``; names are looked up
    linearly and may repeat (rcl renames entries in place while it flattens nested mappings).
    """

    def __init__(self) -> None:
        self.sections: list[tuple[str, list[list[Any]]]] = []

    def find_node(self, key: str) -> int:
        """Index of the section ``key`` (created at the end if new)."""
        for i, (k, _) in enumerate(self.sections):
            if k == key:
                return i
        self.sections.append((key, []))
        return len(self.sections) - 1

    def find_parameter(self, node_idx: int, name: str) -> int:
        """Index of ``name`` in a section (created at the end if new)."""
        params = self.sections[node_idx][1]
        for i, (n, _) in enumerate(params):
            if n == name:
                return i
        params.append([name, _Variant()])
        return len(params) - 1

    def variant(self, node_idx: int, param_idx: int) -> _Variant:
        return self.sections[node_idx][1][param_idx][1]

    def values(self, node_key: str) -> dict[str, Any]:
        """``{name: value}`` of one section as written (no matching), for inspection and tests."""
        for k, params in self.sections:
            if k == node_key:
                return {n: v.effective()[0] for n, v in params}
        return {}


class _SeqState:
    """rcl's sequence typing: the element type of the sequence being read (None before its first value)."""

    __slots__ = ("seq_type",)

    def __init__(self) -> None:
        self.seq_type: ParameterType | None = None


def _add_scalar(variant: _Variant, event: yaml.ScalarEvent, is_seq: bool, seq: _SeqState,
                source: str, strict: bool, where: str) -> None:
    """``parse_value`` of rcl_yaml_param_parser: store one scalar in ``variant``."""
    quoted = event.style in ("'", '"')
    line = event.start_mark.line + 1
    if not quoted and len(event.value) == 0:
        raise _ParseError(f"{where}has no value (line {line})")
    t, value = _scalar(event.value, quoted, event.tag)
    if not is_seq:
        variant.slots[t] = (value, source, strict)
        return
    if seq.seq_type is None:
        seq.seq_type = t
        variant.slots[_ARRAY_OF[t]] = ([value], source, strict)
    elif seq.seq_type != t:
        raise _ParseError(f"{where}is a list mixing {seq.seq_type.name.lower()} and "
                          f"{t.name.lower()} values (line {line}); a list must have one type")
    elif _ARRAY_OF[t] in variant.slots:
        variant.slots[_ARRAY_OF[t]][0].append(value)
    else:
        raise _ParseError(f"{where}continues a list it did not start (line {line})")


class _ParseError(SplineRuntimeError):
    """Internal: a rule or file is malformed (wrapped in ArgumentError / ParamsFileError)."""


def _events(data: bytes) -> Iterable[yaml.Event]:
    try:
        yield from yaml.parse(data, Loader=_YamlLoader)
    except yaml.YAMLError as exc:
        raise _ParseError(f"not valid YAML: {exc}".replace("\n", " ")) from None


# ============================================================================ -p rules
# rcl's lexer (rcl/src/rcl/lexer.c): states S0..S31 -> (else_state, else_movement, transitions).
_L_TILDE_SLASH, _L_URL_SERVICE, _L_URL_TOPIC, _L_COLON, _L_NODE, _L_NS, _L_SEPARATOR = range(32, 39)
_L_TOKEN, _L_FORWARD_SLASH, _L_WILD_ONE, _L_WILD_MULTI, _L_EOF, _L_NONE, _L_DOT = range(48, 55)
_BR = range(39, 48)
_LEX_STATES: list[tuple[int, int, list[tuple[int, str, str]]]] = [
    (_L_NONE, 0, [(_L_FORWARD_SLASH, "/", "/"), (_L_DOT, ".", "."), (1, "\\", "\\"), (2, "~", "~"),
                  (3, "_", "_"), (9, "a", "q"), (9, "s", "z"), (9, "A", "Z"), (11, "r", "r"),
                  (30, "*", "*"), (31, ":", ":")]),
    (_L_NONE, 0, [(_BR[k], str(k + 1), str(k + 1)) for k in range(9)]),
    (_L_NONE, 0, [(_L_TILDE_SLASH, "/", "/")]),
    (10, 1, [(4, "_", "_")]),
    (_L_NONE, 0, [(5, "n", "n")]),
    (_L_NONE, 0, [(_L_NS, "s", "s"), (6, "o", "o"), (7, "a", "a")]),
    (_L_NONE, 0, [(8, "d", "d")]),
    (_L_NONE, 0, [(8, "m", "m")]),
    (_L_NONE, 0, [(_L_NODE, "e", "e")]),
    (_L_TOKEN, 1, [(9, "a", "z"), (9, "A", "Z"), (9, "0", "9"), (10, "_", "_")]),
    (_L_TOKEN, 1, [(9, "a", "z"), (9, "A", "Z"), (9, "0", "9")]),
    *[(9, 1, [(s + 1, c, c)]) for s, c in ((11, "o"), (12, "s"))],
    (9, 1, [(14, "t", "t"), (21, "s", "s")]),
    *[(9, 1, [(s + 1, c, c)]) for s, c in ((14, "o"), (15, "p"), (16, "i"), (17, "c"), (18, ":"))],
    (9, 2, [(20, "/", "/")]),
    (9, 3, [(_L_URL_TOPIC, "/", "/")]),
    *[(9, 1, [(s + 1, c, c)]) for s, c in ((21, "e"), (22, "r"), (23, "v"), (24, "i"), (25, "c"), (26, "e"),
                                           (27, ":"))],
    (9, 2, [(29, "/", "/")]),
    (9, 3, [(_L_URL_SERVICE, "/", "/")]),
    (_L_WILD_ONE, 1, [(_L_WILD_MULTI, "*", "*")]),
    (_L_COLON, 1, [(_L_SEPARATOR, "=", "=")]),
]
_FIRST_TERMINAL = 32


def _lex(text: bytes, start: int) -> tuple[int, int]:
    """``rcl_lexer_analyze``: (lexeme, length) of the lexeme at ``text[start:]``."""
    if start >= len(text):
        return _L_EOF, 0
    length, state = 0, 0
    while True:
        else_state, else_move, transitions = _LEX_STATES[state]
        c = chr(text[start + length]) if start + length < len(text) else "\0"
        nxt = next((to for to, lo, hi in transitions if lo <= c <= hi), None)
        move = 0
        if nxt is None:
            nxt, move = else_state, else_move
        if move == 0:
            if c != "\0":
                length += 1
        else:
            length -= move - 1
        state = nxt
        if state >= _FIRST_TERMINAL:
            return state, length


def _param_name(text: bytes, pos: int) -> int:
    """End of ``token ('.' token)*`` at ``pos`` (tokens of TOKEN/``/`` lexemes), as rcl."""

    def name_token(p: int) -> int:
        lexeme, n = _lex(text, p)
        if lexeme in (_L_WILD_ONE, _L_WILD_MULTI):
            raise _ParseError("wildcards are not allowed in a parameter name")
        if lexeme not in (_L_TOKEN, _L_FORWARD_SLASH):
            raise _ParseError(f"expected a name at {text[p:].decode(errors='replace')!r}")
        while lexeme in (_L_TOKEN, _L_FORWARD_SLASH):
            p += n
            lexeme, n = _lex(text, p)
        return p

    pos = name_token(pos)
    lexeme, n = _lex(text, pos)
    while lexeme != _L_SEPARATOR:
        if lexeme != _L_DOT:
            raise _ParseError("expected '.' or ':=' after "
                              f"{text[:pos].decode(errors='replace')!r}")
        pos = name_token(pos + n)
        lexeme, n = _lex(text, pos)
    return pos


def parse_param_rule(rule: str) -> tuple[str, str, str]:
    """Split a ``-p`` rule ``[NODE:]NAME:=VALUE`` as rcl does.

    Returns
    -------
    node_key, name, yaml_value : str
        ``node_key`` is ``"/**"`` without a ``NODE:`` prefix.

    Raises
    ------
    ArgumentError
        Names the rule: a NODE that is not one name token, a NAME that is not
        ``token(.token)*`` (tokens ``[A-Za-z_][A-Za-z0-9_]*`` and ``/``; no ``__`` start, no
        wildcard), no ``:=``, or an empty VALUE.
    """
    text = rule.encode("utf-8", errors="surrogateescape")
    try:
        first, n1 = _lex(text, 0)
        second = _lex(text, n1)[0] if first not in (_L_NONE, _L_EOF) else first
        pos, node = 0, "/**"
        if first == _L_TOKEN and second == _L_COLON:
            node = text[:n1].decode()
            pos = n1 + 1
        end = _param_name(text, pos)
        name = text[pos:end].decode()
        value = text[end + 2:].decode("utf-8", errors="surrogateescape")
    except _ParseError as exc:
        raise ArgumentError(f"-p {rule!r}: expected [NODE:]NAME:=VALUE: {exc}") from None
    if not value:
        raise ArgumentError(f"-p {rule!r}: expected [NODE:]NAME:=VALUE: the value is empty")
    return node, name, value


def _parse_value_into(table: ParamTable, node: str, name: str, text: str, source: str) -> None:
    """``rcl_parse_yaml_value``: parse ``text`` into ``table[node][name]``."""
    node_idx = table.find_node(node)
    variant = table.variant(node_idx, table.find_parameter(node_idx, name))
    variant.origin = (source, True)
    is_seq, seq = False, _SeqState()
    for event in _events(text.encode("utf-8", errors="surrogateescape")):
        if isinstance(event, yaml.ScalarEvent):
            _add_scalar(variant, event, is_seq, seq, source, True, "the value ")
        elif isinstance(event, yaml.SequenceStartEvent):
            is_seq, seq.seq_type = True, None
        elif isinstance(event, yaml.SequenceEndEvent):
            is_seq = False
        elif isinstance(event, (yaml.MappingStartEvent, yaml.MappingEndEvent)):
            raise _ParseError("a mapping is not a parameter value")
        elif isinstance(event, yaml.AliasEvent):
            raise _ParseError("aliases are not supported")


def parse_param_value(text: str) -> Any:
    """The value ``-p NAME:=text`` gives (rcl's typing, see the module docstring).

    Returns ``None`` for a value of type NOT_SET (``[]``).

    Raises
    ------
    ArgumentError
        If rcl rejects the value (mixed-type list, mapping, empty, invalid YAML).

    Examples
    --------
    >>> parse_param_value("1e-3"), parse_param_value("yes"), parse_param_value("010"), parse_param_value("1_000")
    (0.001, True, 8, '1_000')
    """
    table = ParamTable()
    if not text:
        raise ArgumentError("-p value: empty")
    try:
        _parse_value_into(table, "/**", "v", text, "-p")
    except _ParseError as exc:
        raise ArgumentError(f"-p value {text!r}: {exc}") from None
    return table.values("/**")["v"]


# ============================================================================ params files
def _validate_node_key(key: str) -> str | None:
    """rcl's ``_validate_name`` of a params-file node key: None if valid, else the reason.

    Each namespace part (``/ns``) must be a valid ROS namespace or ``/*``/``/**``; the node
    name must be valid or ``*``/``**``.
    """
    if key in ("/**", "/*"):
        return None
    node = key
    if "/" in key:
        sep = key.rindex("/")
        namespace, node = key[:sep + 1], key[sep + 1:]
        absolute = namespace if namespace.startswith("/") else "/" + namespace
        i, nxt = 0, absolute.find("/", 1)
        while nxt != -1:
            part = absolute[i:nxt]
            if part == "/":
                return f"namespace {absolute!r} has a repeated '/'"
            if part not in ("/**", "/*"):
                if not re.fullmatch(r"/[A-Za-z_][A-Za-z0-9_]*", part, re.ASCII):
                    return f"namespace part {part!r} is not a valid ROS name"
                if len(part) > 245:
                    return f"namespace part {part[:20]!r}... is longer than 245 characters"
            i, nxt = nxt, absolute.find("/", nxt + 1)
    if node in ("*", "**"):
        return None
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", node, re.ASCII):
        return f"node name {node!r} is not valid ([A-Za-z_][A-Za-z0-9_]*)"
    if len(node) > 255:
        return "node name is longer than 255 characters"
    return None


def _parse_file_into(table: ParamTable, data: bytes, path: str) -> None:
    """``parse_file_events`` of rcl_yaml_param_parser, event for event.

    Raises
    ------
    _ParseError
        With a message that names the node key and parameter where known.
    """
    node_level, params_level = 1, 2
    is_key, is_seq, is_new_map = True, False, False
    map_level, map_depth = node_level, 0
    node_idx, param_idx = 0, 0
    node_ns: str | None = None
    num_node_ns = 0
    param_ns: str | None = None
    num_param_ns = 0
    seq = _SeqState()
    node_key = ""

    def rem_last(ns: str | None, count: int, sep: str) -> tuple[str | None, int]:
        if count == 0:
            return ns, 0
        if count == 1:
            return None, 0
        assert ns is not None
        return (ns[:ns.rindex(sep)] if sep in ns else ns), count - 1

    def where(name: str | None = None) -> str:
        text = f"{node_ns or node_key}: " if map_level == node_level else f"{node_key}: "
        return text + (f"parameter {name!r} " if name else "")

    for event in _events(data):
        line = event.start_mark.line + 1
        if isinstance(event, yaml.ScalarEvent):
            if is_key:
                if len(event.value) == 0:
                    raise _ParseError(f"{where()}empty key (line {line})")
                key = event.value.split("\0", 1)[0]
                if map_level == node_level:
                    if not key.startswith(_PARAMS_KEY):
                        if num_node_ns == 0 or node_ns is None:
                            node_ns = key
                        else:
                            node_ns = node_ns + key if node_ns.endswith("/") else f"{node_ns}/{key}"
                        num_node_ns += 1
                    else:
                        if num_node_ns == 0 or node_ns is None:
                            raise _ParseError(f"no node name before '{_PARAMS_KEY}' (line {line})")
                        reason = _validate_node_key(node_ns)
                        if reason is not None:
                            raise _ParseError(f"{node_ns}: {reason} (line {line})")
                        node_key = node_ns
                        node_idx = table.find_node(node_ns)
                        node_ns, num_node_ns = rem_last(node_ns, num_node_ns, "/")
                        map_level += 1
                else:
                    params = table.sections[node_idx][1]
                    if is_new_map:
                        if param_idx >= len(params):
                            raise _ParseError(f"{where()}mapping without a parameter name (line {line})")
                        param_ns, num_param_ns = params[param_idx][0], num_param_ns + 1
                        is_new_map = False
                    if param_ns is None:
                        param_idx = table.find_parameter(node_idx, key)
                    else:
                        param_idx = table.find_parameter(node_idx, param_ns)
                        params[param_idx][0] = f"{param_ns}.{key}"
                    params[param_idx][1].origin = (f"{path}:{node_key}", "*" not in node_key)
                is_key = False
            else:
                if map_level < params_level or not table.sections or not table.sections[node_idx][1]:
                    raise _ParseError(f"{where()}value before any '{_PARAMS_KEY}' (line {line})")
                params = table.sections[node_idx][1]
                # rcl writes at the current indices; a stale index past the section's end is lost
                variant, name = (params[param_idx][1], params[param_idx][0]) if param_idx < len(params) \
                    else (_Variant(), None)
                _add_scalar(variant, event, is_seq, seq, f"{path}:{node_key}", "*" not in node_key, where(name))
                if not is_seq:
                    is_key = True
        elif isinstance(event, yaml.SequenceStartEvent):
            if is_key:
                raise _ParseError(f"{where()}a list cannot be a key (line {line})")
            if map_level < params_level:
                raise _ParseError(f"{where()}list before any '{_PARAMS_KEY}' (line {line})")
            is_seq, seq.seq_type = True, None
        elif isinstance(event, yaml.SequenceEndEvent):
            is_seq, is_key = False, True
        elif isinstance(event, yaml.MappingStartEvent):
            map_depth += 1
            is_new_map, is_key = True, True
            if map_level == params_level and map_depth - (num_node_ns + 1) == 2:
                is_new_map = False
        elif isinstance(event, yaml.MappingEndEvent):
            if map_level == params_level:
                if num_param_ns > 0:
                    param_ns, num_param_ns = rem_last(param_ns, num_param_ns, ".")
                else:
                    map_level -= 1
            elif map_level == node_level and map_depth == num_node_ns + 1:
                node_ns, num_node_ns = rem_last(node_ns, num_node_ns, "/")
            map_depth -= 1
        elif isinstance(event, yaml.AliasEvent):
            raise _ParseError(f"{where()}aliases are not supported (line {line})")


def load_params_file(path: str | Path, table: ParamTable | None = None) -> ParamTable:
    """Read a ROS 2 parameters YAML file into ``table`` (a new one if None), as rcl does.

    Raises
    ------
    ParamsFileError
        Naming the file (and the node key, parameter and line where known) if the file is
        missing or unreadable, is not YAML, or rcl would reject it (a value outside a
        ``ros__parameters`` mapping, an invalid node key, an empty value, a mixed-type list,
        an alias).
    """
    path = str(path)
    table = ParamTable() if table is None else table
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ParamsFileError(f"--params-file {path}: {exc.strerror}") from None
    try:
        _parse_file_into(table, data, path)
    except _ParseError as exc:
        raise ParamsFileError(f"--params-file {path}:{exc}") from None
    return table


# ============================================================================ --ros-args
@dataclass
class RosArgs:
    """What ``--ros-args`` sections said (see the module docstring).

    Attributes
    ----------
    params : list of (node_key, name, value)
        The ``-p`` rules in order, each value typed on its own (``node_key`` ``"/**"``
        without a ``NODE:`` prefix).
    params_files : list of str
    table : ParamTable
        All ``-p`` and file values, for :func:`overrides_for_node`.
    """

    params: list[tuple[str, str, Any]] = field(default_factory=list)
    params_files: list[str] = field(default_factory=list)
    remaps: dict[str, str] = field(default_factory=dict)
    node_name: str | None = None
    namespace: str | None = None
    log_levels: dict[str, str] = field(default_factory=dict)  # "" = default level
    table: ParamTable = field(default_factory=ParamTable)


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
        malformed ``-p`` rule or value (the message quotes it).
    ParamsFileError
        If a ``--params-file`` cannot be read or rcl would reject it.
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
            rule = value()
            node, name, text = parse_param_rule(rule)
            source = f"-p {rule.split(':=', 1)[0]}:=..."
            try:
                _parse_value_into(out.table, node, name, text, source)
                single = ParamTable()
                _parse_value_into(single, node, name, text, source)
            except _ParseError as exc:
                raise ArgumentError(f"{arg} {rule!r}: {exc}") from None
            out.params.append((node, name, single.values(node)[name]))
            i += 2
        elif arg == "--params-file":
            path = value()
            out.params_files.append(path)
            load_params_file(path, out.table)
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


# ============================================================================ matching
def _key_regex(key: str) -> re.Pattern[str] | None:
    """rclpy's match of a node key: ``/*`` -> ``(/\\w+)``, so ``/**`` -> ``(/\\w+)*``."""
    if not key.startswith("/"):
        key = "/" + key
    try:
        return re.compile(key.replace("/*", r"(/\w+)"), re.ASCII)
    except re.error:
        return None


def node_pattern_matches(pattern: str, node_fqn: str) -> bool:
    """True if a node key (``/**``, ``plant``, ``/sim/*``, ``/**/plant``) matches ``/ns/name``."""
    regex = _key_regex(pattern)
    return regex is not None and regex.fullmatch(node_fqn) is not None


def overrides_for_node(ros_args: RosArgs, node_fqn: str) -> dict[str, ParamEntry]:
    """All parameter values that apply to ``node_fqn``, by name, with rcl's precedence.

    Sections whose key matches are taken in creation order, each value replacing an earlier
    one of the same name (see the module docstring).
    """
    result: dict[str, ParamEntry] = {}
    for key, params in ros_args.table.sections:
        if not node_pattern_matches(key, node_fqn):
            continue
        for name, variant in params:
            value, source, strict = variant.effective()
            result[name] = ParamEntry(name, value, source, strict)
    return result
