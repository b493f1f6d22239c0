"""Internal: a record-by-record scan of one MCAP file that survives any damage.

:func:`scan` walks the file from the leading magic to the trailing one, checks every length
field against the file and against the record's own fields, decompresses every chunk and
checks its CRC, checks the data-section and summary CRCs, and never raises on bad bytes: what
it finds is in :class:`FileScan` (the good chunks, the bad ones, the regions where the framing
was lost and found again, and :attr:`FileScan.problems` in file order).

Framing: a record is ``opcode (u8), length (u64), body``. When a length field is implausible
(runs past the end of a finalised file, or the next opcode is not an MCAP one), the scan
resynchronises at the next offset holding a complete chunk record whose CRC checks (a chunk
whose two length fields disagree is also accepted under the one that makes its CRC check), or
a ``DataEnd`` record. Everything between is a lost region. A record running past the end of a
file that does not end with a footer and the magic is the cut of an unfinished file
(truncation), not damage.

Used by the reader (:func:`verify`: the first problem as an exception, before any message is
used) and by :func:`~spline_msgs_py.bag.recover` (every message of every good chunk).
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BagCorruptError, BagCrcError, BagFormatError, BagTruncatedError

__all__ = ["MCAP_MAGIC", "ChunkScan", "FileScan", "Problem", "scan", "verify"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX = 1, 2, 3, 4, 5, 6, 7
_CHUNK_INDEX, _ATTACHMENT, _ATTACHMENT_INDEX, _STATISTICS, _METADATA = 8, 9, 10, 11, 12
_METADATA_INDEX, _SUMMARY_OFFSET, _DATA_END = 13, 14, 15
_KNOWN = frozenset(range(1, 16))
_FOOTER_SIZE = 9 + 20
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4 + 8  # chunk body without the compression string and records
_MAX_UNCOMPRESSED = 1 << 30  # refuse to inflate a (damaged) chunk claiming more than 1 GiB


class _Bad(BagCorruptError):
    """A record body that does not parse (internal: the scan catches it)."""


class _Cursor:
    """Bounded little-endian reader over ``buf[pos:end]``; raises :class:`_Bad` past ``end``."""

    __slots__ = ("buf", "pos", "end")

    def __init__(self, buf: bytes, pos: int, end: int) -> None:
        self.buf, self.pos, self.end = buf, pos, end

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > self.end:
            raise _Bad(f"field of {n} bytes runs past its record")
        out = self.buf[self.pos : self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return int.from_bytes(self.take(2), "little")

    def u32(self) -> int:
        return int.from_bytes(self.take(4), "little")

    def u64(self) -> int:
        return int.from_bytes(self.take(8), "little")

    def string(self) -> str:
        try:
            return self.take(self.u32()).decode("utf-8")
        except UnicodeDecodeError:
            raise _Bad("string is not UTF-8") from None

    def str_map(self) -> dict[str, str]:
        n = self.u32()
        end = self.pos + n
        if end > self.end:
            raise _Bad("map runs past its record")
        out: dict[str, str] = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        if self.pos != end:
            raise _Bad("map length disagrees with its entries")
        return out


@dataclass(frozen=True)
class Problem:
    """One finding: ``kind`` in {"truncated", "crc", "corrupt"}, byte ``offset``, ``text``."""

    kind: str
    offset: int
    text: str


@dataclass(frozen=True)
class SchemaRec:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelRec:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class MessageRec:
    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class ChunkScan:
    """One chunk record: where, its time range, whether it is good, what it held.

    ``index_counts`` are per-channel message counts from the message index records that
    follow the chunk (``None`` when none survived); ``records`` (schemas, channels, messages in
    file order) only when scanned with ``messages=True`` and the chunk is good.
    """

    offset: int
    length: int
    start_ns: int | None
    end_ns: int | None
    ok: bool
    problem: str = ""
    index_counts: dict[int, int] | None = None
    records: list[SchemaRec | ChannelRec | MessageRec] = field(default_factory=list)


@dataclass(frozen=True)
class IndexedChunk:
    """A chunk as the summary's chunk index describes it (times, message index offsets)."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    message_index_offsets: dict[int, int]


