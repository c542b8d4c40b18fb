"""A lean reader for the message records of an MCAP file's chunks.

skyscan's files are written by :mod:`.writer`: zstd chunks whose records are schemas, channels and
messages (lz4 and uncompressed chunks, as other MCAP tools may write them, read too). Walking the chunk index of the (already parsed) summary and unpacking message records
with :mod:`struct` reads them several times faster than the general record reader of the ``mcap``
package, which stays the reference for everything else (summary, metadata, attachments).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from typing import BinaryIO

import lz4.frame
import zstandard
from mcap.records import ChunkIndex

_OPCODE_CHUNK = 0x06
_OPCODE_MESSAGE = 0x05
_RECORD = struct.Struct("<BQ")  # opcode, content length
_CHUNK = struct.Struct("<QQQII")  # start time, end time, uncompressed size, crc, compression length
_U64 = struct.Struct("<Q")
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time

_zstd = zstandard.ZstdDecompressor()


class ChunkError(ValueError):
    """A chunk that does not parse; the caller names the file."""


def iter_chunk_messages(f: BinaryIO, chunk_indexes: list[ChunkIndex],
                        channels: set[int] | None = None) -> Iterator[tuple[int, int, memoryview]]:
    """(channel id, log time, data) of every message in file order.

    Parameters
    ----------
    f : binary file, seekable
    chunk_indexes : the summary's chunk index records
    channels : only messages on these channel ids (all if None)
    """
    for ci in sorted(chunk_indexes, key=lambda c: c.chunk_start_offset):
        f.seek(ci.chunk_start_offset)
        raw = f.read(ci.chunk_length)
        if len(raw) != ci.chunk_length:
            raise ChunkError(f"chunk at byte {ci.chunk_start_offset} is cut short")
        opcode, _ = _RECORD.unpack_from(raw, 0)
        if opcode != _OPCODE_CHUNK:
            raise ChunkError(f"no chunk record at byte {ci.chunk_start_offset}")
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
                raise ChunkError(f"chunk at byte {ci.chunk_start_offset}: {e}") from None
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
