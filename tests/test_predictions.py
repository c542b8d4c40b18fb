"""predictions/<sequence>.mcap: round trip, Foxglove boxes, atomic writes, clear errors."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader

from skyscan.errors import FormatError
from skyscan.format.predictions import (
    DETECTIONS_TOPIC,
    TRACK_BOXES_TOPIC,
    TRACKS_TOPIC,
    PredictionsInfo,
    PredictionsWriter,
    read_predictions,
)
from skyscan.results import Detections, FrameResult, TrackState


def _result(t: int, n_points: int, seed: int) -> FrameResult:
    rng = np.random.default_rng(seed)
    m = 3
    clusters = rng.integers(-1, m, n_points).astype(np.int32)
    det = Detections(center=rng.normal(0, 10, (m, 3)).astype(np.float32),
                     extent=rng.random((m, 3)).astype(np.float32),
                     num_points=np.bincount(clusters[clusters >= 0], minlength=m).astype(np.int32),
                     score=rng.random(m).astype(np.float32))
    cov = np.diag([0.04, 0.09, 0.01, 1.0, 1.0, 1.0])
    tracks = (TrackState(7, np.array([1.5, -2.0, 3.25]), np.array([4.0, 0.0, 0.0]), cov, "confirmed", 0.9),
              TrackState(9, np.array([10.0, 0.0, 1.0]), np.zeros(3), np.eye(6), "coasting", 0.2))
    return FrameResult(t, clusters, det, tracks, {"segment": 0.01})


def test_round_trip_is_exact(tmp_path: Path):
    path = tmp_path / "seq.mcap"
    results = [_result(1_000 + 100 * i, 50 + i, i) for i in range(4)]
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
        for r in results:
            w.write(r)
    info, back = read_predictions(path)
    assert info.sequence_id == "seq" and info.method == "m"
    assert len(back) == 4
    for a, b in zip(results, back):
        assert a.timestamp_ns == b.timestamp_ns
        assert b.clusters.dtype == np.int32 and np.array_equal(a.clusters, b.clusters)
        for k in ("center", "extent", "num_points", "score"):
            x, y = getattr(a.detections, k), getattr(b.detections, k)
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert [t.track_id for t in b.tracks] == [7, 9]
        assert np.array_equal(b.tracks[0].position, [1.5, -2.0, 3.25])
        assert np.array_equal(b.tracks[0].covariance, a.tracks[0].covariance)
        assert b.tracks[1].status == "coasting"
        assert b.timings == {}  # timings live in timings.csv, so predictions are reproducible


def test_boxes_are_foxglove_scene_updates_in_the_world_frame(tmp_path: Path):
    path = tmp_path / "seq.mcap"
    with PredictionsWriter(path, PredictionsInfo("seq", "m"), box_lifetime_ns=150_000_000) as w:
        w.write(_result(5_000_000_000, 10, 0))
    with open(path, "rb") as f:
        reader = make_reader(f)
        topics = {c.topic: (s.name, c.message_encoding) for c in reader.get_summary().channels.values()
                  for s in [reader.get_summary().schemas[c.schema_id]]}
        assert topics[TRACK_BOXES_TOPIC] == ("foxglove.SceneUpdate", "protobuf")
        assert topics[DETECTIONS_TOPIC][1] == topics[TRACKS_TOPIC][1] == "json"
        (_, _, msg), = reader.iter_messages(topics=[TRACK_BOXES_TOPIC])
    update = SceneUpdate.FromString(msg.data)
    assert msg.log_time == 5_000_000_000
    assert [e.id for e in update.entities] == ["track-7", "track-9"]
    e = update.entities[0]
    assert e.frame_id == "world" and e.lifetime.nanos == 150_000_000
    p = e.cubes[0].pose.position
    assert (p.x, p.y, p.z) == (1.5, -2.0, 3.25)
    # 4 sigma wide, clipped to [0.3, 3] m: sigma 0.2, 0.3, 0.1 m -> 0.8, 1.2, 0.4 m
    s = e.cubes[0].size
    assert (round(s.x, 6), round(s.y, 6), round(s.z, 6)) == (0.8, 1.2, 0.4)
    assert (e.timestamp.seconds, e.timestamp.nanos) == (5, 0)
    q = e.cubes[0].pose.orientation
    assert (q.x, q.y, q.z, q.w) == (0, 0, 0, 1)
    c = e.cubes[0].color
    assert (c.r, c.g, c.b, c.a) == pytest.approx((0.1, 0.9, 1.0, 0.6))  # confirmed: cyan
    text = e.texts[0]
    assert text.text == "track 7 (confirmed)" and text.billboard
    assert text.pose.position.z == pytest.approx(3.25 + 0.4 / 2 + 0.3)  # 0.3 m over the box's top
    assert text.pose.orientation.w == 1
    coasting = update.entities[1]
    s, c = coasting.cubes[0].size, coasting.cubes[0].color
    assert (s.x, s.y, s.z) == (3.0, 3.0, 3.0)  # sigma 1 m: 4 m, clipped to 3
    assert (c.r, c.g, c.b, c.a) == pytest.approx((0.7, 0.7, 0.7, 0.4))  # coasting: grey
    long = tmp_path / "long.mcap"
    with PredictionsWriter(long, PredictionsInfo("seq", "m"), box_lifetime_ns=1_500_000_000) as w:
        w.write(_result(5_000_000_000, 10, 0))
    with open(long, "rb") as f:
        (_, _, msg), = make_reader(f).iter_messages(topics=[TRACK_BOXES_TOPIC])
    life = SceneUpdate.FromString(msg.data).entities[0].lifetime
    assert (life.seconds, life.nanos) == (1, 500_000_000)


def test_a_failed_write_leaves_no_file(tmp_path: Path):
    path = tmp_path / "seq.mcap"
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
        w.write(_result(100, 5, 0))
        assert not path.exists()  # only a hidden temporary name until the file is complete
    assert path.exists()
    path.unlink()
    with pytest.raises(ValueError, match="increase"):
        with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
            w.write(_result(200, 5, 0))
            w.write(_result(100, 5, 1))
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="must increase, got 200 after 200"):  # strictly
        with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
            w.write(_result(200, 5, 0))
            w.write(_result(200, 5, 1))
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:  # a first frame at t = 0
        w.write(_result(0, 5, 0))
    assert [r.timestamp_ns for r in read_predictions(path)[1]] == [0]


def test_bad_files_are_one_clear_error(tmp_path: Path, dataset: Path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not mcap at all")
    with pytest.raises(FormatError, match="not an MCAP file"):
        read_predictions(junk)
    good = tmp_path / "seq.mcap"
    with PredictionsWriter(good, PredictionsInfo("seq", "m")) as w:
        w.write(_result(100, 5, 0))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[:-40])
    with pytest.raises(FormatError, match="truncated"):
        read_predictions(cut)
    with pytest.raises(FormatError, match="not a predictions file"):
        read_predictions(dataset / "sequences" / "seq000.mcap")


def _messages_without_crcs(data: bytes) -> list[bytes] | None:
    """The messages as the mcap package reads them with its CRC checks off (None if it fails)."""
    import io
    try:
        return [m.data for _, _, m in make_reader(io.BytesIO(data)).iter_messages()]
    except Exception:
        return None


def test_a_flipped_byte_is_an_error_never_other_predictions(tmp_path: Path):
    """A bit flip that zstd still decodes changes detections silently unless the chunk CRC is
    checked (65 of 1000 random flips of a real predictions file did, before): now it is one error.
    A flip that zstd cannot decode is one error too, not zstandard's traceback."""
    path = tmp_path / "seq.mcap"
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
        for i in range(3):
            w.write(_result(1_000 + 100 * i, 400, i))
    data = path.read_bytes()
    clean = _messages_without_crcs(data)
    with open(path, "rb") as f:
        (chunk,) = make_reader(f).get_summary().chunk_indexes
    start = chunk.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len("zstd") + 8  # the compressed records
    assert data[start:start + 4] == b"\x28\xb5\x2f\xfd"  # zstd's frame magic
    silent = next(k for k in range(start + 4, start + chunk.compressed_size)
                  if (m := _messages_without_crcs(data[:k] + bytes([data[k] ^ 1]) + data[k + 1:]))
                  is not None and m != clean)
    flipped = tmp_path / "flipped.mcap"
    flipped.write_bytes(data[:silent] + bytes([data[silent] ^ 1]) + data[silent + 1:])
    with pytest.raises(FormatError, match=r"flipped.mcap: unreadable predictions \(.*CRC"):
        read_predictions(flipped)
    flipped.write_bytes(data[:start] + b"\0\0\0\0" + data[start + 4:])
    with pytest.raises(FormatError, match=r"flipped.mcap: unreadable predictions \(ZstdError: "):
        read_predictions(flipped)
    # the metadata record (the method's name) lies outside the chunks, and the mcap package's
    # writer records no CRC of the data section: the record carries its own sha256
    at = data.index(b"\x01\x00\x00\x00m") + 4  # the method's name, "m"
    flipped.write_bytes(data[:at] + b"n" + data[at + 1:])
    with pytest.raises(FormatError, match=r"flipped.mcap: the 'skyscan.predictions' metadata record does not match its sha256"):
        read_predictions(flipped)
    # the chunk's uncompressed size (outside every CRC), which the mcap package sizes its buffer by
    size_at = chunk.chunk_start_offset + 9 + 8 + 8
    assert struct.unpack_from("<Q", data, size_at)[0] == chunk.uncompressed_size
    flipped.write_bytes(data[:size_at] + struct.pack("<Q", (1 << 64) - 1) + data[size_at + 8:])
    with pytest.raises(FormatError, match=r"flipped.mcap: unreadable predictions \(OverflowError: .*damaged"):
        read_predictions(flipped)