@dataclass
class FileScan:
    """Everything :func:`scan` found in one file."""

    path: Path
    size: int
    is_mcap: bool = True
    profile: str | None = None
    library: str | None = None
    schemas: dict[int, SchemaRec] = field(default_factory=dict)  # data section + good chunks
    channels: dict[int, ChannelRec] = field(default_factory=dict)
    summary_schemas: dict[int, SchemaRec] = field(default_factory=dict)
    summary_channels: dict[int, ChannelRec] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    chunks: list[ChunkScan] = field(default_factory=list)
    indexed_chunks: list[IndexedChunk] = field(default_factory=list)
    lost_regions: list[tuple[int, int]] = field(default_factory=list)  # [start, end) bytes
    problems: list[Problem] = field(default_factory=list)
    truncated_at: int | None = None  # offset of the cut record (unfinished file)
    data_end: int | None = None
    finalised: bool = False  # footer and trailing magic found and consistent
    summary_ok: bool = False  # summary section parsed and its CRC (if any) matched
    messages_outside_chunks: list[MessageRec] = field(default_factory=list)

    @property
    def clean(self) -> bool:
        """No problem at all: a finalised file every check passed."""
        return not self.problems and self.finalised

    def problem(self, kind: str, offset: int, text: str) -> None:
        self.problems.append(Problem(kind, offset, text))

    def channel(self, channel_id: int) -> ChannelRec | None:
        """A channel definition from the data section, else from the summary."""
        return self.channels.get(channel_id) or self.summary_channels.get(channel_id)

    def schema(self, schema_id: int) -> SchemaRec | None:
        return self.schemas.get(schema_id) or self.summary_schemas.get(schema_id)


def _schema(c: _Cursor) -> SchemaRec:
    sid = c.u16()
    name = c.string()
    encoding = c.string()
    return SchemaRec(sid, name, encoding, c.take(c.u32()))


def _channel(c: _Cursor) -> ChannelRec:
    cid = c.u16()
    sid = c.u16()
    topic = c.string()
    encoding = c.string()
    return ChannelRec(cid, sid, topic, encoding, c.str_map())


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if size > _MAX_UNCOMPRESSED:
        raise _Bad(f"claims {size} uncompressed bytes")
    try:
        if compression == "":
            out = payload
        elif compression == "zstd":
            import zstandard

            out = zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
        elif compression == "lz4":
            import lz4.frame

            out = lz4.frame.decompress(payload)
        else:
            raise _Bad(f"unknown compression {compression[:16]!r}")
    except _Bad:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd/lz4 raise their own error types
        raise _Bad(f"{compression} decompression failed ({type(exc).__name__}: {exc})") from None
    if len(out) != size:
        raise _Bad(f"inflates to {len(out)} bytes, its header says {size}")
    return out


def _chunk_body(data: bytes, body: int, length: int, records_length: int | None = None):
    """Parse a chunk body at ``data[body:body+length]``; returns (start, end, inflated, crc_ok).

    ``records_length`` overrides the body's own records-length field (used to try the other
    interpretation when the two length fields disagree). Raises :class:`_Bad`.
    """
    c = _Cursor(data, body, body + length)
    start, end, size, crc = c.u64(), c.u64(), c.u64(), c.u32()
    compression = c.string()
    stored = c.u64()
    n = stored if records_length is None else records_length
    if c.pos + n != c.end:
        raise _Bad(f"records length {stored} disagrees with the record length {length}")
    payload = c.take(n)
    inflated = _decompress(compression, payload, size)
    if crc and zlib.crc32(inflated) != crc:
        raise _CrcBad(start, end, crc, zlib.crc32(inflated))
    return start, end, inflated


class _CrcBad(_Bad):
    def __init__(self, start: int, end: int, expected: int, actual: int) -> None:
        super().__init__(f"chunk CRC mismatch (stored {expected:#010x}, computed {actual:#010x})")
        self.start, self.end = start, end


