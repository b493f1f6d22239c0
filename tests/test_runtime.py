"""The runtime on the Cyclone adapter, with real processes on loopback.

Processes synchronise on their printed events (READY / MATCHED / DONE lines), never on
sleeps: a talker waits until its publisher is matched, the test waits until both sides
report the match, then tells the talker to go.  Each test uses its own random DDS domain
and the runtime's default loopback-only configuration (``CYCLONEDDS_URI`` unset).
"""

from __future__ import annotations

import json
import signal
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "helpers"))

from procs import NodeProcess, isolated_env, run_code, run_helper  # noqa: E402
from rt_common import LAYOUT, sample, string_sample  # noqa: E402

from spline_msgs_py import msg  # noqa: E402
from spline_msgs_py.convert import encode_cdr  # noqa: E402
from spline_msgs_py.runtime import arguments, dds_config, parameters  # noqa: E402
from spline_msgs_py.runtime.errors import ArgumentError, ParamsFileError  # noqa: E402


def _start_pair(topic: str, count: int, *, kind: str = "array", raw: bool = False, period: str = "0.001",
                talker_backend: str = "cyclone", listener_backend: str = "cyclone"):
    # histories hold the whole run: with reliable keep-last, a reader the host stalls for longer than
    # its depth loses samples by design, and this test is about delivery and exact values
    env = isolated_env()
    depth = str(max(100, 2 * count))
    listener = NodeProcess("rt_listener.py", "--topic", topic, "--count", str(count), "--kind", kind, "--depth", depth,
                           *(["--raw"] if raw else []), env=dict(env, SPLINE_STACK_BACKEND=listener_backend))
    talker = NodeProcess("rt_talker.py", "--topic", topic, "--count", str(count), "--kind", kind,
                         "--period", period, "--depth", depth, env=dict(env, SPLINE_STACK_BACKEND=talker_backend))
    listener.expect("READY")
    talker.expect("READY")
    return talker, listener


# ============================================================================ pub/sub
@pytest.mark.parametrize("talker_backend,listener_backend", [
    ("cyclone", "cyclone"), ("rclpy", "rclpy"), ("rclpy", "cyclone"), ("cyclone", "rclpy")])
def test_talker_to_listener_delivers_every_sample_in_order_with_exact_values(talker_backend, listener_backend):
    n = 500  # 0.5 s at 1 kHz through ROS-default reliable QoS (reliable, volatile)
    talker, listener = _start_pair("/test/chatter", n, talker_backend=talker_backend,
                                   listener_backend=listener_backend)
    with talker, listener:
        assert talker.expect("MATCHED") == "MATCHED subs=1"  # graph count (count_subscribers)
        assert listener.expect("MATCHED") == "MATCHED pubs=1"
        talker.send("go")
        talker.expect("SENT", timeout=30)
        lines = listener.lines("MSG", n, timeout=30)
        listener.expect("DONE")
        for k, line in enumerate(lines, start=1):
            t_hex, *v_hex = line.split()[1:]
            t, values = sample(k)
            # exact float64 round trip: compared bit for bit via float.hex()
            assert float.fromhex(t_hex) == t, f"sample {k}: t"
            assert [float.fromhex(h) for h in v_hex] == values, f"sample {k}: values"
        # graceful shutdown on both signals: exit code 0 and nothing on stderr
        assert listener.stop(signal.SIGINT) == 0
        assert talker.stop(signal.SIGTERM) == 0
        assert listener.stderr == "" and talker.stderr == ""


def test_raw_subscription_bytes_equal_cyclonedds_serialization_of_the_same_sample():
    n = 40
    talker, listener = _start_pair("/test/raw", n, raw=True)
    with talker, listener:
        talker.expect("MATCHED")
        listener.expect("MATCHED")
        talker.send("go")
        lines = listener.lines("RAW", n)
        for k, line in enumerate(lines, start=1):
            expected = encode_cdr(LAYOUT, *sample(k))  # = cyclonedds' bytes (tests/test_msgs_cdr.py)
            assert bytes.fromhex(line.split()[1]) == expected, f"sample {k}"
        assert listener.stop() == 0 and talker.stop() == 0


