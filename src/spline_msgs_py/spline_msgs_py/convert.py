"""Signal convention: arrays <-> ``std_msgs/Float64MultiArray``.

Every signal topic carries one ``Float64MultiArray`` per sample:

* ``data[0]`` is the exact sample time ``t`` [s] computed by the sender as
  ``step_index * dt`` (never a wall-clock receive time); ``data[1:]`` are the values;
* ``layout.dim`` holds exactly one ``MultiArrayDimension`` with
  ``size == stride == len(data)`` and ``label`` = comma-separated ``name[unit]``
  for every element including the leading ``t[s]``, e.g.
  ``t[s],x.theta[rad],x.theta_dot[rad/s],y.theta[rad]``; ``layout.data_offset == 0``.

So names and units are recoverable from a recording alone
(:meth:`SignalLayout.parse`).

:func:`decode` runs on every received sample (1 kHz): the expected label and
length are precomputed in the :class:`SignalLayout`, so it costs one string
comparison, one array conversion and one finiteness check.  Rejections raise a
:class:`MessageRejected` subclass whose ``reason`` is one of
:data:`REJECT_REASONS`, so a node can count them per reason.

Works with both backends' message classes (``rclpy`` stores ``float64[]`` as
``array.array('d')``, the Cyclone adapter as ``list``).

Hot path without message objects: :func:`encode_cdr` returns the serialized CDR bytes of the
same message (byte for byte what either backend's serializer writes), ready for
``publisher.publish(bytes)``; :func:`decode` also accepts the CDR bytes a ``raw=True``
subscription delivers. Both skip the Python-level IDL (de)serializer (~20-30 us per message on
the dev machine) for ~1-3 us: the part of the bytes in front of ``data`` is a constant of the
layout (:attr:`SignalLayout.cdr_prefix`), so encoding is one concatenation and decoding one
comparison plus one ``numpy.frombuffer``. Bytes that do not start with that prefix (another
label, length, endianness or encoding) go through the full deserializer and the message checks,
so the accepted samples and the rejection reasons are exactly those of the message path.
:func:`clock_cdr` does the same for ``rosgraph_msgs/Clock``.
"""

from __future__ import annotations

import array
import math
import re
import struct
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .errors import SplineMsgsError

__all__ = [
    "SplineMsgsError", "MessageRejected", "WrongLength", "LabelMismatch", "NonFinite",
    "MalformedLayout", "REJECT_REASONS", "SignalLayout", "TIME_ELEMENT", "encode", "decode", "encode_cdr",
    "clock_cdr", "CDR_HEADER", "float64_multiarray_cdr", "clock_message_cdr",
]


class MessageRejected(SplineMsgsError):
    """A received message does not satisfy the signal convention.

    Attributes
    ----------
    reason : str
        Machine-readable cause, one of :data:`REJECT_REASONS`.
    detail : str
        Human-readable explanation.
    """

    reason: str = "rejected"

    def __init__(self, detail: str) -> None:
        self.detail = detail
        super().__init__(f"message rejected ({self.reason}): {detail}")


class WrongLength(MessageRejected):
    """``len(data)`` (or ``size``/``stride``) differs from the layout's ``1 + n_values``."""

    reason = "wrong_length"


class LabelMismatch(MessageRejected):
    """``layout.dim[0].label`` is not the expected label (other names, units or order)."""

    reason = "label_mismatch"


class NonFinite(MessageRejected):
    """``t`` or a value is NaN or infinite (NaN means "no data": hold, count, log)."""

    reason = "non_finite"


class MalformedLayout(MessageRejected):
    """``layout`` does not have exactly one dimension, or a non-zero ``data_offset``."""

    reason = "malformed_layout"


#: Every ``MessageRejected.reason``, in the order decode checks them.
REJECT_REASONS: tuple[str, ...] = (MalformedLayout.reason, LabelMismatch.reason, WrongLength.reason,
                                   NonFinite.reason)

#: The first element of every label.
TIME_ELEMENT = "t[s]"

#: Encapsulation header of every message the stack writes: XCDR1 (classic CDR), little endian.
CDR_HEADER = b"\x00\x01\x00\x00"

_isfinite = math.isfinite
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_CLOCK = struct.Struct("<4siI")  # header, builtin_interfaces/Time {int32 sec, uint32 nanosec}