def _inner_records(inflated: bytes) -> list[SchemaRec | ChannelRec | MessageRec]:
    out: list[SchemaRec | ChannelRec | MessageRec] = []
    pos, end = 0, len(inflated)
    while pos < end:
        if pos + 9 > end:
            raise _Bad("chunk content ends inside a record header")
        op = inflated[pos]
        length = int.from_bytes(inflated[pos + 1 : pos + 9], "little")
        body, stop = pos + 9, pos + 9 + length
        if stop > end:
            raise _Bad("a record inside the chunk runs past its end")
        c = _Cursor(inflated, body, stop)
        if op == _MESSAGE:
            if length < 22:
                raise _Bad("message record shorter than its fields")
            cid, seq, log, pub = c.u16(), c.u32(), c.u64(), c.u64()
            out.append(MessageRec(cid, seq, log, pub, inflated[c.pos : stop]))
        elif op == _SCHEMA:
            out.append(_schema(c))
        elif op == _CHANNEL:
            out.append(_channel(c))
        pos = stop
    return out


def _try_chunk(data: bytes, pos: int, limit: int, want_records: bool):
    """A chunk record at ``pos`` that checks out completely, else ``None``.

    Returns (ChunkScan, end offset, note) where ``note`` says which length field was damaged.
    """
    if pos + 9 + _CHUNK_FIXED > limit or data[pos] != _CHUNK:
        return None
    length = int.from_bytes(data[pos + 1 : pos + 9], "little")
    body = pos + 9
    candidates: list[tuple[int, int | None, str]] = []
    if body + length <= limit and length >= _CHUNK_FIXED:
        candidates.append((length, None, ""))
    # the body's own fields imply a record length; try it when the stored one is off
    try:
        c = _Cursor(data, body, limit)
        c.take(28)
        clen = c.u32()
        if clen <= 16:
            c.take(clen)
            rlen = c.u64()
            implied = _CHUNK_FIXED + clen + rlen
            if implied != length and body + implied <= limit:
                candidates.append((implied, None, "the chunk's record length field is damaged"))
            if length >= _CHUNK_FIXED + clen and body + length <= limit:
                other = length - _CHUNK_FIXED - clen
                if other != rlen:
                    candidates.append((length, other, "the chunk's records length field is damaged"))
    except _Bad:
        pass
    for rec_len, records_length, note in candidates:
        try:
            start, end, inflated = _chunk_body(data, body, rec_len, records_length)
            records = _inner_records(inflated) if want_records else []
        except _Bad:
            continue
        chunk = ChunkScan(pos, 9 + rec_len, start, end, True, records=records)
        return chunk, body + rec_len, note
    return None


def _resync(data: bytes, start: int, limit: int, want_records: bool):
    """Next offset >= ``start`` holding a good chunk (or DataEnd): (offset, chunk result)."""
    pos = start
    while True:
        a = data.find(b"\x06", pos, limit)
        b = data.find(b"\x0f\x04\x00\x00\x00\x00\x00\x00\x00", pos, limit)
        candidates = [p for p in (a, b) if p >= 0]
        if not candidates:
            return None, None
        q = min(candidates)
        if q == b:
            return q, None
        found = _try_chunk(data, q, limit, want_records)
        if found is not None:
            return q, found
        pos = q + 1


def _learn(s: FileScan, chunk: ChunkScan) -> None:
    for rec in chunk.records:
        if isinstance(rec, SchemaRec):
            s.schemas.setdefault(rec.id, rec)
        elif isinstance(rec, ChannelRec):
            s.channels.setdefault(rec.id, rec)


