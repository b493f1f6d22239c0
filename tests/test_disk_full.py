"""Disk full and I/O errors: nothing is lost without a line saying so.

* The bag writer on a file that fails with ``ENOSPC`` after N bytes: one error type
  (:class:`~spline_msgs_py.bag.writer.BagWriteError`), nothing written after it, and every
  message it reports as saved is in the bag after ``recover``, in order, unchanged.
* The logger and the standard streams on ``/dev/full``: records are dropped and counted,
  the caller goes on.
* A whole run on a 3 MB tmpfs holding the bag and the logs (root only; skipped with the
  reason otherwise): the recorder reports "disk full at t = ...", the plant completes its
  run and reports, the bag recovers up to the failure, no traceback in any log.
"""
from __future__ import annotations

import errno
import io
import json
import os
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest

from spline_msgs_py.bag import BagWriter, read_messages, recover, summary
from spline_msgs_py.bag import writer as writer_mod
from spline_msgs_py.bag.schemas import ros2msg_schema
from spline_msgs_py.bag.writer import BagWriteError
from spline_msgs_py.runtime import _log

STRING = "std_msgs/msg/String"
T0 = 1_700_000_000_000_000_000
PERIOD_NS = 10_000_000  # 100 Hz log time


class _Disk:
    """A disk with ``left`` bytes free, shared by every file opened on it."""

    def __init__(self, left: int) -> None:
        self.left = left

    def open(self, path: Path) -> io.BufferedWriter:
        disk = self

        class FullFile(io.FileIO):
            def write(self, b) -> int:  # noqa: ANN001
                if disk.left <= 0:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
                n = super().write(memoryview(b)[: disk.left])
                disk.left -= n
                return n

        return io.BufferedWriter(FullFile(path, "xb"))


def _cdr_string(text: str) -> bytes:
    raw = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + len(raw).to_bytes(4, "little") + raw


def _payloads(n: int) -> list[bytes]:
    rng = np.random.default_rng(7)
    return [_cdr_string(f"{i}:" + rng.bytes(60).hex()) for i in range(n)]


@pytest.mark.parametrize("budget", [6_000, 40_000, 150_000])
def test_writer_disk_full_one_error_and_a_recoverable_prefix(tmp_path, monkeypatch, budget):
    disk = _Disk(budget)
    monkeypatch.setattr(writer_mod, "_open_data_file", disk.open)
    bag_dir = tmp_path / "bag"
    payloads = _payloads(20_000)
    bag = BagWriter(bag_dir, split_seconds=2.0, flush_seconds=10.0, background=False)
    bag.add_topic("/status", STRING, ros2msg_schema(STRING))
    failure = None
    written = 0
    for i, data in enumerate(payloads):
        try:
            bag.write("/status", T0 + i * PERIOD_NS, data)
            written += 1
            if i % 25 == 24:
                bag.flush()
        except BagWriteError as exc:
            failure = exc
            break
    assert failure is not None, "the disk never filled"
    assert isinstance(failure, OSError) and failure.errno == errno.ENOSPC and failure.disk_full
    assert "disk full" in str(failure) and "\n" not in str(failure)
    assert bag.failure is failure
    # nothing more is written, and every call says so with the same error
    left = disk.left
    with pytest.raises(BagWriteError):
        bag.write("/status", T0 + written * PERIOD_NS, payloads[written])
    with pytest.raises(BagWriteError):
        bag.flush()
    with pytest.raises(BagWriteError):
        bag.finish()
    bag.finish()  # idempotent, quiet
    assert disk.left == left
    saved, last = bag.saved("/status")
    assert 0 < saved <= written
    assert last == payloads[saved - 1]

    recover(bag_dir)  # the lock is released: recover may run
    got = [m.data for m in read_messages(bag_dir, ["/status"])]
    assert len(got) >= saved  # every saved message is there ...
    assert got == payloads[: len(got)]  # ... in order, unchanged, nothing invented
    assert len(got) <= written
    assert summary(bag_dir).topics["/status"].message_count == len(got)