def test_raw_string_bytes_are_the_cdr_bytes_padded_to_a_multiple_of_4():
    # DDS carries payloads in multiples of 4 bytes: a raw subscription hands out the bytes as
    # received (what rosbag2 stores), i.e. the CDR serialization plus 0-3 zero bytes.
    from mcap_ros2._dynamic import generate_dynamic
    from rosbags.typesys import Stores, get_typestore

    n = 14
    decode_mcap = generate_dynamic("std_msgs/msg/String", msg.schema_text("std_msgs/msg/String"))
    store = get_typestore(Stores.ROS2_HUMBLE)
    talker, listener = _start_pair("/test/raw_string", n, kind="string", raw=True)
    with talker, listener:
        talker.expect("MATCHED")
        listener.expect("MATCHED")
        talker.send("go")
        for k, line in enumerate(listener.lines("RAW", n), start=1):
            raw = bytes.fromhex(line.split()[1])
            ser = msg.serialize(msg.String(data=string_sample(k)))
            assert raw == ser + bytes(-len(ser) % 4)
            assert msg.deserialize(raw, msg.String).data == string_sample(k)
            assert decode_mcap["std_msgs/msg/String"](raw).data == string_sample(k)
            assert store.deserialize_cdr(raw, "std_msgs/msg/String").data == string_sample(k)
        assert listener.stop() == 0 and talker.stop() == 0


@pytest.mark.parametrize("distro, gid_size", [("", 16), ("humble", 24)])
def test_ros_discovery_info_lists_the_node_and_its_writer(distro, gid_size):
    # Jazzy's layout by default (16-byte Gid); SPLINE_STACK_ROS_DISTRO=humble: Humble's (24 bytes)
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
    from cyclonedds.core import Policy, ReadCondition, WaitSet
    from cyclonedds.domain import Domain, DomainParticipant
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from spline_msgs_py.msg import idl
    from spline_msgs_py.qos import QosProfile
    from spline_msgs_py.runtime.cyclone._dds import ANY_SAMPLE, cyclone_qos, delete_entity

    env = isolated_env(SPLINE_STACK_ROS_DISTRO=distro, ROS_DISTRO="")
    info_cls = idl.HumbleParticipantEntitiesInfo if distro == "humble" else idl.ParticipantEntitiesInfo
    domain_id = int(env["ROS_DOMAIN_ID"])
    domain = Domain(domain_id, dds_config.LOOPBACK_CONFIG)
    dp = DomainParticipant(domain_id)
    try:
        reader = DataReader(dp, Topic(dp, "ros_discovery_info", info_cls),
                            qos=cyclone_qos(QosProfile("reliable", "transient_local", "keep_last", 1)))
        ws = WaitSet(dp)
        ws.attach(ReadCondition(reader, ANY_SAMPLE))
        with NodeProcess("rt_talker.py", "--topic", "/test/disc", env=env) as talker:
            talker.expect("READY")  # publisher created -> graph sample with its writer
            talker_info = None
            end = time.monotonic() + 20
            while talker_info is None and time.monotonic() < end:
                ws.wait(int(1e9))
                for info in reader.take(N=100):
                    nodes = {n.node_name: n for n in info.node_entities_info_seq}
                    if "talker" in nodes and nodes["talker"].writer_gid_seq:
                        talker_info = nodes["talker"]
            assert talker_info is not None, "no ros_discovery_info sample for node 'talker'"
            assert talker_info.node_namespace == "/"
            pubs = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
            end = time.monotonic() + 20
            keys = set()
            while time.monotonic() < end and not keys:
                keys = {e.key.bytes for e in pubs.read(N=1000) if e.topic_name == "rt/test/disc"}
                if not keys:
                    ws.wait(int(1e8))  # discovery of the writer is asynchronous; bounded wait
            # what remote ROS 2 readers see of that writer: XCDR1 only (rmw_cyclonedds/fastrtps
            # readers accept nothing else) and the profile asked for (reliable, volatile, depth 100)
            (endpoint,) = [e for e in pubs.read(N=1000) if e.topic_name == "rt/test/disc"]
            assert endpoint.type_name == "std_msgs::msg::dds_::Float64MultiArray_"
            assert endpoint.qos[Policy.DataRepresentation] == Policy.DataRepresentation(
                use_cdrv0_representation=True, use_xcdrv2_representation=False)
            assert endpoint.qos[Policy.Durability] == Policy.Durability.Volatile
            assert endpoint.qos[Policy.History] == Policy.History.KeepLast(100)
            assert isinstance(endpoint.qos[Policy.Reliability], Policy.Reliability.Reliable)
            assert endpoint.qos[Policy.Userdata].data == (
                f"typehash={msg.type_hash('std_msgs/msg/Float64MultiArray')};".encode())
            gids = {bytes(g.data[:16]) for g in talker_info.writer_gid_seq}
            assert keys and keys <= gids, "the DDS writer of /test/disc is listed as the node's writer"
            assert all(len(g.data) == gid_size and bytes(g.data[16:]) == bytes(gid_size - 16)
                       for g in talker_info.writer_gid_seq)
            assert talker.stop() == 0
    finally:
        delete_entity(dp)
        delete_entity(domain)


