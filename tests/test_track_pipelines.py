"""The registered tracking pipelines end to end on hand-made frames from a tilted sensor."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.frame import Frame, ObjectLabel, Points
from skyscan.registry import methods
from skyscan.methods.association import TrackingError
from skyscan.results import FrameResult
from skyscan.taxonomy import DRONE_ID, class_by_name

from test_correlation import _quad

NAMES = ["rbnn-voxnet-kf", "rbnn-voxnet-corr", "rbnn-voxnet-ukf", "rbnn-voxnet-imm"]
TREE_ID = class_by_name("tree").id
#: a mount 1.8 m up, pitched up 15 degrees (as canopy-pass)
_P = np.deg2rad(15.0)
POSE = np.array([[np.cos(_P), 0, -np.sin(_P), 0], [0, 1, 0, 0], [np.sin(_P), 0, np.cos(_P), 1.8],
                 [0, 0, 0, 1.0]])


def _column(rng, center, n=300):
    c = np.asarray(center, float)
    return c + np.column_stack([rng.normal(0, 0.08, n), rng.normal(0, 0.08, n), rng.uniform(-1.5, 1.5, n)])


def _frame(t_ns, parts, pose=POSE):
    """Points from (world points, instance, class) parts, in the sensor frame of ``pose``."""
    world = np.concatenate([p for p, _, _ in parts]) if parts else np.zeros((0, 3))
    xyz = ((world - pose[:3, 3]) @ pose[:3, :3]).astype(np.float32)
    n = len(xyz)
    inst = np.concatenate([np.full(len(p), i, np.uint32) for p, i, _ in parts]) if parts else np.zeros(0, np.uint32)
    cls = np.concatenate([np.full(len(p), c, np.uint8) for p, _, c in parts]) if parts else np.zeros(0, np.uint8)
    labels = []
    for p, i, c in parts:
        centre = (p.mean(0) - pose[:3, 3]) @ pose[:3, :3]
        labels.append(ObjectLabel(int(i), int(c), tuple(map(float, centre)), (0.8, 0.8, 0.2),
                                  (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0, len(p), True))
    pts = Points(xyz, np.ones(n, np.float32), np.zeros(n, np.uint16), np.zeros(n, np.uint32), inst, cls)
    return Frame(int(t_ns), pose, pts, tuple(labels))


def _train_frames(seed=0, n=12):
    rng = np.random.default_rng(seed)
    return [_frame(0, [(_quad(rng, rng.uniform([8, -4, 2], [14, 4, 5])), 1, DRONE_ID),
                       (_column(rng, rng.uniform([8, -4, 2], [14, 4, 5]) + [0, 6, 0]), 2, TREE_ID)])
            for _ in range(n)]


def _flight(seed=1, n=12):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        drone = np.array([10.0 + 0.4 * k, -2.0, 4.0])
        out.append((_frame(k * 100_000_000, [(_quad(rng, drone), 1, DRONE_ID),
                                            (_column(rng, [12.0, 4.0, 3.0]), 2, TREE_ID)]), drone))
    return out


DETECTOR = {"grid": 16, "voxel_m": 0.15, "epochs": 4, "batch_size": 8, "lr": 3e-3,
            "negatives_per_positive": 1.0, "threads": 1}


@pytest.fixture(scope="module")
def trained_kf():
    return methods.create("rbnn-voxnet-kf", detector=DETECTOR, seed=0).fit(_train_frames())


def test_all_trackers_are_registered():
    assert set(NAMES) <= set(methods.names())


def test_kalman_pipeline_tracks_a_drone_in_the_world_frame(trained_kf):
    trained_kf.reset()
    results = [trained_kf.step(f) for f, _ in _flight()]
    assert all(isinstance(r, FrameResult) for r in results)
    assert set(results[-1].timings) == {"segment", "describe", "classify", "track"}
    last = [t for t in results[-1].tracks if t.status == "confirmed"]
    assert len(last) == 1
    truth = _flight()[-1][1]
    assert np.linalg.norm(last[0].position - truth) < 0.3          # world, not sensor, frame
    assert last[0].velocity[0] == pytest.approx(4.0, abs=1.0)       # 0.4 m per 0.1 s along +x
    assert len({t.track_id for r in results[3:] for t in r.tracks if t.status != "tentative"}) == 1


def test_pipelines_are_deterministic_and_survive_empty_frames(trained_kf, tmp_path):
    ckpt = tmp_path / "det.pt"
    trained_kf.detector_.save(ckpt)
    flight = [f for f, _ in _flight(n=6)] + [_frame(600_000_000, [])]
    for name in NAMES:
        m = methods.create(name, detector_checkpoint=str(ckpt)).fit([])
        runs = []
        for _ in range(2):
            m.reset()
            runs.append([m.step(f) for f in flight])
        a, b = runs
        for ra, rb in zip(a, b):
            assert [(t.track_id, t.status) for t in ra.tracks] == [(t.track_id, t.status) for t in rb.tracks]
            for ta, tb in zip(ra.tracks, rb.tracks):
                np.testing.assert_array_equal(ta.position, tb.position)
                np.testing.assert_array_equal(ta.covariance, tb.covariance)
        assert len(a[-1].detections) == 0 and all(t.status != "confirmed" for t in a[-1].tracks)
        assert m.get_params()["detector_checkpoint"] == str(ckpt)


def test_step_before_fit_is_an_error():
    with pytest.raises(TrackingError, match="before fit"):
        methods.create("rbnn-voxnet-kf").step(_flight(n=1)[0][0])


def test_world_detections_move_every_clustered_point_and_each_cluster():
    """The tracker works in the world frame: every point of a cluster (cluster 0 included), each
    detection's centre and its own points, moved by the frame's pose; unclustered points dropped."""
    from skyscan.methods.samples import ClusterBatch
    from skyscan.methods.track_pipelines import world_detections

    xyz = np.array([[1.0, 0, 0], [3.0, 0, 0], [0, 2.0, 0], [9.0, 9.0, 9.0]], np.float32)
    clusters = np.array([0, 0, 1, -1])
    pose = np.eye(4)
    pose[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # yaw 90 degrees
    pose[:3, 3] = [10.0, 0.0, 2.0]
    n = len(xyz)
    pts = Points(xyz=xyz, intensity=np.zeros(n, np.float32), ring=np.zeros(n, np.uint16),
                 t_offset_ns=np.zeros(n, np.uint32), instance=np.zeros(n, np.uint32),
                 class_id=np.zeros(n, np.uint8))
    frame = Frame(0, pose, pts, ())
    batch = ClusterBatch.from_labels(xyz, clusters)
    points, det = world_detections(frame, clusters, batch, np.array([0.9, 0.2]))
    np.testing.assert_allclose(points, [[10, 1, 2], [10, 3, 2], [8, 0, 2]])
    np.testing.assert_allclose(det.centers, [[10, 2, 2], [8, 0, 2]])
    np.testing.assert_allclose(det.scores, [0.9, 0.2])
    assert len(det.points) == 2
    np.testing.assert_allclose(det.points[0], [[10, 1, 2], [10, 3, 2]])
    np.testing.assert_allclose(det.points[1], [[8, 0, 2]])
