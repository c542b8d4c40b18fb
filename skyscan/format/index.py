"""Random access to the frames of a sequence file, from the MCAP summary and message indexes.

The summary's chunk indexes (parsed by :func:`.lean.read_summary`) point at one MessageIndex record
per channel and chunk: the log time of every message in that chunk. Reading those small,
uncompressed records tells which chunk(s) hold frame ``i`` without decompressing anything, so
fetching a frame decompresses only its own chunk(s) (format v1 writes chunks of about 4 MiB, a few
frames each). A file written without message indexes (other MCAP tools may omit them) is indexed by
one pass over its chunks instead; an unchunked file falls back to streaming.
"""

from __future__ import annotations

import struct
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..errors import FormatError
from ..frame import Frame
from .chunks import iter_chunk_messages
from .lean import ChunkError, LeanSummary
from .reader import SequenceReader
from .topics import POINTS_TOPIC

_OP_MESSAGE_INDEX = 0x07
_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel id, byte length of the entries

#: Decoded chunks kept per reader: a frame may straddle two chunks.
CACHED_CHUNKS = 2


@dataclass(frozen=True)
class FrameIndex:
    """Where each frame of a sequence file lies.

    Attributes
    ----------
    timestamps_ns : int64 (F,), ns
        Log time of frame ``i`` (its sweep start), increasing.
    chunks : tuple of F tuples of (offset, length)
        The chunk records holding frame ``i``'s messages, in file order.
    """

    timestamps_ns: np.ndarray
    chunks: tuple[tuple[tuple[int, int], ...], ...]

    def __len__(self) -> int:
        return len(self.chunks)


def read_message_index(f: BinaryIO, offset: int) -> np.ndarray:
    """The (log time, offset in the chunk) entries of the MessageIndex record at ``offset``.

    Returns uint64 (K, 2). Raises :class:`ChunkError` where there is no such record.
    """
    f.seek(offset)
    head = f.read(_HEAD.size)
    if len(head) != _HEAD.size:
        raise ChunkError(f"message index at byte {offset} is cut short")
    op, _, _, n = _HEAD.unpack(head)
    if op != _OP_MESSAGE_INDEX:
        raise ChunkError(f"no message index record at byte {offset}")
    body = f.read(n)
    if len(body) != n or n % 16:
        raise ChunkError(f"message index at byte {offset} is cut short")
    return np.frombuffer(body, dtype="<u8").reshape(-1, 2)


def build_frame_index(f: BinaryIO, summary: LeanSummary, channels: set[int],
                      points_channel: int) -> FrameIndex:
    """Index the frames of a chunked file: one entry per message on ``points_channel``.

    Parameters
    ----------
    f : binary file, seekable
    summary : the file's summary (with ``message_indexes`` where the writer wrote them)
    channels : ids of every channel that makes up a frame
    points_channel : the channel with exactly one message per frame
    """
    times: list[np.ndarray] = []
    where: dict[int, list[tuple[int, int]]] = {}
    for chunk in summary.chunks:
        offsets = summary.message_indexes.get(chunk[0], {})
        if offsets:
            per_channel = {cid: read_message_index(f, offsets[cid])[:, 0]
                           for cid in channels if cid in offsets}
        else:  # no message index for this chunk: read its records once
            seen: dict[int, list[int]] = {}
            for cid, t, _ in iter_chunk_messages(f, [chunk], channels):
                seen.setdefault(cid, []).append(t)
            per_channel = {cid: np.asarray(ts, dtype=np.uint64) for cid, ts in seen.items()}
        if points_channel in per_channel:
            times.append(per_channel[points_channel])
        for t in set(np.concatenate(list(per_channel.values())).tolist()) if per_channel else ():
            where.setdefault(t, []).append(chunk)
    stamps = np.concatenate(times).astype(np.int64) if times else np.zeros(0, np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise ChunkError("frame timestamps on the points topic do not increase")
    return FrameIndex(stamps, tuple(tuple(where[t]) for t in stamps.tolist()))


class IndexedSequenceReader(SequenceReader):
    """A :class:`SequenceReader` that also fetches frame ``i`` directly.

    Opening builds the :class:`FrameIndex` (a few small reads per chunk); ``reader[i]`` then
    decompresses only the chunk(s) holding frame ``i`` and keeps the last :data:`CACHED_CHUNKS`
    decoded, so a run of neighbouring frames decompresses each chunk once.
    """

    def __init__(self, path: Path):
        super().__init__(path)
        self._cache: OrderedDict[tuple[int, int], dict[int, dict[str, memoryview]]] = OrderedDict()
        self.index: FrameIndex | None = None
        if not self._summary.chunks:
            return  # an unchunked file: frames are reached by streaming
        points = next(c for c, t in self._frame_channels.items() if t == POINTS_TOPIC)
        try:
            self.index = build_frame_index(self._file, self._summary, set(self._frame_channels),
                                           points)
        except (ChunkError, struct.error, ValueError) as e:
            self.close()
            raise FormatError(f"{self.path}: cannot index frames ({e})") from None
        if len(self.index) != self.num_frames:
            self.close()
            raise FormatError(f"{self.path}: {len(self.index)} frames in the message indexes, "
                              f"{self.num_frames} in the statistics")

    def __len__(self) -> int:
        return self.num_frames

    def __getitem__(self, i: int) -> Frame:
        """Frame ``i`` (negative counts from the end)."""
        n = self.num_frames
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"frame index must be an integer, got {type(i).__name__}")
        if not -n <= i < n:
            raise IndexError(f"{self.path.name}: frame {i} out of range ({n} frames)")
        i = int(i) % n
        if self.index is None:
            return next(islice(iter(self), i, None))
        t = int(self.index.timestamps_ns[i])
        msgs: dict[str, memoryview] = {}
        for chunk in self.index.chunks[i]:
            msgs.update(self._chunk(chunk).get(t, {}))
        return self._frame(t, msgs)

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Frames ``start`` to ``stop - 1``, each chunk decompressed once."""
        for i in range(*slice(start, stop).indices(self.num_frames)):
            yield self[i]

    def _chunk(self, chunk: tuple[int, int]) -> dict[int, dict[str, memoryview]]:
        """The frame messages of one chunk, by log time (cached)."""
        if chunk in self._cache:
            self._cache.move_to_end(chunk)
            return self._cache[chunk]
        by_time: dict[int, dict[str, memoryview]] = {}
        try:
            for cid, t, data in iter_chunk_messages(self._file, [chunk], set(self._frame_channels)):
                by_time.setdefault(t, {})[self._frame_channels[cid]] = data
        except (ChunkError, struct.error, RuntimeError) as e:
            raise FormatError(f"{self.path}: corrupt MCAP data ({e})") from None
        self._cache[chunk] = by_time
        if len(self._cache) > CACHED_CHUNKS:
            self._cache.popitem(last=False)
        return by_time

    def close(self) -> None:
        self._cache = OrderedDict()
        super().close()
