"""The plain-geometry check of a dataset's difficulty (bench/hard_calibration.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skyscan.bench import hard_calibration as hc
from skyscan.bench.info import format_summary
from skyscan.format import Dataset


def test_segment_features_by_hand():
    # the corners of a 2 x 1 x 0.5 m box, 10 m out, level with a sensor 3 m up: the covariance
    # eigenvalues are the half extents squared (1, 0.25, 0.0625)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-0.5, 0.5) for z in (-0.25, 0.25)], float)
    f = dict(zip(hc.FEATURES, hc.segment_features(corners + [10.0, 0.0, 3.0], np.array([0.0, 0.0, 3.0]))))
    assert [f["extent_1"], f["extent_2"], f["extent_3"]] == pytest.approx([2.0, 1.0, 0.5])
    assert f["vertical_extent"] == pytest.approx(0.5) and f["log_points"] == pytest.approx(np.log(8))
    assert f["range"] == pytest.approx(10.0) and f["height"] == pytest.approx(3.0)
    assert f["linearity"] == pytest.approx(0.75) and f["planarity"] == pytest.approx(0.1875)
    assert f["scattering"] == pytest.approx(0.0625)


def test_boosted_auc_is_one_when_a_feature_names_the_class_and_chance_when_none_does():
    rng = np.random.default_rng(0)
    y = (rng.random(300) < 0.3).astype(int)
    X = rng.normal(size=(300, 10))
    assert hc.boosted_auc(X, y, shuffles=2).mean() == pytest.approx(0.5, abs=0.15)
    X[:, 3] = y + 0.1 * rng.random(300)  # one feature alone splits the classes
    assert hc.boosted_auc(X, y, shuffles=2) == pytest.approx([1.0, 1.0])


def test_segments_are_points_grouped_by_instance(dataset: Path):
    feats, classes, counts = hc.segments([dataset], min_points=5)
    ds = Dataset(dataset)
    frames = [f for sid in ds.sequence_ids for f in ds.frames(sid)]
    # the hand-made frames have instances 0-3 spread over 500 points: three segments each
    assert len(frames) == 6 and len(counts) == 3 * 6
    assert counts.sum() == sum(int((f.points.instance > 0).sum()) for f in frames)
    assert np.allclose(np.exp(feats[:, hc.FEATURES.index("log_points")]), counts)
    assert classes.min() >= 0 and feats.shape == (18, 10)


def test_info_names_the_confusers():
    s = {"name": "d", "dataset_version": "1", "format_version": "1.0.0", "skyscan_version": "0", "preset": "hard",
         "seed": 1, "sequences": 1, "frames": 1, "points": 10, "splits": {}, "min_points": 5,
         "classes": {n: {"labels": 1, "tracks": 1, "visible": 1, "scanned": 1, "points": 5}
                     for n in ("drone", "bird", "tree")}, "confusers": ["bird"]}
    lines = format_summary(s).splitlines()
    assert any(line.split()[:2] == ["bird", "confuser"] for line in lines)
    assert any(line.split()[:2] == ["drone", "target"] for line in lines)
    assert "(confusers: drone-sized not-drones: bird;" in lines[-1]