def scan(path: str | os.PathLike[str], *, messages: bool = True) -> FileScan:
    """Scan one MCAP file; never raises on bad content (only :class:`OSError` on I/O).

    Parameters
    ----------
    path : str or Path
    messages : bool, optional
        Also parse every record inside the good chunks into :attr:`ChunkScan.records`
        (recover needs them; the reader's :func:`verify` does not).
    """
    path = Path(path)
    data = path.read_bytes()
    size = len(data)
    s = FileScan(path, size)
    head = data[:8]
    if head != MCAP_MAGIC:
        if size < 8 and MCAP_MAGIC.startswith(head):
            s.truncated_at = 0
            s.problem("truncated", 0, f"truncated: {size} bytes, cut inside the leading magic")
            return s
        if sum(x != y for x, y in zip(head, MCAP_MAGIC)) > 2 or len(head) < 8 or data[8:9] != b"\x01":
            s.is_mcap = False
            s.problem("corrupt", 0, "not an MCAP file (no MCAP magic at its start)")
            return s
        s.problem("corrupt", 0, "the leading MCAP magic is damaged")

    # a file whose last bytes are a footer record and the magic is finalised: a record that
    # runs past the footer is damaged framing, not the cut of an unfinished file
    footer_at = size - 8 - _FOOTER_SIZE
    looks_final = (
        footer_at >= 8
        and data[-8:] == MCAP_MAGIC
        and data[footer_at] == _FOOTER
        and int.from_bytes(data[footer_at + 1 : footer_at + 9], "little") == 20
    )
    limit = footer_at if looks_final else size
    pos = 8
    last_chunk: ChunkScan | None = None
    first = True
    in_summary = False
    summary_start: int | None = None

    def lose(at: int, why: str) -> int | None:
        """Framing lost at ``at``: record it, resync; the offset to go on from, or None."""
        nonlocal last_chunk
        if in_summary:
            s.problem("corrupt", at, f"summary section damaged: {why}")
            return None
        q, found = _resync(data, at + 1, limit, messages)
        if q is None:
            s.problem("corrupt", at, f"{why}; no intact chunk after it, the rest is lost")
            s.lost_regions.append((at, limit))
            return None
        s.problem("corrupt", at, f"{why}; framing found again at byte {q}")
        s.lost_regions.append((at, q))
        last_chunk = None
        if found is not None:
            chunk, q_end, _note = found
            _learn(s, chunk)
            s.chunks.append(chunk)
            last_chunk = chunk
            return q_end
        return q

    while True:
        if pos >= limit:
            if not looks_final:
                s.truncated_at = pos
                s.problem("truncated", pos, f"truncated: ends after byte {pos} without its summary "
                          "and footer (unfinished file)")
            elif pos > limit:
                s.problem("corrupt", limit, "a record runs into the footer")
            break
        if pos + 9 > limit:
            if looks_final:
                nxt = lose(pos, f"a record header at byte {pos} runs into the footer")
                if nxt is None:
                    break
                pos = nxt
                continue
            s.truncated_at = pos
            s.problem("truncated", pos, f"truncated at byte {size}: cut inside a record header")
            break
        op = data[pos]
        length = int.from_bytes(data[pos + 1 : pos + 9], "little")
        body, end = pos + 9, pos + 9 + length
        if op == _FOOTER and in_summary and not looks_final:
            if end <= size < end + 8 and MCAP_MAGIC.startswith(data[end:]):
                s.truncated_at = end
                s.problem("truncated", end, f"truncated at byte {size}: cut inside the trailing magic")
            elif end == size - 8:
                s.problem("corrupt", size - 8, "the trailing MCAP magic is damaged")
            else:
                s.problem("corrupt", pos, f"footer at byte {pos} is not followed by the magic")
            break
        if op not in _KNOWN or (first and op != _HEADER) or op == _FOOTER:
            what = "the first record is not a header" if first and op in _KNOWN else (
                f"unknown opcode {op:#04x}" if op not in _KNOWN else "a footer before the summary")
            first = False
            nxt = lose(pos, f"bad record at byte {pos} ({what})")
            if nxt is None:
                break
            pos = nxt
            continue
        first = False
        if end > limit:
            if op == _CHUNK:
                found = _try_chunk(data, pos, limit, messages)
                if found is not None:  # its record length field was the damaged one
                    chunk, end, note = found
                    _learn(s, chunk)
                    s.chunks.append(chunk)
                    last_chunk = chunk
                    s.problem("corrupt", pos, f"chunk at byte {pos}: {note}")
                    pos = end
                    continue
            if not looks_final:
                s.truncated_at = pos
                cut = f"truncated at byte {size}: cut inside a record that starts at byte {pos}"
                if op == _CHUNK and pos + 9 + 16 <= size:
                    c0 = int.from_bytes(data[body : body + 8], "little")
                    c1 = int.from_bytes(data[body + 8 : body + 16], "little")
                    s.chunks.append(ChunkScan(pos, 9 + length, c0, c1, False, "cut by the end of the file"))
                s.problem("truncated", pos, cut)
                break
            nxt = lose(pos, f"record at byte {pos} has a length ({length}) that runs past the file")
            if nxt is None:
                break
            pos = nxt
            continue
        c = _Cursor(data, body, end)
        try:
            if op == _CHUNK:
                if in_summary:
                    raise _Bad("a chunk in the summary section")
                found = _try_chunk(data, pos, limit, messages)
                if found is not None:
                    chunk, new_end, note = found
                    if note:
                        s.problem("corrupt", pos, f"chunk at byte {pos}: {note}")
                        end = new_end
                    _learn(s, chunk)
                    s.chunks.append(chunk)
                    last_chunk = chunk
                else:
                    try:
                        _chunk_body(data, body, length)
                        reason, kind = "does not parse", "corrupt"
                    except _CrcBad as exc:
                        reason, kind = str(exc), "crc"
                    except _Bad as exc:
                        reason, kind = str(exc), "corrupt"
                    c0 = int.from_bytes(data[body : body + 8], "little")
                    c1 = int.from_bytes(data[body + 8 : body + 16], "little")
                    chunk = ChunkScan(pos, 9 + length, c0, c1, False, reason)
                    s.chunks.append(chunk)
                    last_chunk = chunk
                    s.problem(kind, pos, f"chunk at byte {pos}: {reason}")
            elif op == _MESSAGE_INDEX:
                cid = c.u16()
                n = c.u32()
                if n % 16 or c.pos + n != end:
                    raise _Bad("message index length disagrees with its record")
                if last_chunk is not None and not in_summary:
                    counts = last_chunk.index_counts if last_chunk.index_counts is not None else {}
                    counts[cid] = counts.get(cid, 0) + n // 16
                    last_chunk.index_counts = counts
            elif op == _HEADER:
                s.profile, s.library = c.string(), c.string()
            elif op in (_SCHEMA, _CHANNEL):
                rec = _schema(c) if op == _SCHEMA else _channel(c)
                target = (s.summary_schemas if op == _SCHEMA else s.summary_channels) if in_summary else (
                    s.schemas if op == _SCHEMA else s.channels)
                target.setdefault(rec.id, rec)  # type: ignore[arg-type]
            elif op == _METADATA:
                name = c.string()
                values = c.str_map()
                if not in_summary:
                    s.metadata.append((name, values))
            elif op == _MESSAGE:
                if length < 22:
                    raise _Bad("message record shorter than its fields")
                cid, seq, log, pub = c.u16(), c.u32(), c.u64(), c.u64()
                s.messages_outside_chunks.append(MessageRec(cid, seq, log, pub, data[c.pos : end]))
            elif op == _CHUNK_INDEX:
                start, stop, offset, clen = c.u64(), c.u64(), c.u64(), c.u64()
                m_len = c.u32()
                m_end = c.pos + m_len
                offsets: dict[int, int] = {}
                while c.pos < m_end:
                    key = c.u16()
                    offsets[key] = c.u64()
                if in_summary:
                    s.indexed_chunks.append(IndexedChunk(offset, clen, start, stop, offsets))
            elif op == _DATA_END:
                if length < 4:
                    raise _Bad("DataEnd shorter than its CRC")
                crc = c.u32()
                s.data_end = pos
                if crc and zlib.crc32(memoryview(data)[:pos]) != crc:
                    s.problem("crc", pos, f"data section CRC mismatch (stored {crc:#010x}, "
                              f"computed {zlib.crc32(memoryview(data)[:pos]):#010x})")
                if length != 4 and (looks_final and int.from_bytes(
                        data[footer_at + 9:footer_at + 17], "little") == pos + 13):
                    # DataEnd's content is its 4-byte CRC; a damaged length field would move
                    # the summary, and the footer says where it really starts
                    s.problem("corrupt", pos, f"DataEnd record at byte {pos} claims {length} bytes, not 4")
                    end = pos + 13
                in_summary = True
                summary_start = end
        except _Bad as exc:
            nxt = lose(pos, f"record at byte {pos} (opcode {op:#04x}) is damaged: {exc}")
            if nxt is None:
                break
            pos = nxt
            continue
        pos = end

    if looks_final:
        c = _Cursor(data, footer_at + 9, footer_at + _FOOTER_SIZE)
        f_summary, _f_offsets, f_crc = c.u64(), c.u64(), c.u32()
        if s.data_end is None:
            s.problem("corrupt", footer_at, "footer found but no DataEnd record before it")
        else:
            expected = summary_start if f_summary else 0
            if f_summary and f_summary != expected:
                s.problem("corrupt", footer_at, f"footer's summary start {f_summary} is not where "
                          f"the summary begins ({summary_start})")
            elif f_crc and f_summary:
                actual = zlib.crc32(memoryview(data)[f_summary : footer_at + 25])
                if actual != f_crc:
                    s.problem("crc", footer_at, f"summary CRC mismatch (stored {f_crc:#010x}, "
                              f"computed {actual:#010x})")
                else:
                    s.summary_ok = True
            else:
                s.summary_ok = not any(p.offset >= (summary_start or 0) for p in s.problems)
            s.finalised = True
        if s.summary_ok:
            found = {ch.offset: ch for ch in s.chunks}
            for index in s.indexed_chunks:
                chunk = found.get(index.offset)
                if chunk is not None and chunk.length == index.length and (
                    chunk.start_ns, chunk.end_ns) != (index.start_ns, index.end_ns):
                    s.problem("corrupt", index.offset, f"chunk at byte {index.offset}: its time "
                              "range disagrees with the summary's chunk index")
                if chunk is None or chunk.length != index.length:
                    if not any(a <= index.offset < b for a, b in s.lost_regions):
                        s.problem("corrupt", index.offset, f"the summary indexes a chunk at byte "
                                  f"{index.offset} that the data section does not have")
    return s


