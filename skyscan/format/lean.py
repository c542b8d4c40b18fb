"""A lean reader for the parts of an MCAP file that skyscan reads on opening a file.

skyscan's files are written by :mod:`.writer`: a summary section, and zstd chunks whose records are
schemas, channels and messages. Unpacking the footer, the summary's schema, channel, statistics,
chunk-index and metadata-index records, and the metadata and attachment records with
:mod:`struct` reads a dataset several times faster than the general record reader of the ``mcap``
package, which remains the reference in the tests and does everything else (unchunked files, files
this parser does not understand). The chunks themselves are read by :mod:`.chunks`.

It keeps the guarantees of the reader it replaces: the summary's CRC is checked on every read, and
every record CRC where the writer recorded one (a CRC of 0 means none was written, as the MCAP
specification says). :func:`seal_crcs` writes them into a file whose writer did not (the ROS 2
export's bags).
"""

from __future__ import annotations

import mmap
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

try:  # ISA-L's CRC-32 gives zlib.crc32's values ~50x faster: checking a chunk costs ~2 us, not ~90
    from isal.isal_zlib import crc32
except ImportError:  # a platform without an isal wheel: the same check, slower
    from zlib import crc32

MAGIC = b"\x89MCAP0\r\n"

_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
_OP_CHUNK_INDEX, _OP_STATISTICS, _OP_METADATA, _OP_METADATA_INDEX = 0x08, 0x0B, 0x0C, 0x0D
_OP_ATTACHMENT, _OP_ATTACHMENT_INDEX, _OP_DATA_END = 0x09, 0x0A, 0x0F
_OP_HEADER, _OP_MESSAGE_INDEX, _OP_SUMMARY_OFFSET = 0x01, 0x07, 0x0E  # (written, not read)
_RECORD = struct.Struct("<BQ")  # opcode, content length
_CHUNK = struct.Struct("<QQQII")  # start time, end time, uncompressed size, crc, compression length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_FOOTER = struct.Struct("<QQI")  # summary start, summary offset start, summary crc
_COUNT = struct.Struct("<HQ")  # channel id, message count
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")

class ChunkError(ValueError):
    """A record that does not parse; the caller names the file."""