# ============================================================================ parameters
def _params(result) -> dict:
    line = next(line for line in result.stdout.splitlines() if line.startswith("PARAMS "))
    return json.loads(line[len("PARAMS "):])


def test_parameters_from_command_line_are_typed_by_their_defaults():
    r = run_helper("rt_param_node.py", "--ros-args", "-p", "gain:=2", "-p", "count:=7", "-p", "label:=abc",
                   "-p", "enabled:=true", "-p", "weights:=[1, 2]", "-p", "gains.kp:=1e-3", env=isolated_env())
    assert r.returncode == 0, r.stderr
    p = _params(r)
    assert p["gain"] == [2.0, "DOUBLE"]  # int given for a float parameter: converted
    assert p["count"] == [7, "INTEGER"]
    assert p["label"] == ["abc", "STRING"]
    assert p["enabled"] == [True, "BOOL"]
    assert p["weights"] == [[1.0, 2.0], "DOUBLE_ARRAY"]  # integer list given for a float list: converted
    assert p["gains.kp"] == [0.001, "DOUBLE"]  # ROS reads 1e-3 as a float (PyYAML alone: a string)
    assert p["knots"] == [[0.0, 0.5, 1.0], "DOUBLE_ARRAY"]  # default kept
    # set_parameters: read-only rejected, callback rejects gain < 0, type error, valid change applied
    (ro_ok, ro_reason), (cb_ok, cb_reason), (ty_ok, ty_reason), (ok, _) = p["_set"]
    assert not ro_ok and "read-only" in ro_reason
    assert not cb_ok and cb_reason == "gain must be >= 0"
    assert not ty_ok and "count" in ty_reason and "integer" in ty_reason
    assert ok and p["_gain_after_set"] == 0.25
    assert r.stderr == ""


