"""Tests of the recording library ``spline_msgs_py.bag`` (rosbag2-layout MCAP bags).

Independent routes: our reader, ``mcap.reader.make_reader`` + ``mcap_ros2`` decoder,
``rosbags.rosbag2.Reader`` and the ``rosbags-convert`` console script; a real writer process
killed with SIGKILL for the crash-safety guarantee.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_typestore

from spline_msgs_py.bag import (
    BagExistsError,
    BagInUseError,
    BagMessage,
    BagReader,
    BagStateError,
    BagWriter,
    read_messages,
    recover,
    summary,
)
from spline_msgs_py.bag.schemas import SEPARATOR, ros2msg_schema

HELPERS = Path(__file__).resolve().parent / "helpers"
sys.path.insert(0, str(HELPERS))
import bag_messages as bm  # noqa: E402

VENV_BIN = Path(sys.executable).parent
STORE = get_typestore(Stores.ROS2_HUMBLE)
STORE_JAZZY = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
CLOCK, ARRAY, STRING = bm.CLOCK, bm.ARRAY, bm.STRING

T0 = 1_700_000_000_000_000_000  # log-time origin of the synthetic round-trip bag [ns]
RATE_PERIOD_NS = 5_000_000  # 200 Hz
STATUS_PERIOD_NS = 100_000_000  # 10 Hz
STATUS_LAG_NS = 37_500_000  # /status log time lags its writing -> out of order in the stream
DURATION_NS = 4_600_000_000
RUN_METADATA = {
    "scenario": "round_trip",
    "mode": "sim",
    "signals": ["x1", "x2", "u"],
    "units": {"x1": "rad", "x2": "rad/s", "u": "N m"},
    "gain": 2.5,
}


# ----------------------------------------------------------------------------- helpers
def _clock(t_ns: int) -> bytes:
    msg = T[CLOCK](clock=T["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9))
    return bytes(STORE.serialize_cdr(msg, CLOCK))


def _array(label: str, data: np.ndarray) -> bytes:
    dim = T["std_msgs/msg/MultiArrayDimension"](label=label, size=data.size, stride=data.size)
    msg = T[ARRAY](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=data)
    return bytes(STORE.serialize_cdr(msg, ARRAY))


def _string(text: str) -> bytes:
    return bytes(STORE.serialize_cdr(T[STRING](data=text), STRING))


def _write_round_trip_bag(directory: Path, version: int = 9) -> list[dict[str, Any]]:
    """Write the synthetic bag; return the messages in writing order with their values."""
    rng = np.random.default_rng(20240611)
    written: list[dict[str, Any]] = []
    with BagWriter(
        directory, split_seconds=1.0, metadata=RUN_METADATA, rosbag2_version=version
    ) as bag:
        bag.add_topic("/clock", CLOCK, ros2msg_schema(CLOCK), bm.TOPICS["/clock"][1])
        bag.add_topic("/plant/state", ARRAY, ros2msg_schema(ARRAY))
        bag.add_topic("/status", STRING, ros2msg_schema(STRING), bm.TOPICS["/status"][1])

        def put(topic: str, t_ns: int, data: bytes, value: Any, publish: int | None) -> None:
            bag.write(topic, t_ns, data, publish)
            written.append(
                {"topic": topic, "t": t_ns, "pub": t_ns if publish is None else publish,
                 "data": data, "value": value}
            )

        for t in range(T0, T0 + DURATION_NS, RATE_PERIOD_NS):
            put("/clock", t, _clock(t), (t // 10**9, t % 10**9), None)
            state = rng.normal(size=6)
            put("/plant/state", t, _array("state", state), state, t - 1000)
            if (t - T0) % STATUS_PERIOD_NS == 0 and t > T0:
                text = f"step {(t - T0) // STATUS_PERIOD_NS} θ̂={rng.normal():.6f}" + "x" * int(
                    rng.integers(0, 40)
                )
                put("/status", t - STATUS_LAG_NS, _string(text), text, None)
    return written


def _expected_order(written: list[dict[str, Any]]) -> list[BagMessage]:
    type_of = {"/clock": CLOCK, "/plant/state": ARRAY, "/status": STRING}
    ordered = sorted(written, key=lambda m: m["t"])  # stable: ties keep writing order
    return [
        BagMessage(m["topic"], type_of[m["topic"]], m["t"], m["pub"], m["data"]) for m in ordered
    ]


def _decoded_value(topic: str, msg: Any) -> Any:
    if topic == "/clock":
        return (msg.clock.sec, msg.clock.nanosec)
    if topic == "/status":
        return msg.data
    return np.asarray(msg.data, dtype=float)


def _assert_value_equal(topic: str, got: Any, want: Any) -> None:
    if isinstance(want, np.ndarray):
        np.testing.assert_array_equal(np.asarray(got, dtype=float), want, err_msg=topic)
    else:
        assert got == want, topic


def _snapshot(directory: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(directory.iterdir())}


def _metadata(directory: Path) -> dict[str, Any]:
    return yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def _count_with_mcap(directory: Path) -> Counter[str]:
    counts: Counter[str] = Counter()
    for name in _metadata(directory)["relative_file_paths"]:
        with open(directory / name, "rb") as stream:
            for _, channel, _ in make_reader(stream).iter_messages(log_time_order=False):
                counts[channel.topic] += 1
    return counts


@pytest.fixture(scope="module")
def round_trip_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]]]:
    directory = tmp_path_factory.mktemp("rt") / "round_trip"
    return directory, _write_round_trip_bag(directory)


# ----------------------------------------------------------------------------- round trip
def test_round_trip_own_reader_returns_every_message_in_time_order_bytes_exact(round_trip_bag):
    directory, written = round_trip_bag
    files = sorted(directory.glob("*.mcap"))
    assert len(files) >= 4, "several split files expected for 4.6 s at split_seconds=1"
    expected = _expected_order(written)
    got = list(read_messages(directory))
    assert len(got) == len(written)
    assert got == expected  # order, topic, type, both times and bytes
    # The merge across files is needed: per-file concatenation is not in time order.
    reader = BagReader(directory)
    concatenated = []
    for path in reader.files:
        with open(path, "rb") as stream:
            concatenated += [m.log_time for _, _, m in make_reader(stream).iter_messages(
                log_time_order=False)]
    assert len(concatenated) == len(written) and concatenated != sorted(concatenated)
    only_status = list(read_messages(directory, ["/status"]))
    assert only_status == [m for m in expected if m.topic == "/status"]
    window = list(reader.messages(start_ns=T0 + 10**9, end_ns=T0 + 2 * 10**9))
    assert window == [m for m in expected if T0 + 10**9 <= m.log_time_ns < T0 + 2 * 10**9]


def test_round_trip_mcap_reader_with_ros2_decoder_gives_field_values(round_trip_bag):
    directory, written = round_trip_bag
    want = {(m["topic"], m["t"]): m for m in written}
    assert len(want) == len(written)
    seen = 0
    for name in _metadata(directory)["relative_file_paths"]:
        with open(directory / name, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == "ros2"
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
                item = want[(channel.topic, message.log_time)]
                assert schema.name == {"/clock": CLOCK, "/plant/state": ARRAY,
                                       "/status": STRING}[channel.topic]
                assert schema.data.decode() == ros2msg_schema(schema.name)
                assert message.data == item["data"]
                assert message.publish_time == item["pub"]
                _assert_value_equal(channel.topic, _decoded_value(channel.topic, decoded),
                                    item["value"])
                seen += 1
    assert seen == len(written)


def test_round_trip_rosbags_reader_counts_and_deserialized_values(round_trip_bag):
    directory, written = round_trip_bag
    want = {(m["topic"], m["t"]): m for m in written}
    counts = Counter(m["topic"] for m in written)
    with RosbagsReader(directory) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        assert reader.message_count == len(written)
        assert reader.ros_distro == "jazzy"
        assert reader.duration == max(m["t"] for m in written) - min(m["t"] for m in written) + 1
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
        assert qos["/clock"].reliability == QosReliability.BEST_EFFORT
        assert qos["/status"].durability == QosDurability.TRANSIENT_LOCAL
        assert qos["/plant/state"].reliability == QosReliability.RELIABLE
        seen = Counter()
        for connection, timestamp, raw in reader.messages():
            item = want[(connection.topic, timestamp)]
            assert bytes(raw) == item["data"]
            msg = STORE.deserialize_cdr(raw, connection.msgtype)
            _assert_value_equal(connection.topic, _decoded_value(connection.topic, msg),
                                item["value"])
            seen[connection.topic] += 1
    assert seen == counts


def test_rosbags_convert_to_sqlite3_keeps_counts_and_bytes(round_trip_bag, tmp_path):
    directory, written = round_trip_bag
    converted = tmp_path / "converted"
    script = shutil.which("rosbags-convert", path=str(VENV_BIN)) or shutil.which("rosbags-convert")
    assert script, "the rosbags-convert console script is not installed"
    result = subprocess.run(
        [script, "--src", str(directory), "--dst", str(converted), "--dst-storage", "sqlite3"],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert result.returncode == 0, result.stderr
    assert _metadata(converted)["storage_identifier"] == "sqlite3"
    with RosbagsReader(converted) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == Counter(
            m["topic"] for m in written
        )
        got = sorted((c.topic, t, bytes(raw)) for c, t, raw in reader.messages())
    assert got == sorted((m["topic"], m["t"], m["data"]) for m in written)


def test_metadata_yaml_is_rosbag2_v9_with_counts_equal_to_actual_counts(round_trip_bag):
    directory, written = round_trip_bag
    info = _metadata(directory)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    names = sorted(p.name for p in directory.glob("*.mcap"))
    assert sorted(info["relative_file_paths"]) == names
    assert [f["path"] for f in info["files"]] == info["relative_file_paths"]
    actual = _count_with_mcap(directory)
    assert actual == Counter(m["topic"] for m in written)
    listed = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert listed == actual
    assert info["message_count"] == sum(actual.values())
    assert info["message_count"] == sum(f["message_count"] for f in info["files"])
    times = [m["t"] for m in written]
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert info["duration"]["nanoseconds"] == max(times) - min(times)
    for topic in info["topics_with_message_count"]:
        meta = topic["topic_metadata"]
        assert meta["serialization_format"] == "cdr"
        assert isinstance(meta["offered_qos_profiles"], list)  # v9: a list, names as strings
        assert meta["type_description_hash"] == STORE_JAZZY.hash_rihs01(meta["type"])
    assert info["custom_data"]["scenario"] == "round_trip"
    assert json.loads(info["custom_data"]["signals"]) == RUN_METADATA["signals"]
    s = summary(directory)
    assert s.metadata == RUN_METADATA  # exact round trip via the MCAP metadata record
    assert {n: t.message_count for n, t in s.topics.items()} == actual
    assert s.start_ns == min(times) and s.end_ns == max(times) and not s.needs_recovery


def test_schema_text_has_rosbag2_dependency_layout():
    text = ros2msg_schema(ARRAY)
    blocks = text.split(SEPARATOR + "\n")
    assert blocks[0].startswith("std_msgs/MultiArrayLayout layout\n")
    assert sorted(b.splitlines()[0] for b in blocks[1:]) == [
        "MSG: std_msgs/MultiArrayDimension", "MSG: std_msgs/MultiArrayLayout"]
    clock_blocks = ros2msg_schema(CLOCK).split(SEPARATOR + "\n")
    assert clock_blocks[1].startswith("MSG: builtin_interfaces/Time\n")


def test_humble_v5_bag_is_readable_by_rosbags_and_recover_keeps_it(tmp_path):
    directory = tmp_path / "humble"
    written = _write_round_trip_bag(directory, version=5)
    info = _metadata(directory)
    assert info["version"] == 5
    assert "custom_data" not in info and "ros_distro" not in info
    for topic in info["topics_with_message_count"]:
        qos = topic["topic_metadata"]["offered_qos_profiles"]
        assert isinstance(qos, str) and "reliability: " in qos  # Humble: YAML text, int enums
        assert isinstance(yaml.safe_load(qos)[0]["reliability"], int)
    with RosbagsReader(directory) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == Counter(
            m["topic"] for m in written)
    assert summary(directory).metadata == RUN_METADATA  # kept in the MCAP records
    before = _snapshot(directory)
    assert not recover(directory).changed
    assert _snapshot(directory) == before


# ----------------------------------------------------------------------------- recovery
def test_recover_on_clean_bag_changes_nothing(round_trip_bag, tmp_path):
    source, written = round_trip_bag
    directory = tmp_path / "clean"
    shutil.copytree(source, directory)
    before = _snapshot(directory)
    report = recover(directory)
    assert not report.changed and not report.metadata_rewritten
    assert [f.action for f in report.files] == ["kept"] * len(report.files)
    assert report.message_count == len(written)
    assert _snapshot(directory) == before  # bytes and mtimes
    listed = {t["topic_metadata"]["name"]: t["message_count"]
              for t in _metadata(directory)["topics_with_message_count"]}
    assert listed == _count_with_mcap(directory)


def test_recover_rebuilds_metadata_yaml_identical_to_the_writers(round_trip_bag, tmp_path):
    # A kill between finishing a split file and rewriting metadata.yaml leaves it stale or
    # absent; everything it holds (QoS, type hashes, custom_data) is in the MCAP files too.
    source, _ = round_trip_bag
    directory = tmp_path / "nometa"
    shutil.copytree(source, directory)
    original = _metadata(directory)
    (directory / "metadata.yaml").unlink()
    report = recover(directory)
    assert report.metadata_rewritten and all(f.action == "kept" for f in report.files)
    assert _metadata(directory) == original


def test_recover_truncated_file_keeps_exactly_the_complete_chunks(tmp_path):
    rng = np.random.default_rng(7)
    source = tmp_path / "src" / "cut"
    flushed: list[tuple[int, int]] = []  # (file size after flush, messages in the file)
    payloads: list[tuple[str, int, bytes]] = []
    with BagWriter(source, split_seconds=None, flush_seconds=10.0, background=False) as bag:
        bag.add_topic("/clock", CLOCK, ros2msg_schema(CLOCK))
        bag.add_topic("/plant/state", ARRAY, ros2msg_schema(ARRAY))
        data_file = bag.current_file
        for k in range(1200):
            t = T0 + k * 1_000_000
            item = ("/clock", t, _clock(t)) if k % 2 else ("/plant/state", t,
                                                             _array("s", rng.normal(size=3)))
            bag.write(*item)
            payloads.append(item)
            if k % 100 == 99:
                bag.flush()
                flushed.append((data_file.stat().st_size, k + 1))
    data_end = flushed[-1][0]
    cuts = [0, 5, 30, flushed[0][0] - 1, flushed[0][0], *rng.integers(9, data_end, size=7)]
    for i, cut in enumerate(sorted(int(c) for c in cuts)):
        directory = tmp_path / f"cut{i}" / "cut"
        shutil.copytree(source, directory)
        path = directory / data_file.name
        with open(path, "r+b") as stream:
            stream.truncate(cut)
        if i % 2:
            (directory / "metadata.yaml").unlink()  # the writer may die before writing it
        with open(path, "rb") as stream:  # the normal reader rejects the cut file
            with pytest.raises(Exception):
                list(make_reader(stream).iter_messages())
        report = recover(directory)
        assert report.changed
        lower = max([n for size, n in flushed if size <= cut], default=0)
        upper = min([n for size, n in flushed if size >= cut], default=lower)
        got = list(read_messages(directory))
        assert lower <= len(got) <= upper, (cut, lower, upper)
        assert len(got) in {0, *(n for _, n in flushed)}  # whole chunks only
        assert [(m.topic, m.log_time_ns, m.data) for m in got] == payloads[: len(got)]
        if got:
            with RosbagsReader(directory) as reader:
                assert reader.message_count == len(got)
        else:
            assert report.files[0].action == "removed" and not list(directory.glob("*.mcap"))
        assert _metadata(directory)["message_count"] == len(got)
        before = _snapshot(directory)
        assert not recover(directory).changed  # idempotent
        assert _snapshot(directory) == before


def test_recover_refuses_a_bag_whose_writer_is_alive(tmp_path):
    with BagWriter(tmp_path / "live") as bag:
        bag.add_topic("/status", STRING, ros2msg_schema(STRING))
        bag.write("/status", T0, _string("alive"))
        with pytest.raises(BagInUseError):
            recover(tmp_path / "live")
    assert not recover(tmp_path / "live").changed


def test_idle_writer_hands_data_to_the_os_within_flush_seconds(tmp_path):
    flush_s = 0.2
    with BagWriter(tmp_path / "idle", flush_seconds=flush_s) as bag:
        bag.add_topic("/status", STRING, ros2msg_schema(STRING))
        path = bag.current_file
        size0 = path.stat().st_size
        bag.write("/status", T0, _string("only message"))
        written_at = time.monotonic()
        deadline = written_at + 5.0
        while path.stat().st_size == size0 and time.monotonic() < deadline:
            time.sleep(0.005)  # poll the file (the event), bounded
        delay = time.monotonic() - written_at
        assert path.stat().st_size > size0, "background flush never happened"
        assert delay <= flush_s + 0.3
        # A crash now loses nothing: recovering a copy of the live bag finds the message.
        copy = tmp_path / "copy" / "idle"
        shutil.copytree(bag.directory, copy)
        recover(copy)
        assert [m.data for m in read_messages(copy)] == [_string("only message")]


def test_writer_rejects_bad_arguments_and_states(tmp_path):
    with pytest.raises(ValueError, match="flush_seconds"):
        BagWriter(tmp_path / "a", flush_seconds=0)
    with pytest.raises(ValueError, match="split_seconds"):
        BagWriter(tmp_path / "a", split_seconds=-1.0)
    with pytest.raises(ValueError, match="rosbag2_version"):
        BagWriter(tmp_path / "a", rosbag2_version=7)
    with pytest.raises(ValueError, match="metadata"):
        BagWriter(tmp_path / "a", metadata={"x": object()})
    bag = BagWriter(tmp_path / "a")
    with pytest.raises(BagExistsError):
        BagWriter(tmp_path / "a")
    with pytest.raises(ValueError, match="name"):
        bag.add_topic("clock", CLOCK, ros2msg_schema(CLOCK))
    with pytest.raises(ValueError, match="type_name"):
        bag.add_topic("/clock", "rosgraph_msgs/Clock", ros2msg_schema(CLOCK))
    with pytest.raises(ValueError, match="qos"):
        bag.add_topic("/clock", CLOCK, ros2msg_schema(CLOCK), "- reliability: sometimes")
    bag.add_topic("/clock", CLOCK, ros2msg_schema(CLOCK))
    with pytest.raises(BagStateError):
        bag.write("/nope", T0, _clock(T0))
    with pytest.raises(ValueError):
        bag.write("/clock", -1, _clock(T0))
    with pytest.raises(TypeError):
        bag.write("/clock", T0, "not bytes")  # rejected before anything is encoded
    with pytest.raises(TypeError):
        bag.write("/clock", 1.5, _clock(T0))
    bag.write("/clock", T0, _clock(T0))
    bag.finish()
    bag.finish()  # idempotent
    with pytest.raises(BagStateError):
        bag.write("/clock", T0, _clock(T0))
    assert [m.data for m in read_messages(tmp_path / "a")] == [_clock(T0)]


# ----------------------------------------------------------------------------- kill -9
class _Lines:
    """Line reader on a pipe with a timeout (select + os.read, no blocking readline)."""

    def __init__(self, stream: Any) -> None:
        self._fd = stream.fileno()
        self._buffer = b""
        self.eof = False

    def next(self, timeout: float) -> str | None:
        deadline = time.monotonic() + timeout
        while b"\n" not in self._buffer:
            if self.eof:
                return None
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError("no output from the writer process")
            ready, _, _ = select.select([self._fd], [], [], remaining)
            if ready:
                chunk = os.read(self._fd, 65536)
                self.eof = not chunk
                self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode()


def test_kill_minus_9_writer_loses_at_most_the_last_second(tmp_path):
    directory = tmp_path / "killed"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, str(HELPERS / "bag_writer_proc.py"), str(directory),
         "--seconds", "30", "--split", "1.0", "--flush", "0.5"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
    )
    lines = _Lines(proc.stdout)
    last_k = -1
    try:
        ready = lines.next(timeout=30.0)
        assert ready is not None and ready.startswith("READY"), ready
        t0 = int(ready.split()[1])
        # Synchronise on the progress output: kill once 2.9 s are handed to the writer.
        # Flushes are phase-locked to the 1 s splits (a new file starts with a flush), so
        # 2.9 s (+ the checks below) lands late in a 0.5 s flush interval: near worst case.
        while True:
            line = lines.next(timeout=10.0)
            assert line is not None, proc.stderr.read().decode()
            _, k, t_k, _ = line.split()
            last_k = int(k)
            if int(t_k) - t0 >= 2_900_000_000:
                break
        # While it runs: recovery refuses, and the finalised files are readable already.
        with pytest.raises(BagInUseError):
            recover(directory)
        live = summary(directory)
        assert live.needs_recovery and len(live.files) >= 2 and live.message_count > 0
        with RosbagsReader(directory) as reader:  # may see a newer split than `live`
            assert sum(1 for _ in reader.messages()) == reader.message_count
            assert reader.message_count >= live.message_count
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    while (line := lines.next(timeout=5.0)) is not None:  # everything it reported before dying
        if line.startswith("PROGRESS"):
            last_k = max(last_k, int(line.split()[1]))
    t_last = t0 + last_k * bm.PERIOD_NS

    result = subprocess.run(
        [sys.executable, "-m", "spline_msgs_py.bag", "recover", str(directory), "--json"],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["changed"]

    ticks: dict[str, list[int]] = {topic: [] for topic in bm.TOPICS}
    for message in read_messages(directory):
        k = bm.tick_of(message.topic, message.log_time_ns, t0)
        assert message.data == bm.message_bytes(message.topic, k, t0), (message.topic, k)
        assert message.type_name == bm.TOPICS[message.topic][0]
        ticks[message.topic].append(k)
    losses = {}
    horizon = last_k - 1_000_000_000 // bm.PERIOD_NS  # newest tick that must survive
    for topic, got in ticks.items():
        every = 1 if topic != "/status" else bm.STATUS_EVERY
        assert got == list(range(0, len(got) * every, every)), f"{topic}: gap or duplicate"
        required = list(range(0, horizon + 1, every))  # every message with t <= t_last - 1 s
        assert got[: len(required)] == required, f"{topic}: lost data older than 1 s"
        # Nothing beyond what the process wrote: at most the ticks after its last report.
        assert got[-1] <= last_k + bm.REPORT_EVERY
        losses[topic] = (t_last - (t0 + got[-1] * bm.PERIOD_NS)) * 1e-9
    print(f"\nkill -9: last reported tick {last_k}, loss per topic [s]: "
          + ", ".join(f"{t}={v:.3f}" for t, v in losses.items()))

    counts = Counter({t: len(v) for t, v in ticks.items()})
    with RosbagsReader(directory) as reader:
        assert Counter({c.topic: c.msgcount for c in reader.connections}) == counts
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    assert _count_with_mcap(directory) == counts
    assert summary(directory).metadata["scenario"] == "kill_test"
    before = _snapshot(directory)
    assert not recover(directory).changed  # idempotent after the repair
    assert _snapshot(directory) == before


# ----------------------------------------------------------------------------- rosbag2 layouts
# What rosbag2 writes, from its sources (jazzy branch unless noted):
# rosbag2_storage/include/rosbag2_storage/yaml.hpp (convert<BagMetadata/TopicInformation/
# TopicMetadata/FileInformation>::encode), rosbag2_storage/src/rosbag2_storage/qos.cpp
# (convert<rclcpp::QoS>::encode, enum names from rmw_qos_*_policy_to_str from version 9),
# rosbag2_storage_mcap/src/mcap_storage.cpp (update_metadata: record "rosbag2" with the only key
# "serialized_metadata" = YAML::Dump of the encoded BagMetadata; create_topic: channel metadata
# "offered_qos_profiles" = serialize_rclcpp_qos_vector(profiles) with version 9, and
# "topic_type_hash" always), rosbag2_cpp/src/rosbag2_cpp/writers/sequential_writer.cpp
# (update_metadata when a file is opened and before it is closed). Humble and Iron write the
# record {"ROS_DISTRO": ...} instead; Humble's channels have no topic_type_hash.
JAZZY_BAG_KEYS = ["version", "storage_identifier", "duration", "starting_time", "message_count",
                  "topics_with_message_count", "compression_format", "compression_mode",
                  "relative_file_paths", "files", "custom_data", "ros_distro"]
HUMBLE_BAG_KEYS = JAZZY_BAG_KEYS[:10]
TOPIC_INFO_KEYS = ["topic_metadata", "message_count"]
JAZZY_TOPIC_KEYS = ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
FILE_KEYS = ["path", "starting_time", "duration", "message_count"]
QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions"]
RMW_NAMES = {  # rmw/src/qos_string_conversions.c, plus "unknown" (rosbag2 qos.cpp)
    "history": {"system_default", "keep_last", "keep_all", "unknown"},
    "reliability": {"system_default", "reliable", "best_effort", "best_available", "unknown"},
    "durability": {"system_default", "transient_local", "volatile", "best_available", "unknown"},
    "liveliness": {"system_default", "automatic", "manual_by_topic", "best_available", "unknown"},
}


def _is_uint(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _jazzy_decode_qos(profiles: Any, version: int) -> list[dict[str, Any]]:
    """convert<std::vector<rclcpp::QoS>>::decode: the reads and types rosbag2 Jazzy checks."""
    assert isinstance(profiles, list), profiles
    for p in profiles:
        assert list(p) == QOS_KEYS, list(p)
        as_numbers = _is_uint(p["history"]) and p["history"] <= 3  # rosbag2's format detection
        assert as_numbers == (version < 9), (version, p)
        for field, names in RMW_NAMES.items():
            assert (_is_uint(p[field]) if as_numbers else p[field] in names), (field, p[field])
        assert _is_uint(p["depth"]) and isinstance(p["avoid_ros_namespace_conventions"], bool)
        for field in ("deadline", "lifespan", "liveliness_lease_duration"):
            assert list(p[field]) == ["sec", "nsec"] and all(_is_uint(v) for v in p[field].values())
    return profiles


def _jazzy_decode(info: dict[str, Any]) -> None:
    """Every read of rosbag2 Jazzy's convert<BagMetadata>::decode, with the types it converts to."""
    version = info["version"]
    assert isinstance(version, int) and isinstance(info["storage_identifier"], str)
    assert list(info["duration"]) == ["nanoseconds"] and _is_uint(info["duration"]["nanoseconds"])
    assert list(info["starting_time"]) == ["nanoseconds_since_epoch"]
    assert _is_uint(info["starting_time"]["nanoseconds_since_epoch"]) and _is_uint(info["message_count"])
    for item in info["topics_with_message_count"]:
        assert list(item) == TOPIC_INFO_KEYS and _is_uint(item["message_count"])
        meta = item["topic_metadata"]
        assert all(isinstance(meta[k], str) for k in ("name", "type", "serialization_format"))
        qos = meta["offered_qos_profiles"]
        if version >= 9:
            _jazzy_decode_qos(qos, version)
        else:  # a string; to_rclcpp_qos_vector("") is no profile
            assert isinstance(qos, str)
            _jazzy_decode_qos(yaml.safe_load(qos) if qos else [], version)
        if version >= 7:
            assert isinstance(meta["type_description_hash"], str)
    assert all(isinstance(p, str) for p in info["relative_file_paths"])
    assert isinstance(info["compression_format"], str) and isinstance(info["compression_mode"], str)
    for f in info["files"]:
        assert list(f) == FILE_KEYS and isinstance(f["path"], str) and _is_uint(f["message_count"])
        assert _is_uint(f["starting_time"]["nanoseconds_since_epoch"]) and _is_uint(f["duration"]["nanoseconds"])
    if version >= 6:  # a null node iterates as an empty map
        custom = info["custom_data"]
        assert custom is None or all(isinstance(k, str) and isinstance(v, str) for k, v in custom.items())
    if version >= 8:
        assert isinstance(info["ros_distro"], str)


