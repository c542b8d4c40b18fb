"""The lean MCAP writer writes the bytes the ``mcap`` package's writer writes (the oracle).

Both writers get the same calls (schemas and channels registered interleaved, as skyscan does,
messages on several channels with out-of-order times, one metadata record, one attachment); the
files must be identical, for one chunk, many chunks, chunks closed mid-stream, and no messages.
"""

from __future__ import annotations

import hashlib
import io

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from skyscan.format.lean_writer import LeanWriter


def _calls(rng: np.random.Generator, messages: int):
    """One writer session as a list of (method, args), as SequenceWriter makes them."""
    calls = []
    for k in range(3):
        calls.append(("register_schema", (f"pkg.Schema{k}", "protobuf", rng.bytes(int(rng.integers(1, 400))))))
        calls.append(("register_channel", (f"/topic/{k}", "protobuf", k + 1)))
    calls.append(("register_schema", ("labels", "jsonschema", b'{"type": "object"}')))
    calls.append(("register_channel", ("/labels", "json", 4)))
    t = 1_700_000_000_000_000_000
    for i in range(messages):
        t += int(rng.integers(0, 3)) * 1000  # repeated times too
        jitter = int(rng.integers(-5, 5))  # not in time order: start/end times are min/max
        channel = int(rng.integers(1, 5))
        size = int(rng.choice([0, 1, 37, 900, 5000]))
        first = 10_000 if i == 0 else 0  # the first message is not the earliest
        calls.append(("add_message", (channel, t + jitter + first, rng.bytes(size), t, i)))
    return calls


def _finish(writer, metadata: bool):
    if metadata:
        writer.add_metadata("skyscan", {"sequence_id": "s0", "frames": "3", "ünïcode": "ø"})
        writer.add_attachment(0, 0, "config.yaml", "application/yaml", b"seed: 1\n" * 50)
    writer.finish()


def _replay(writer, calls, metadata: bool) -> None:
    for name, args in calls:
        getattr(writer, name)(*args)
    _finish(writer, metadata)


def _pair(calls, chunk_size: int, metadata: bool = True) -> tuple[bytes, bytes, LeanWriter]:
    ref = io.BytesIO()
    w = Writer(ref, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True)
    w.start(profile="", library="skyscan test")
    for name, args in calls:
        if name == "add_message":
            channel, log, data, pub, seq = args
            w.add_message(channel, log_time=log, data=data, publish_time=pub, sequence=seq)
        else:
            getattr(w, name)(*args)
    _finish(w, metadata)
    out = io.BytesIO()
    lean = LeanWriter(out, "skyscan test", chunk_size)
    _replay(lean, calls, metadata)
    return ref.getvalue(), out.getvalue(), lean


@pytest.mark.parametrize("messages,chunk_size", [(40, 4 << 20), (40, 700), (200, 6000), (1, 1), (0, 4 << 20)])
def test_the_same_bytes_as_the_mcap_writer(messages, chunk_size):
    rng = np.random.default_rng(messages * 7919 + chunk_size)
    ref, got, lean = _pair(_calls(rng, messages), chunk_size)
    assert got == ref
    assert lean.sha256 == hashlib.sha256(ref).hexdigest()
    # and the mcap reader, checking every CRC, reads it back
    reader = make_reader(io.BytesIO(got), validate_crcs=True)
    assert sum(1 for _ in reader.iter_messages()) == messages
    if chunk_size == 700 and messages:
        assert len(reader.get_summary().chunk_indexes) > 3  # the many-chunk case is many chunks


def test_the_same_bytes_without_metadata_or_attachment():
    ref, got, _ = _pair(_calls(np.random.default_rng(3), 25), 2000, metadata=False)
    assert got == ref


def test_a_chunk_closes_once_it_passes_the_chunk_size_not_when_it_reaches_it():
    # hand-sized records: schema 9 + 2 + (4 + 1) + (4 + 8) + 4 + 3 = 35 bytes, channel
    # 9 + 2 + 2 + (4 + 2) + (4 + 8) + 4 = 35, each message 9 + 22 + 9 = 40: a chunk of exactly
    # opening + 3 messages stays open until the 4th message is in it
    calls = [("register_schema", ("S", "protobuf", b"abc")), ("register_channel", ("/t", "protobuf", 1))]
    calls += [("add_message", (1, 1000 + i, bytes(9), 1000 + i, i)) for i in range(8)]
    ref, got, _ = _pair(calls, 35 + 35 + 3 * 40)
    assert got == ref
    chunks = make_reader(io.BytesIO(got)).get_summary().chunk_indexes
    assert [c.uncompressed_size for c in chunks] == [35 + 35 + 4 * 40, 4 * 40]


def test_writers_in_threads_write_the_same_bytes():
    # each thread compresses with its own zstd compressor (python-zstandard's are not thread-safe)
    from concurrent.futures import ThreadPoolExecutor

    calls = _calls(np.random.default_rng(9), 300)
    ref, _, _ = _pair(calls, 3000)

    def write(_):
        out = io.BytesIO()
        _replay(LeanWriter(out, "skyscan test", 3000), calls, True)
        return out.getvalue()

    with ThreadPoolExecutor(4) as pool:
        assert all(got == ref for got in pool.map(write, range(8)))