def test_opening_a_predictions_file_as_a_sequence_says_what_it_is(tmp_path: Path):
    import skyscan

    path = tmp_path / "seq.mcap"
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
        w.write(_result(1_000, 50, 0))
    with pytest.raises(FormatError, match="a skyscan predictions file .*read_predictions"):
        skyscan.open(path)


def test_reading_predictions_leaves_the_sequence_readers_summary_cache(tmp_path: Path, dataset: Path):
    """The sequence reader reuses the last file's parsed schema records (every file of a dataset
    starts its summary with the same ones); evaluation reads a predictions file between any two
    sequence files, and must not throw that away each time."""
    from skyscan.format import SequenceReader, lean

    with SequenceReader(dataset / "sequences" / "seq000.mcap"):
        pass
    before = lean._KNOWN_PREFIX
    path = tmp_path / "p.mcap"
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
        w.write(_result(100, 5, 0))
    read_predictions(path)
    assert before is not None and lean._KNOWN_PREFIX is before


def test_a_flipped_byte_in_the_summary_is_one_error(tmp_path: Path):
    """The mcap package checks only the chunks' CRCs; the summary's is checked too."""
    path = tmp_path / "seq.mcap"
    with PredictionsWriter(path, PredictionsInfo("seq", "m")) as w:
        w.write(_result(100, 50, 0))
    data = path.read_bytes()
    summary_start = struct.unpack("<Q", data[-8 - 20:-8 - 12])[0]
    at = summary_start + 20
    path.write_bytes(data[:at] + bytes([data[at] ^ 1]) + data[at + 1:])
    with pytest.raises(FormatError, match=r"seq.mcap: summary section: CRC mismatch"):
        read_predictions(path)
