"""CDR bytes of the adapter's IDL message types equal ROS 2's, checked by two independent serializers.

For every message type: a random non-trivial sample (negative numbers, odd-length
and non-ASCII strings so string padding and the 8-byte alignment of float64 after
them are exercised, non-empty sequences) is serialized by cyclonedds (XCDR1), by
``mcap_ros2`` driven by *our* schema text, and by ``rosbags`` both from its own
ROS 2 Humble type store and from our schema text.  All must be identical, and
each serializer must decode the cyclonedds bytes back to the sample.
"""

from __future__ import annotations

import array
import types
import typing

import numpy as np
import pytest
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as idl_types
from cyclonedds.idl._main import get_extended_type_hints
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from spline_msgs_py import msg
from spline_msgs_py.msg import idl, schemas

ALL_TYPES = sorted(idl.IDL_TYPES)  # node-facing types + rmw_dds_common discovery types
INT_RANGES = {"int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1),
              "uint8": (0, 255)}
WORDS = ["a", "abc", "héllo", "x.theta[rad]", "t[s],x[m],y[m/s]", "odd_len", ""]


# ----------------------------------------------------------------------------- sample builders
def random_sample(cls: type, rng: np.random.Generator, depth: int = 0) -> IdlStruct:
    """A random instance of an IDL struct, every field non-default where possible."""
    values = {}
    for name, hint in get_extended_type_hints(cls).items():
        values[name] = _random_value(hint, rng, depth)
    return cls(**values)


def _random_value(hint, rng, depth):
    if isinstance(hint, type) and issubclass(hint, IdlStruct):
        return random_sample(hint, rng, depth + 1)
    if isinstance(hint, idl_types.sequence):
        n = int(rng.integers(1, 4)) if depth < 3 else 0
        return [_random_value(hint.subtype, rng, depth + 1) for _ in range(n)]
    if isinstance(hint, idl_types.array):
        # a ROS byte: < 128, where rosbags (int8) and mcap_ros2 (uint8) read the same number
        return bytes(rng.integers(0, 128 if _is_ros_byte(hint) else 256, hint.length).astype(np.uint8))
    if isinstance(hint, idl_types.bounded_str):
        return WORDS[int(rng.integers(0, len(WORDS) - 1))][: hint.max_length]
    if hint is str:
        # odd-length most of the time, sometimes non-ASCII (UTF-8 byte length != char count)
        return WORDS[int(rng.integers(0, len(WORDS) - 1))] + "z" * int(rng.integers(0, 3))
    if hint is bool:
        return True
    if typing.get_origin(hint) is typing.Annotated:
        kind = typing.get_args(hint)[1]
        if kind == "float64":
            return float(rng.normal() * 1e3) * (-1 if rng.random() < 0.5 else 1)
        lo, hi = INT_RANGES[kind]
        return int(rng.integers(lo, hi, endpoint=True))
    raise AssertionError(f"no sample generator for {hint!r}")


def to_plain(obj, signed_bytes: bool = False):
    """IDL / mcap_ros2 / rosbags message -> nested dicts, lists and Python scalars.

    ``signed_bytes``: byte arrays (ROS ``char[N]``) as int8 values, which is how
    ``mcap_ros2`` reads and writes ``char`` (rosbags and rclpy use uint8; same bytes).
    """
    if isinstance(obj, (bytes, bytearray)):
        return [b - 256 if signed_bytes and b > 127 else int(b) for b in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (list, tuple, array.array)):  # array.array: rclpy's float64[]
        return [to_plain(v, signed_bytes) for v in obj]
    if isinstance(obj, (bool, int, float, str)):
        return obj
    if hasattr(obj, "__dataclass_fields__"):
        hints = get_extended_type_hints(type(obj)) if isinstance(obj, IdlStruct) else {}
        # a ROS ``byte`` (DiagnosticStatus.level) is a 1-byte bytes here, as in rclpy; an int elsewhere
        return {k: (getattr(obj, k)[0] if _is_ros_byte(hints.get(k)) else to_plain(getattr(obj, k), signed_bytes))
                for k in obj.__dataclass_fields__ if not k.startswith("__") and not k.isupper()}
    if hasattr(obj, "__slots__"):  # mcap_ros2 dynamic classes
        return {k: to_plain(getattr(obj, k), signed_bytes) for k in obj.__slots__
                if not k.isupper()}  # constants (DiagnosticStatus.OK ...) are not fields
    raise AssertionError(f"cannot convert {obj!r}")


