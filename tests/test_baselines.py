"""The baselines: hand-crafted features by hand, gradient boosting and PointNet on toy clusters."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.methods.features import FEATURE_NAMES, cluster_features
from skyscan.methods.pipelines import RbnnFeatures, RbnnPointNet
from skyscan.methods.pointnet import point_sets
from skyscan.methods.samples import ClusterBatch
from skyscan.registry import methods

from test_voxnet_pipeline import _scene


def test_features_by_hand():
    # a 2 x 1 x 0 m rectangle of 4 corner points at (10, 0, 3): PCA variances 1, 0.25, 0
    xyz = np.array([[9, -0.5, 3], [11, -0.5, 3], [9, 0.5, 3], [11, 0.5, 3]], float)
    f = dict(zip(FEATURE_NAMES, cluster_features(ClusterBatch.from_labels(xyz, np.zeros(4, int)))[0]))
    assert (f["extent_h_max"], f["extent_h_min"], f["extent_v"]) == (2.0, 1.0, 0.0)
    assert f["log_points"] == pytest.approx(np.log(4))
    assert f["range"] == pytest.approx(np.hypot(10, 3)) and f["height"] == pytest.approx(3.0)
    assert f["elevation"] == pytest.approx(np.arctan2(3, 10))
    assert (f["sqrt_l1"], f["sqrt_l2"], f["sqrt_l3"]) == pytest.approx((1.0, 0.5, 0.0), abs=1e-9)
    assert f["linearity"] == pytest.approx(0.75) and f["planarity"] == pytest.approx(0.25)
    assert f["vertical_axis1"] == pytest.approx(0.0, abs=1e-9) and f["vertical_axis3"] == pytest.approx(1.0)
    # a flat cluster's apparent area takes a 5 cm floor for its height: 4 / (2 x 0.05) x (r / 10 m)^2
    assert f["points_per_m2_at_range"] == pytest.approx(4 / 0.1 * (np.hypot(10, 3) / 10) ** 2)
    # the 8 corners of a 4 x 2 x 1 m box at (20, 0, 3): PCA variances 4, 1, 0.25
    box = np.array([[20 + x, y, 3 + z] for x in (-2, 2) for y in (-1, 1) for z in (-0.5, 0.5)], float)
    f = dict(zip(FEATURE_NAMES, cluster_features(ClusterBatch.from_labels(box, np.zeros(8, int)))[0]))
    assert (f["sqrt_l1"], f["sqrt_l2"], f["sqrt_l3"]) == pytest.approx((2.0, 1.0, 0.5))
    assert (f["linearity"], f["planarity"], f["scattering"]) == pytest.approx((3 / 4, 0.75 / 4, 0.25 / 4))
    assert f["points_per_m2_at_range"] == pytest.approx(8 / (4 * 1) * (np.hypot(20, 3) / 10) ** 2)
    assert cluster_features(ClusterBatch.from_labels(np.zeros((0, 3)), np.zeros(0, int))).shape == (0, len(FEATURE_NAMES))


def test_features_are_gravity_aligned():
    # the same vertical pole seen by a sensor rolled 90 deg about x: its points lie along sensor y
    pole = np.column_stack([np.full(10, 8.0), np.zeros(10), np.linspace(0, 3, 10)])
    roll = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # world <- sensor
    pose = np.eye(4)
    pose[:3, :3] = roll
    seen = pole @ roll  # sensor <- world (roll.T applied to each row)
    f_up = cluster_features(ClusterBatch.from_labels(pole, np.zeros(10, int)))[0]
    f_rolled = cluster_features(ClusterBatch.from_labels(seen, np.zeros(10, int), pose))[0]
    np.testing.assert_allclose(f_rolled, f_up, atol=1e-9)


def test_point_sets_centre_pad_and_subsample():
    xyz = np.array([[10, 0, 0], [12, 0, 0], [11, 3, 0]], float)
    b = ClusterBatch.from_labels(np.concatenate([xyz, np.random.default_rng(0).normal(0, 1, (300, 3)) + 40]),
                                 np.repeat([0, 1], [3, 300]))
    p = point_sets(b, 8, seed=0)
    assert p.shape == (2, 8, 5)
    np.testing.assert_allclose(p[0, :3, :3], xyz - [11, 1, 0], atol=1e-5)
    np.testing.assert_allclose(p[0, 3:6, :3], p[0, :3, :3])  # cyclic repeat
    assert p[0, 0, 3] == pytest.approx(np.hypot(11, 1), rel=1e-6) and p[0, 0, 4] == pytest.approx(np.log(3))
    np.testing.assert_array_equal(p, point_sets(b, 8, seed=0))


@pytest.mark.parametrize("name, extra", [("rbnn-features", dict(max_iter=30, min_samples_leaf=3)),
                                         ("rbnn-pointnet", dict(points=32, epochs=15, lr=3e-3,
                                                                negatives_per_positive=0, threads=1))])
def test_baseline_pipelines_learn_plates_from_columns(name, extra):
    rng = np.random.default_rng(0)
    frames = [_scene(rng) for _ in range(16)]
    det = methods.create(name, radius=0.5, min_size=3, seed=2, **extra).fit(frames)
    assert isinstance(det, (RbnnFeatures, RbnnPointNet))
    test = [_scene(np.random.default_rng(s)) for s in range(50, 56)]
    s = np.array([det.step(f).detections.score for f in test])
    assert (s[:, 0] > s[:, 1]).all()  # the plate (drone) outscores the column in every frame
    again = methods.create(name, radius=0.5, min_size=3, seed=2, **extra).fit(frames)
    np.testing.assert_array_equal(again.step(test[0]).detections.score, s[0])


def test_cluster_batches_concatenate_with_their_clusters_renumbered():
    """Two frames' batches become one: the second's clusters follow the first's (owners shifted by
    the first's cluster count), every per-cluster array in order, and an empty list is an empty
    batch."""
    a = ClusterBatch.from_labels(np.array([[1.0, 0, 0], [3.0, 0, 0], [10.0, 0, 0]]), np.array([0, 0, 1]))
    roll = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    b = ClusterBatch.from_labels(np.array([[0.0, 5, 0], [0.0, 7, 0]]), np.array([0, 0]), roll)
    ab = ClusterBatch.concat([a, b])
    assert len(ab) == 3
    np.testing.assert_array_equal(ab.owner, [0, 0, 1, 2, 2])
    np.testing.assert_array_equal(ab.num_points, [2, 1, 2])
    np.testing.assert_allclose(ab.center, [[2, 0, 0], [10, 0, 0], [0, 6, 0]])
    np.testing.assert_allclose(ab.extent, [[2, 0, 0], [0, 0, 0], [0, 2, 0]])
    np.testing.assert_allclose(ab.range, [2, 10, 6])
    np.testing.assert_array_equal(ab.rotation, [np.eye(3), np.eye(3), roll])
    empty = ClusterBatch.concat([])
    assert len(empty) == 0 and empty.points.shape == (0, 3)
