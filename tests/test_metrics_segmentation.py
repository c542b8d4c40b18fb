"""Segmentation metrics on a hand-built frame whose outcomes and PQ are derived by hand."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.metrics.segmentation import InstanceOutcomes, ground_scores, match_instances, summarise


def _frame():
    # instance 1 (drone, 4 pts): exactly cluster 0                          -> matched, IoU 1
    # instance 2 (tree, 6 pts): cluster 1 holds 4 of them + 4 of instance 3 -> under (4/6 >= 1/2, IoU 4/10)
    # instance 3 (cube, 4 pts): all in cluster 1                            -> under (IoU 4/10)
    # instance 4 (tree, 6 pts): split 2 / 2 / 2 over clusters 2, 3, 4      -> over
    # instance 5 (drone, 2 pts): noise                                      -> missed
    # instance 2's other 2 points: noise; cluster 5: 3 ground points (instance 0) -> clutter
    inst = np.array([1] * 4 + [2] * 4 + [3] * 4 + [4] * 6 + [5] * 2 + [2] * 2 + [0] * 3)
    cls = np.array([1] * 4 + [2] * 4 + [3] * 4 + [2] * 6 + [1] * 2 + [2] * 2 + [9] * 3)
    clu = np.array([0] * 4 + [1] * 8 + [2, 2, 3, 3, 4, 4] + [-1, -1] + [-1, -1] + [5] * 3)
    xyz = np.zeros((len(inst), 3))
    xyz[:, 0] = np.where(inst == 1, 10.0, 25.0)
    return clu, inst, cls, xyz


def test_outcomes_by_hand():
    o = match_instances(*_frame())
    np.testing.assert_array_equal(o.class_id, [1, 2, 3, 2, 1])
    np.testing.assert_array_equal(o.outcome, [0, 1, 1, 2, 3])  # matched under under over missed
    np.testing.assert_allclose(o.iou, [1, 0, 0, 0, 0])
    np.testing.assert_allclose(o.range_m, [10, 25, 25, 25, 25])
    # unmatched: cluster 1 (4 tree + 4 cube points: the tie goes to the higher instance, cube),
    # clusters 2, 3, 4 (tree), cluster 5 (ground: clutter, class 0)
    assert sorted(o.false_clusters.tolist()) == [0, 2, 2, 2, 3]


def test_pq_and_rates_by_hand():
    o = match_instances(*_frame())
    s = summarise(o, {1: "drone", 2: "tree", 3: "cube"}, range_bins=(0, 20, 50))
    a = s["all"]
    assert (a["matched"], a["under"], a["over"], a["missed"], a["false_clusters"]) == (1, 2, 1, 1, 5)
    # PQ = 1 / (1 + 5/2 + 4/2) = 2/11
    assert a["pq"] == pytest.approx(2 / 11)
    assert a["under_rate"] == pytest.approx(2 / 5) and a["sq"] == 1.0
    d = s["per_class"]["drone"]
    assert (d["matched"], d["missed"], d["false_clusters"]) == (1, 1, 0)
    assert d["pq"] == pytest.approx(1 / (1 + 0 + 0.5))
    assert s["per_range"]["0-20"]["instances"] == 1 and s["per_range"]["20-50"]["instances"] == 4
    assert summarise(o, {}, min_points=3)["all"]["instances"] == 4  # the 2-point drone is left out


def test_concat_sums_counts():
    o = match_instances(*_frame())
    both = summarise(InstanceOutcomes.concat([o, o]), {})["all"]
    assert both["instances"] == 10 and both["pq"] == pytest.approx(2 / 11)


def test_ground_scores_by_hand():
    s = ground_scores(np.array([1, 1, 0, 0, 1], bool), np.array([1, 0, 1, 0, 1], bool))
    assert (s["tp"], s["fp"], s["fn"]) == (2, 1, 1)
    assert s["precision"] == pytest.approx(2 / 3) and s["recall"] == pytest.approx(2 / 3)


def _random_frame(rng: np.random.Generator):
    n, m = int(rng.integers(1, 200)), int(rng.integers(0, 9))
    ids = rng.choice(np.array([0, 1, 9, 12345, 2**32 - 1], np.uint32), size=int(rng.integers(1, 6)), replace=False)
    inst = rng.choice(ids, n)
    cls = np.where(inst > 0, inst % 4 + 1, 0).astype(np.uint8)
    clu = rng.integers(-1, max(m, 1), n)
    return clu, inst, cls, rng.normal(0, 20, (n, 3)).astype(np.float32)


def test_outcomes_against_a_point_by_point_count():
    """IoU, outcome, size and false-cluster count of random frames (ids up to 2^32 - 1, empty and
    absent clusters) against sets of point indices compared pair by pair."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        clu, inst, cls, xyz = _random_frame(rng)
        o = match_instances(clu, inst, cls, xyz)
        objects = sorted(set(inst.tolist()) - {0})
        members = {c: set(np.flatnonzero(clu == c)) for c in set(clu.tolist()) - {-1}}
        matched_clusters = set()
        for k, i in enumerate(objects):
            pts = set(np.flatnonzero(inst == i))
            ious = {c: len(pts & s) / len(pts | s) for c, s in members.items()}
            best = max((v for v in ious.values() if v > 0.5), default=0.0)
            matched_clusters |= {c for c, v in ious.items() if v > 0.5}
            most = max((len(pts & s) for s in members.values()), default=0)
            want = 0 if best else 3 if all(clu[j] < 0 for j in pts) else 1 if 2 * most >= len(pts) else 2
            assert o.num_points[k] == len(pts) and o.outcome[k] == want
            assert o.iou[k] == pytest.approx(best)
            centre = np.asarray(xyz, float)[sorted(pts)].mean(axis=0)
            assert o.range_m[k] == pytest.approx(np.linalg.norm(centre))
        assert len(o.false_clusters) == len(set(range(int(clu.max(initial=-1)) + 1)) - matched_clusters)