def _is_ros_byte(hint) -> bool:
    return isinstance(hint, idl_types.array) and hint.length == 1


def to_rosbags(typestore, type_name: str, plain: dict):
    """Build a rosbags message object of ``type_name`` from :func:`to_plain` output."""
    _, fields = typestore.fielddefs[type_name]
    kwargs = {name: _rosbags_value(typestore, desc, plain[name]) for name, desc in fields}
    return typestore.types[type_name](**kwargs)


_NP_DTYPES = {"float64": np.float64, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
              "uint8": np.uint8, "char": np.uint8, "byte": np.uint8, "bool": np.bool_}


def _rosbags_value(typestore, desc, value):
    nodetype, sub = desc
    if nodetype == 1:  # BASE
        return value
    if nodetype == 2:  # NAME (nested message)
        return to_rosbags(typestore, sub, value)
    (subtype, subdesc), _length = sub  # ARRAY (3) or SEQUENCE (4)
    if subtype == 1 and subdesc[0] != "string":
        return np.array(value, dtype=_NP_DTYPES[subdesc[0]])
    return [_rosbags_value(typestore, (subtype, subdesc), v) for v in value]


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def humble():
    return get_typestore(Stores.ROS2_HUMBLE)


@pytest.fixture(scope="module")
def jazzy():
    return get_typestore(Stores.ROS2_JAZZY)


def _reference(type_name, humble, jazzy):
    """Humble's store, but Jazzy's for rmw_dds_common (Humble's Gid is 24 bytes: HUMBLE_DISCOVERY_TYPES)."""
    return jazzy if type_name.startswith("rmw_dds_common/") else humble


@pytest.fixture(scope="module")
def from_our_schemas():
    """A rosbags type store built only from our schema texts (checks them independently)."""
    store = get_typestore(Stores.EMPTY)
    for name in ALL_TYPES:
        store.register(get_types_from_msg(msg.schema_text(name), name))
    return store


# ----------------------------------------------------------------------------- tests
@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_cdr_bytes_equal_mcap_ros2_and_rosbags_for_random_samples(type_name, humble, jazzy, from_our_schemas):
    ref = _reference(type_name, humble, jazzy)  # rosbags' ROS 2 type store for this type
    rng = np.random.default_rng(abs(hash(type_name)) % 2**32)
    cls = idl.IDL_TYPES[type_name]
    encoders = serialize_dynamic(type_name, msg.schema_text(type_name))
    decoders = generate_dynamic(type_name, msg.schema_text(type_name))
    for _ in range(5):
        sample = random_sample(cls, rng)
        plain = to_plain(sample)
        data = msg.serialize(sample)
        assert data[:4] == b"\x00\x01\x00\x00"  # CDR_LE encapsulation, options 0

        mcap_plain = to_plain(sample, signed_bytes=True)
        assert encoders[type_name](mcap_plain) == data
        assert bytes(ref.serialize_cdr(to_rosbags(ref, type_name, plain), type_name)) == data
        ours = from_our_schemas.serialize_cdr(to_rosbags(from_our_schemas, type_name, plain), type_name)
        assert bytes(ours) == data

        # round trips: every decoder reads the cyclonedds bytes back to the sample, exactly
        assert msg.deserialize(data, cls) == sample
        assert to_plain(decoders[type_name](data)) == mcap_plain
        assert to_plain(ref.deserialize_cdr(data, type_name)) == plain


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_default_constructed_message_equals_schema_defaults(type_name):
    # mcap_ros2 fills absent fields from the schema text (e.g. Quaternion "float64 w 1"), so
    # an empty dict encodes the .msg defaults; the IDL defaults must produce the same bytes.
    cls = idl.IDL_TYPES[type_name]
    encoders = serialize_dynamic(type_name, msg.schema_text(type_name))
    # (an empty object, not a dict: mcap_ros2 would read a "values" field as dict.values)
    assert msg.serialize(cls()) == encoders[type_name](types.SimpleNamespace())


def test_quaternion_defaults_to_identity_like_ros2():
    q = idl.Quaternion()
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)