def test_writer_disk_full_at_creation(tmp_path, monkeypatch):
    monkeypatch.setattr(writer_mod, "_open_data_file", _Disk(100).open)
    with pytest.raises(BagWriteError, match="disk full while creating the bag"):
        BagWriter(tmp_path / "bag", background=False)
    # the directory lock was released: a new writer (on a real file) may take the folder over
    monkeypatch.setattr(writer_mod, "_open_data_file", _Disk(10**7).open)
    (tmp_path / "bag" / "bag_0.mcap").unlink()
    (tmp_path / "bag" / "metadata.yaml").unlink()
    BagWriter(tmp_path / "bag", background=False).finish()


def test_writer_other_io_error_is_not_called_disk_full(tmp_path, monkeypatch):
    def eio_open(path: Path):
        class EioFile(io.FileIO):
            def write(self, b) -> int:  # noqa: ANN001
                if self.tell() > 2000:
                    raise OSError(errno.EIO, os.strerror(errno.EIO), str(path))
                return super().write(b)

        return io.BufferedWriter(EioFile(path, "xb"), buffer_size=256)

    monkeypatch.setattr(writer_mod, "_open_data_file", eio_open)
    bag = BagWriter(tmp_path / "bag", background=False, flush_seconds=10.0)
    bag.add_topic("/status", STRING, ros2msg_schema(STRING))
    with pytest.raises(BagWriteError, match="I/O error") as info:
        for i, data in enumerate(_payloads(5000)):
            bag.write("/status", T0 + i * PERIOD_NS, data)
            bag.flush()
    assert info.value.errno == errno.EIO and not info.value.disk_full
    with pytest.raises(BagWriteError):
        bag.finish()


# ------------------------------------------------------------------ logging on a full disk
def test_logger_drops_and_counts_records_on_a_full_stream():
    full = open("/dev/full", "w", buffering=1)  # noqa: SIM115 - every write fails with ENOSPC
    before = _log.dropped_records()
    old = sys.stderr
    sys.stderr = full
    try:
        log = _log.Logger("disk_full_test")
        for i in range(5):
            log.info(f"record {i}")  # must not raise
        print("a line", file=sys.stderr)  # a plain print fails: what the node wrapper is for
    except OSError:
        pass
    finally:
        sys.stderr = old
        try:
            full.close()
        except OSError:
            pass
    assert _log.dropped_records() - before == 5


