"""Damaged and foreign bags: truncation, bit flips, broken metadata, other tools' MCAP files.

Properties (hypothesis draws the damage): reading a damaged bag raises a one-line
``BagError`` naming the file, never another exception and never wrong data; the command
lines exit non-zero in bounded time with one line on stderr and no traceback; nothing reads
into the input; ``recover`` either salvages every intact chunk (and reports what it lost) or
says it cannot, after which reading works or fails with one line.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.configuration import set_hypothesis_home_dir
from mcap.writer import Writer

from spline_msgs_py import topics
from spline_msgs_py.bag import (
    BagCrcError,
    BagError,
    BagForeignError,
    BagFormatError,
    BagNotFoundError,
    BagSchemaError,
    BagTopicError,
    BagTruncatedError,
    BagWriter,
    read_messages,
    recover,
    summary,
)
from spline_msgs_py.bag._scan import scan
from spline_msgs_py.bag.schemas import ros2msg_schema
from spline_msgs_py.convert import SignalLayout, encode_cdr
from spline_msgs_py.msg import schema_text
from spline_stack.analyze import load_recording

VENV_BIN = Path(sys.executable).parent
T0 = 1_700_000_000_000_000_000
TICKS, FLUSH_EVERY, PERIOD_NS = 200, 40, 10_000_000  # 5 chunks of 40 ticks x 3 topics
STATE = SignalLayout(("x.a", "x.b", "y.a"), ("m", "m/s", "m"))
REF = SignalLayout(("r.a",), ("m",))
CMD = SignalLayout(("u.f",), ("N",))
STACK = (topics.PLANT_STATE, topics.REFERENCE, topics.CONTROLLER_COMMAND)


def _messages() -> list[tuple[str, int, bytes]]:
    out = []
    for k in range(TICKS):
        t, tn = k * 0.01, T0 + k * PERIOD_NS
        out.append(("/plant/state", tn, encode_cdr(STATE, t, [np.sin(t), np.cos(t), np.sin(t)])))
        out.append(("/reference", tn, encode_cdr(REF, t, [0.5])))
        out.append(("/controller/command", tn + 1000, encode_cdr(CMD, t, [0.1 * k])))
    return out


MESSAGES = _messages()


def _write_stack_bag(directory: Path) -> None:
    """A small bag of the stack's three signal topics, 5 chunks, in one file."""
    with BagWriter(directory, split_seconds=None, flush_seconds=10.0, background=False,
                   metadata={"scenario": "faults", "mode": "sim"}) as bag:
        for spec in STACK:
            bag.add_topic(spec.name, spec.msg_type_name, schema_text(spec.msg_type_name))
        for i, (topic, t, data) in enumerate(MESSAGES):
            bag.write(topic, t, data)
            if i % (3 * FLUSH_EVERY) == 3 * FLUSH_EVERY - 1:
                bag.flush()


@pytest.fixture(scope="module")
def stack_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("faults") / "stack"
    _write_stack_bag(directory)
    return directory


def _data_file(directory: Path) -> Path:
    return next(directory.glob("*.mcap"))