def test_parameters_file_node_section_beats_wildcard_and_command_line_beats_file(tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text(textwrap.dedent("""\
        /**:
          ros__parameters:
            count: 5
            label: from_wildcard
            only_for_other_nodes: 1.0
        param_node:
          ros__parameters:
            label: from_node_section
            gains:
              kp: 4.0
            weights: [3, 4]
        """))
    r = run_helper("rt_param_node.py", "--ros-args", "--params-file", str(f), "-p", "count:=9", env=isolated_env())
    assert r.returncode == 0, r.stderr
    p = _params(r)
    assert p["count"] == [9, "INTEGER"]
    assert p["label"] == ["from_node_section", "STRING"]
    assert p["gains.kp"] == [4.0, "DOUBLE"]
    assert p["weights"] == [[3.0, 4.0], "DOUBLE_ARRAY"]
    assert p["gain"] == [1.5, "DOUBLE"]


@pytest.mark.parametrize("ros_args, must_contain", [
    (["-p", "count:=abc"], ["'count'", "expected integer", "'abc'", "-p count"]),
    (["-p", "count:=2.5"], ["'count'", "expected integer"]),
    (["-p", "enabled:=1"], ["'enabled'", "expected bool"]),
    (["-p", "gain:=-2.0"], ["'gain'", "gain must be >= 0"]),
    (["-p", "gian:=1.0"], ["'gian'", "no parameter"]),
    (["-p", "gain"], ["-p", "NAME:=VALUE"]),
    (["--frobnicate"], ["--frobnicate"]),
    (["--params-file", "/nonexistent/params.yaml"], ["/nonexistent/params.yaml"]),
])
def test_bad_parameters_fail_at_startup_with_a_message_naming_them(ros_args, must_contain):
    r = run_helper("rt_param_node.py", "--ros-args", *ros_args, env=isolated_env())
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    for text in must_contain:
        assert text in r.stderr, (text, r.stderr)


def test_unknown_parameter_in_node_section_of_file_fails_naming_it(tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text("param_node:\n  ros__parameters:\n    bogus: 1\n")
    r = run_helper("rt_param_node.py", "--ros-args", "--params-file", str(f), env=isolated_env())
    assert r.returncode == 2 and "'bogus'" in r.stderr and str(f) in r.stderr


@pytest.mark.parametrize("backend", ["cyclone", "rclpy"])
def test_node_spinning_exits_zero_and_quietly_on_sigterm_and_sigint(backend):
    for sig in (signal.SIGTERM, signal.SIGINT):
        with NodeProcess("rt_param_node.py", "--spin", env=isolated_env(SPLINE_STACK_BACKEND=backend)) as node:
            node.expect("PARAMS")
            assert node.stop(sig) == 0
            assert node.stderr == ""


def _spin_once_after_publishing_to_itself(count: int, depth: int, before_spin: str = "pass") -> tuple[list, float]:
    """A node publishes Int64 samples 0..count-1 to its own subscription (same participant: each
    is in the reader when ``publish`` returns), runs the statement ``before_spin``, then one
    ``spin_once``: the data the callback got, and how long the ``spin_once`` took [s]."""
    code = textwrap.dedent(f"""
        import json, os, signal, time
        from spline_msgs_py import msg, runtime
        runtime.init([])
        node = runtime.Node("self_delivery")
        got = []
        node.create_subscription(msg.Int64, "/test/self_delivery", lambda m: got.append(m.data), {depth})
        pub = node.create_publisher(msg.Int64, "/test/self_delivery", {depth})
        assert pub.wait_for_subscriptions(1, 10.0)
        for k in range({count}):
            pub.publish(msg.Int64(data=k))
        {before_spin}
        t0 = time.monotonic()
        runtime.spin_once(node, timeout_sec=5.0)
        print("GOT", json.dumps([got, time.monotonic() - t0]))
        runtime.shutdown()
        """)
    r = run_code(code, env=isolated_env())
    assert r.returncode == 0, r.stderr
    got, elapsed = json.loads(r.stdout.split("GOT ", 1)[1])
    return got, elapsed


def test_after_sigint_spin_once_drains_received_samples_without_blocking():
    # what a recorder's destroy_node relies on: data already received is still delivered
    got, elapsed = _spin_once_after_publishing_to_itself(
        5, depth=10, before_spin="os.kill(os.getpid(), signal.SIGINT); assert not runtime.ok()")
    assert got == [0, 1, 2, 3, 4] and elapsed < 1.0


def test_topic_table_topics_refuse_other_reliability_durability_or_type():
    code = textwrap.dedent("""
        from spline_msgs_py import runtime, topics, msg
        runtime.init([])
        node = runtime.Node("qos_check")
        spec = topics.PLANT_STATE
        pub = node.create_publisher(spec.msg_type, spec.name)          # None -> the spec's profile
        assert pub.qos_profile == spec.qos
        sub = node.create_subscription(spec.msg_type, spec.name, print, spec.qos)
        for args in [(spec.msg_type, spec.name, topics.DIAGNOSTICS), (msg.String, spec.name, None)]:
            try:
                node.create_publisher(*args)
            except runtime.TopicMismatch as exc:
                print("REFUSED", exc)
        d = node.create_publisher(msg.DiagnosticArray, "/diagnostics")
        assert d.qos_profile == topics.DIAGNOSTICS
        # history depth is endpoint-local: a recorder may keep a deeper reader history
        import dataclasses
        deep = node.create_subscription(spec.msg_type, spec.name, print, dataclasses.replace(spec.qos, depth=1000))
        assert deep.qos_profile.depth == 1000
        try:
            node.create_subscription(spec.msg_type, spec.name, print,
                                     dataclasses.replace(spec.qos, reliability="best_effort"))
        except runtime.TopicMismatch as exc:
            print("REFUSED", exc)
        runtime.shutdown()
        """)
    r = run_code(code, env=isolated_env())
    assert r.returncode == 0, r.stderr
    refused = [line for line in r.stdout.splitlines() if line.startswith("REFUSED")]
    assert len(refused) == 3 and all("/plant/state" in line for line in refused)


# ============================================================================ timers
def test_timer_at_1khz_is_drift_free_with_median_period_within_5_percent():
    r = run_helper("rt_timer_probe.py", "--period", "0.001", "--count", "1000", env=isolated_env())
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.split("STATS ", 1)[1])
    stamps = np.array(s["stamps"], dtype=np.int64)
    period = s["period_ns"]
    periods = np.diff(stamps)
    assert abs(np.median(periods) - period) < 0.05 * period
    # drift-free: call i serves deadline k_i = i + 1 + (deadlines skipped so far), and starts
    # at or after it, and (median) well within one period of it
    k = np.arange(1, len(stamps) + 1) + np.array(s["missed_at"])
    lateness = stamps - (s["start_ns"] + k * period)
    assert lateness.min() >= 0  # never early
    assert np.median(lateness) < 0.2 * period
    assert s["calls"] == 1000 and s["calls"] + s["missed"] == k[-1]
    # no catch-up bursts even when the host preempts us: each call serves a later deadline
    # than the one before, so any three consecutive calls span more than one period
    assert (stamps[2:] - stamps[:-2] > period).all()
    print(f"1 kHz timer: median period {np.median(periods) / 1e3:.1f} us, "
          f"p1/p99 {np.percentile(periods, 1) / 1e3:.1f}/{np.percentile(periods, 99) / 1e3:.1f} us, "
          f"lateness median {np.median(lateness) / 1e3:.1f} us p99 {np.percentile(lateness, 99) / 1e3:.1f} us, "
          f"missed {s['missed']}, margin {s['margin_ns'] / 1e3:.0f} us")


def test_timer_that_falls_behind_counts_missed_periods_instead_of_bursting():
    # period 2 ms; callback 10 overruns by 7 ms: it returns 3.5 periods after its deadline D10,
    # so D11 and D12 are skipped (missed += 2), D13 is served late at once, then D14, D15, ...
    period_ms, stall_ms = 2.0, 7.0
    r = run_helper("rt_timer_probe.py", "--period", str(period_ms / 1e3), "--count", "30", "--stall-at", "10",
                   "--stall-ms", str(stall_ms), env=isolated_env())
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.split("STATS ", 1)[1])
    stamps = np.array(s["stamps"], dtype=np.int64)
    period = s["period_ns"]
    missed_at = np.array(s["missed_at"])
    assert np.diff(stamps)[9] >= stall_ms * 1e6  # the stall itself
    k_served = np.arange(1, len(stamps) + 1) + missed_at  # deadline index each call served
    k_due = (stamps - s["start_ns"]) // period  # latest deadline passed when it started (clock)
    jump = missed_at[10] - missed_at[9]  # counted by the first call after the stall
    # the stall ends >= 3.5 periods after D10: D11 and D12 are skipped (more on a loaded host),
    # and the count is exactly the deadlines that passed, as the timestamps say
    assert jump >= 2 and jump == k_due[10] - k_served[9] - 1, (jump, k_due[10], k_served[9])
    assert (k_served <= k_due).all() and np.mean(k_served == k_due) >= 0.9
    # no burst: the calls after the stall do not catch up on D11, D12 (three consecutive calls
    # would then fall within one period)
    assert (stamps[2:] - stamps[:-2] > period).all(), "burst of catch-up calls"
    k = np.arange(1, len(stamps) + 1) + missed_at
    lateness = stamps - (s["start_ns"] + k * period)
    assert (lateness >= 0).all() and np.median(lateness[11:]) < 0.2 * period  # back on the grid