def _rosbag2_records(path: Path) -> list[dict[str, str]]:
    with open(path, "rb") as stream:
        return [dict(m.metadata) for m in make_reader(stream).iter_metadata() if m.name == "rosbag2"]


def _channels(path: Path) -> dict[str, dict[str, str]]:
    with open(path, "rb") as stream:
        return {c.topic: dict(c.metadata) for c in make_reader(stream).get_summary().channels.values()}


def test_v9_metadata_yaml_has_the_fields_of_jazzys_encoder_in_its_order(round_trip_bag):
    directory, _ = round_trip_bag
    info = _metadata(directory)
    assert list(info) == JAZZY_BAG_KEYS
    _jazzy_decode(info)
    for item in info["topics_with_message_count"]:
        assert list(item) == TOPIC_INFO_KEYS and list(item["topic_metadata"]) == JAZZY_TOPIC_KEYS
    assert [list(f) for f in info["files"]] == [FILE_KEYS] * len(info["files"])
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
           for t in info["topics_with_message_count"]}
    assert (qos["/clock"]["reliability"], qos["/plant/state"]["reliability"]) == ("best_effort", "reliable")
    # an empty custom_data is written as yaml-cpp writes a null node
    empty = directory.parent / "no_custom_data"
    with BagWriter(empty, rosbag2_version=9):
        pass
    assert "\n  custom_data: ~\n" in (empty / "metadata.yaml").read_text()
    assert _metadata(empty)["topics_with_message_count"] == []