def test_float64_alignment_after_odd_string_needs_xcdr1():
    # "t[s]" + NUL = 5 bytes -> in XCDR1 the float64 data after it is aligned to 8, in XCDR2
    # only to 4.  ROS 2 uses XCDR1; this is why the runtime pins the representation.
    m = idl.Float64MultiArray(layout=idl.MultiArrayLayout(dim=[idl.MultiArrayDimension("t[s]", 1, 1)]),
                              data=[-1.5])
    v1 = m.serialize(use_version_2=False)
    v2 = m.serialize(use_version_2=True)
    assert v1 == msg.serialize(m)
    assert v1 != v2
    assert np.frombuffer(v1[-8:], "<f8")[0] == -1.5
    assert (len(v1) - 4) % 8 == 0  # float64 aligned to 8 relative to the end of the 4-byte header


def test_deserialize_accepts_dds_padding():
    # DDS pads payloads to a multiple of 4; received raw bytes may carry up to 3 zero bytes.
    s = idl.String(data="ab")  # 4 + 4 + 3 = 11 bytes
    data = msg.serialize(s)
    assert len(data) == 11
    assert msg.deserialize(data + b"\x00", idl.String) == s


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_schema_text_fields_match_rosbags_humble_definitions(type_name, humble, jazzy, from_our_schemas):
    # field names and types of every definition reachable from the schema, compared with the
    # Humble type store's (independent of any sample values); rmw_dds_common with Jazzy's
    assert from_our_schemas.fielddefs[type_name] == _reference(type_name, humble, jazzy).fielddefs[type_name]


@pytest.mark.parametrize("type_name", sorted(idl.HUMBLE_DISCOVERY_TYPES))
def test_humble_discovery_types_match_the_humble_store(type_name, humble):
    defs = {**schemas.MSG_DEFINITIONS, **schemas.HUMBLE_DISCOVERY_DEFINITIONS}
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msg.schema_text(type_name, defs), type_name))
    assert store.fielddefs[type_name] == humble.fielddefs[type_name]
    cls = idl.HUMBLE_DISCOVERY_TYPES[type_name]
    assert cls.__idl_typename__ == idl.IDL_TYPES[type_name].__idl_typename__
    rng = np.random.default_rng(3)
    for _ in range(3):
        sample = random_sample(cls, rng)
        data = msg.serialize(sample)
        assert bytes(humble.serialize_cdr(to_rosbags(humble, type_name, to_plain(sample)), type_name)) == data
        assert msg.deserialize(data, cls) == sample


def test_schema_text_uses_rosbag2_delimiters_and_order():
    text = msg.schema_text("std_msgs/msg/Float64MultiArray")
    blocks = text.split("\n" + "=" * 80 + "\n")
    assert blocks[0] == "MultiArrayLayout layout\nfloat64[] data\n"
    assert [b.splitlines()[0] for b in blocks[1:]] == [
        "MSG: std_msgs/MultiArrayLayout", "MSG: std_msgs/MultiArrayDimension"]
    # depth first, sorted dependencies, each once: Header (and its Time) after Pose's subtree
    names = [line[5:] for line in msg.schema_text("geometry_msgs/PoseStamped").splitlines()
             if line.startswith("MSG: ")]
    assert names == ["geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
                     "std_msgs/Header", "builtin_interfaces/Time"]


def test_type_names_round_trip_between_ros_and_dds_forms():
    for name, cls in idl.IDL_TYPES.items():
        assert msg.ros_type_name(cls) == name
        assert msg.ros_type_name(cls()) == name
        assert schemas.dds_type_name(name) == cls.__idl_typename__
        assert msg.normalize_type_name(name.replace("/msg/", "/")) == name
    with pytest.raises(KeyError, match="type_name"):
        msg.schema_text("std_msgs/msg/NoSuchType")
    with pytest.raises(KeyError, match="dds_name"):
        schemas.ros_type_name_from_dds("std_msgs::Float64")


def test_msg_exports_backend_classes_for_all_node_types():
    assert msg.BACKEND in ("cyclone", "rclpy")
    for name in msg.TYPE_NAMES:
        cls = msg.type_by_name(name)
        assert msg.ros_type_name(cls) == name
        assert getattr(msg, name.rsplit("/", 1)[1]) is cls


# ============================================================================ signal convention
import array  # noqa: E402
import math  # noqa: E402