def _tree_hash(directory: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(directory.rglob("*")):
        h.update(str(p.relative_to(directory)).encode())
        if p.is_file():
            h.update(p.read_bytes())
            h.update(str(p.stat().st_mtime_ns).encode())
    return h.hexdigest()


def _damaged_copy(source: Path, target: Path, cut: int | None = None,
                  flips: tuple[tuple[int, int], ...] = ()) -> Path:
    directory = target / source.name
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(source, directory)
    path = _data_file(directory)
    data = bytearray(path.read_bytes())
    for offset, bit in flips:
        data[offset % len(data)] ^= 1 << bit
    if cut is not None:
        data = data[:cut]
    path.write_bytes(bytes(data))
    return directory


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(list(args), capture_output=True, text=True, timeout=60, check=False)


def _assert_one_line_error(result: subprocess.CompletedProcess[str], code: int | None = None) -> str:
    assert result.returncode != 0, result.stdout
    if code is not None:
        assert result.returncode == code, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


def _read_all(directory: Path) -> list[tuple[str, int, bytes]]:
    summary(directory)
    return [(m.topic, m.log_time_ns, m.data) for m in read_messages(directory)]


# ----------------------------------------------------------------------------- in-process properties
SIZE_HINT = 40_000  # bytes; offsets are taken modulo the real size
# nothing of hypothesis's in the checkout (no example database, its caches in the temp folder)
set_hypothesis_home_dir(Path(tempfile.gettempdir()) / "spline_stack_hypothesis")
# derandomized: every run explores the same examples, so a CI failure reproduces;
# SPLINE_STACK_HYPOTHESIS_RANDOM=1 explores new ones (how the two explicit examples were found)
HYPOTHESIS = {"deadline": None, "database": None,
              "derandomize": not os.environ.get("SPLINE_STACK_HYPOTHESIS_RANDOM"),
              "suppress_health_check": [HealthCheck.function_scoped_fixture]}


@settings(max_examples=200, **HYPOTHESIS)
@given(offset=st.integers(0, SIZE_HINT), bit=st.integers(0, 7), truncate=st.booleans())
def test_any_single_fault_is_detected_and_named_by_the_reader(stack_bag, tmp_path, offset, bit, truncate):
    size = _data_file(stack_bag).stat().st_size
    if truncate:
        directory = _damaged_copy(stack_bag, tmp_path / "c", cut=offset % size)
    else:
        directory = _damaged_copy(stack_bag, tmp_path / "c", flips=((offset % size, bit),))
    before = _tree_hash(directory)
    with pytest.raises(BagError) as info:
        _read_all(directory)
    with pytest.raises(BagError):  # the path of `spline-stack analyze`
        load_recording(directory)
    message = str(info.value)
    assert "\n" not in message and _data_file(directory).name in message
    if truncate:
        assert isinstance(info.value, BagTruncatedError)
    assert _tree_hash(directory) == before  # reading never writes


def test_truncation_at_every_chunk_boundary_and_inside_each_record(stack_bag, tmp_path):
    path = _data_file(stack_bag)
    result = scan(path)
    assert result.clean and len(result.chunks) == TICKS // FLUSH_EVERY
    cuts = {0, 4, 8, 9, 30}
    for chunk in result.chunks:
        cuts |= {chunk.offset - 1, chunk.offset, chunk.offset + 5, chunk.offset + chunk.length - 1,
                 chunk.offset + chunk.length}
    cuts |= {result.data_end or 0, path.stat().st_size - 8, path.stat().st_size - 1}
    per_chunk = 3 * FLUSH_EVERY
    for cut in sorted(cuts):
        directory = _damaged_copy(stack_bag, tmp_path / "t", cut=cut)
        with pytest.raises(BagTruncatedError, match="truncated"):
            _read_all(directory)
        report = recover(directory)
        complete = sum(1 for c in result.chunks if c.offset + c.length <= cut)
        got = list(read_messages(directory)) if report.message_count else []
        assert len(got) == complete * per_chunk, cut
        assert [(m.topic, m.log_time_ns, m.data) for m in got] == sorted(
            MESSAGES[: complete * per_chunk], key=lambda m: m[1])
        assert (directory / f"{path.name}.orig").exists() == (cut > 8)


@settings(max_examples=60, **HYPOTHESIS)
@given(flips=st.lists(st.tuples(st.integers(0, SIZE_HINT), st.integers(0, 7)), min_size=1, max_size=3))
# found by this test: the first chunk's header and DataEnd's length field flipped, so the
# channel definitions survive only in the summary, which the damaged length had moved
@example(flips=[(774, 0), (25550, 0)])
@example(flips=[(774, 0), (25562, 0)])
def test_recover_salvages_every_intact_chunk_after_bit_flips(stack_bag, tmp_path, flips):
    size = _data_file(stack_bag).stat().st_size
    flips = tuple((o % size, b) for o, b in flips)
    directory = _damaged_copy(stack_bag, tmp_path / "f", flips=flips)
    original = _data_file(directory).read_bytes()
    clean = scan(_data_file(stack_bag))
    if original == _data_file(stack_bag).read_bytes():  # the flips cancelled out
        assert not recover(directory).changed
        return
    # the chunks no flip touched, whose framing is intact before them, must all survive
    hit = {c.offset for c in clean.chunks if any(c.offset <= o < c.offset + c.length for o, _ in flips)}
    try:
        report = recover(directory)
    except BagFormatError as exc:  # e.g. the leading magic destroyed: refused, nothing written
        assert "\n" not in str(exc)
        assert _data_file(directory).read_bytes() == original
        return
    name = _data_file(stack_bag).name
    backup = directory / f"{name}.orig"
    assert backup.read_bytes() == original  # the damaged original is kept
    f = report.files[0]
    assert f.action in ("repaired", "removed") and f.problems
    try:
        got = _read_all(directory) if f.action == "repaired" else []
    except BagError as exc:
        raise AssertionError(f"recovered bag does not read: {exc}") from None
    expected = [m for i, m in enumerate(MESSAGES) if clean.chunks[i // (3 * FLUSH_EVERY)].offset not in hit]
    assert set(got) <= set(MESSAGES)  # never a changed message
    framing_intact = not any(o < (clean.data_end or 0) and not any(
        c.offset + 9 <= o < c.offset + c.length for c in clean.chunks) for o, _ in flips)
    # the channel definitions live in the first chunk and in the summary: with both hit, the
    # messages of intact chunks cannot be given a topic, and the report must say so instead
    definitions_lost = clean.chunks[0].offset in hit and any(o >= (clean.data_end or 0) for o, _ in flips)
    if framing_intact and definitions_lost and not set(expected) <= set(got):
        assert any(item.offset == -1 and "channel definition" in item.reason for item in f.lost), f.lost
    elif framing_intact:
        assert set(expected) <= set(got)  # every chunk no flip touched is salvaged
    lost_known = f.lost_messages
    if lost_known is not None and framing_intact and not definitions_lost:
        assert lost_known == len(MESSAGES) - len(got)
    for item in f.lost:
        if item.start_ns is not None and item.counts is not None and item.offset in hit:
            times = [m[1] for i, m in enumerate(MESSAGES)
                     if clean.chunks[i // (3 * FLUSH_EVERY)].offset == item.offset]
            assert (item.start_ns, item.end_ns) == (min(times), max(times))
    before = _tree_hash(directory)
    assert not recover(directory).changed  # idempotent
    assert _tree_hash(directory) == before


# ----------------------------------------------------------------------------- command lines
@settings(max_examples=25, **HYPOTHESIS)
@given(offset=st.integers(0, SIZE_HINT), bit=st.integers(0, 7), truncate=st.booleans())
def test_bag_info_on_a_damaged_bag_prints_one_line_and_changes_nothing(stack_bag, tmp_path, offset, bit,
                                                                        truncate):
    size = _data_file(stack_bag).stat().st_size
    kw = {"cut": offset % size} if truncate else {"flips": ((offset % size, bit),)}
    directory = _damaged_copy(stack_bag, tmp_path / "cli", **kw)
    before = _tree_hash(directory)
    line = _assert_one_line_error(_run(sys.executable, "-m", "spline_msgs_py.bag", "info", str(directory)), 1)
    assert _data_file(directory).name in line
    assert _tree_hash(directory) == before


@pytest.mark.parametrize("where", ["cut_in_chunk", "flip_in_chunk", "flip_in_chunk_length", "flip_in_summary"])
def test_analyze_on_a_damaged_bag_prints_one_line_and_changes_nothing(stack_bag, tmp_path, where):
    result = scan(_data_file(stack_bag))
    chunk = result.chunks[2]
    kw = {
        "cut_in_chunk": {"cut": chunk.offset + chunk.length // 2},
        "flip_in_chunk": {"flips": ((chunk.offset + chunk.length - 10, 0),)},
        "flip_in_chunk_length": {"flips": ((chunk.offset + 6, 2),)},
        "flip_in_summary": {"flips": ((result.data_end + 30, 1),)},
    }[where]
    directory = _damaged_copy(stack_bag, tmp_path / "an", **kw)
    before = _tree_hash(directory)
    line = _assert_one_line_error(_run(str(VENV_BIN / "spline-stack"), "analyze", str(directory),
                                       "--out", str(tmp_path / "out")), 1)
    assert _data_file(directory).name in line
    expected = {"cut_in_chunk": "truncated", "flip_in_chunk": "chunk CRC mismatch",
                "flip_in_chunk_length": f"chunk at byte {chunk.offset}", "flip_in_summary": "summary"}[where]
    assert expected in line
    assert _tree_hash(directory) == before
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("case", ["missing", "empty", "garbage_yaml", "binary_yaml", "no_topics_yaml",
                                  "text_file"])
def test_cli_on_missing_or_garbage_input_prints_one_line(stack_bag, tmp_path, case):
    directory = tmp_path / "bag"
    if case != "missing":
        shutil.copytree(stack_bag, directory) if case != "empty" else directory.mkdir()
    meta = directory / "metadata.yaml"
    if case == "garbage_yaml":
        meta.write_text("rosbag2_bagfile_information: [\n  {")
    elif case == "binary_yaml":
        meta.write_bytes(bytes(range(256)))
    elif case == "no_topics_yaml":
        meta.write_text("rosbag2_bagfile_information:\n  relative_file_paths: [stack_0.mcap]\n"
                        "  topics_with_message_count: [{message_count: 3}]\n")
    target = directory / "metadata.yaml" if case == "text_file" else directory
    before = _tree_hash(directory) if directory.exists() else None
    code = 2 if case in ("missing", "text_file") else 1
    line = _assert_one_line_error(_run(str(VENV_BIN / "spline-stack"), "analyze", str(target),
                                       "--out", str(tmp_path / "out")), code)
    assert str(directory) in line
    _assert_one_line_error(_run(str(VENV_BIN / "spline-stack"), "bag", "info", str(target)),
                           code if case != "empty" else 1)
    assert (_tree_hash(directory) if directory.exists() else None) == before


def test_cli_recover_of_a_bit_flipped_bag_reports_the_loss_and_analyze_then_works(stack_bag, tmp_path):
    path = _data_file(stack_bag)
    second = scan(path).chunks[1]
    directory = _damaged_copy(stack_bag, tmp_path / "r", flips=((second.offset + second.length - 10, 3),))
    line = _assert_one_line_error(_run(str(VENV_BIN / "spline-stack"), "analyze", str(directory),
                                       "--out", str(tmp_path / "out")), 1)
    assert "chunk CRC mismatch" in line and f"byte {second.offset}" in line
    result = _run(str(VENV_BIN / "spline-stack"), "bag", "recover", str(directory))
    assert result.returncode == 0, result.stderr
    assert "with losses" in result.stdout and "/plant/state: 40" in result.stdout
    t1, t2 = T0 + FLUSH_EVERY * PERIOD_NS, T0 + (2 * FLUSH_EVERY - 1) * PERIOD_NS + 1000
    assert f"log time {t1}..{t2} ns" in result.stdout
    out = _run(str(VENV_BIN / "spline-stack"), "analyze", str(directory), "--out", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    assert '"/plant/state": 160' in out.stdout


# ----------------------------------------------------------------------------- foreign and other bags
def _foreign_folder(directory: Path) -> None:
    directory.mkdir(parents=True)
    with open(directory / "capture.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="protobuf-demo", library="other-tool 1.0")
        schema = writer.register_schema("Point", "jsonschema", b"{}")
        channel = writer.register_channel("/points", "json", schema)
        for k in range(5):
            writer.add_message(channel, T0 + k, b'{"x": 1}', T0 + k)
        writer.finish()


def test_recover_refuses_a_foreign_mcap_folder_unless_forced(tmp_path):
    directory = tmp_path / "capture"
    _foreign_folder(directory)
    before = _tree_hash(directory)
    with pytest.raises(BagForeignError, match="protobuf-demo"):
        recover(directory)
    assert _tree_hash(directory) == before
    line = _assert_one_line_error(_run(str(VENV_BIN / "spline-stack"), "bag", "recover", str(directory)), 1)
    assert "not a bag of ours" in line and "--force" in line
    assert _tree_hash(directory) == before and not (directory / "metadata.yaml").exists()
    report = recover(directory, force=True)
    assert report.metadata_rewritten and report.message_count == 5
    assert summary(directory).topics["/points"].message_count == 5


def test_recover_refuses_a_folder_of_unnamed_mcap_files_without_metadata(tmp_path):
    directory = tmp_path / "plain"
    directory.mkdir()
    (directory / "notes.mcap").write_bytes(b"\x89MCAP0\r")  # no header to tell whose it is
    with pytest.raises(BagForeignError):
        recover(directory)
    assert sorted(p.name for p in directory.iterdir()) == ["notes.mcap"]


def test_a_rosbag2_bag_with_other_topics_gets_the_topics_it_has(tmp_path):
    directory = tmp_path / "other"
    with BagWriter(directory, background=False) as bag:
        bag.add_topic("/foo", "std_msgs/msg/String", ros2msg_schema("std_msgs/msg/String"))
        bag.write("/foo", T0, b"\x00\x01\x00\x00\x04\x00\x00\x00abc\x00")
    with pytest.raises(BagTopicError) as info:
        load_recording(directory)
    assert str(info.value) == f"{directory}: no /plant/state; topics present: /foo (std_msgs/msg/String)"
    line = _assert_one_line_error(_run(str(VENV_BIN / "spline-stack"), "analyze", str(directory),
                                       "--out", str(tmp_path / "out")), 1)
    assert line.endswith("topics present: /foo (std_msgs/msg/String)")


def test_a_stack_topic_with_another_type_is_a_foreign_schema(tmp_path):
    directory = tmp_path / "foreign_schema"
    with BagWriter(directory, background=False) as bag:
        bag.add_topic("/plant/state", "std_msgs/msg/String", ros2msg_schema("std_msgs/msg/String"))
        bag.write("/plant/state", T0, b"\x00\x01\x00\x00\x04\x00\x00\x00abc\x00")
    with pytest.raises(BagSchemaError, match="/plant/state has type std_msgs/msg/String, expected "
                                             "std_msgs/msg/Float64MultiArray"):
        load_recording(directory)


def test_an_mcap_file_path_is_read_as_that_file(stack_bag, tmp_path):
    path = _data_file(stack_bag)
    assert summary(path).message_count == len(MESSAGES)
    assert [(m.topic, m.log_time_ns, m.data) for m in read_messages(path)] == sorted(
        MESSAGES, key=lambda m: m[1])
    rec = load_recording(path)
    assert rec.counts["/plant/state"] == TICKS and rec.metadata["scenario"] == "faults"
    result = _run(sys.executable, "-m", "spline_msgs_py.bag", "info", str(path))
    assert result.returncode == 0 and f"messages: {len(MESSAGES)}" in result.stdout
    line = _assert_one_line_error(_run(sys.executable, "-m", "spline_msgs_py.bag", "recover", str(path)), 2)
    assert "is a file; pass its folder" in line
    with pytest.raises(BagNotFoundError):
        summary(tmp_path / "nothing.mcap")


def test_crc_error_names_the_chunk_and_the_file(stack_bag, tmp_path):
    chunk = scan(_data_file(stack_bag)).chunks[2]
    directory = _damaged_copy(stack_bag, tmp_path / "crc", flips=((chunk.offset + chunk.length - 10, 0),))
    with pytest.raises(BagCrcError, match=f"chunk at byte {chunk.offset}: chunk CRC mismatch"):
        summary(directory)


@pytest.mark.parametrize("where", ["message_index_length", "chunk_record_length"])
def test_a_flipped_length_field_loses_no_chunk(stack_bag, tmp_path, where):
    result = scan(_data_file(stack_bag))
    chunk = result.chunks[1]
    offset = chunk.offset + chunk.length + 5 if where == "message_index_length" else chunk.offset + 3
    directory = _damaged_copy(stack_bag, tmp_path / "len", flips=((offset, 6),))
    with pytest.raises(BagError):
        _read_all(directory)
    report = recover(directory)
    f = report.files[0]
    assert f.action == "repaired" and f.problems and f.lost == () and f.lost_messages == 0
    assert "nothing lost" in report.describe()
    assert sorted(_read_all(directory)) == sorted(MESSAGES)