def test_v9_files_embed_jazzys_serialized_metadata_record(round_trip_bag):
    directory, _ = round_trip_bag
    info = _metadata(directory)
    names = info["relative_file_paths"]
    assert len(names) >= 4
    for i, name in enumerate(names):
        records = _rosbag2_records(directory / name)
        # one when the file is opened, one when it is closed; only the key Jazzy writes
        assert [list(r) for r in records] == [["serialized_metadata"], ["serialized_metadata"]], name
        opened, closed = (yaml.safe_load(r["serialized_metadata"]) for r in records)
        for embedded in (opened, closed):
            assert "rosbag2_bagfile_information" not in embedded and list(embedded) == JAZZY_BAG_KEYS
            _jazzy_decode(embedded)
            assert (embedded["version"], embedded["ros_distro"]) == (9, "jazzy")
            assert embedded["custom_data"] == info["custom_data"]
        # opened: the files so far plus this one, still empty; closed: this file counted
        assert opened["relative_file_paths"] == names[:i + 1]
        assert opened["files"][:i] == info["files"][:i] and opened["files"][i]["message_count"] == 0
        assert closed["files"] == info["files"][:i + 1]
        assert closed["message_count"] == sum(f["message_count"] for f in info["files"][:i + 1])
        counts = {t["topic_metadata"]["name"]: t["message_count"] for t in closed["topics_with_message_count"]}
        assert sum(counts.values()) == closed["message_count"]
    # the record closing the last file is metadata.yaml itself
    assert yaml.safe_load(_rosbag2_records(directory / names[-1])[-1]["serialized_metadata"]) == info


