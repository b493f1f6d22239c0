"""The Cyclone adapter in a ROS 2 Jazzy graph, checked against the real rclpy (Fast DDS).

In-process: our CDR bytes against ``rclpy.serialization`` and our REP-2011 type hashes
against the ``type_hashes`` rosidl wrote into the installed wheels' type-description
files (``share/<pkg>/msg/<Type>.json``).

Processes: an adapter node process (``SPLINE_STACK_BACKEND=cyclone``) and a plain rclpy
process on one random ``ROS_DOMAIN_ID``, synchronised on the lines they print.  rclpy
must list the adapter's nodes, report valid type hashes equal to its own for the same
types, and decode the samples; the adapter must see the rclpy node and its endpoints
(with rclpy's type hashes); an adapter node with ``use_sim_time`` must follow a
best-effort ``/clock`` published by rclpy.
"""

from __future__ import annotations

import importlib
import json
import sys
import textwrap
import typing
from pathlib import Path

import numpy as np
import pytest
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as idl_types
from cyclonedds.idl._main import get_extended_type_hints

sys.path.insert(0, str(Path(__file__).resolve().parent / "helpers"))

from graph_common import EXPECTED_TOPICS, diagnostics_sample  # noqa: E402
from procs import NodeProcess, isolated_env  # noqa: E402

from spline_msgs_py.msg import idl, schemas, type_hashes  # noqa: E402

rclpy_serialization = pytest.importorskip("rclpy.serialization")

SHARE = Path(sys.prefix) / "share"
NODE_TYPES = [name for name in idl.IDL_TYPES if not name.startswith("rmw_dds_common/")]


# ============================================================================ helpers
def _rclpy_class(ros_name: str) -> type:
    pkg, _, name = ros_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _random_idl(cls: type, rng: np.random.Generator, depth: int = 0) -> IdlStruct:
    """A random IDL sample: odd-length and non-ASCII strings, non-empty sequences, negative numbers."""
    values = {}
    for name, hint in get_extended_type_hints(cls).items():
        values[name] = _random_value(hint, rng, depth)
    return cls(**values)


def _random_value(hint: typing.Any, rng: np.random.Generator, depth: int) -> typing.Any:
    if isinstance(hint, type) and issubclass(hint, IdlStruct):
        return _random_idl(hint, rng, depth + 1)
    if isinstance(hint, idl_types.sequence):
        return [_random_value(hint.subtype, rng, depth + 1) for _ in range(int(rng.integers(1, 4)) if depth < 3 else 0)]
    if isinstance(hint, idl_types.array):
        return bytes(rng.integers(0, 256, hint.length).astype(np.uint8))
    if hint is str or isinstance(hint, idl_types.bounded_str):
        return ["a", "héllo", "x.theta[rad]", "odd_len", ""][int(rng.integers(0, 5))] + "z" * int(rng.integers(0, 3))
    if hint is bool:
        return bool(rng.integers(0, 2))
    kind = typing.get_args(hint)[1]
    if kind == "float64":
        return float(rng.normal() * 1e3)
    bits = {"int32": 31, "uint32": 32, "int64": 63}[kind]
    return int(rng.integers(-(2 ** bits) if kind.startswith("int") else 0, 2 ** bits - 1, endpoint=True))


def _to_rclpy(sample: IdlStruct) -> typing.Any:
    """The same message as an rclpy object (class from the IDL type name, fields copied)."""
    out = _rclpy_class(schemas.ros_type_name_from_dds(sample.__idl_typename__))()
    for name in sample.__dataclass_fields__:
        value = getattr(sample, name)
        if isinstance(value, IdlStruct):
            value = _to_rclpy(value)
        elif isinstance(value, list) and value and isinstance(value[0], IdlStruct):
            value = [_to_rclpy(v) for v in value]
        setattr(out, name, value)
    return out


