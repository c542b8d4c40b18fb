"""A lean reader for the parts of an MCAP file that skyscan reads on every frame.

skyscan's files are written by :mod:`.writer`: a summary section, and zstd chunks whose records are
schemas, channels and messages (lz4 and uncompressed chunks, as other MCAP tools may write them,
read too). Unpacking the summary's channel, statistics, chunk-index and metadata-index records and
the chunks' message records with :mod:`struct` reads a dataset several times faster than the
general record reader of the ``mcap`` package, which remains the reference in the tests and does
everything else (attachments, unchunked files, files this parser does not understand).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

import lz4.frame
import zstandard

_OPCODE_CHUNK = 0x06
_OPCODE_MESSAGE = 0x05
_RECORD = struct.Struct("<BQ")  # opcode, content length
_CHUNK = struct.Struct("<QQQII")  # start time, end time, uncompressed size, crc, compression length
_U64 = struct.Struct("<Q")
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time

_zstd = zstandard.ZstdDecompressor()


class ChunkError(ValueError):
    """A chunk that does not parse; the caller names the file."""


def iter_chunk_messages(f: BinaryIO, chunks: list[tuple[int, int]],
                        channels: set[int] | None = None) -> Iterator[tuple[int, int, memoryview]]:
    """(channel id, log time, data) of every message in file order.

    Parameters
    ----------
    f : binary file, seekable
    chunks : (offset, length) of each chunk record, from the summary's chunk indexes
    channels : only messages on these channel ids (all if None)
    """
    for start, length in sorted(chunks):
        f.seek(start)
        raw = f.read(length)
        if len(raw) != length:
            raise ChunkError(f"chunk at byte {start} is cut short")
        opcode, _ = _RECORD.unpack_from(raw, 0)
        if opcode != _OPCODE_CHUNK:
            raise ChunkError(f"no chunk record at byte {start}")
        _, _, size, _, clen = _CHUNK.unpack_from(raw, _RECORD.size)
        pos = _RECORD.size + _CHUNK.size
        compression = raw[pos:pos + clen].decode()
        pos += clen
        (dlen,) = _U64.unpack_from(raw, pos)
        pos += 8
        body = memoryview(raw)[pos:pos + dlen]
        if compression == "zstd":
            try:
                data = _zstd.decompress(body, max_output_size=size)
            except zstandard.ZstdError as e:
                raise ChunkError(f"chunk at byte {start}: {e}") from None
        elif compression == "lz4":
            data = lz4.frame.decompress(body)
        elif compression == "":
            data = bytes(body)
        else:
            raise ChunkError(f"chunk compression {compression!r} is not supported (zstd, lz4, none)")
        view = memoryview(data)
        pos, end = 0, len(data)
        while pos < end:
            op, length = _RECORD.unpack_from(data, pos)
            pos += _RECORD.size
            if op == _OPCODE_MESSAGE:
                cid, _, log_time, _ = _MESSAGE.unpack_from(data, pos)
                if channels is None or cid in channels:
                    yield cid, log_time, view[pos + _MESSAGE.size:pos + length]
            pos += length


_OPCODE_METADATA = 0x0C
_U32 = struct.Struct("<I")


def read_metadata(f: BinaryIO, offset: int, length: int) -> tuple[str, dict[str, str]]:
    """(name, map) of the Metadata record at ``offset`` (from the summary's metadata index)."""
    f.seek(offset)
    raw = f.read(length)
    if len(raw) != length:
        raise ChunkError(f"metadata record at byte {offset} is cut short")
    opcode, _ = _RECORD.unpack_from(raw, 0)
    if opcode != _OPCODE_METADATA:
        raise ChunkError(f"no metadata record at byte {offset}")
    pos = _RECORD.size

    def string() -> str:
        nonlocal pos
        (n,) = _U32.unpack_from(raw, pos)
        pos += 4
        s = raw[pos:pos + n].decode()
        pos += n
        return s

    name = string()
    (map_len,) = _U32.unpack_from(raw, pos)
    pos += 4
    stop = pos + map_len
    out = {}
    while pos < stop:
        k = string()
        out[k] = string()
    return name, out


_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL = 0x02, 0x03, 0x04
_OP_CHUNK_INDEX, _OP_STATISTICS, _OP_METADATA_INDEX = 0x08, 0x0B, 0x0D
_MAGIC = b"\x89MCAP0\r\n"
_FOOTER = struct.Struct("<QQI")  # summary start, summary offset start, summary crc
_U16 = struct.Struct("<H")
_COUNT = struct.Struct("<HQ")


@dataclass
class LeanSummary:
    """What skyscan needs of an MCAP summary section.

    Attributes
    ----------
    schemas : dict of schema id to (name, encoding)
    channels : dict of channel id to (topic, schema id)
    message_counts : dict of channel id to message count
    chunks : list of (chunk record offset, chunk record length), in file order
    metadata : dict of metadata name to (record offset, record length)
    """

    schemas: dict[int, tuple[str, str]] = field(default_factory=dict)
    channels: dict[int, tuple[str, int]] = field(default_factory=dict)
    message_counts: dict[int, int] = field(default_factory=dict)
    chunks: list[tuple[int, int]] = field(default_factory=list)
    metadata: dict[str, tuple[int, int]] = field(default_factory=dict)


def read_summary(f: BinaryIO) -> LeanSummary | None:
    """Parse the summary section through the footer; None if the file has no summary.

    Raises :class:`ChunkError` (or :class:`struct.error`) on a malformed one.
    """
    f.seek(0, 2)
    size = f.tell()
    tail_len = _RECORD.size + _FOOTER.size + len(_MAGIC)
    if size < tail_len + len(_MAGIC):
        raise ChunkError("file too short for an MCAP footer")
    f.seek(size - tail_len)
    tail = f.read(tail_len)
    if tail[-len(_MAGIC):] != _MAGIC:
        raise ChunkError("no closing MCAP magic")
    opcode, _ = _RECORD.unpack_from(tail, 0)
    if opcode != _OP_FOOTER:
        raise ChunkError("no footer record before the closing magic")
    summary_start, offsets_start, _ = _FOOTER.unpack_from(tail, _RECORD.size)
    if summary_start == 0:
        return None
    end = (offsets_start or (size - tail_len))
    f.seek(summary_start)
    buf = f.read(end - summary_start)
    out = LeanSummary()
    pos = 0

    def string(p: int) -> tuple[str, int]:
        (n,) = _U32.unpack_from(buf, p)
        return buf[p + 4:p + 4 + n].decode(), p + 4 + n

    while pos < len(buf):
        op, length = _RECORD.unpack_from(buf, pos)
        p = pos + _RECORD.size
        nxt = p + length
        if op == _OP_SCHEMA:
            (sid,) = _U16.unpack_from(buf, p)
            name, p = string(p + 2)
            encoding, p = string(p)
            out.schemas[sid] = (name, encoding)
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", buf, p)
            topic, p = string(p + 4)
            out.channels[cid] = (topic, sid)
        elif op == _OP_STATISTICS:
            p += 8 + 2 + 4 * 4 + 8 + 8  # counts and times before the per-channel map
            (map_len,) = _U32.unpack_from(buf, p)
            p += 4
            for q in range(p, p + map_len, _COUNT.size):
                cid, n = _COUNT.unpack_from(buf, q)
                out.message_counts[cid] = n
        elif op == _OP_CHUNK_INDEX:
            _, _, offset, clen = struct.unpack_from("<QQQQ", buf, p)
            out.chunks.append((offset, clen))
        elif op == _OP_METADATA_INDEX:
            offset, mlen = struct.unpack_from("<QQ", buf, p)
            name, _ = string(p + 16)
            out.metadata[name] = (offset, mlen)
        pos = nxt
    if pos != len(buf):
        raise ChunkError("summary section does not end on a record boundary")
    out.chunks.sort()
    return out
