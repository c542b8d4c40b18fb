"""A lean MCAP writer: the bytes ``mcap.writer.Writer`` writes with skyscan's settings, faster.

skyscan writes every sequence the same way: zstd chunks of about 4 MiB with their CRCs, a data
section CRC, the schemas and channels first in the first chunk, one metadata record and one
attachment, and a full summary (schemas, channels, statistics, chunk, attachment and metadata
indexes, summary offsets). The ``mcap`` package's general writer builds every record through a
Python stream of small writes, which costs a one-frame file about a millisecond; this writer packs
each record with :mod:`struct`, reuses what is the same in every file (the schema and channel records), and checks CRCs with ISA-L. It writes the file byte for byte as the ``mcap`` writer does
(``tests/test_lean_writer.py`` compares the two on single- and multi-chunk files), so the files,
their checksums and the readers are unchanged.

Record layouts follow the MCAP specification (https://mcap.dev/spec); opcodes and field orders are
the ones :mod:`.lean` reads.
"""

from __future__ import annotations

import hashlib
import struct
import threading
from functools import lru_cache
from typing import BinaryIO

import zstandard

from .lean import (_COUNT, _OP_ATTACHMENT, _OP_ATTACHMENT_INDEX, _OP_CHANNEL, _OP_CHUNK, _OP_CHUNK_INDEX,
                   _OP_DATA_END, _OP_FOOTER, _OP_HEADER, _OP_MESSAGE, _OP_MESSAGE_INDEX, _OP_METADATA,
                   _OP_METADATA_INDEX, _OP_SCHEMA, _OP_STATISTICS, _OP_SUMMARY_OFFSET, _RECORD, _U16, _U32,
                   _U64, MAGIC, crc32)

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # record head, channel id, sequence, log time, publish time

_local = threading.local()


def _zstd() -> zstandard.ZstdCompressor:
    """This thread's compressor (python-zstandard's are not safe to share between threads). The
    ``mcap`` writer compresses each chunk with ``zstandard.compress`` (level 3); one compressor with
    the same parameters gives the same bytes without being made anew for every chunk."""
    c = getattr(_local, "zstd", None)
    if c is None:
        c = _local.zstd = zstandard.ZstdCompressor(level=3)
    return c


def _string(s: str) -> bytes:
    b = s.encode()
    return _U32.pack(len(b)) + b