def test_false_clusters_classes_ranges_and_rates_by_hand():
    """A frame without ground points (so instance index 0 is an object):
    instance 1 (drone, 5 pts at 5 m) split 2 / 2 / 1 over clusters 0, 1, 2  -> over
    instance 2 (tree, 2 pts at 40 m) exactly cluster 3                       -> matched, IoU 1
    instance 3 (cube, 3 pts at 25 m): 1 point alone in cluster 4, 2 noise    -> over (1 of 3)
    instance 4 (drone, 2 pts at 60 m): noise                                 -> missed
    Unmatched clusters: 0, 1, 2 (drone's, at 5 m; cluster 2 holds one point) and 4 (cube's, 25 m)."""
    inst = np.array([1] * 5 + [2] * 2 + [3] * 3 + [4] * 2)
    cls = np.array([1] * 5 + [2] * 2 + [3] * 3 + [1] * 2)
    clu = np.array([0, 0, 1, 1, 2, 3, 3, 4, -1, -1, -1, -1])
    xyz = np.zeros((len(inst), 3))
    xyz[:, 0] = np.select([inst == 1, inst == 2, inst == 3], [5.0, 40.0, 25.0], 60.0)
    o = match_instances(clu, inst, cls, xyz)
    np.testing.assert_array_equal(o.outcome, [2, 0, 2, 3])
    np.testing.assert_array_equal(o.false_clusters, [1, 1, 1, 3])  # clusters 0, 1, 2, 4 in order
    np.testing.assert_allclose(o.false_range_m, [5, 5, 5, 25])  # one-point clusters too
    s = summarise(o, {1: "drone", 3: "cube"}, range_bins=(0, 10, 30, 100))
    a = s["all"]
    assert (a["instances"], a["matched"], a["under"], a["over"], a["missed"], a["false_clusters"]) == (4, 1, 0, 2, 1, 4)
    assert (a["under_rate"], a["over_rate"], a["missed_rate"]) == (0.0, 0.5, 0.25)
    # PQ = RQ = 1 / (1 + 4/2 + 3/2) = 2/9, SQ = 1
    assert a["pq"] == pytest.approx(2 / 9) and a["rq"] == pytest.approx(2 / 9) and a["sq"] == 1.0
    per = s["per_range"]
    assert [per[b]["false_clusters"] for b in ("0-10", "10-30", "30-100")] == [3, 1, 0]
    assert [per[b]["instances"] for b in ("0-10", "10-30", "30-100")] == [1, 1, 2]
    assert s["per_class"]["drone"]["false_clusters"] == 3 and s["per_class"]["cube"]["false_clusters"] == 1
    assert list(summarise(o, {})["per_range"]) == ["0-10", "10-20", "20-30", "30-50", "50-120"]