def test_v9_channel_metadata_is_jazzys_qos_string_and_type_hash(round_trip_bag):
    directory, _ = round_trip_bag
    info = _metadata(directory)
    listed = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    for name in info["relative_file_paths"]:
        for topic, meta in _channels(directory / name).items():
            assert sorted(meta) == ["offered_qos_profiles", "topic_type_hash"]
            assert isinstance(meta["offered_qos_profiles"], str)  # channel metadata is text
            assert yaml.safe_load(meta["offered_qos_profiles"]) == listed[topic]["offered_qos_profiles"]
            assert meta["topic_type_hash"] == listed[topic]["type_description_hash"]
            assert meta["topic_type_hash"] == STORE_JAZZY.hash_rihs01(listed[topic]["type"])
    with RosbagsReader(directory) as reader:  # rosbags reads the v9 list and the hash
        for c in reader.connections:
            assert c.digest == listed[c.topic]["type_description_hash"]
            want = listed[c.topic]["offered_qos_profiles"][0]
            got = c.ext.offered_qos_profiles[0]
            assert (got.reliability.name.lower(), got.durability.name.lower(), got.history.name.lower(),
                    got.depth) == (want["reliability"], want["durability"], want["history"], want["depth"])


@pytest.mark.parametrize("version, distro", [(5, "humble"), (8, "iron")])
def test_v5_and_v8_bags_have_humbles_and_irons_layout_and_distro_record(tmp_path, version, distro):
    directory = tmp_path / f"v{version}"
    written = _write_round_trip_bag(directory, version=version)
    info = _metadata(directory)
    assert list(info) == (HUMBLE_BAG_KEYS if version == 5 else JAZZY_BAG_KEYS)
    _jazzy_decode(info)  # Jazzy reads the older versions too
    topic_keys = JAZZY_TOPIC_KEYS if version >= 7 else JAZZY_TOPIC_KEYS[:4]
    for item in info["topics_with_message_count"]:
        assert list(item["topic_metadata"]) == topic_keys
    if version == 8:
        assert info["ros_distro"] == distro and info["custom_data"]["scenario"] == "round_trip"
    for name in info["relative_file_paths"]:
        assert _rosbag2_records(directory / name) == [{"ROS_DISTRO": distro}]
        for meta in _channels(directory / name).values():
            assert sorted(meta) == (["offered_qos_profiles", "topic_type_hash"] if version >= 7
                                    else ["offered_qos_profiles"])
            assert isinstance(yaml.safe_load(meta["offered_qos_profiles"])[0]["history"], int)
    with RosbagsReader(directory) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == Counter(m["topic"] for m in written)