def _map(items: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in items.items())
    return _U32.pack(len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _RECORD.pack(opcode, len(body)) + body


@lru_cache(maxsize=64)
def _schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(_OP_SCHEMA, _U16.pack(schema_id) + _string(name) + _string(encoding)
                   + _U32.pack(len(data)) + data)


@lru_cache(maxsize=64)
def _channel_record(channel_id: int, topic: str, encoding: str, schema_id: int) -> bytes:
    return _record(_OP_CHANNEL, _U16.pack(channel_id) + _U16.pack(schema_id) + _string(topic)
                   + _string(encoding) + _map({}))


class LeanWriter:
    """Write one MCAP file to ``stream``, as ``mcap.writer.Writer(stream, chunk_size,
    CompressionType.ZSTD, enable_data_crcs=True)`` with ``start(profile="", library)`` and the
    schemas and channels registered in the given order would.

    Schemas and channels are registered as with ``mcap``: their records open the first chunk, in
    the order registered, and are repeated in the summary.

    Parameters
    ----------
    stream : binary file
        Written sequentially; :attr:`sha256` is the hex digest of everything written.
    library : str
        The header's library field.
    chunk_size : int
        A chunk is closed once its records pass this many bytes.
    """

    def __init__(self, stream: BinaryIO, library: str, chunk_size: int):
        self._stream = stream
        self._hash = hashlib.sha256()
        self._chunk_size = int(chunk_size)
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._offset = 0
        self._data_crc = 0
        self._write(MAGIC + _record(_OP_HEADER, _string("") + _string(library)))
        self._chunk: list[bytes] = []
        self._chunk_len = 0
        self._chunk_index: dict[int, list[int]] = {}  # channel -> [time, offset, time, offset, ...]
        self._chunk_start = self._chunk_end = 0
        self._chunk_messages = 0
        self._chunk_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}
        self._messages = 0
        self._start_time = self._end_time = 0
        self._attachments: list[bytes] = []
        self._metadata: list[bytes] = []

    @property
    def sha256(self) -> str:
        """Hex sha256 of the bytes written so far (of the whole file once finished)."""
        return self._hash.hexdigest()

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema; returns its id (1, 2, ...)."""
        rec = _schema_record(len(self._schemas) + 1, name, encoding, bytes(data))
        self._schemas.append(rec)
        self._chunk.append(rec)
        self._chunk_len += len(rec)
        return len(self._schemas)

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        """Add a channel (no metadata); returns its id (1, 2, ...)."""
        rec = _channel_record(len(self._channels) + 1, topic, message_encoding, int(schema_id))
        self._channels.append(rec)
        self._chunk.append(rec)
        self._chunk_len += len(rec)
        return len(self._channels)

    def _write(self, buf: bytes, in_data_section: bool = True) -> None:
        self._stream.write(buf)
        self._hash.update(buf)
        self._offset += len(buf)
        if in_data_section:
            self._data_crc = crc32(buf, self._data_crc)

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        """Append a message to the chunk in progress (closing the chunk once it is full)."""
        if self._messages == 0:
            self._start_time = log_time
        else:
            self._start_time = min(self._start_time, log_time)
        self._end_time = max(self._end_time, log_time)
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        self._messages += 1
        if self._chunk_messages == 0:
            self._chunk_start = log_time
        else:
            self._chunk_start = min(self._chunk_start, log_time)
        self._chunk_end = max(self._chunk_end, log_time)
        self._chunk_index.setdefault(channel_id, []).extend((log_time, self._chunk_len))
        self._chunk_messages += 1
        head = _MESSAGE_HEAD.pack(_OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time)
        self._chunk.append(head)
        self._chunk.append(data)
        self._chunk_len += len(head) + len(data)
        if self._chunk_len > self._chunk_size:
            self._close_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (written now, before the chunk in progress, as ``mcap`` does)."""
        rec = _record(_OP_METADATA, _string(name) + _map(data))
        self._metadata.append(_record(_OP_METADATA_INDEX, _U64.pack(self._offset) + _U64.pack(len(rec))
                                      + _string(name)))
        self._write(rec)

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str,
                       data: bytes) -> None:
        """An attachment record with its CRC (written now, before the chunk in progress)."""
        body = (_U64.pack(log_time) + _U64.pack(create_time) + _string(name) + _string(media_type)
                + _U64.pack(len(data)) + data)
        rec = _RECORD.pack(_OP_ATTACHMENT, len(body) + 4) + body + _U32.pack(crc32(body))
        self._attachments.append(_record(
            _OP_ATTACHMENT_INDEX, _U64.pack(self._offset) + _U64.pack(len(rec)) + _U64.pack(log_time)
            + _U64.pack(create_time) + _U64.pack(len(data)) + _string(name) + _string(media_type)))
        self._write(rec)

    def _close_chunk(self) -> None:
        if self._chunk_messages == 0:
            return
        raw = b"".join(self._chunk)
        packed = _zstd().compress(raw)
        head = (_U64.pack(self._chunk_start) + _U64.pack(self._chunk_end) + _U64.pack(len(raw))
                + _U32.pack(crc32(raw)) + _string("zstd") + _U64.pack(len(packed)))
        chunk_offset = self._offset
        rec_head = _RECORD.pack(_OP_CHUNK, len(head) + len(packed)) + head
        self._write(rec_head)
        self._write(packed)
        chunk_length = self._offset - chunk_offset
        index_start = self._offset
        offsets, indexes, pos = [], [], index_start
        for channel, entries in self._chunk_index.items():
            pairs = struct.pack(f"<{len(entries)}Q", *entries)
            rec = _record(_OP_MESSAGE_INDEX, _U16.pack(channel) + _U32.pack(len(pairs)) + pairs)
            offsets.append(_U16.pack(channel) + _U64.pack(pos))
            indexes.append(rec)
            pos += len(rec)
        self._write(b"".join(indexes))
        offsets_map = b"".join(offsets)
        self._chunk_indexes.append(_record(
            _OP_CHUNK_INDEX, _U64.pack(self._chunk_start) + _U64.pack(self._chunk_end)
            + _U64.pack(chunk_offset) + _U64.pack(chunk_length) + _U32.pack(len(offsets_map)) + offsets_map
            + _U64.pack(pos - index_start) + _string("zstd") + _U64.pack(len(packed)) + _U64.pack(len(raw))))
        self._chunk, self._chunk_len, self._chunk_index = [], 0, {}
        self._chunk_start = self._chunk_end = 0
        self._chunk_messages = 0

    def finish(self) -> None:
        """Close the last chunk and write the data end, the summary and the footer."""
        self._close_chunk()
        self._write(_record(_OP_DATA_END, _U32.pack(self._data_crc)))
        summary_start = self._offset
        counts = b"".join(_COUNT.pack(c, n) for c, n in self._counts.items())
        statistics = _record(_OP_STATISTICS, struct.pack(
            "<QHIIIIQQI", self._messages, len(self._schemas), len(self._channels), len(self._attachments),
            len(self._metadata), len(self._chunk_indexes), self._start_time, self._end_time, len(counts))
            + counts)
        groups = ((_OP_SCHEMA, b"".join(self._schemas)), (_OP_CHANNEL, b"".join(self._channels)),
                  (_OP_STATISTICS, statistics), (_OP_CHUNK_INDEX, b"".join(self._chunk_indexes)),
                  (_OP_ATTACHMENT_INDEX, b"".join(self._attachments)),
                  (_OP_METADATA_INDEX, b"".join(self._metadata)))
        parts, pos = [], summary_start
        for _, group in groups:
            parts.append(group)
        offsets = []
        for opcode, group in groups:
            offsets.append(_record(_OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, pos, len(group))))
            pos += len(group)
        summary_offset_start = pos
        summary = b"".join(parts + offsets)
        footer_head = struct.pack("<BQQQ", _OP_FOOTER, 20, summary_start, summary_offset_start)
        summary_crc = crc32(footer_head, crc32(summary))
        self._write(summary + footer_head + _U32.pack(summary_crc) + MAGIC, in_data_section=False)
