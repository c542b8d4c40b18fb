"""The reader's fast paths read exactly what the plain ones read, and every corruption still fails.

A file is read whole at opening when it is small (:data:`skyscan.format.reader.SMALL_FILE`), else
record by record; a large zstd chunk is decompressed into a reused buffer
(:data:`skyscan.format.chunks.REUSE_MIN`), else into bytes of its own. Each test runs on every
combination, forced by the two thresholds, against the frames that were written (the oracle) and
the ``mcap`` package's reading of the same file.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

from skyscan.errors import CorruptFileError, FormatError, SchemaError, TruncatedFileError
from skyscan.format import SequenceReader, codec, reader, write_sequence
from skyscan.format import chunks as chunk_reader

from conftest import make_frames, make_info

PATHS = {"whole+reuse": (1 << 40, 0), "whole+fresh": (1 << 40, 1 << 40),
         "streamed+reuse": (0, 0), "streamed+fresh": (0, 1 << 40)}


@pytest.fixture(params=sorted(PATHS))
def path_kind(request, monkeypatch) -> str:
    small, reuse = PATHS[request.param]
    monkeypatch.setattr(reader, "SMALL_FILE", small)
    monkeypatch.setattr(chunk_reader, "REUSE_MIN", reuse)
    return request.param


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> tuple[Path, list]:
    """A file of 3 zstd chunks (4 MiB each) whose chunk boundaries fall inside frames."""
    frames = make_frames(seed=3, n_frames=8, n_points=40_000)
    path = tmp_path_factory.mktemp("paths") / "big.mcap"
    write_sequence(path, make_info("big"), frames, "big: true\n")
    return path, frames


def _same(got, want) -> bool:
    return (got.timestamp_ns == want.timestamp_ns and got.points.equals(want.points)
            and got.objects == want.objects and np.array_equal(got.sensor_pose, want.sensor_pose))


def test_the_file_has_frames_across_chunk_boundaries(written):
    path, _ = written
    with open(path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    # a frame's messages share one log time: a chunk ending at the time the next one starts splits it
    assert any(a.message_end_time == b.message_start_time for a, b in zip(chunks, chunks[1:]))


def test_every_path_reads_the_frames_that_were_written(written, path_kind):
    path, frames = written
    with SequenceReader(path) as r:
        got = list(r)
        assert [o for _, o in r.iter_objects()] == [f.objects for f in frames]
        counts, points = r.verify()
    assert len(got) == len(frames) and all(_same(g, w) for g, w in zip(got, frames))
    assert all(a.flags["C_CONTIGUOUS"] and a.flags["OWNDATA"] for g in got
               for a in (g.points.xyz, g.points.intensity, g.points.ring, g.points.class_id))
    with open(path, "rb") as f:  # the mcap package counts the same messages
        want = {}
        for _, ch, _ in make_reader(f, validate_crcs=True).iter_messages():
            want[ch.topic] = want.get(ch.topic, 0) + 1
    assert counts == want and points == sum(len(f.points) for f in frames)


def test_two_readers_interleaved_keep_their_own_chunks(written, path_kind, tmp_path):
    """Reused buffers come from a pool: two iterations at once must not share one."""
    path, frames = written
    other = tmp_path / "other.mcap"
    frames2 = make_frames(seed=4, n_frames=8, n_points=40_000)
    write_sequence(other, make_info("other"), frames2, "other: true\n")
    with SequenceReader(path) as a, SequenceReader(other) as b:
        pairs = list(zip(a, b, strict=True))
    assert all(_same(x, w) for (x, _), w in zip(pairs, frames))
    assert all(_same(y, w) for (_, y), w in zip(pairs, frames2))
    with SequenceReader(path) as again:  # and a buffer handed back is good for the next reader
        assert all(_same(g, w) for g, w in zip(again, frames, strict=True))


def test_chunk_buffers_go_back_to_a_bounded_pool_and_are_reused(written, monkeypatch):
    """Memory stays flat however many readers come and go: each reader takes a buffer from the pool
    (or a new one) and gives it back when done; the pool keeps at most ``_SPARE_MAX`` of them, and
    the next reader decompresses into one of those instead of allocating its own."""
    monkeypatch.setattr(chunk_reader, "_SPARE", [])
    monkeypatch.setattr(chunk_reader, "REUSE_MIN", 0)
    path, frames = written
    readers = [SequenceReader(path) for _ in range(4)]
    iterators = [iter(r) for r in readers]
    for it in iterators:
        next(it)  # four iterations at once, each holding a buffer of its own
    assert chunk_reader._SPARE == []
    for it in iterators:
        assert sum(1 for _ in it) == len(frames) - 1
    assert len(chunk_reader._SPARE) == chunk_reader._SPARE_MAX == 2
    assert all(isinstance(b, bytearray) and len(b) >= 1 << 20 for b in chunk_reader._SPARE)
    kept = list(chunk_reader._SPARE)
    with SequenceReader(path) as again:
        it = iter(again)
        got = [next(it)]
        assert chunk_reader._SPARE == [kept[0]] and chunk_reader._SPARE[0] is kept[0]  # took kept[1]
        got += list(it)
    assert all(_same(g, w) for g, w in zip(got, frames, strict=True))
    assert [id(b) for b in chunk_reader._SPARE] == [id(b) for b in kept]  # and gave it back
    for r in readers:
        r.close()


def _chunk_header(path: Path, k: int) -> int:
    """Byte offset of chunk ``k``'s uncompressed-size field (after opcode, length, start, end)."""
    with open(path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    return chunks[k].chunk_start_offset + 9 + 16


def _patched(src: Path, dst: Path, offset: int, value: bytes) -> Path:
    data = bytearray(src.read_bytes())
    data[offset:offset + len(value)] = value
    dst.write_bytes(bytes(data))
    return dst


@pytest.mark.parametrize("delta", [-1, 1])
def test_a_chunk_whose_size_field_lies_is_refused_naming_file_and_chunk(written, path_kind, tmp_path,
                                                                        delta):
    path, _ = written
    at = _chunk_header(path, 1)
    (size,) = struct.unpack_from("<Q", path.read_bytes(), at)
    bad = _patched(path, tmp_path / "size.mcap", at, struct.pack("<Q", size + delta))
    with pytest.raises(FormatError, match=r"size.mcap: corrupt MCAP data \(chunk 2 of 3 .*bytes"):
        with SequenceReader(bad) as r:
            list(r)


def test_a_chunk_crc_that_differs_is_caught(written, path_kind, tmp_path):
    path, _ = written
    at = _chunk_header(path, 2) + 8  # the CRC follows the uncompressed size
    (crc,) = struct.unpack_from("<I", path.read_bytes(), at)
    bad = _patched(path, tmp_path / "crc.mcap", at, struct.pack("<I", crc ^ 1))
    with pytest.raises(CorruptFileError, match=r"crc.mcap: chunk 3 of 3 \(at byte \d+\): CRC mismatch"):
        with SequenceReader(bad) as r:
            list(r)


def test_a_cut_zstd_frame_is_refused(written, path_kind, tmp_path):
    """A chunk record whose compressed bytes end early (its lengths say so, so the record still
    parses): decompression must not hand back the part it got."""
    path, _ = written
    data = path.read_bytes()
    at = _chunk_header(path, 0)
    start = at - 16 - 9
    (clen,) = struct.unpack_from("<I", data, at + 12)
    pos = at + 16 + clen  # the compressed length
    (n,) = struct.unpack_from("<Q", data, pos)
    rec = bytearray(data[start:pos] + struct.pack("<Q", n // 2) + data[pos + 8:pos + 8 + n // 2])
    struct.pack_into("<Q", rec, 1, len(rec) - 9)  # the record's own length
    (tmp_path / "rec.bin").write_bytes(bytes(rec))
    with open(tmp_path / "rec.bin", "rb") as f:
        with pytest.raises(chunk_reader.ChunkError, match="chunk 1 of 1 .*did not decompress full frame"):
            list(chunk_reader.iter_chunks(f, [(0, len(rec))]))


def test_a_flipped_summary_byte_and_a_truncated_file_fail_on_opening(written, path_kind, tmp_path):
    path, _ = written
    data = path.read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)
    bad = _patched(path, tmp_path / "summary.mcap", summary_start + 12,
                   bytes([data[summary_start + 12] ^ 0x40]))
    with pytest.raises(CorruptFileError, match="summary.mcap: summary section: CRC mismatch"):
        SequenceReader(bad)
    cut = tmp_path / "truncated.mcap"
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(TruncatedFileError, match="truncated.mcap: truncated"):
        SequenceReader(cut)


def test_a_foreign_schema_after_a_good_file_is_still_refused(written, path_kind, tmp_path):
    """The summary's schema records and their checks are remembered between files: a file whose
    records differ must be checked afresh."""
    from test_integrity import _foreign

    path, frames = written
    with SequenceReader(path) as r:  # the good file's schemas are now the remembered ones
        assert r.num_frames == len(frames)
    bag = tmp_path / "ros2.mcap"
    _foreign(bag)
    with pytest.raises(SchemaError, match="ros2.mcap: topic"):
        SequenceReader(bag)
    with SequenceReader(path) as r:  # and the good one reads again after it
        assert _same(next(iter(r)), frames[0])


def test_a_point_layout_that_differs_from_the_checked_one_is_refused():
    from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

    pts = make_frames(n_frames=1, n_points=50)[0].points
    good = codec.encode_points(pts, 0)
    assert codec.decode_points(good).equals(pts)  # this layout is now the remembered one
    msg = PointCloud()
    msg.ParseFromString(good)
    msg.fields[2].offset = 9  # z one byte later
    with pytest.raises(ValueError, match="point fields"):
        codec.decode_points(msg.SerializeToString())
    wide = PointCloud()  # a later 1.x: 4 more bytes a point, after the known fields
    wide.ParseFromString(good)
    wide.point_stride = 32
    raw = np.frombuffer(wide.data, np.uint8).reshape(-1, 28)
    wide.data = np.hstack([raw, np.full((len(raw), 4), 0xAB, np.uint8)]).tobytes()
    assert codec.decode_points(wide.SerializeToString()).equals(pts)
    assert codec.decode_points(good).equals(pts)


def test_the_pose_is_scipys_rotation_and_the_translation():
    rng = np.random.default_rng(5)
    for r, t in zip(Rotation.random(50, random_state=rng), rng.normal(0, 100, (50, 3))):
        pose = codec.decode_tf(codec.encode_tf(np.block([[r.as_matrix(), t[:, None]],
                                                         [np.zeros((1, 3)), np.ones((1, 1))]]), 0))
        np.testing.assert_allclose(pose[:3, :3], r.as_matrix(), atol=1e-12)
        np.testing.assert_array_equal(pose[:3, 3], t)
        np.testing.assert_array_equal(pose[3], [0, 0, 0, 1])
        assert pose.dtype == np.float64 and pose.flags["C_CONTIGUOUS"]


def test_decoded_points_are_what_the_checked_constructor_accepts(written):
    """The decoder builds Points without the constructor's checks: its arrays must pass them."""
    from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

    from skyscan.frame import POINT_FIELDS, Points

    path, _ = written
    with SequenceReader(path) as r:
        decoded = [f.points for f in r]
    msg = PointCloud()  # a format 1.0 message: no `return` field, every point the strongest return
    msg.ParseFromString(codec.encode_points(decoded[0], 0))
    del msg.fields[-1]
    assert msg.fields[-1].name == "class_id"
    v10 = codec.decode_points(msg.SerializeToString())
    assert v10.return_id.dtype == np.uint8 and not v10.return_id.any()
    for p in (*decoded, v10):
        for name, (dtype, tail, _, _) in POINT_FIELDS.items():
            a = getattr(p, name)
            assert a.dtype == dtype and a.shape == (len(p), *tail) and a.flags["C_CONTIGUOUS"], name
        assert Points(**{name: getattr(p, name) for name in POINT_FIELDS}).equals(p)


def test_a_label_from_json_is_the_constructors_label():
    """from_json sets the fields without calling __init__: it must equal the constructor's label,
    value for value and type for type, also from JSON ints, and that needs no __post_init__."""
    import dataclasses

    from skyscan.frame import ObjectLabel

    assert not hasattr(ObjectLabel, "__post_init__")  # else from_json would skip it
    rng = np.random.default_rng(9)
    for k in range(50):
        c, s, o, v = rng.normal(size=3), rng.random(3), rng.normal(size=4), rng.normal(size=3)
        doc = {"track_id": k + 1, "class_id": k % 9, "class": "x", "center": c.tolist(),
               "size": [int(x) for x in 10 * s] if k % 2 else s.tolist(), "orientation": o.tolist(),
               "velocity": v.tolist(), "t_offset_ns": 1000 * k, "num_points": k,
               "visible": (k % 3 > 0) if k % 2 else int(k % 3 > 0)}
        want = ObjectLabel(k + 1, k % 9, tuple(map(float, c)), tuple(float(x) for x in doc["size"]),
                           tuple(map(float, o)), tuple(map(float, v)), 1000 * k, k, k % 3 > 0)
        got = ObjectLabel.from_json(doc)
        assert got == want and hash(got) == hash(want) and repr(got) == repr(want)
        assert [type(x) for x in dataclasses.astuple(got)] == [type(x) for x in dataclasses.astuple(want)]
        assert all(type(x) is float for x in got.size)
        with pytest.raises(dataclasses.FrozenInstanceError):
            got.track_id = 0


def test_readers_in_threads_read_what_was_written(written, path_kind):
    """Each thread decompresses with its own zstd decompressor (python-zstandard's are not safe to
    share) and its own reused buffer."""
    from concurrent.futures import ThreadPoolExecutor

    path, frames = written

    def read(_):
        with SequenceReader(path) as r:
            return list(r)

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(read, range(8)))
    assert all(len(got) == len(frames) and all(_same(g, w) for g, w in zip(got, frames)) for got in results)


def test_a_label_vector_of_the_wrong_length_does_not_parse():
    from skyscan.frame import ObjectLabel

    good = {"track_id": 1, "class_id": 1, "center": [1, 2, 3], "size": [1, 1, 1],
            "orientation": [0, 0, 0, 1], "velocity": [0, 0, 0], "t_offset_ns": 5, "num_points": 2,
            "visible": True}
    assert ObjectLabel.from_json(good).center == (1.0, 2.0, 3.0)
    for key, bad in [("center", [1, 2]), ("orientation", [0, 0, 1]), ("velocity", [0, 0, 0, 0])]:
        with pytest.raises(ValueError):
            ObjectLabel.from_json({**good, key: bad})