from spline_msgs_py import convert, topics  # noqa: E402
from spline_msgs_py.convert import (  # noqa: E402
    LabelMismatch, MalformedLayout, MessageRejected, NonFinite, SignalLayout, SplineMsgsError, WrongLength,
    decode, encode,
)

PENDULUM = SignalLayout(("x.theta", "x.theta_dot", "y.theta"), ("rad", "rad/s", "rad"))


def test_signal_label_names_every_element_including_time():
    assert PENDULUM.label == "t[s],x.theta[rad],x.theta_dot[rad/s],y.theta[rad]"
    assert PENDULUM.size == 4 and len(PENDULUM) == 3 and PENDULUM.index("x.theta_dot") == 1
    assert SignalLayout.parse(PENDULUM.label) == PENDULUM
    assert SignalLayout.parse("t[s]") == SignalLayout((), ())
    assert SignalLayout.parse("t[s],n.rejected[]").units == ("",)


def test_encode_builds_the_convention_and_decode_inverts_it_exactly():
    rng = np.random.default_rng(7)
    for step in (0, 1, 12345):
        values = rng.normal(size=3) * 10.0 ** rng.integers(-300, 300, size=3)
        t = step * 0.001  # sender's exact sample time
        m = encode(PENDULUM, t, values)
        assert list(m.data) == [t, *values.tolist()]
        (dim,) = m.layout.dim
        assert (dim.label, dim.size, dim.stride, m.layout.data_offset) == (PENDULUM.label, 4, 4, 0)
        t2, v2 = decode(msg.deserialize(msg.serialize(m), idl.Float64MultiArray), PENDULUM)
        assert t2 == t and np.array_equal(v2, values) and v2.dtype == np.float64
        # the label alone (e.g. read from a bag) recovers names and units
        assert SignalLayout.parse(dim.label) == PENDULUM


def test_decode_accepts_rclpy_style_array_data_and_returns_a_copy():
    m = encode(PENDULUM, 0.5, [1.0, -2.0, 3.0])
    m.data = array.array("d", m.data)  # what rclpy puts in a float64[] field
    t, v = decode(m, PENDULUM)
    v[0] = 99.0
    assert t == 0.5 and m.data[1] == 1.0


def _with(m, **changes):
    m = msg.deserialize(msg.serialize(m), idl.Float64MultiArray)
    for path, value in changes.items():
        obj = m
        *parents, leaf = path.split("__")
        for p in parents:
            obj = getattr(obj, p) if not p.isdigit() else obj[int(p)]
        setattr(obj, leaf, value)
    return m


def _rclpy_roundtrip(data: bytes, m) -> bool:
    """rclpy deserializes ``data`` to a message equal to ``m`` (the backend's message), and
    serializing that gives bytes of the same length whose every non-padding byte equals ours."""
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray as RosArray

    ros = deserialize_message(data, RosArray)
    same = (list(ros.data) == list(m.data) and ros.layout.dim[0].label == m.layout.dim[0].label
            and ros.layout.dim[0].size == m.layout.dim[0].size)
    theirs = serialize_message(ros)
    label_end = 4 + 4 + 4 + len(m.layout.dim[0].label.encode()) + 1  # header, dim count, length, text, NUL
    pad_end = label_end + (-label_end % 4)
    data_start = pad_end + 4 + 4 + 4 + 4  # size, stride, data_offset, data length
    aligned = data_start + (-(data_start - 4) % 8)  # float64 aligned to 8 from the CDR origin
    mask = set(range(label_end, pad_end)) | set(range(data_start, aligned))
    return same and len(theirs) >= len(data) and all(
        a == b for i, (a, b) in enumerate(zip(data, theirs)) if i not in mask)


