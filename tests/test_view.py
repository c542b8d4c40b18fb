"""``skyscan view --save``: the .rrd passes ``rerun rrd verify`` and holds what the dataset holds.

The file is read back with the Rerun SDK's own reader (``rerun.chunk.RrdReader``); expected values
come from the hand-made frames of ``conftest`` (or, for a generated dataset, from skyscan's reader),
never from the code under test.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from conftest import make_frames
from skyscan.bench.cli import main
from skyscan.bench.rerun_columns import covariance_ellipsoid
from skyscan.bench.run import RUN_FILE
from skyscan.format import Dataset
from skyscan.format.predictions import PREDICTIONS_DIR, PredictionsInfo, PredictionsWriter
from skyscan.results import Detections, FrameResult, TrackState
from skyscan.rotations import matrix_from_quat

rerun_chunk = pytest.importorskip("rerun.chunk")

POINT_FIELDS = ("intensity", "ring", "t_offset_ns", "instance", "class_id")


def _rerun() -> str:
    return str(Path(sys.executable).with_name("rerun"))


def read_rrd(path: Path) -> dict[str, dict[str, dict[str, list]]]:
    """recording id -> entity -> column -> rows (one per logged frame, in sensor-time order)."""
    reader = rerun_chunk.RrdReader(path)
    out: dict[str, dict[str, dict[str, list]]] = {}
    for store in reader.recordings():
        entities: dict[str, list[pa.RecordBatch]] = {}
        for chunk in reader.stream(store=store):
            if not chunk.is_static:
                entities.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
        rec = out.setdefault(store.recording_id, {})
        for entity, batches in entities.items():
            table = pa.Table.from_batches(batches).sort_by("sensor_time")
            rec[entity] = {name: table.column(name).to_pylist() for name in table.column_names}
    return out


def verify(path: Path) -> None:
    done = subprocess.run([_rerun(), "rrd", "verify", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr


def test_saved_rrd_verifies_and_holds_every_field_box_and_pose(dataset: Path, tmp_path: Path):
    out = tmp_path / "view.rrd"
    assert main(["view", str(dataset), "--save", str(out), "--no-progress"]) == 0
    verify(out)
    recs = read_rrd(out)
    assert sorted(recs) == ["ds/seq000", "ds/seq001"]
    for k, sid in enumerate(("seq000", "seq001")):
        frames = make_frames(seed=k)  # what conftest wrote into the sequence
        rec = recs[f"ds/{sid}"]
        times = [f.timestamp_ns for f in frames]
        for entity in ("/world/lidar", "/world/lidar/points", "/world/lidar/labels"):
            got = [int(np.datetime64(t, "ns").astype(np.int64)) for t in rec[entity]["sensor_time"]]
            assert got == times, entity
        pts, boxes, pose = rec["/world/lidar/points"], rec["/world/lidar/labels"], rec["/world/lidar"]
        for i, f in enumerate(frames):
            np.testing.assert_array_equal(np.array(pts["Points3D:positions"][i], np.float32), f.points.xyz)
            np.testing.assert_array_equal(pts["Points3D:class_ids"][i], f.points.class_id)
            for name in POINT_FIELDS:
                np.testing.assert_array_equal(np.array(pts[f"skyscan.Point:{name}"][i]),
                                              getattr(f.points, name), err_msg=name)
            # conftest's two objects: a drone at (10 + i, 2, 3.5) of 0.6 x 0.6 x 0.2 m, a tree
            np.testing.assert_allclose(boxes["Boxes3D:centers"][i], [[10.0 + i, 2.0, 3.5], [-5, 7, 2]])
            np.testing.assert_allclose(boxes["Boxes3D:half_sizes"][i], [[0.3, 0.3, 0.1], [1.5, 1.5, 3]],
                                       rtol=1e-6)
            assert boxes["Boxes3D:labels"][i] == ["drone #1", "tree #2"]
            assert boxes["Boxes3D:class_ids"][i] == [1, 2]
            assert boxes["skyscan.ObjectLabel:num_points"][i] == [42, 0]
            np.testing.assert_allclose(pose["Transform3D:translation"][i], [[0.0, 0.0, 1.8]])
            np.testing.assert_allclose(pose["Transform3D:quaternion"][i], [[0, 0, 0, 1]], atol=1e-7)


def test_view_of_a_generated_dataset_matches_the_reader_frame_by_frame(tmp_path: Path):
    from skyscan.generators.dataset import generate_dataset
    from skyscan.generators.presets import resolve

    cfg, preset = resolve("tiny")
    root = tmp_path / "tiny"
    generate_dataset(cfg, root, preset=preset, workers=1)
    ds = Dataset(root)
    sid = next(s.id for s in ds.manifest.sequences if s.frames > 1)
    out = tmp_path / "one.rrd"
    assert main(["view", str(root), "--sequence", sid, "--save", str(out), "--no-progress"]) == 0
    verify(out)
    (rec,) = read_rrd(out).values()
    frames = list(ds.frames(sid))
    pts, boxes = rec["/world/lidar/points"], rec["/world/lidar/labels"]
    assert len(pts["frame"]) == len(boxes["frame"]) == len(frames) > 1
    for i, f in enumerate(frames):
        assert len(pts["Points3D:positions"][i]) == len(f.points) > 0
        np.testing.assert_array_equal(np.array(pts["skyscan.Point:instance"][i]), f.points.instance)
        assert boxes["skyscan.ObjectLabel:track_id"][i] == [o.track_id for o in f.objects]


def test_view_of_one_sequence_file(dataset: Path, tmp_path: Path):
    out = tmp_path / "seq.rrd"
    assert main(["view", str(dataset / "sequences" / "seq001.mcap"), "--save", str(out)]) == 0
    verify(out)
    assert list(read_rrd(out)) == ["seq001/seq001"]


@pytest.mark.parametrize("argv, message", [
    (["--sequence", "nope"], "no sequence 'nope'"),
    (["--run", "UNFINISHED"], "not a finished run folder"),
    (["--run", "RUN", "--sequence", "seq000"], "no predictions for sequence 'seq000'"),
    (["--run", "OTHER"], "is not the dataset"),
    (["--run", "BROKEN"], "run.yaml: not valid YAML (while parsing"),
])
def test_bad_input_is_one_error_and_no_file(dataset: Path, tmp_path: Path, capsys, argv, message):
    (tmp_path / "out").mkdir()
    out = tmp_path / "out" / "x.rrd"
    write_run(tmp_path / "run", "seq001", make_frames(seed=1))
    write_run(tmp_path / "unfinished", "seq001", make_frames(seed=1))
    (tmp_path / "unfinished" / RUN_FILE).unlink()
    write_run(tmp_path / "other", "seq001", make_frames(seed=1))  # a run record of another dataset
    (tmp_path / "other" / RUN_FILE).write_text("method: hand\ndataset: {sha256: '" + "ab" * 32 + "'}\n")
    write_run(tmp_path / "broken", "seq001", make_frames(seed=1))
    (tmp_path / "broken" / RUN_FILE).write_text("method: [\n")
    argv = [a.replace("RUN", str(tmp_path / "run")).replace("UNFINISHED", str(tmp_path / "unfinished"))
            .replace("OTHER", str(tmp_path / "other")).replace("BROKEN", str(tmp_path / "broken"))
            for a in argv]
    assert main(["view", str(dataset), "--save", str(out), *argv]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert list(out.parent.iterdir()) == []


def hand_results(frames) -> list[FrameResult]:
    """One detection per frame (the first 10 points, score 0.9) and track 7 moving +1 m in x per
    frame, coasting in the last frame, with position sigmas 0.5, 1 and 2 m."""
    cov = np.diag([0.25, 1.0, 4.0, 1.0, 1.0, 1.0])
    out = []
    for i, f in enumerate(frames):
        clusters = np.full(len(f.points), -1, np.int32)
        clusters[:10] = 0
        det = Detections(center=np.array([[10.0 + i, 2.0, 3.5]], np.float32),
                         extent=np.array([[0.6, 0.6, 0.2]], np.float32),
                         num_points=np.array([10], np.int32), score=np.array([0.9], np.float32))
        status = "coasting" if i == len(frames) - 1 else "confirmed"
        track = TrackState(track_id=7, position=np.array([10.0 + i, 2.0, 5.3]), velocity=np.array([10.0, 0, 0]),
                           covariance=cov, status=status, score=0.8)
        out.append(FrameResult(timestamp_ns=f.timestamp_ns, clusters=clusters, detections=det,
                               tracks=(track,)))
    return out


def write_run(run_dir: Path, sequence_id: str, frames) -> None:
    (run_dir / PREDICTIONS_DIR).mkdir(parents=True)
    with PredictionsWriter(run_dir / PREDICTIONS_DIR / f"{sequence_id}.mcap",
                           PredictionsInfo(sequence_id=sequence_id, method="hand")) as w:
        for r in hand_results(frames):
            w.write(r)
    (run_dir / RUN_FILE).write_text("method: hand\n")


def test_run_overlay_holds_detections_tracks_trails_and_covariance(dataset: Path, tmp_path: Path):
    frames = make_frames(seed=1)  # conftest's seq001
    write_run(tmp_path / "run", "seq001", frames)
    out = tmp_path / "run.rrd"
    assert main(["view", str(dataset), "--run", str(tmp_path / "run"), "--save", str(out)]) == 0
    verify(out)
    recs = read_rrd(out)
    assert list(recs) == ["ds/seq001"]  # the run predicted only seq001
    rec = recs["ds/seq001"]
    n = len(frames)
    pts = rec["/world/lidar/points"]
    for i in range(n):
        assert pts["skyscan.Point:cluster"][i] == [0] * 10 + [-1] * (len(frames[i].points) - 10)
    det = rec["/world/lidar/detections"]
    assert det["Boxes3D:labels"] == [["0.90"]] * n
    np.testing.assert_allclose(det["Boxes3D:half_sizes"], [[[0.3, 0.3, 0.1]]] * n, rtol=1e-6)
    tracks = rec["/world/tracks"]
    assert tracks["Points3D:labels"] == [["#7 confirmed"]] * (n - 1) + [["#7 coasting"]]
    assert tracks["skyscan.Track:status"][-1] == ["coasting"]
    trails = rec["/world/tracks/trails"]["LineStrips3D:strips"]
    for i in range(n):  # the trail holds every position so far: x = 10, 11, ... 10 + i
        (strip,) = trails[i]
        np.testing.assert_allclose(strip, [[10.0 + k, 2.0, 5.3] for k in range(i + 1)], rtol=1e-6)
    ell = rec["/world/tracks/covariance"]
    for i in range(n):  # one-sigma half-axes sqrt(0.25), sqrt(1), sqrt(4)
        np.testing.assert_allclose(sorted(ell["Ellipsoids3D:half_sizes"][i][0]), [0.5, 1.0, 2.0], rtol=1e-6)
        np.testing.assert_allclose(ell["Ellipsoids3D:centers"][i][0], [10.0 + i, 2.0, 5.3], rtol=1e-6)


def test_save_wants_an_rrd_name(dataset: Path, tmp_path: Path, capsys):
    assert main(["view", str(dataset), "--save", str(tmp_path / "x.mcap")]) == 1
    assert "ending in .rrd" in capsys.readouterr().err


@pytest.mark.parametrize("axes, yaw", [((0.5, 1.0, 2.0), 0.0), ((0.1, 0.2, 0.3), 0.7)])
def test_covariance_ellipsoid_axes_and_rotation(axes, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    cov = R @ np.diag(np.square(axes)) @ R.T
    half, quat = covariance_ellipsoid(cov)
    np.testing.assert_allclose(sorted(half), axes, rtol=1e-9)
    Q = matrix_from_quat(quat)
    np.testing.assert_allclose(Q @ np.diag(np.square(half)) @ Q.T, cov, atol=1e-12)
    assert np.linalg.det(Q) == pytest.approx(1.0)


@pytest.mark.slow
def test_tiny_dataset_and_a_real_run_give_points_boxes_and_tracks_for_every_frame(tmp_path: Path):
    """The acceptance check: ``skyscan run rbnn-voxnet-kf`` on ``tiny``, then ``view --run --save``."""
    import json

    from skyscan.generators.dataset import generate_dataset
    from skyscan.generators.presets import resolve

    cfg, preset = resolve("tiny")
    root = tmp_path / "tiny"
    generate_dataset(cfg, root, preset=preset, workers=1)
    detector = {"grid": 16, "epochs": 1, "batch_size": 8, "threads": 1, "min_steps": 0}
    run = tmp_path / "run"
    assert main(["run", "rbnn-voxnet-kf", "--dataset", str(root), "--out", str(run),
                 "--param", f"detector={json.dumps(detector)}"]) == 0
    out = tmp_path / "tiny.rrd"
    assert main(["view", str(root), "--run", str(run), "--save", str(out), "--no-progress"]) == 0
    verify(out)
    ds = Dataset(root)
    recs = read_rrd(out)
    assert sorted(recs) == sorted(f"tiny/{sid}" for sid in ds.split("test"))
    for rid, rec in recs.items():
        frames = list(ds.frames(rid.split("/", 1)[1]))
        times = [f.timestamp_ns for f in frames]
        for entity in ("/world/lidar", "/world/lidar/points", "/world/lidar/labels", "/world/lidar/detections",
                       "/world/tracks", "/world/tracks/trails", "/world/tracks/covariance"):
            got = [int(np.datetime64(t, "ns").astype(np.int64)) for t in rec[entity]["sensor_time"]]
            assert got == times, (rid, entity)
        pts = rec["/world/lidar/points"]
        for i, f in enumerate(frames):
            for name in POINT_FIELDS:
                np.testing.assert_array_equal(np.array(pts[f"skyscan.Point:{name}"][i]), getattr(f.points, name))
            assert len(pts["skyscan.Point:cluster"][i]) == len(f.points)
            assert rec["/world/lidar/labels"]["skyscan.ObjectLabel:track_id"][i] == [o.track_id for o in f.objects]