def test_recover_takes_version_distro_and_custom_data_from_a_rosbag2_record(tmp_path):
    # a bag as rosbag2 Jazzy leaves it after a crash: no metadata.yaml, no spline_stack records
    from mcap.writer import Writer

    from spline_msgs_py.bag.metadata import serialize_metadata

    directory = tmp_path / "jazzy_crash"
    directory.mkdir()
    embedded = {"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "duration": {"nanoseconds": 0},
        "starting_time": {"nanoseconds_since_epoch": 0}, "message_count": 0, "topics_with_message_count": [],
        "compression_format": "", "compression_mode": "", "relative_file_paths": ["jazzy_crash_0.mcap"],
        "files": [], "custom_data": {"operator": "ada", "run": "7"}, "ros_distro": "rolling"}}
    with open(directory / "jazzy_crash_0.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="rosbag2")
        writer.add_metadata("rosbag2", {"serialized_metadata": serialize_metadata(embedded)})
        schema = writer.register_schema(STRING, "ros2msg", ros2msg_schema(STRING).encode())
        channel = writer.register_channel("/chatter", "cdr", schema, {"offered_qos_profiles": "",
                                                                     "topic_type_hash": ""})
        for k in range(3):
            writer.add_message(channel, T0 + k, _string(f"hello {k}"), T0 + k, k)
        writer.finish()
    recover(directory)
    info = _metadata(directory)
    assert (info["version"], info["ros_distro"]) == (9, "rolling")
    assert info["custom_data"] == {"operator": "ada", "run": "7"} and info["message_count"] == 3


# ----------------------------------------------------------------------------- recorder node
def _recorder(bag: Path, *ros_args: str) -> subprocess.Popen[str]:
    from procs import isolated_env

    return subprocess.Popen(
        [sys.executable, "-m", "spline_stack.nodes.recorder_node", "--ros-args", "-p", f"bag:={bag}", *ros_args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=isolated_env())


@pytest.mark.parametrize("version", [5, 9])
def test_recorder_node_writes_the_rosbag2_version_parameter(tmp_path, version):
    bag = tmp_path / f"rec{version}"
    proc = _recorder(bag, "-p", f"rosbag2_version:={version}")
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 90
        line = ""
        while not line.startswith("READY") and time.monotonic() < deadline:
            ready, _, _ = select.select([proc.stdout], [], [], 1.0)
            line = proc.stdout.readline() if ready else line
            assert proc.poll() is None or line.startswith("READY"), proc.stderr.read() if proc.stderr else ""
        assert line.startswith("READY"), "recorder did not start"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    info = _metadata(bag)
    assert info["version"] == version
    _jazzy_decode(info)
    record = _rosbag2_records(bag / info["relative_file_paths"][0])
    if version == 5:
        assert list(info) == HUMBLE_BAG_KEYS and record == [{"ROS_DISTRO": "humble"}]
        assert all(isinstance(t["topic_metadata"]["offered_qos_profiles"], str)
                   for t in info["topics_with_message_count"])
        with RosbagsReader(bag) as reader:  # the Humble form is what older readers parse
            assert {c.topic for c in reader.connections} == {t["topic_metadata"]["name"]
                                                            for t in info["topics_with_message_count"]}
    else:
        assert list(info) == JAZZY_BAG_KEYS and [list(r) for r in record] == [["serialized_metadata"]] * 2
        from spline_msgs_py import topics

        hashes = {t["topic_metadata"]["type"]: t["topic_metadata"]["type_description_hash"]
                  for t in info["topics_with_message_count"]}
        assert set(hashes) == {s.msg_type_name for s in topics.TOPICS.values()}
        assert all(h == STORE_JAZZY.hash_rihs01(n) for n, h in hashes.items())


@pytest.mark.parametrize("value, must_contain", [
    ("7", ["rosbag2_version", "7", "(5, 8, 9)"]),
    ("9.0", ["rosbag2_version", "expected integer"]),
    ("nine", ["rosbag2_version", "expected integer"]),
])
def test_recorder_node_rejects_a_bad_rosbag2_version_at_start_up(tmp_path, value, must_contain):
    bag = tmp_path / "bad"
    proc = _recorder(bag, "-p", f"rosbag2_version:={value}")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "Traceback" not in err, err
    for text in must_contain:
        assert text in err, (text, err)
    assert not bag.exists()  # nothing written before the check