# changes to encode(PENDULUM, 0.25, [1.0, 2.0, 3.0]) that break the convention: (change, exception, reason)
_CONVENTION_BREAKS = [
    ({"data": [0.0, 1.0, 2.0]}, WrongLength, "wrong_length"),
    ({"data": [0.0, 1.0, 2.0, 3.0, 4.0]}, WrongLength, "wrong_length"),
    ({"layout__dim__0__size": 5}, WrongLength, "wrong_length"),
    ({"layout__dim__0__stride": 3}, WrongLength, "wrong_length"),
    ({"layout__dim__0__label": "t[s],x.theta[deg],x.theta_dot[rad/s],y.theta[rad]"}, LabelMismatch,
     "label_mismatch"),
    ({"layout__dim__0__label": "t[s],x.theta_dot[rad/s],x.theta[rad],y.theta[rad]"}, LabelMismatch,
     "label_mismatch"),
    ({"data": [math.nan, 1.0, 2.0, 3.0]}, NonFinite, "non_finite"),
    ({"data": [0.0, 1.0, math.inf, 3.0]}, NonFinite, "non_finite"),
    ({"data": [0.0, 1.0, -math.inf, 3.0]}, NonFinite, "non_finite"),
    ({"layout__dim": []}, MalformedLayout, "malformed_layout"),
    ({"layout__data_offset": 1}, MalformedLayout, "malformed_layout"),
]


@pytest.mark.parametrize("change, exc, reason", _CONVENTION_BREAKS)
def test_decode_rejects_messages_that_break_the_convention(change, exc, reason):
    m = _with(encode(PENDULUM, 0.25, [1.0, 2.0, 3.0]), **change)
    with pytest.raises(exc) as info:
        decode(m, PENDULUM)
    assert info.value.reason == reason and reason in convert.REJECT_REASONS
    assert isinstance(info.value, MessageRejected) and isinstance(info.value, SplineMsgsError)


def test_decode_rejects_two_dimensions():
    m = encode(PENDULUM, 0.0, [1.0, 2.0, 3.0])
    m.layout.dim.append(idl.MultiArrayDimension("extra", 1, 1))
    with pytest.raises(MalformedLayout):
        decode(m, PENDULUM)


def test_nonfinite_rejection_names_the_element():
    with pytest.raises(NonFinite, match=r"x\.theta_dot\[rad/s\]"):
        decode(encode(PENDULUM, 0.0, [0.0, math.nan, 0.0]), PENDULUM)


@pytest.mark.parametrize("names, units, argument", [
    (("a", "b"), ("m",), "names"), (("t",), ("s",), "names"), (("a", "a"), ("m", "m"), "names"),
    (("1a",), ("m",), "names"), (("a,b",), ("m",), "names"), (("a",), ("m]",), "units"),
    (("a",), ("m s",), "units"),
])
def test_signal_layout_validates_at_construction(names, units, argument):
    with pytest.raises(ValueError, match=argument):
        SignalLayout(names, units)


@pytest.mark.parametrize("label", ["x[m]", "t[s],x", "t[s],x[m],x[m]", "t[s],[m]", "t[ms],x[m]", "t[s],x[m]y"])
def test_signal_layout_parse_rejects_malformed_labels(label):
    with pytest.raises(MalformedLayout):
        SignalLayout.parse(label)


def test_encode_checks_the_number_of_values():
    with pytest.raises(ValueError, match="values"):
        encode(PENDULUM, 0.0, [1.0, 2.0])


def test_topic_table_gives_each_topic_one_type_and_profile():
    assert set(topics.TOPICS) == {"/plant/state", "/reference", "/controller/command", "/clock",
                                  "/plant/description", "/diagnostics"}
    assert topics.TOPICS["/diagnostics"].msg_type_name == "diagnostic_msgs/msg/DiagnosticArray"
    latched = ("/diagnostics", "/plant/description")  # a late joiner gets the latest sample
    for name, spec in topics.TOPICS.items():
        assert spec.name == name and spec.dds_topic_name == "rt" + name
        assert spec.msg_type_name in msg.TYPE_NAMES
        assert msg.ros_type_name(spec.msg_type) == spec.msg_type_name
        expected = (topics.CLOCK if name == "/clock" else topics.DIAGNOSTICS if name in latched
                    else topics.DEFAULT)
        assert spec.qos is expected
    assert topics.DEFAULT == topics.QosProfile("reliable", "volatile", "keep_last", 10)
    assert topics.DIAGNOSTICS == topics.QosProfile("reliable", "transient_local", "keep_last", 1)


@pytest.mark.parametrize("kwargs, field_name", [
    ({"reliability": "sometimes"}, "reliability"), ({"durability": "forever"}, "durability"),
    ({"history": "keep_some"}, "history"), ({"depth": -1}, "depth"), ({"liveliness": "often"}, "liveliness"),
    ({"deadline": (1,)}, "deadline"), ({"avoid_ros_namespace_conventions": 1}, "avoid_ros_namespace_conventions"),
])
def test_qos_profile_validates_each_field(kwargs, field_name):
    with pytest.raises(ValueError, match=field_name):
        topics.QosProfile(**kwargs)