def test_node_process_survives_a_full_stderr_and_stdout():
    """A program whose stdout and stderr are /dev/full: protected streams let it finish."""
    code = (
        "import sys\n"
        "from spline_msgs_py.runtime import _log\n"
        "_log.protect_std_streams()\n"
        "log = _log.Logger('n')\n"
        "for i in range(100):\n"
        "    log.warn(f'w {i}')\n"
        "    print('report', i, flush=True)\n"
        "print('x', file=sys.stderr, flush=True)\n"
        "open(sys.argv[1], 'w').write(f'{_log.dropped_records()} {_log.dropped_writes()}')\n"
    )
    out = Path(f"/tmp/disk_full_{uuid.uuid4().hex}.txt")
    try:
        with open("/dev/full", "w") as full:
            proc = subprocess.run([sys.executable, "-c", code, str(out)], stdout=full, stderr=full,
                                  timeout=60, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        assert proc.returncode == 0
        records, writes = map(int, out.read_text().split())
        assert records == 100  # every log record dropped and counted
        assert writes >= 101  # every print (a print is one or more writes and a flush)
    finally:
        out.unlink(missing_ok=True)


# ------------------------------------------------------------------ a whole run on a full disk
SCN = "intro_spline_adaptive"
TMPFS_SIZE = "3m"
FREE_AT_START = 400_000  # bytes left free by a filler file, so that the run fills the disk early


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs (root only), filled up to FREE_AT_START bytes; unmounted afterwards."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={TMPFS_SIZE}", "tmpfs", str(mnt)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        reason = f"cannot mount a tmpfs here: {(proc.stderr or proc.stdout).strip() or proc.returncode}"
        print(reason)
        pytest.skip(reason)
    try:
        st = os.statvfs(mnt)
        free = st.f_bavail * st.f_frsize
        with open(mnt / "filler", "wb") as f:
            f.write(b"\0" * max(0, free - FREE_AT_START))
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


@pytest.fixture
def dds_env(monkeypatch):
    """Own domain (30..89: a range the other stack tests do not use), loopback only."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(30 + (os.getpid() + int.from_bytes(os.urandom(2), "little")) % 60))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    monkeypatch.setenv("SPLINE_STACK_DDS", "loopback")
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)


def _sample_times(bag: Path) -> np.ndarray:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    return np.array([store.deserialize_cdr(m.data, "std_msgs/msg/Float64MultiArray").data[0]
                     for m in read_messages(bag, ["/plant/state"])])


def test_a_run_that_fills_the_disk_loses_nothing_silently(small_disk, dds_env):
    from spline_stack.launch import launch

    bag, logs = small_disk / "bag", small_disk / "logs"
    duration, dt = 15.0, 0.001
    procs: list = []
    res = launch(SCN, mode="lockstep", duration=duration, bag=bag, log_dir=logs, startup_timeout=60.0,
                 on_started=lambda ps: procs.append(ps))
    assert os.statvfs(small_disk).f_bavail * os.statvfs(small_disk).f_frsize < 16_384, "the disk never filled"
    assert all(p.proc.returncode is not None for p in procs[0]), "a node outlived the launch"
    # the plant completed its run and reported it
    assert res["returncodes"]["plant"] == 0, res
    assert res["plant"] is not None and res["plant"]["steps"] == round(duration / dt), res["plant"]
    # the recorder said why in its final report, which the launcher shows, and exited 1
    rec = next(p for p in procs[0] if p.name == "recorder")
    assert res["returncodes"]["recorder"] == 1, (res, rec.output[-5:])
    why = res["failed"].get("recorder", "")
    assert "disk full at t = " in why, (res, rec.output[-5:])
    t_fail = float(why.split("disk full at t = ")[1].split(" s")[0])
    assert 0.0 < t_fail < duration
    final = json.loads(next(line for line in reversed(rec.output) if line.startswith("{")))
    assert final["error"] == f"disk full at t = {t_fail:.1f} s"
    dropped = final["recorder_dropped"]
    assert dropped["/plant/state"] > 0  # the run went on after the failure: counted, not written
    assert final["recorder_done"]["/plant/state"] + dropped["/plant/state"] == res["plant"]["states_published"]
    # no traceback in any log (whatever reached them before the disk filled)
    for log in logs.glob("*.log"):
        assert "Traceback" not in log.read_text(errors="replace"), log
    # the bag recovers and holds the run, without a gap, from t = 0 up to the failure
    (small_disk / "filler").unlink()  # room for the repair
    recover(bag)
    s = summary(bag)
    t = _sample_times(bag)
    assert s.topics["/plant/state"].message_count == len(t) >= final["recorder_done"]["/plant/state"] > 0
    assert t[0] == 0.0 and np.allclose(np.diff(t), dt)
    assert t[-1] >= t_fail - 0.05 - 1e-9  # the reported time is in the bag (printed to 0.1 s)
    print(f"disk full: launcher says {why!r}; recorded {final['recorder_done']['/plant/state']} states, "
          f"dropped {dropped['/plant/state']}; after recover the bag holds t = {t[0]:.3f} .. {t[-1]:.3f} s "
          f"({len(t)} states); plant ran {res['plant']['steps']} steps")
