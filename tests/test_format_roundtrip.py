"""Frames built here -> dataset on disk -> read back equal, field by field, dtype by dtype."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from skyscan.format import Dataset, SequenceReader, validate_dataset
from skyscan.frame import POINT_FIELDS

from conftest import make_frames, resave_mcap


def test_round_trip_field_by_field(dataset: Path):
    ds = Dataset(dataset)
    assert ds.sequence_ids == ["seq000", "seq001"]
    assert ds.split("train") == ["seq000"] and ds.split("test") == ["seq001"]
    for k, sid in enumerate(ds.sequence_ids):
        want = make_frames(seed=k)
        got = list(ds.frames(sid))
        assert len(got) == len(want)
        for g, w in zip(got, want):
            assert g.timestamp_ns == w.timestamp_ns
            np.testing.assert_allclose(g.sensor_pose, w.sensor_pose, atol=1e-12)
            for name, (dtype, _, _, _) in POINT_FIELDS.items():
                a, b = getattr(g.points, name), getattr(w.points, name)
                assert a.dtype == dtype == b.dtype, name
                assert a.flags["C_CONTIGUOUS"], name
                np.testing.assert_array_equal(a, b, err_msg=name)
            assert g.objects == w.objects  # frozen dataclasses: every label field, exactly


def test_manifest_counts_and_metadata(dataset: Path):
    ds = Dataset(dataset)
    m = ds.manifest
    assert [s.frames for s in m.sequences] == [3, 3]
    assert [s.points for s in m.sequences] == [1500, 1500]
    with ds.open("seq001") as r:
        assert r.info.sequence_id == "seq001" and r.info.seed == 7
        assert r.num_frames == 3
        assert r.config_yaml() == "handmade: true\n"
    assert validate_dataset(dataset, checksums=True).ok
    assert not (dataset / ".skyscan-journal.jsonl").exists()


def test_empty_frame_round_trips(tmp_path: Path):
    from skyscan.format import write_sequence
    from skyscan.frame import Frame, Points

    from conftest import make_info

    path = tmp_path / "empty.mcap"
    write_sequence(path, make_info("empty"), [Frame(5, np.eye(4), Points.empty(), ())], "{}\n")
    (frame,) = list(SequenceReader(path))
    assert len(frame.points) == 0 and frame.objects == () and frame.timestamp_ns == 5


def test_decodes_with_plain_mcap_and_protobuf_decoder(dataset: Path):
    """Another implementation (mcap + mcap_protobuf's dynamic decoder) reads what we wrote."""
    path = dataset / "sequences" / "seq000.mcap"
    want = make_frames(seed=0)
    seen = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message in reader.iter_messages():
            seen.setdefault(channel.topic, []).append((schema.name, schema.encoding, message))
        for _, channel, message, decoded in reader.iter_decoded_messages(
                topics=["/lidar/points", "/tf", "/labels/boxes"]):
            i = (message.log_time - 1_000_000_000) // 100_000_000
            if channel.topic == "/lidar/points":
                assert decoded.point_stride == 28 and decoded.frame_id == "lidar"
                # Foxglove places the cloud by this pose within its frame: it must be the identity
                pos, rot = decoded.pose.position, decoded.pose.orientation
                assert (pos.x, pos.y, pos.z, rot.x, rot.y, rot.z, rot.w) == (0, 0, 0, 0, 0, 0, 1)
                assert decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos == message.log_time
                fields = {fl.name: fl.offset for fl in decoded.fields}
                x = np.frombuffer(decoded.data, np.float32).reshape(-1, 7)[:, fields["x"] // 4]
                np.testing.assert_array_equal(x, want[i].points.xyz[:, 0])
            elif channel.topic == "/tf":
                assert (decoded.parent_frame_id, decoded.child_frame_id) == ("world", "lidar")
                # a viewer looks the transform up by this time
                assert decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos == message.log_time
                assert decoded.translation.z == pytest.approx(1.8)
            else:
                ids = sorted(e.id for e in decoded.entities)
                assert ids == ["1", "2"]
                drone = next(e for e in decoded.entities if e.id == "1")
                assert drone.cubes[0].size.x == pytest.approx(0.6)
                assert drone.lifetime.nanos == 150_000_000
    assert {t: {s[:2] for s in v} for t, v in seen.items()} == {
        "/lidar/points": {("foxglove.PointCloud", "protobuf")},
        "/labels/boxes": {("foxglove.SceneUpdate", "protobuf")},
        "/tf": {("foxglove.FrameTransform", "protobuf")},
        "/labels/objects": {("skyscan.ObjectLabels", "jsonschema")},
    }
    labels = json.loads(seen["/labels/objects"][0][2].data)
    assert labels["objects"][0]["class"] == "drone" and labels["objects"][1]["num_points"] == 0


def _rerun() -> str:
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else (shutil.which("rerun") or "")


@pytest.mark.skipif(not _rerun(), reason="the rerun binary ships with rerun-sdk")
def test_rerun_mcap_check_passes(dataset: Path):
    for path in sorted((dataset / "sequences").glob("*.mcap")):
        out = subprocess.run([_rerun(), "mcap", "check", "--full", str(path)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stdout + out.stderr
        for topic in ("/lidar/points", "/labels/boxes", "/tf", "/labels/objects"):
            line = next(ln for ln in out.stdout.splitlines() if topic in ln)
            assert line.split()[0] == "ok", line


def test_lean_chunk_reader_matches_the_mcap_reader(tmp_path: Path):
    """skyscan's fast message walk yields exactly what the mcap package reads, across chunks."""
    from skyscan.format import write_sequence
    from skyscan.format.chunks import iter_chunk_messages
    from skyscan.format.lean import read_metadata, read_summary

    from conftest import make_info

    path = tmp_path / "big.mcap"
    write_sequence(path, make_info("big"), make_frames(n_frames=8, n_points=40_000), "{}\n")
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) >= 2
        want = [(c.id, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
        lean = read_summary(f)
        assert lean.chunks == sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)
        assert lean.channels == {i: (c.topic, c.schema_id) for i, c in summary.channels.items()}
        assert lean.schemas == {i: (s.name, s.encoding) for i, s in summary.schemas.items()}
        assert lean.message_counts == summary.statistics.channel_message_counts
        assert lean.metadata == {m.name: (m.offset, m.length) for m in summary.metadata_indexes}
        assert lean.attachments == {a.name: (a.offset, a.length) for a in summary.attachment_indexes}
        got = [(cid, t, bytes(d)) for cid, t, d in iter_chunk_messages(f, lean.chunks)]
        assert got == want
        (idx,) = summary.metadata_indexes
        name, meta = read_metadata(f, idx.offset, idx.length)
        (ref,) = list(reader.iter_metadata())
        assert (name, meta) == (ref.name, ref.metadata)


def test_rotation_helpers_agree_with_scipy():
    from scipy.spatial.transform import Rotation

    from skyscan.rotations import matrix_from_quat, quat_from_matrix, quat_mul

    rots = Rotation.random(200, random_state=np.random.default_rng(0))
    for r in rots:
        q = r.as_quat()
        q = -q if q[3] < 0 else q
        np.testing.assert_allclose(quat_from_matrix(r.as_matrix()), q, atol=1e-12)
        np.testing.assert_allclose(matrix_from_quat(q), r.as_matrix(), atol=1e-12)
    a, b = rots[0], rots[1]
    np.testing.assert_allclose(matrix_from_quat(quat_mul(a.as_quat(), b.as_quat())),
                               (a * b).as_matrix(), atol=1e-12)


@pytest.mark.parametrize("compression, chunked", [("lz4", True), ("none", True), ("none", False)])
def test_files_rewritten_by_other_tools_still_read(tmp_path: Path, dataset: Path, compression, chunked):
    """A sequence re-saved with other chunking or compression reads back the same frames."""
    from mcap.writer import CompressionType

    src = dataset / "sequences" / "seq000.mcap"
    dst = tmp_path / "resaved.mcap"
    resave_mcap(src, dst, compression=CompressionType[compression.upper()], use_chunking=chunked)
    got, want = list(SequenceReader(dst)), list(SequenceReader(src))
    assert len(got) == len(want) == 3
    for g, w_ in zip(got, want, strict=True):
        assert g.points.equals(w_.points) and g.objects == w_.objects


def test_labels_decode_exactly_with_the_fast_json_parser():
    """The labels' parser (orjson where installed) gives back every float exactly, edge cases too."""
    import json
    import math

    from skyscan.format.codec import decode_objects, encode_objects
    from skyscan.frame import ObjectLabel

    awkward = [0.1 + 0.2, 1e-300, 5e-324, 1.7976931348623157e308, -0.0, 2.0**-1074 * 3, 123456.789e-17,
               -9.999999999999999e22, 1 / 3]
    labels = tuple(
        ObjectLabel(track_id=i + 1, class_id=1, center=(v, -v, 1.5), size=(v, 1.0, 2.0),
                    orientation=(0.0, 0.0, v, 1.0), velocity=(v, 0.0, -v), t_offset_ns=i,
                    num_points=i, visible=bool(i % 2))
        for i, v in enumerate(awkward))
    data = encode_objects(labels, 5)
    got = decode_objects(data)
    assert got == labels
    assert got == tuple(ObjectLabel.from_json(o) for o in json.loads(data)["objects"])
    assert math.copysign(1.0, got[4].center[0]) == -1.0  # -0.0 keeps its sign