@pytest.mark.parametrize("kwargs, field_name", [
    ({"reliability": "system_default"}, "reliability"), ({"durability": "best_available"}, "durability"),
    ({"history": "unknown"}, "history"), ({"depth": 0}, "depth"), ({"deadline": (1, 0)}, "deadline"),
    ({"liveliness": "automatic"}, "liveliness"),
])
def test_endpoints_need_a_concrete_qos_profile(kwargs, field_name):
    profile = topics.QosProfile(**kwargs)  # rmw can report it (a recorded or discovered profile)
    with pytest.raises(ValueError, match=field_name):
        profile.check_endpoint()
    with pytest.raises(ValueError, match=field_name):
        topics.TopicSpec("/x", topics.SIGNAL_TYPE, profile)
    assert topics.DEFAULT.check_endpoint() is topics.DEFAULT


def test_topics_runtime_and_bags_share_one_qos_profile_class():
    from spline_msgs_py import bag, qos, runtime

    assert topics.QosProfile is bag.QosProfile is runtime.QosProfile is qos.QosProfile
    assert bag.DEFAULT_QOS == topics.DEFAULT
    assert str(topics.DIAGNOSTICS) == "reliable, transient_local, keep_last 1"
    assert str(qos.QosProfile(history="keep_all", deadline=(1, 0))) == "reliable, volatile, keep_all, deadline=(1, 0)"


def test_every_exception_class_of_the_package_is_below_one_root():
    import importlib
    import inspect
    import pkgutil

    import spline_msgs_py
    from spline_msgs_py import bag, convert, runtime
    from spline_msgs_py.errors import SplineMsgsError

    assert spline_msgs_py.SplineMsgsError is SplineMsgsError is convert.SplineMsgsError
    found = []
    for info in pkgutil.walk_packages(spline_msgs_py.__path__, "spline_msgs_py."):
        if info.name.rsplit(".", 1)[-1] == "__main__" or (info.name.endswith("._rclpy") and runtime.BACKEND != "rclpy"):
            continue
        module = importlib.import_module(info.name)
        found += [cls for _, cls in inspect.getmembers(module, inspect.isclass)
                  if issubclass(cls, BaseException) and cls.__module__ == info.name]
    assert {bag.BagError, convert.MessageRejected, runtime.SplineRuntimeError} <= set(found)
    assert [cls for cls in found if not issubclass(cls, SplineMsgsError)] == []
    # classes that also mean a built-in error keep that base
    assert issubclass(bag.BagExistsError, FileExistsError) and issubclass(bag.BagError, SplineMsgsError)


# ============================================================================ CDR hot path (no message objects)
from spline_msgs_py.convert import clock_cdr, encode_cdr  # noqa: E402


@pytest.mark.parametrize("names, units", [
    ((), ()), (("a",), ("m",)), (("x.theta", "x.theta_dot", "y.theta"), ("rad", "rad/s", "rad")),
    (("ab",), ("",)), (("abc",), ("",)), (("u.thrust",), ("N",)), (("x.T",), ("°C",)),  # label length mod 4, UTF-8
])
def test_encode_cdr_is_the_serializers_bytes_and_decode_reads_them_like_the_message(names, units):
    layout = SignalLayout(names, units)
    rng = np.random.default_rng(len(layout.label))
    encoders = serialize_dynamic("std_msgs/msg/Float64MultiArray", msg.schema_text("std_msgs/msg/Float64MultiArray"))
    for _ in range(10):
        t = float(rng.integers(0, 10**6)) * 1e-3
        values = rng.normal(size=len(names)) * 10.0 ** rng.integers(-300, 300, size=len(names))
        data = encode_cdr(layout, t, values)
        m = encode(layout, t, values)
        n = layout.size
        # two independent serializers: cyclonedds (the IDL struct) and mcap_ros2 (from the schema text)
        assert data == msg.serialize(idl.Float64MultiArray(
            layout=idl.MultiArrayLayout(dim=[idl.MultiArrayDimension(layout.label, n, n)]), data=[t, *values]))
        # and ROS 2's own (rclpy, Fast CDR): it reads our bytes back to the message; its own bytes
        # differ from ours only in padding, which Fast CDR leaves unwritten
        assert _rclpy_roundtrip(data, m)
        assert data == encoders["std_msgs/msg/Float64MultiArray"](
            {"layout": {"dim": [{"label": layout.label, "size": n, "stride": n}], "data_offset": 0},
             "data": [t, *values.tolist()]})
        assert data.startswith(layout.cdr_prefix) and len(data) == len(layout.cdr_prefix) + 8 * n
        for raw in (data, bytearray(data), memoryview(data)):
            t2, v2 = decode(raw, layout)
            assert t2 == t and np.array_equal(v2, values) and v2.dtype == np.float64