# ============================================================================ pure pieces
def test_ros_args_parsing_remaps_levels_and_removal():
    argv = ["prog", "--mine", "--ros-args", "-r", "__node:=plant2", "-r", "__ns:=/sim", "-r", "state:=/x/state",
            "--log-level", "debug", "-e", "/enclave", "-p", "a.b:=[1, 2]", "--", "--after"]
    ra = arguments.parse_ros_args(argv)
    assert (ra.node_name, ra.namespace, ra.remaps) == ("plant2", "/sim", {"state": "/x/state"})
    assert ra.log_levels == {"": "debug"} and ra.params == [("/**", "a.b", [1, 2])]
    assert arguments.remove_ros_args(argv) == ["prog", "--mine", "--after"]
    with pytest.raises(ArgumentError, match="--bogus"):
        arguments.parse_ros_args(["--ros-args", "--bogus"])
    with pytest.raises(ArgumentError, match="needs a value"):
        arguments.parse_ros_args(["--ros-args", "-p"])


@pytest.mark.parametrize("text, value", [
    ("2", 2), ("2.0", 2.0), ("1e-3", 1e-3), ("-2E+4", -2e4), ("true", True), ("False", False),
    ("abc", "abc"), ("'1'", "1"), ("[1.0, 2.5]", [1.0, 2.5]), ("[a, b]", ["a", "b"]), (".inf", float("inf")),
])
def test_param_values_are_parsed_as_ros2_yaml(text, value):
    assert arguments.parse_param_value(text) == value
    assert type(arguments.parse_param_value(text)) is type(value)


@pytest.mark.parametrize("pattern, fqn, matches", [
    ("/**", "/plant", True), ("/**", "/sim/plant", True), ("plant", "/plant", True), ("/plant", "/plant", True),
    ("plant", "/sim/plant", False), ("/sim/plant", "/sim/plant", True), ("sim/plant", "/sim/plant", True),
    ("/**/plant", "/sim/a/plant", True), ("/**/plant", "/plant", True), ("/*", "/plant", True),
    ("/*", "/sim/plant", False), ("/sim/*", "/sim/plant", True), ("controller", "/plant", False),
])
def test_params_file_node_keys_match_like_ros2(pattern, fqn, matches):
    assert arguments.node_pattern_matches(pattern, fqn) is matches