# ============================================================================ bytes vs rclpy
@pytest.mark.parametrize("type_name", NODE_TYPES)
def test_cdr_bytes_equal_rclpy_serialize_message(type_name):
    # rclpy (Fast CDR) may append up to 3 bytes after the message (DDS-style padding) and leaves
    # alignment padding uninitialised: where the streams differ our byte must be a zero, and each
    # side must decode the other's bytes to the same message.
    rng = np.random.default_rng(sum(map(ord, type_name)))
    cls, rcl_cls = idl.IDL_TYPES[type_name], _rclpy_class(type_name)
    for _ in range(5):
        sample = _random_idl(cls, rng)
        ours = sample.serialize(use_version_2=False)
        theirs = rclpy_serialization.serialize_message(_to_rclpy(sample))
        assert len(ours) <= len(theirs) <= len(ours) + 3
        assert all(a == 0 for a, b in zip(ours, theirs) if a != b), "differences outside padding"
        assert rclpy_serialization.deserialize_message(ours, rcl_cls) == _to_rclpy(sample)
        assert cls.deserialize(theirs) == sample


def test_diagnostic_status_level_is_a_byte_like_rclpy():
    from diagnostic_msgs.msg import DiagnosticStatus

    for name in ("OK", "WARN", "ERROR", "STALE"):
        assert getattr(idl.DiagnosticStatus, name) == getattr(DiagnosticStatus, name)  # b"\x00" .. b"\x03"
    assert idl.DiagnosticStatus().level == DiagnosticStatus().level == b"\x00"
    sample = diagnostics_sample(7)
    data = sample.serialize(use_version_2=False)
    back = rclpy_serialization.deserialize_message(data, _rclpy_class("diagnostic_msgs/msg/DiagnosticArray"))
    assert [s.level for s in back.status] == [s.level for s in sample.status]
    assert back.status[0].values[0].key == sample.status[0].values[0].key


# ============================================================================ type hashes
def _wheel_json(type_name: str) -> dict:
    pkg, _, name = type_name.split("/")
    return json.loads((SHARE / pkg / "msg" / f"{name}.json").read_text())


@pytest.mark.parametrize("type_name", sorted(idl.IDL_TYPES))
def test_type_hash_equals_the_hash_rosidl_generated(type_name):
    doc = _wheel_json(type_name)
    generated = {h["type_name"]: h["hash_string"] for h in doc["type_hashes"]}
    assert type_hashes.type_hash(type_name) == generated[type_name]
    # and the hashed description itself is rosidl's, minus the default values
    reference = doc["type_description_msg"]
    for td in [reference["type_description"], *reference["referenced_type_descriptions"]]:
        for f in td["fields"]:
            del f["default_value"]
    assert type_hashes.type_description(type_name) == reference


def test_humble_discovery_hashes_differ_only_where_the_layout_does():
    assert type_hashes.humble_type_hash("rmw_dds_common/msg/Gid") != type_hashes.type_hash("rmw_dds_common/msg/Gid")
    assert type_hashes.humble_type_hash("std_msgs/msg/Header") == type_hashes.type_hash("std_msgs/msg/Header")
    gid = type_hashes.type_description("rmw_dds_common/msg/Gid",
                                       {**schemas.MSG_DEFINITIONS, **schemas.HUMBLE_DISCOVERY_DEFINITIONS})
    assert gid["type_description"]["fields"][0]["type"]["capacity"] == 24


def test_type_hash_user_data_round_trips_and_rejects_junk():
    h = type_hashes.type_hash("std_msgs/msg/Float64MultiArray")
    data = type_hashes.type_hash_user_data(h)
    assert data == f"typehash={h};".encode()
    assert type_hashes.parse_type_hash_user_data(b"enclave=/;" + data) == h
    assert type_hashes.parse_type_hash_user_data(b"typehash=RIHS01_xyz;") is None
    assert type_hashes.parse_type_hash_user_data(None) is None
    with pytest.raises(ValueError, match="hash_string"):
        type_hashes.type_hash_user_data("RIHS01_abc")


# ============================================================================ real processes
COUNT = 5