@pytest.mark.parametrize("change, exc, reason", _CONVENTION_BREAKS)
def test_decode_of_cdr_bytes_rejects_with_the_message_paths_reason_and_text(change, exc, reason):
    m = _with(encode(PENDULUM, 0.25, [1.0, 2.0, 3.0]), **change)
    with pytest.raises(exc) as from_message:
        decode(m, PENDULUM)
    with pytest.raises(exc) as from_bytes:
        decode(msg.serialize(m), PENDULUM)
    assert from_bytes.value.reason == reason and str(from_bytes.value) == str(from_message.value)


def test_decode_of_truncated_or_big_endian_cdr_bytes(humble):
    data = encode_cdr(PENDULUM, 0.5, [1.0, 2.0, 3.0])
    with pytest.raises(MalformedLayout, match="deserialize"):
        decode(data[:-5], PENDULUM)
    # a big-endian writer's bytes (rosbags) are not the little-endian prefix: decoded in full instead
    m = msg.deserialize(data, idl.Float64MultiArray)
    be = bytes(humble.serialize_cdr(to_rosbags(humble, "std_msgs/msg/Float64MultiArray", to_plain(m)),
                                    "std_msgs/msg/Float64MultiArray", little_endian=False))
    assert be[:2] == b"\x00\x00" and be[4:] != data[4:]
    t, v = decode(be, PENDULUM)
    assert t == 0.5 and v.tolist() == [1.0, 2.0, 3.0]


def test_encode_cdr_checks_the_number_of_values_like_encode():
    with pytest.raises(ValueError, match="values"):
        encode_cdr(PENDULUM, 0.0, [1.0, 2.0])


def test_clock_cdr_is_the_serialized_clock_message():
    rng = np.random.default_rng(3)
    for ns in [0, 999_999_999, 1_000_000_000, *rng.integers(0, 2**31 * 10**9, size=20).tolist()]:
        sec, nanosec = divmod(int(ns), 10**9)
        assert clock_cdr(ns) == msg.serialize(idl.Clock(clock=idl.Time(sec=sec, nanosec=nanosec)))
    with pytest.raises(ValueError, match="time_ns"):
        clock_cdr(-1)


def test_cached_prefix_serializer_of_any_float64_multiarray_equals_the_idl_serializer():
    # what the adapter's Publisher uses for Float64MultiArray objects (any dims, labels, lengths)
    from spline_msgs_py.convert import float64_multiarray_cdr

    rng = np.random.default_rng(11)
    cls = idl.IDL_TYPES["std_msgs/msg/Float64MultiArray"]
    for _ in range(50):
        sample = random_sample(cls, rng)
        sample.data = sample.data[: int(rng.integers(0, len(sample.data) + 1))]  # also empty data
        assert float64_multiarray_cdr(sample) == msg.serialize(sample)
        assert float64_multiarray_cdr(sample) == msg.serialize(sample)  # second time: from the cache
    bad = cls(layout=idl.MultiArrayLayout(dim=[idl.MultiArrayDimension("x", -1, 1)]), data=[1.0])
    assert float64_multiarray_cdr(bad) is None  # left to the IDL serializer (which validates)


def test_direct_clock_serializer_equals_the_idl_serializer():
    from spline_msgs_py.convert import clock_message_cdr

    rng = np.random.default_rng(12)
    cls = idl.IDL_TYPES["rosgraph_msgs/msg/Clock"]
    for _ in range(20):
        sample = random_sample(cls, rng)
        assert clock_message_cdr(sample) == msg.serialize(sample)
    assert clock_message_cdr(cls(clock=idl.Time(sec=2**31, nanosec=0))) is None  # out of int32: IDL path