def test_params_file_errors_name_the_file_and_key(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("plant:\n  parameters:\n    a: 1\n")
    with pytest.raises(ParamsFileError, match=r"p\.yaml:plant.*ros__parameters"):
        arguments.load_params_file(f)
    f.write_text("plant:\n  ros__parameters:\n    a:\n")
    with pytest.raises(ParamsFileError, match="'a' has no value"):
        arguments.load_params_file(f)


@pytest.mark.parametrize("value, declared, ok, out", [
    (2, parameters.ParameterType.DOUBLE, True, 2.0),
    (2.5, parameters.ParameterType.INTEGER, False, None),
    (True, parameters.ParameterType.INTEGER, False, None),
    (1, parameters.ParameterType.BOOL, False, None),
    ([1, 2], parameters.ParameterType.DOUBLE_ARRAY, True, [1.0, 2.0]),
    ([1, "a"], parameters.ParameterType.STRING_ARRAY, False, None),
    ([], parameters.ParameterType.INTEGER_ARRAY, True, []),
    ("x", parameters.ParameterType.STRING, True, "x"),
])
def test_parameter_values_must_have_the_declared_type(value, declared, ok, out):
    accepted, coerced = parameters.coerce_value(value, declared)
    assert accepted is ok
    if ok:
        assert coerced == out and type(coerced) is type(out)


def test_loopback_config_is_set_only_when_the_user_gave_none(monkeypatch):
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv("SPLINE_STACK_DDS", raising=False)
    assert "loopback" in dds_config.ensure_dds_config()
    import os

    uri = os.environ["CYCLONEDDS_URI"]
    assert uri == dds_config.LOOPBACK_CONFIG and 'address="127.0.0.1"' in uri
    monkeypatch.setenv("CYCLONEDDS_URI", "file:///etc/mine.xml")
    dds_config.ensure_dds_config()
    assert os.environ["CYCLONEDDS_URI"] == "file:///etc/mine.xml"
    monkeypatch.delenv("CYCLONEDDS_URI")
    monkeypatch.setenv("SPLINE_STACK_DDS", "network")
    dds_config.ensure_dds_config()
    assert os.environ["CYCLONEDDS_URI"] == dds_config.LOSSY_LINK_CONFIG  # timing only: no interface
    assert "Interfaces" not in dds_config.LOSSY_LINK_CONFIG and "Peer" not in dds_config.LOSSY_LINK_CONFIG
    monkeypatch.delenv("CYCLONEDDS_URI")
    monkeypatch.setenv("SPLINE_STACK_DDS", "bogus")
    with pytest.raises(ValueError, match="SPLINE_STACK_DDS"):
        dds_config.ensure_dds_config()


@pytest.mark.parametrize("backend", ["cyclone", "rclpy"])
def test_an_exit_code_set_while_the_node_is_destroyed_is_the_process_exit_code(backend):
    # the recorder sets it when the bag cannot be finalised at shutdown (disk full)
    code = textwrap.dedent("""
        import sys
        from spline_msgs_py import runtime

        class N(runtime.Node):
            def __init__(self):
                super().__init__("closing")
                self.create_timer(0.01, runtime.request_shutdown)

            def destroy_node(self):
                self.exit_code = int(sys.argv[1])
                super().destroy_node()

        sys.exit(runtime.run(N, ["closing"]))
    """)
    for want in (0, 1, 3):
        r = run_code(code, str(want), env=isolated_env(SPLINE_STACK_BACKEND=backend))
        assert r.returncode == want, r.stderr[-2000:]


def test_rclpy_gets_the_fast_recovery_profile_in_both_modes_unless_the_user_names_one(monkeypatch):
    import os
    import xml.etree.ElementTree as ET

    for var in ("CYCLONEDDS_URI", "ROS_AUTOMATIC_DISCOVERY_RANGE", *dds_config.FASTDDS_PROFILE_ENVS):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("SPLINE_STACK_DDS", "network")
    assert "fast-recovery" in dds_config.ensure_ros_discovery_range()
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" not in os.environ  # ROS 2's SUBNET default
    profile = dds_config.FASTDDS_LOSSY_LINK_PROFILE
    assert all(os.environ[v] == str(profile) for v in dds_config.FASTDDS_PROFILE_ENVS)
    for var in dds_config.FASTDDS_PROFILE_ENVS:  # loopback mode: the same profile
        monkeypatch.delenv(var)
    monkeypatch.setenv("SPLINE_STACK_DDS", "loopback")
    assert "fast-recovery" in dds_config.ensure_ros_discovery_range()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert all(os.environ[v] == str(profile) for v in dds_config.FASTDDS_PROFILE_ENVS)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE")
    # the shipped profile: default writer and reader profiles, 2 ms heartbeats, no response delays
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(profile).getroot()
    writer = root.find("p:data_writer[@is_default_profile='true']", ns)
    reader = root.find("p:data_reader[@is_default_profile='true']", ns)
    assert writer is not None and reader is not None

    def ns_of(el, path):
        d = el.find(path, ns)
        return int(d.find("p:sec", ns).text) * 10**9 + int(d.find("p:nanosec", ns).text)

    assert ns_of(writer, "p:times/p:heartbeatPeriod") == 2_000_000
    assert ns_of(writer, "p:times/p:nackResponseDelay") == 0
    assert ns_of(reader, "p:times/p:heartbeatResponseDelay") == 0
    # a profiles file the user named wins; so does an explicit discovery range
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/mine.xml")
    monkeypatch.delenv("FASTDDS_DEFAULT_PROFILES_FILE")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    assert "from the environment" in dds_config.ensure_ros_discovery_range()
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/mine.xml"
    assert "FASTDDS_DEFAULT_PROFILES_FILE" not in os.environ
    monkeypatch.setenv("SPLINE_STACK_DDS", "bogus")
    with pytest.raises(ValueError, match="SPLINE_STACK_DDS"):
        dds_config.ensure_ros_discovery_range()


def test_the_lossy_link_config_is_one_cyclone_document_with_reliable_timing_only():
    import xml.etree.ElementTree as ET

    root = ET.fromstring(dds_config.LOSSY_LINK_CONFIG)
    internal = root.find("{https://cdds.io/config}Domain/{https://cdds.io/config}Internal")
    assert internal is not None and len(root.find("{https://cdds.io/config}Domain")) == 1
    hb = internal.find("{https://cdds.io/config}HeartbeatInterval")
    assert hb.text == "2ms" and hb.attrib["min"] == "1ms" and hb.attrib["minsched"] == "1ms"
    assert internal.find("{https://cdds.io/config}NackDelay").text == "0ms"


# ============================================================================ rclpy layer
def test_rclpy_backend_layer_on_real_rclpy():
    # the layer's own logic on real rclpy (Jazzy wheels): QoS table, parameter descriptor,
    # int -> float override, typed errors, unknown overrides, timer.missed, and a spin that a
    # stop request (what SIGINT/SIGTERM and the plant's end of run do) ends quietly
    code = textwrap.dedent("""
        import time
        from spline_msgs_py import msg, runtime, topics
        from rclpy.parameter import Parameter
        assert runtime.BACKEND == "rclpy" and msg.BACKEND == "rclpy"
        import std_msgs.msg
        assert msg.Float64MultiArray is std_msgs.msg.Float64MultiArray
        runtime.init([])
        node = runtime.Node("n", "", parameter_overrides=[Parameter("gain", value=2), Parameter("typo", value=1.0)])
        p = node.declare_parameter("gain", 1.0, "a gain", read_only=True)
        assert p.value == 2.0 and isinstance(p.value, float)
        d = node.describe_parameter("gain")
        assert d.read_only and d.description == "a gain"
        node._parameter_overrides["count"] = Parameter("count", value="x")
        try:
            node.declare_parameter("count", 3)
        except runtime.ParameterTypeError as exc:
            assert "'count'" in str(exc)
            print("TYPEERROR")
        try:
            node.check_parameter_overrides()
        except runtime.UnknownParameter as exc:
            assert "'typo'" in str(exc)
            print("UNKNOWN")
        pub = node.create_publisher(msg.Float64MultiArray, "/plant/state")
        assert pub.qos_profile.durability.name == "VOLATILE" and pub.qos_profile.depth == 10
        diag = node.create_subscription(msg.DiagnosticArray, "/diagnostics", print, None, raw=True)
        assert diag.qos_profile.durability.name == "TRANSIENT_LOCAL" and diag.raw
        try:
            node.create_publisher(msg.String, "/plant/state")
        except runtime.TopicMismatch:
            print("MISMATCH")
        real = time.monotonic_ns
        now = [real()]
        time.monotonic_ns = lambda: now[0]  # steady clock under test control
        t = node.create_timer(10.0, lambda: None)
        start = now[0]
        now[0] = start + 10_100_000_000  # on time for deadline 1
        t.callback()
        now[0] = start + 45_000_000_000  # the executor got here 3.5 periods later: 2 and 3 skipped
        t.callback()
        assert t.missed == 2, t.missed
        now[0] = start + 50_200_000_000
        t.callback()
        assert t.missed == 2, t.missed
        time.monotonic_ns = real
        t.cancel()
        node._spline_overrides_checked = True
        stopper = node.create_timer(0.05, runtime.request_shutdown)
        t0 = time.monotonic()
        runtime.spin(node)  # returns on the stop request, no exception
        assert time.monotonic() - t0 < 5.0 and not runtime.ok()
        pub.publish(msg.Float64MultiArray(data=[0.0]))  # the context is still valid after spin
        assert runtime.flush(pub, 0.1)
        node.destroy_node()
        runtime.shutdown()
        print("OK")
        """)
    env = isolated_env(SPLINE_STACK_BACKEND="rclpy")
    r = run_code(code, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["TYPEERROR", "UNKNOWN", "MISMATCH", "OK"]


def test_logger_throttles_per_call_site_and_formats_like_rcutils():
    from spline_msgs_py.runtime import _log

    lines: list[str] = []
    log = _log.Logger("plant", sink=lines.append)
    for _ in range(5):
        log.warn("late", throttle_duration_sec=60.0)  # one call site: printed once per minute
        log.info("every time")
        log.debug("hidden at INFO")
        log.error("once only", once=True)
    assert [line.split("]: ")[1] for line in lines] == ["late", "every time", "once only"] + ["every time"] * 4
    assert lines[0].startswith("[WARN] [") and "] [plant]: late" in lines[0]


def test_one_spin_once_delivers_every_queued_sample_in_order_beyond_one_take():
    # _dispatch takes in batches of 32 and goes on while they come back full (up to 256)
    got, _ = _spin_once_after_publishing_to_itself(100, depth=200)
    assert got == list(range(100))


def test_sample_arriving_while_the_executor_spins_for_a_timer_is_delivered_before_the_timer():
    # event order: a sample that arrives before a timer's deadline (e.g. a command just before the
    # plant's tick) is handled before the timer callback, also during the final busy-wait. The
    # busy-wait lead is forced to a quarter period (0.5 s of a 2 s timer) and the sample is sent
    # 0.4 s before the deadline, well inside it.
    code = textwrap.dedent("""
        import threading, time
        from spline_msgs_py import msg, runtime
        runtime.init([])
        node = runtime.Node("order")
        events = []
        ex = runtime.get_global_executor()
        ex._wake._margin = lambda: 10**9
        ex._wake.margin_ns = 10**9
        node.create_subscription(msg.Int64, "/test/order", lambda m: events.append("sample"), 10)
        pub = node.create_publisher(msg.Int64, "/test/order", 10)
        assert pub.wait_for_subscriptions(1, 10.0)
        timer = node.create_timer(2.0, lambda: events.append("timer"))
        threading.Timer(1.6, lambda: pub.publish(msg.Int64(data=1))).start()
        t0 = time.monotonic()
        while "timer" not in events and time.monotonic() - t0 < 20:
            runtime.spin_once(node, timeout_sec=5.0)
        print("EVENTS", events, timer.missed)
        runtime.shutdown()
        """)
    r = run_code(code, env=isolated_env())
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "EVENTS ['sample', 'timer'] 0"


def test_cpu_list_parameter_and_realtime_priority_validation():
    from spline_msgs_py.runtime import scheduling

    assert scheduling.parse_cpu_list("") == ()
    assert scheduling.parse_cpu_list("1") == (1,)
    assert scheduling.parse_cpu_list(" 3, 0-1 ,1") == (0, 1, 3)
    for bad in ("a", "2-1", "-1", "0-x"):
        with pytest.raises(ValueError, match="cpu_affinity"):
            scheduling.parse_cpu_list(bad)
    for prio in (-1, 100):
        with pytest.raises(ValueError, match="realtime_priority"):
            scheduling.set_realtime_priority(prio)
    import os
    if hasattr(os, "sched_getaffinity"):
        allowed = sorted(os.sched_getaffinity(0))
        with pytest.raises(ValueError, match="cpu_affinity"):
            scheduling.set_realtime_priority(0, [max(allowed) + 1000])
        # priority 0 and the CPUs this process already has: changes nothing, needs no privilege
        assert "normal scheduling" in scheduling.set_realtime_priority(0, allowed)
        assert sorted(os.sched_getaffinity(0)) == allowed
