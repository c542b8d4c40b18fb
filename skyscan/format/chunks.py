"""Chunks of an MCAP file: each read, decompressed, its CRC checked, and its messages walked.

The chunk records are located by the summary (:func:`.lean.read_summary`); zstd, lz4 and
uncompressed chunks are read. Every chunk's CRC (zlib.crc32 of its uncompressed records) is
checked before any of its messages is handed out, where the writer recorded one.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import BinaryIO

import lz4.frame
import zstandard

from .lean import _CHUNK, _MESSAGE, _OP_CHUNK, _OP_MESSAGE, _RECORD, _U64, ChunkError, CrcError, \
    _record, crc32

_local = threading.local()


def _zstd() -> zstandard.ZstdDecompressor:
    """This thread's decompressor: python-zstandard's are not safe to share between threads."""
    d = getattr(_local, "zstd", None)
    if d is None:
        d = _local.zstd = zstandard.ZstdDecompressor()
    return d


def iter_chunk_messages(f: BinaryIO, chunks: list[tuple[int, int]],
                        channels: set[int] | None = None) -> Iterator[tuple[int, int, memoryview]]:
    """(channel id, log time, data) of every message, in the order of ``chunks``.

    Each chunk's CRC is checked before any of its messages is yielded; a mismatch raises
    :class:`CrcError` naming the chunk (its index in file order and its byte offset). Every chunk
    is decompressed into bytes of its own, so the views stay valid as long as the caller keeps them.

    Parameters
    ----------
    f : binary file, seekable
    chunks : (offset, length) of each chunk record in file order (:attr:`LeanSummary.chunks`)
    channels : only messages on these channel ids (all if None)
    """
    for messages in iter_chunks(f, chunks, channels, reuse=False):
        yield from messages


def iter_chunks(f: BinaryIO, chunks: list[tuple[int, int]], channels: set[int] | None = None,
                reuse: bool = True) -> Iterator[list[tuple[int, int, memoryview]]]:
    """The messages of each chunk in turn: a list of (channel id, log time, data) per chunk.

    With ``reuse``, a large chunk is decompressed into a buffer that is reused for a later large
    chunk (a 4 MiB chunk decompresses 1.3-1.6x faster that way than into fresh bytes, in a
    micro-benchmark): the views of a chunk are then valid only until the next chunk is asked for,
    and the caller must copy whatever it keeps longer. The buffer goes back to a small per-process
    pool when the generator ends, so a later reader reuses it too. CRC checks as
    :func:`iter_chunk_messages`.
    """
    buf = _take_buffer() if reuse else None
    try:
        for k, (start, length) in enumerate(chunks):
            what = f"chunk {k + 1} of {len(chunks)} (at byte {start})"
            data, buf = _chunk_records(f, start, length, what, buf)
            out = []
            pos, end = 0, len(data)
            while pos < end:
                op, length = _RECORD.unpack_from(data, pos)
                pos += _RECORD.size
                if op == _OP_MESSAGE:
                    cid, _, log_time, _ = _MESSAGE.unpack_from(data, pos)
                    if channels is None or cid in channels:
                        out.append((cid, log_time, data[pos + _MESSAGE.size:pos + length]))
                pos += length
            yield out
    finally:
        if buf is not None and len(_SPARE) < _SPARE_MAX:
            _SPARE.append(buf)


#: Chunks at least this large (uncompressed, bytes) are decompressed into a reused buffer; below
#: it, one-shot decompression into fresh bytes is as fast (the page faults that a reused buffer
#: saves cost little on a small chunk, and the streaming decoder's setup costs more).
REUSE_MIN = 1 << 19
#: Free chunk buffers kept for reuse by later readers (each is as large as the largest chunk seen).
_SPARE: list[bytearray] = []
_SPARE_MAX = 2


def detach(view: memoryview | bytes) -> memoryview | bytes:
    """``view`` itself where it is a view of bytes of their own, else a copy: what a caller of
    :func:`iter_chunks` keeps beyond the next chunk."""
    return bytes(view) if isinstance(view, memoryview) and isinstance(view.obj, bytearray) else view


def _take_buffer() -> bytearray:
    """A free chunk buffer from the pool (empty if none); the caller owns it until it gives it back."""
    try:
        return _SPARE.pop()
    except IndexError:
        return bytearray()


def _chunk_records(f: BinaryIO, start: int, length: int, what: str,
                   buf: bytearray | None = None) -> tuple[memoryview, bytearray | None]:
    """The uncompressed records of the chunk record at ``start``, their size and CRC checked, and
    the buffer to pass on to the next call.

    With a buffer (``buf`` not None), a zstd chunk of at least :data:`REUSE_MIN` bytes is
    decompressed into it (grown if too small) and the records are a view of it; otherwise they are
    bytes of their own.
    """
    raw = _record(f, start, length, _OP_CHUNK, "chunk")
    _, _, size, crc, clen = _CHUNK.unpack_from(raw, _RECORD.size)
    pos = _RECORD.size + _CHUNK.size
    compression = raw[pos:pos + clen].decode()
    pos += clen
    (dlen,) = _U64.unpack_from(raw, pos)
    pos += 8
    body = memoryview(raw)[pos:pos + dlen]
    if compression == "zstd":
        try:
            if buf is not None and size >= REUSE_MIN:
                if len(buf) < size:
                    buf = bytearray(size)
                data = _zstd_into(body, buf, size, what)
            else:
                data = _zstd().decompress(body, max_output_size=size)
        except zstandard.ZstdError as e:
            raise ChunkError(f"{what}: {e}") from None
    elif compression == "lz4":
        data = lz4.frame.decompress(body)
    elif compression == "":
        data = bytes(body)
    else:
        raise ChunkError(f"{what}: compression {compression!r} is not supported (zstd, lz4, none)")
    if len(data) != size:
        raise ChunkError(f"{what}: {len(data)} bytes uncompressed, its header says {size}")
    if crc != 0:
        got = crc32(data)
        if got != crc:
            raise CrcError(f"{what}: CRC mismatch (recorded {crc:08x}, computed {got:08x}); the "
                           "file's bytes changed after it was written")
    return memoryview(data), buf


def _zstd_into(body: memoryview, buf: bytearray, size: int, what: str) -> memoryview:
    """The zstd frame ``body`` decompressed into ``buf[:size]``; it must fill exactly ``size`` bytes
    (:class:`ChunkError` if it ends short, as one-shot decompression of a cut frame does, or runs
    longer)."""
    out = memoryview(buf)
    n = 0
    with _zstd().stream_reader(body) as reader:
        while n < size:
            got = reader.readinto(out[n:size])
            if not got:
                break
            n += got
        if n < size:
            raise ChunkError(f"{what}: decompression error: did not decompress full frame "
                             f"({n} of {size} bytes)")
        if reader.readinto(bytearray(1)):
            raise ChunkError(f"{what}: more than the {size} bytes its header says uncompressed")
    return out[:size]