def test_a_frame_without_points_has_no_instances():
    empty = np.zeros(0, np.int64)
    o = match_instances(empty, empty, empty, np.zeros((0, 3)))
    assert len(o.outcome) == 0 and len(o.false_clusters) == 0
    a = summarise(o, {})["all"]
    assert a["instances"] == 0 and a["false_clusters"] == 0 and a["pq"] is None and a["under_rate"] is None


def test_segmentation_quality_bin_edges_and_point_floor_by_hand():
    """Drone 1 (4 points, exactly 10 m) and drone 2 (3 points, 9.5 m) are matched at IoU 4/5 and
    3/5 (their clusters hold 1 and 2 ground points too): SQ is the mean, 0.7. A lone ground point
    exactly 30 m away is a false cluster. Bins are half-open [lo, hi); min_points keeps instances
    with at least that many points."""
    inst = np.array([1] * 4 + [2] * 3 + [0] * 4)
    cls = np.array([1] * 7 + [9] * 4)
    clu = np.array([0, 0, 0, 0, 1, 1, 1, 0, 1, 1, 2])
    xyz = np.zeros((len(inst), 3))
    xyz[:, 0] = [10.0] * 4 + [9.5] * 3 + [10.0, 9.5, 9.5, 30.0]
    o = match_instances(clu, inst, cls, xyz)
    np.testing.assert_array_equal(o.outcome, [0, 0])
    np.testing.assert_allclose(o.iou, [0.8, 0.6])
    np.testing.assert_array_equal(o.false_clusters, [0])
    np.testing.assert_allclose(o.false_range_m, [30.0])
    s = summarise(o, {1: "drone"}, range_bins=(0, 10, 30, 50))
    assert [s["per_range"][b]["instances"] for b in ("0-10", "10-30", "30-50")] == [1, 1, 0]
    assert [s["per_range"][b]["false_clusters"] for b in ("0-10", "10-30", "30-50")] == [0, 0, 1]
    assert s["all"]["sq"] == pytest.approx(0.7) and s["all"]["pq"] == pytest.approx(1.4 / 2.5)
    assert summarise(o, {}, min_points=3)["all"]["instances"] == 2
    assert summarise(o, {}, min_points=4)["all"]["instances"] == 1
    empty = InstanceOutcomes.concat([])
    assert len(empty.outcome) == 0 and len(empty.false_clusters) == 0


def test_ground_scores_with_as_many_false_as_true():
    s = ground_scores(np.array([1, 1, 1, 0], bool), np.array([1, 0, 0, 1], bool))
    assert (s["tp"], s["fp"], s["fn"]) == (1, 2, 1)
    assert s["precision"] == pytest.approx(1 / 3) and s["recall"] == pytest.approx(0.5)
    even = ground_scores(np.array([1, 1, 0], bool), np.array([1, 0, 1], bool))  # tp = fp = fn = 1
    assert even["precision"] == 0.5 and even["recall"] == 0.5
    assert ground_scores(np.zeros(3, bool), np.zeros(3, bool))["precision"] is None