# ----------------------------------------------------------------------------- reader side
_VERIFIED: dict[tuple[str, int, int, int], None] = {}


def first_error(result: FileScan) -> BagFormatError | None:
    """The exception for the first problem of a scan (``None`` for a clean file)."""
    for problem in result.problems:
        cls = {"truncated": BagTruncatedError, "crc": BagCrcError}.get(problem.kind, BagCorruptError)
        extra = ""
        more = len(result.problems) - 1
        if more:
            extra = f" (and {more} more problem{'s' if more > 1 else ''})"
        return cls(f"{result.path}: {problem.text}{extra}; run `spline-stack bag recover "
                   f"{result.path.parent}` to salvage the intact chunks")
    if not result.finalised:
        return BagTruncatedError(f"{result.path}: unfinished file (no footer)")
    return None


def verify(path: Path) -> None:
    """Check every CRC and length of a data file before it is read.

    Cached per (path, inode, size, mtime) for the life of the process, so reading a bag
    several times (per topic) scans each file once.

    Raises
    ------
    BagTruncatedError, BagCrcError, BagCorruptError
        The first problem found, naming the file and the byte offset.
    """
    st = path.stat()
    key = (str(path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    if key in _VERIFIED:
        return
    error = first_error(scan(path, messages=False))
    if error is not None:
        raise error
    if len(_VERIFIED) > 256:
        _VERIFIED.clear()
    _VERIFIED[key] = None