class CrcError(ChunkError):
    """Bytes whose CRC differs from the one recorded when they were written."""


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    """The length-prefixed UTF-8 string at ``pos``, and the position after it."""
    (n,) = _U32.unpack_from(buf, pos)
    return buf[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def _record(f: BinaryIO, offset: int, length: int, opcode: int, what: str) -> bytes:
    """The whole record (opcode, length, content) at ``offset``, checked to be an ``opcode`` one."""
    f.seek(offset)
    raw = f.read(length)
    if len(raw) != length:
        raise ChunkError(f"{what} record at byte {offset} is cut short")
    if _RECORD.unpack_from(raw, 0)[0] != opcode:
        raise ChunkError(f"no {what} record at byte {offset}")
    return raw


def read_metadata(f: BinaryIO, offset: int, length: int) -> tuple[str, dict[str, str]]:
    """(name, map) of the Metadata record at ``offset`` (from the summary's metadata index)."""
    raw = _record(f, offset, length, _OP_METADATA, "metadata")
    name, pos = _string(raw, _RECORD.size)
    (map_len,) = _U32.unpack_from(raw, pos)
    pos += 4
    stop = pos + map_len
    out = {}
    unpack = _U32.unpack_from
    while pos < stop:  # key and value strings, inline (a metadata record is read per file)
        (n,) = unpack(raw, pos)
        key = raw[pos + 4:pos + 4 + n]
        pos += 4 + n
        (n,) = unpack(raw, pos)
        out[key.decode()] = raw[pos + 4:pos + 4 + n].decode()
        pos += 4 + n
    if pos != stop:
        raise ChunkError(f"metadata record at byte {offset}: its map runs past its length")
    return name, out


def read_attachment(f: BinaryIO, offset: int, length: int) -> tuple[str, bytes]:
    """(name, data) of the Attachment record at ``offset``, its CRC checked where one was written."""
    raw = _record(f, offset, length, _OP_ATTACHMENT, "attachment")
    name, pos = _string(raw, _RECORD.size + 16)  # after log time and create time
    _, pos = _string(raw, pos)  # media type
    (dlen,) = _U64.unpack_from(raw, pos)
    data = raw[pos + 8:pos + 8 + dlen]
    (crc,) = _U32.unpack_from(raw, pos + 8 + dlen)
    if crc != 0:
        got = crc32(memoryview(raw)[_RECORD.size:pos + 8 + dlen])  # every field before the CRC
        if got != crc:
            raise CrcError(f"attachment {name!r} (at byte {offset}): CRC mismatch (recorded "
                           f"{crc:08x}, computed {got:08x}); the file's bytes changed after it was "
                           "written")
    return name, data


def check_data_section(f: BinaryIO, summary_start: int, block: int = 1 << 22) -> None:
    """Check the data section's CRC (every byte from the magic to the DataEnd record, which sits
    just before the summary) where the writer recorded one; :class:`CrcError` if it differs."""
    end = summary_start - (_RECORD.size + 4)
    if end < len(MAGIC):
        return
    f.seek(end)
    rec = f.read(_RECORD.size + 4)
    op, length = _RECORD.unpack_from(rec)
    if op != _OP_DATA_END:
        raise ChunkError(f"no DataEnd record before the summary (byte {end})")
    if length != 4:  # the one field no CRC covers: a reader walking the records would lose its way
        raise ChunkError(f"the DataEnd record at byte {end} says it is {length} bytes long, not 4")
    (crc,) = _U32.unpack_from(rec, _RECORD.size)
    if crc == 0:
        return
    f.seek(0)
    got, left = 0, end
    while left > 0:
        buf = f.read(min(block, left))
        if not buf:
            raise ChunkError("data section cut short")
        got = crc32(buf, got)
        left -= len(buf)
    if got != crc:
        raise CrcError(f"data section: CRC mismatch (recorded {crc:08x}, computed {got:08x}); the "
                       "file's bytes changed after it was written")



def seal_crcs(path: Path) -> int:
    """Write, in place, the CRCs that another writer left 0 ("none", in the MCAP specification):
    each uncompressed chunk's and the data section's (what :func:`check_data_section` checks), so
    that readers which check CRCs where a file has them see a flipped byte instead of decoding it.
    Returns how many chunks were sealed; :class:`ChunkError` for a file that is not a complete MCAP
    of uncompressed chunks (the caller names the file)."""
    with open(path, "r+b") as f, mmap.mmap(f.fileno(), 0) as m:
        if m[:len(MAGIC)] != MAGIC:
            raise ChunkError("not an MCAP file (no magic)")
        pos, chunks = len(MAGIC), 0
        while pos + _RECORD.size <= len(m):
            op, length = _RECORD.unpack_from(m, pos)
            body = pos + _RECORD.size
            if op == _OP_DATA_END:
                _U32.pack_into(m, body, crc32(memoryview(m)[:pos]))
                return chunks
            if op == _OP_CHUNK:
                *_, n = _CHUNK.unpack_from(m, body)
                if n:
                    raise ChunkError(f"chunk at byte {pos} is compressed "
                                     f"({bytes(m[body + _CHUNK.size:body + _CHUNK.size + n])!r}): not sealed")
                (size,) = _U64.unpack_from(m, body + _CHUNK.size)
                start = body + _CHUNK.size + _U64.size
                _U32.pack_into(m, body + 24, crc32(memoryview(m)[start:start + size]))
                chunks += 1
            pos = body + length
    raise ChunkError("no DataEnd record (its writer did not finish)")

@dataclass
class LeanSummary:
    """What skyscan needs of an MCAP summary section.

    Attributes
    ----------
    schemas : dict of schema id to (name, encoding)
    channels : dict of channel id to (topic, schema id)
    message_encodings : dict of channel id to message encoding
    message_counts : dict of channel id to message count
    chunks : list of (chunk record offset, chunk record length), in file order
    metadata : dict of metadata name to (record offset, record length)
    message_indexes : dict of chunk record offset to {channel id: offset of its MessageIndex record}
    attachments : dict of attachment name to (record offset, record length)
    summary_start : int
        Byte offset of the summary section (0 if unknown).
    """

    schemas: dict[int, tuple[str, str]] = field(default_factory=dict)
    channels: dict[int, tuple[str, int]] = field(default_factory=dict)
    message_encodings: dict[int, str] = field(default_factory=dict)
    message_counts: dict[int, int] = field(default_factory=dict)
    chunks: list[tuple[int, int]] = field(default_factory=list)
    metadata: dict[str, tuple[int, int]] = field(default_factory=dict)
    message_indexes: dict[int, dict[int, int]] = field(default_factory=dict)
    attachments: dict[str, tuple[int, int]] = field(default_factory=dict)
    summary_start: int = 0


def summary_section(f: BinaryIO) -> tuple[int, bytes] | None:
    """(offset, bytes) of the summary section without its offsets, its CRC checked; None if the
    file has no summary. :class:`CrcError` if the footer records a CRC the bytes do not match,
    :class:`ChunkError` if the footer is missing or points outside the file."""
    f.seek(0, 2)
    size = f.tell()
    tail_len = _RECORD.size + _FOOTER.size + len(MAGIC)
    if size < tail_len + len(MAGIC):
        raise ChunkError("file too short for an MCAP footer")
    f.seek(size - tail_len)
    tail = f.read(tail_len)
    if tail[-len(MAGIC):] != MAGIC:
        raise ChunkError("no closing MCAP magic")
    opcode, _ = _RECORD.unpack_from(tail, 0)
    if opcode != _OP_FOOTER:
        raise ChunkError("no footer record before the closing magic")
    summary_start, offsets_start, crc = _FOOTER.unpack_from(tail, _RECORD.size)
    if summary_start == 0:
        return None
    footer_start = size - tail_len
    if not 0 < summary_start <= footer_start or not (offsets_start == 0
                                                     or summary_start <= offsets_start <= footer_start):
        raise ChunkError("footer points outside the file")
    f.seek(summary_start)
    whole = f.read(footer_start - summary_start)
    if crc != 0:
        # the CRC covers the summary section (with its offsets) and the footer up to the CRC itself
        got = crc32(tail[:_RECORD.size + 16], crc32(whole))
        if got != crc:
            raise CrcError(f"summary section: CRC mismatch (recorded {crc:08x}, computed {got:08x}); "
                           "the file's bytes changed after it was written")
    return summary_start, whole[:(offsets_start or footer_start) - summary_start]


def read_summary(f: BinaryIO) -> LeanSummary | None:
    """Parse the summary section through the footer; None if the file has no summary.

    Raises :class:`CrcError` if the footer records a summary CRC that the bytes do not match, and
    :class:`ChunkError` (or :class:`struct.error`) on a malformed summary.
    """
    global _KNOWN_PREFIX
    section = summary_section(f)
    if section is None:
        return None
    summary_start, buf = section
    out = LeanSummary(summary_start=summary_start)
    pos = 0
    known = _KNOWN_PREFIX
    if known is not None and buf.startswith(known[0]):
        # the same schema and channel records as the last file: their parse, copied
        pos = len(known[0])
        out.schemas, out.channels, out.message_encodings = (dict(d) for d in known[1:])
    start, prefix = pos, None
    while pos < len(buf):
        op, length = _RECORD.unpack_from(buf, pos)
        p = pos + _RECORD.size
        nxt = p + length
        if prefix is None and op != _OP_SCHEMA and op != _OP_CHANNEL:
            prefix = (pos, dict(out.schemas), dict(out.channels), dict(out.message_encodings))
        if op == _OP_SCHEMA:
            (sid,) = _U16.unpack_from(buf, p)
            name, p = _string(buf, p + 2)
            encoding, p = _string(buf, p)
            out.schemas[sid] = (name, encoding)
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", buf, p)
            topic, p = _string(buf, p + 4)
            out.channels[cid] = (topic, sid)
            out.message_encodings[cid], p = _string(buf, p)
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
            (map_len,) = _U32.unpack_from(buf, p + 32)
            out.message_indexes[offset] = dict(struct.iter_unpack("<HQ", buf[p + 36:p + 36 + map_len]))
        elif op == _OP_METADATA_INDEX:
            offset, mlen = struct.unpack_from("<QQ", buf, p)
            name, _ = _string(buf, p + 16)
            out.metadata[name] = (offset, mlen)
        elif op == _OP_ATTACHMENT_INDEX:
            offset, alen = struct.unpack_from("<QQ", buf, p)
            name, _ = _string(buf, p + 40)  # after log time, create time and data size
            out.attachments[name] = (offset, alen)
        pos = nxt
    if pos != len(buf):
        raise ChunkError("summary section does not end on a record boundary")
    if start == 0 and prefix is not None and prefix[0] > 0:
        _KNOWN_PREFIX = (bytes(buf[:prefix[0]]), *prefix[1:])
    out.chunks.sort()
    return out


#: (bytes, schemas, channels, message encodings) of the leading schema and channel records of the
#: last summary parsed in full: every file of a dataset starts its summary with the same ones.
_KNOWN_PREFIX: tuple[bytes, dict, dict, dict] | None = None