def _rclpy_env(env: dict[str, str]) -> dict[str, str]:
    """The same domain for a plain rclpy (Fast DDS) process; localhost discovery meets the
    adapter's loopback configuration."""
    return dict(env, SPLINE_STACK_BACKEND="rclpy", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def _collect(proc: NodeProcess, counts: dict[str, int], timeout: float = 30.0) -> dict[str, list[str]]:
    """The next lines of ``proc`` until each prefix in ``counts`` was seen that often (any order)."""
    got: dict[str, list[str]] = {p: [] for p in counts}
    while any(len(got[p]) < n for p, n in counts.items()):
        line = proc.expect("", timeout)
        for p in counts:
            if line.startswith(p + " "):
                got[p].append(line)
    return got


def _payload(line: str) -> typing.Any:
    return json.loads(line.split(" ", 1)[1])


def test_rclpy_and_the_adapter_see_each_others_nodes_type_hashes_and_samples():
    from graph_common import (
        ADAPTER_NAMESPACE, ADAPTER_NODE, RCLPY_NODE, RCLPY_TOPIC, array_sample, describe_diagnostics, vector_sample,
    )

    env = isolated_env()
    with NodeProcess("graph_adapter_node.py", "--count", str(COUNT), env=env) as adapter, \
            NodeProcess("graph_rclpy_peer.py", "--count", str(COUNT), env=_rclpy_env(env)) as peer:
        adapter.expect("READY", timeout=60)  # generous: the 2-core host may be busy with other tests
        peer.expect("READY", timeout=60)

        # rclpy lists the adapter's node with its namespace (Jazzy ros_discovery_info) ...
        rclpy_nodes = {tuple(n) for n in _payload(peer.expect("NODES", timeout=60))}
        assert (ADAPTER_NODE, ADAPTER_NAMESPACE) in rclpy_nodes
        # ... attributes the adapter's endpoints to it, with valid type hashes equal to the ones
        # rclpy announces for its own endpoints of the same types (and to rosidl's)
        info = _payload(peer.expect("INFO", timeout=60))
        for topic, type_name in [*EXPECTED_TOPICS.items(), RCLPY_TOPIC]:
            ours = [i for i in info[topic] if i["node_name"] == ADAPTER_NODE]
            theirs = [i for i in info[topic] if i["node_name"] == RCLPY_NODE]
            assert len(ours) == 1 and len(theirs) == 1, info[topic]
            assert ours[0]["node_namespace"] == ADAPTER_NAMESPACE
            assert ours[0]["kind"] != theirs[0]["kind"]  # one publishes, the other subscribes
            assert ours[0]["topic_type"] == theirs[0]["topic_type"] == type_name
            assert ours[0]["topic_type_hash"] != "INVALID"
            assert ours[0]["topic_type_hash"] == theirs[0]["topic_type_hash"] == _wheel_hash(type_name)

        # the adapter lists the rclpy node and attributes its publisher, with rclpy's type hash
        adapter_nodes = {tuple(n) for n in _payload(adapter.expect("NODES", timeout=60))}
        assert {(RCLPY_NODE, "/"), (ADAPTER_NODE, ADAPTER_NAMESPACE)} <= adapter_nodes
        pubinfo = _payload(adapter.expect("PUBINFO"))
        assert pubinfo["count"] == 1
        (seen,) = pubinfo["infos"]
        assert seen == {"node_name": RCLPY_NODE, "node_namespace": "/", "topic_type": RCLPY_TOPIC[1],
                        "topic_type_hash": type_hashes.type_hash(RCLPY_TOPIC[1]), "reliability": "reliable"}

        # samples both ways, decoded exactly
        adapter.expect("MATCHED")
        adapter.send("go")
        peer.send("go")
        got = _collect(peer, {"ARRAY": COUNT, "DIAG": COUNT})
        for k, line in enumerate(got["ARRAY"], start=1):
            _, index, label, *data = line.split()
            sample = array_sample(k)
            assert (int(index), label) == (k, sample.layout.dim[0].label)
            assert [float.fromhex(h) for h in data] == sample.data
        for k, line in enumerate(got["DIAG"], start=1):
            assert line == f"DIAG {k} {describe_diagnostics(diagnostics_sample(k))}"
        vectors = _collect(adapter, {"VEC": COUNT})["VEC"]
        for k, line in enumerate(vectors, start=1):
            _, index, *xyz = line.split()
            assert int(index) == k and tuple(float.fromhex(h) for h in xyz) == vector_sample(k)

        assert adapter.stop() == 0
        assert peer.stop() == 0
        assert adapter.stderr == ""


def _wheel_hash(type_name: str) -> str:
    return {h["type_name"]: h["hash_string"] for h in _wheel_json(type_name)["type_hashes"]}[type_name]


def test_adapter_node_with_use_sim_time_follows_a_best_effort_clock_from_rclpy():
    env = isolated_env()
    with NodeProcess("graph_sim_node.py", "--ros-args", "-p", "use_sim_time:=true", env=env) as sim, \
            NodeProcess("graph_rclpy_clock.py", env=_rclpy_env(env)) as clock:
        # time-source reader as rclpy's: best-effort, keep-last 1; time 0 before any /clock
        assert sim.expect("READY", timeout=60) == "READY 0 best_effort 1"
        clock.expect("READY", timeout=60)
        # a best-effort writer matches only a best-effort reader: both sides see the match
        clock.expect("MATCHED", timeout=60)
        sim.expect("MATCHED", timeout=60)
        for t_ns in (1_500_000_000, 1_500_000_001, 7 * 10**9 + 123):
            clock.send(f"set {t_ns}")
            assert sim.expect("NOW") == f"NOW {t_ns}"
        assert sim.stop() == 0
        assert clock.stop() == 0
        assert sim.stderr == ""


def test_clock_topic_allows_best_effort_readers_and_nothing_else():
    import dataclasses

    from spline_msgs_py import topics

    spec = topics.CLOCK_TOPIC
    assert spec.accepts(topics.CLOCK_READER, "subscription")  # a time source
    assert spec.accepts(dataclasses.replace(spec.qos, depth=100_000), "subscription")  # the recorder
    assert spec.accepts(spec.qos, "publisher")
    assert not spec.accepts(topics.CLOCK_READER, "publisher")  # writers stay reliable
    assert not spec.accepts(dataclasses.replace(topics.CLOCK_READER, durability="transient_local"), "subscription")
    signal = topics.PLANT_STATE
    assert not signal.accepts(dataclasses.replace(signal.qos, reliability="best_effort"), "subscription")
    with pytest.raises(ValueError, match="endpoint"):
        spec.accepts(spec.qos, "reader")


def test_adapter_refuses_a_best_effort_clock_writer_but_takes_a_best_effort_reader():
    from procs import run_code

    code = textwrap.dedent("""
        from spline_msgs_py import msg, runtime, topics
        runtime.init([])
        node = runtime.Node("clock_qos")
        sub = node.create_subscription(msg.Clock, "/clock", print, topics.CLOCK_READER)
        deep = node.create_subscription(msg.Clock, "/clock", print, topics.QosProfile(depth=10000))
        print("SUB", sub.qos_profile.reliability, sub.qos_profile.depth, deep.qos_profile.reliability)
        try:
            node.create_publisher(msg.Clock, "/clock", topics.CLOCK_READER)
        except runtime.TopicMismatch as exc:
            print("REFUSED", exc)
        runtime.shutdown()
        """)
    r = run_code(code, env=isolated_env())
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "SUB best_effort 1 reliable"
    assert lines[1].startswith("REFUSED") and "/clock" in lines[1]


@pytest.mark.parametrize("spline_distro, ros_distro, expected", [
    ("", "", "jazzy"), ("", "jazzy", "jazzy"), ("", "humble", "humble"), ("humble", "", "humble"),
    ("jazzy", "humble", "jazzy"), (" Humble ", "", "humble"),
])
def test_discovery_layout_follows_spline_stack_ros_distro_then_ros_distro(monkeypatch, spline_distro, ros_distro,
                                                                          expected):
    from spline_msgs_py.runtime.cyclone import graph

    monkeypatch.setenv(graph.DISTRO_ENV, spline_distro)
    monkeypatch.setenv("ROS_DISTRO", ros_distro)
    layout = graph.discovery_layout()
    assert layout.name == expected
    assert len(layout.make_gid(bytes(range(16))).data) == (24 if expected == "humble" else 16)
    assert layout.type_hash == (type_hashes.humble_type_hash if expected == "humble" else type_hashes.type_hash)(
        "rmw_dds_common/msg/ParticipantEntitiesInfo")


def test_discovery_layout_rejects_an_unknown_distro(monkeypatch):
    from spline_msgs_py.runtime.cyclone import graph

    monkeypatch.setenv(graph.DISTRO_ENV, "rolling")
    with pytest.raises(ValueError, match=graph.DISTRO_ENV):
        graph.discovery_layout()