def _cdr_prefix(label: str, n: int) -> bytes:
    """XCDR1 little-endian bytes of a one-dimension ``Float64MultiArray`` up to ``data[0]``.

    Offsets are relative to the end of the 4-byte encapsulation header (CDR alignment origin):
    ``dim`` sequence length 1; ``label`` (uint32 length incl. NUL, UTF-8, NUL); pad to 4;
    ``size``; ``stride``; ``data_offset`` 0; ``data`` length; pad to 8 for the doubles.
    """
    text = label.encode("utf-8") + b"\0"
    body = _U32.pack(1) + _U32.pack(len(text)) + text
    body += b"\0" * (-len(body) % 4)
    body += _U32.pack(n) + _U32.pack(n) + _U32.pack(0) + _U32.pack(n)
    body += b"\0" * (-len(body) % 8)
    return CDR_HEADER + body


_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*\Z")
_UNIT_RE = re.compile(r"[^\[\],\s]*\Z")
_ELEMENT_RE = re.compile(r"([^\[\],]*)\[([^\[\],]*)\]\Z")


@dataclass(frozen=True)
class SignalLayout:
    """Names and units of the values of one signal topic (the leading ``t[s]`` is implicit).

    Parameters
    ----------
    names : sequence of str, length n
        Value names, e.g. ``("x.theta", "x.theta_dot")``; each matches
        ``[A-Za-z_][A-Za-z0-9_.]*``, unique, and not ``"t"`` (reserved for time).
    units : sequence of str, length n
        Units, e.g. ``("rad", "rad/s")``; no brackets, commas or whitespace; ``""``
        for dimensionless (rendered ``name[]``).

    Raises
    ------
    ValueError
        If ``names`` and ``units`` differ in length or an entry is invalid (the
        message names the argument and the entry).

    Examples
    --------
    >>> SignalLayout(("x.theta", "x.theta_dot"), ("rad", "rad/s")).label
    't[s],x.theta[rad],x.theta_dot[rad/s]'
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    _label: str = field(init=False, repr=False, compare=False)
    _prefix: bytes = field(init=False, repr=False, compare=False)
    _values: struct.Struct = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = tuple(self.names)
        units = tuple(self.units)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "units", units)
        if len(names) != len(units):
            raise ValueError(f"names ({len(names)}) and units ({len(units)}) must have the same length")
        for name in names:
            if not isinstance(name, str) or not _NAME_RE.match(name):
                raise ValueError(f"names: {name!r} does not match [A-Za-z_][A-Za-z0-9_.]*")
            if name == "t":
                raise ValueError("names: 't' is reserved for the sample time data[0]")
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"names: duplicates {dup}")
        for unit in units:
            if not isinstance(unit, str) or not _UNIT_RE.match(unit):
                raise ValueError(f"units: {unit!r} may not contain '[', ']', ',' or whitespace")
        label = ",".join([TIME_ELEMENT] + [f"{n}[{u}]" for n, u in zip(names, units)])
        object.__setattr__(self, "_label", label)
        object.__setattr__(self, "_prefix", _cdr_prefix(label, 1 + len(names)))
        object.__setattr__(self, "_values", struct.Struct(f"<{1 + len(names)}d"))

    @classmethod
    def from_pairs(cls, pairs: Sequence[tuple[str, str]]) -> "SignalLayout":
        """Build from ``[(name, unit), ...]``."""
        return cls(tuple(p[0] for p in pairs), tuple(p[1] for p in pairs))

    @property
    def label(self) -> str:
        """``t[s],name0[unit0],...``: the ``MultiArrayDimension.label`` of every message."""
        return self._label

    @property
    def size(self) -> int:
        """``len(data)`` of every message: ``1 + len(names)``."""
        return 1 + len(self.names)

    @property
    def cdr_prefix(self) -> bytes:
        """Serialized bytes (XCDR1, little endian, header included) of every message of this
        layout up to ``data[0]``; the message is this prefix plus ``size`` little-endian doubles."""
        return self._prefix

    def __len__(self) -> int:
        """Number of values (excluding ``t``)."""
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of ``name`` in the ``values`` array returned by :func:`decode`.

        Raises
        ------
        KeyError
            If ``name`` is not in the layout.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"name {name!r} not in layout {self.label!r}") from None

    @classmethod
    def parse(cls, label: str) -> "SignalLayout":
        """Recover the layout from a message label (e.g. read from a bag).

        Parameters
        ----------
        label : str
            ``"t[s],x.theta[rad],..."``.

        Raises
        ------
        MalformedLayout
            If the label does not start with ``t[s]`` or an element is not ``name[unit]``
            with a valid name and unit.
        """
        if not isinstance(label, str):
            raise MalformedLayout(f"label must be a str, got {type(label).__name__}")
        elements = label.split(",")
        if elements[0] != TIME_ELEMENT:
            raise MalformedLayout(f"label {label!r} must start with {TIME_ELEMENT!r}")
        names, units = [], []
        for element in elements[1:]:
            match = _ELEMENT_RE.match(element)
            if match is None:
                raise MalformedLayout(f"label element {element!r} is not 'name[unit]'")
            names.append(match.group(1))
            units.append(match.group(2))
        try:
            return cls(tuple(names), tuple(units))
        except ValueError as exc:
            raise MalformedLayout(f"label {label!r}: {exc}") from None


def _message_classes():
    from spline_msgs_py import msg  # deferred: selects the backend on first use

    return msg.Float64MultiArray, msg.MultiArrayLayout, msg.MultiArrayDimension, msg.BACKEND


def encode(layout: SignalLayout, t: float, values: Sequence[float] | np.ndarray) -> Any:
    """Build the backend's ``Float64MultiArray`` for one sample.

    Parameters
    ----------
    layout : SignalLayout
        Names and units of ``values``.
    t : float
        Exact sample time [s] = ``step_index * dt`` (not a wall-clock time).
    values : array_like, shape (len(layout),)
        Values in the layout's units.  Non-finite values are sent as they are
        (NaN = "no data"); the receiver's :func:`decode` rejects them.

    Returns
    -------
    Float64MultiArray
        ``data = [t, *values]``, one dimension labelled ``layout.label``.

    Raises
    ------
    ValueError
        If ``values`` does not have shape ``(len(layout),)``.
    """
    arr = np.asarray(values, dtype=float)
    if arr.shape != (len(layout.names),):
        raise ValueError(f"values: expected shape ({len(layout.names)},) for layout {layout.label!r}, "
                         f"got {arr.shape}")
    cls, layout_cls, dim_cls, backend = _message_classes()
    n = layout.size
    data = [float(t)] + arr.tolist()
    dim = dim_cls(label=layout._label, size=n, stride=n)
    return cls(layout=layout_cls(dim=[dim], data_offset=0),
               data=data if backend == "cyclone" else array.array("d", data))


def encode_cdr(layout: SignalLayout, t: float, values: Sequence[float] | np.ndarray) -> bytes:
    """The serialized CDR bytes of ``encode(layout, t, values)``, without building the message.

    Byte for byte what the backends' serializers write for that message (XCDR1, little
    endian, 4-byte header included); publish them with ``publisher.publish(data)``.

    Parameters
    ----------
    layout : SignalLayout
    t : float
        Exact sample time [s].
    values : array_like, shape (len(layout),)
        Values in the layout's units (non-finite values are sent as they are).

    Returns
    -------
    bytes
        ``layout.cdr_prefix`` followed by ``t`` and ``values`` as little-endian float64.

    Raises
    ------
    ValueError
        If ``values`` does not have shape ``(len(layout),)``.
    """
    arr = np.asarray(values, dtype="<f8")
    if arr.shape != (len(layout.names),):
        raise ValueError(f"values: expected shape ({len(layout.names)},) for layout {layout.label!r}, "
                         f"got {arr.shape}")
    return layout._prefix + _F64.pack(t) + arr.tobytes()


def clock_cdr(time_ns: int) -> bytes:
    """Serialized CDR bytes (XCDR1, little endian, header included) of ``rosgraph_msgs/Clock``.

    Parameters
    ----------
    time_ns : int
        Time [ns] >= 0, split into ``clock.sec`` (int32) and ``clock.nanosec`` (uint32) as ROS does.

    Raises
    ------
    ValueError
        If ``time_ns`` is negative or its seconds do not fit an int32.
    """
    sec, nanosec = divmod(int(time_ns), 1_000_000_000)
    if not 0 <= sec < 2**31:
        raise ValueError(f"time_ns: {time_ns} outside [0, 2**31 s)")
    return _CLOCK.pack(CDR_HEADER, sec, nanosec)


_MULTIARRAY_PREFIXES: dict[tuple[Any, ...], bytes] = {}


def float64_multiarray_cdr(message: Any) -> bytes | None:
    """CDR bytes (XCDR1, little endian, header included) of any ``Float64MultiArray`` instance
    (any number of dimensions), or None if a field has a type the fast path does not handle
    (then serialize it the normal way, which validates). Byte for byte the IDL serializer's
    output (tested on random samples), without its per-field Python machinery: the bytes in
    front of ``data`` are cached per (labels, sizes, strides, data_offset, len(data))."""
    try:
        layout = message.layout
        data = message.data
        key = (tuple((d.label, d.size, d.stride) for d in layout.dim), layout.data_offset, len(data))
        prefix = _MULTIARRAY_PREFIXES.get(key)
        if prefix is None:
            body = bytearray(_U32.pack(len(key[0])))
            for label, size, stride in key[0]:
                text = label.encode("utf-8") + b"\0"
                body += _U32.pack(len(text)) + text
                body += b"\0" * (-len(body) % 4)
                body += _U32.pack(size) + _U32.pack(stride)
            body += _U32.pack(key[1]) + _U32.pack(key[2])
            if key[2]:
                body += b"\0" * (-len(body) % 8)
            prefix = CDR_HEADER + bytes(body)
            if len(_MULTIARRAY_PREFIXES) >= 256:
                _MULTIARRAY_PREFIXES.clear()
            _MULTIARRAY_PREFIXES[key] = prefix
        return prefix + struct.pack(f"<{len(data)}d", *data)
    except (AttributeError, TypeError, ValueError, struct.error, UnicodeError):
        return None


def clock_message_cdr(message: Any) -> bytes | None:
    """CDR bytes of a ``rosgraph_msgs/Clock`` instance, or None if a field is out of range or of
    another type (then serialize it the normal way, which validates)."""
    try:
        stamp = message.clock
        return _CLOCK.pack(CDR_HEADER, stamp.sec, stamp.nanosec)
    except (AttributeError, TypeError, struct.error):
        return None


def _decode_cdr(data: bytes | bytearray | memoryview, layout: SignalLayout) -> tuple[float, np.ndarray]:
    prefix = layout._prefix
    values = layout._values
    lp = len(prefix)
    if len(data) == lp + values.size and (data.startswith(prefix) if type(data) is bytes
                                          else bytes(data[:lp]) == prefix):
        got = values.unpack_from(data, lp)
        if not all(map(_isfinite, got)):
            elements = layout._label.split(",")
            bad = [elements[i] for i, v in enumerate(got) if not _isfinite(v)]
            raise NonFinite(f"non-finite element(s) {bad}")
        return got[0], np.array(got[1:], dtype=np.float64)
    # Not the expected bytes: decode the message in full, so the reason is the message path's.
    from spline_msgs_py import msg  # deferred: selects the backend on first use

    try:
        message = msg.deserialize(bytes(data), msg.Float64MultiArray)
    except Exception as exc:  # noqa: BLE001 - truncated or garbled bytes
        raise MalformedLayout(f"cannot deserialize {len(data)} bytes as Float64MultiArray: {exc}") from None
    return decode(message, layout)


def decode(message: Any, layout: SignalLayout) -> tuple[float, np.ndarray]:
    """Check a received ``Float64MultiArray`` against ``layout`` and unpack it.

    Parameters
    ----------
    message : Float64MultiArray or bytes
        Either backend's class (``data`` a list or an ``array.array('d')``), or its serialized
        CDR bytes (header included) as a ``raw=True`` subscription delivers them; bytes equal
        to what :func:`encode_cdr` writes are unpacked directly, anything else is deserialized
        and checked like a message (same reasons).
    layout : SignalLayout
        Expected layout.

    Returns
    -------
    t : float
        Sample time [s] (``data[0]``).
    values : ndarray, shape (len(layout),)
        A fresh float64 array (does not alias the message).

    Raises
    ------
    MalformedLayout
        ``layout.dim`` does not have exactly one entry, or ``data_offset != 0``.
    LabelMismatch
        The label differs from ``layout.label``.
    WrongLength
        ``len(data)``, ``size`` or ``stride`` differs from ``layout.size``.
    NonFinite
        ``t`` or a value is NaN or infinite.
    MalformedLayout
        Also for bytes that cannot be deserialized as a ``Float64MultiArray``.
    """
    if isinstance(message, (bytes, bytearray, memoryview)):
        return _decode_cdr(message, layout)
    msg_layout = message.layout
    dims = msg_layout.dim
    if len(dims) != 1 or msg_layout.data_offset != 0:
        raise MalformedLayout(f"expected exactly one dimension and data_offset 0, got {len(dims)} "
                              f"dimension(s) and data_offset {msg_layout.data_offset}")
    dim = dims[0]
    if dim.label != layout._label:
        raise LabelMismatch(f"expected label {layout._label!r}, got {dim.label!r}")
    data = message.data
    n = layout.size
    if len(data) != n or dim.size != n or dim.stride != n:
        raise WrongLength(f"expected {n} elements (size=stride={n}), got len(data)={len(data)}, "
                          f"size={dim.size}, stride={dim.stride}")
    arr = np.array(data, dtype=np.float64)
    if not np.isfinite(arr).all():
        elements = layout._label.split(",")
        bad = [elements[i] for i in np.flatnonzero(~np.isfinite(arr))]
        raise NonFinite(f"non-finite element(s) {bad}")
    return float(arr[0]), arr[1:]
