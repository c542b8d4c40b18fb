"""Segmentation scores: clusters against ground-truth instances (pure functions, no I/O).

Matching: a cluster and an instance match when their IoU (shared points over the union of their
points) exceeds 0.5, which makes every match unique. Each ground-truth instance (``instance > 0``)
is then one of

``matched``     IoU > 0.5 with a cluster;
``under``       under-segmented: the cluster holding most of its points holds at least half of them,
                but is not a match, because it also holds other objects (or ground);
``over``        over-segmented: its points are split, no cluster holds half of them;
``missed``      none of its points is in a cluster (too few points, or all noise).

Panoptic quality (Kirillov et al.): PQ = Σ IoU(matches) / (TP + FP/2 + FN/2), with FP the clusters
that match no instance. Counts are summed over frames first and the ratios computed from the sums
(:func:`summarise`), per class and per range bin.

Declared: every ``*_rate`` is lower-is-better, ``pq``/``sq``/``rq`` higher-is-better, unitless.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OUTCOMES = ("matched", "under", "over", "missed")


@dataclass(frozen=True, eq=False)
class InstanceOutcomes:
    """Per ground-truth instance of one frame (or several, concatenated).

    Attributes
    ----------
    class_id : int64 (K,)
    range_m : float64 (K,), distance of the instance's point centroid from the sensor, m
    num_points : int64 (K,)
    outcome : int64 (K,), index into :data:`OUTCOMES`
    iou : float64 (K,), IoU with the matched cluster (0 if none)
    false_clusters : int64 (C,), class of the majority instance of each unmatched cluster (0: clutter)
    false_range_m : float64 (C,), range of each unmatched cluster's centroid, m
    """

    class_id: np.ndarray
    range_m: np.ndarray
    num_points: np.ndarray
    outcome: np.ndarray
    iou: np.ndarray
    false_clusters: np.ndarray
    false_range_m: np.ndarray

    @classmethod
    def concat(cls, parts: list["InstanceOutcomes"]) -> "InstanceOutcomes":
        keys = ("class_id", "range_m", "num_points", "outcome", "iou", "false_clusters", "false_range_m")
        return cls(*(np.concatenate([getattr(p, k) for p in parts]) if parts else np.zeros(0) for k in keys))


def _sums(index: np.ndarray, xyz: np.ndarray, n: int) -> np.ndarray:
    """(n, 3) sums of the rows of ``xyz`` per ``index`` (as ``np.add.at``, point by point in order,
    so the same values; ``bincount`` with weights is ~10x faster)."""
    return np.stack([np.bincount(index, weights=xyz[:, j], minlength=n) for j in range(3)], axis=1) \
        if n else np.zeros((0, 3))


def match_instances(clusters: np.ndarray, instance: np.ndarray, class_id: np.ndarray,
                    xyz: np.ndarray) -> InstanceOutcomes:
    """Outcome of every ground-truth instance of one frame.

    Parameters
    ----------
    clusters : int (N,), predicted cluster per point, -1 = none
    instance : int (N,), ground-truth instance per point, 0 = none (ground, clutter)
    class_id : int (N,), ground-truth class per point
    xyz : float (N, 3), m, sensor frame
    """
    clusters = np.asarray(clusters, np.int64)
    instance = np.asarray(instance, np.int64)
    xyz = np.asarray(xyz, np.float64)
    inst_ids, inst_inv, inst_n = np.unique(instance, return_inverse=True, return_counts=True)
    k = len(inst_ids)
    clu_n = np.bincount(clusters[clusters >= 0], minlength=int(clusters.max(initial=-1)) + 1)
    m = len(clu_n)
    # shared points of every (instance, cluster) pair that meets, counted over one int64 key per
    # point (ordered as the pairs are: by instance, then cluster); np.unique over the stacked pairs
    # (axis=1) sorts them as records, ~20x slower on a dense sensor's 10^5 points a frame
    both = clusters >= 0
    keys, shared = np.unique(inst_inv[both] * max(m, 1) + clusters[both], return_counts=True)
    pi, pc = np.divmod(keys, max(m, 1))
    iou = shared / (inst_n[pi] + clu_n[pc] - shared)
    is_obj = inst_ids > 0
    match = (iou > 0.5) & is_obj[pi]
    best_iou = np.zeros(k)
    best_iou[pi[match]] = iou[match]
    # the cluster holding most of each instance's points
    most = np.zeros(k)
    if len(pi):
        np.maximum.at(most, pi, shared)
    in_cluster = np.bincount(inst_inv[both], minlength=k)
    outcome = np.where(best_iou > 0, 0, np.where(in_cluster == 0, 3, np.where(most * 2 >= inst_n, 1, 2)))
    cls_of = np.zeros(k, np.int64)
    cls_of[inst_inv] = class_id
    cen = _sums(inst_inv, xyz, k)
    rng_m = np.linalg.norm(cen / inst_n[:, None], axis=1)
    # clusters matching nothing: false positives, labelled by their majority instance's class
    matched_c = np.zeros(m, bool)
    matched_c[pc[match]] = True
    major = np.full(m, -1)
    order = np.argsort(shared, kind="stable")
    major[pc[order]] = pi[order]  # the last write (largest share) wins
    false = np.flatnonzero(~matched_c)
    ccen = _sums(clusters[both], xyz[both], m)
    mf = major[false]
    false_cls = np.where((mf >= 0) & (inst_ids[np.maximum(mf, 0)] > 0), cls_of[np.maximum(mf, 0)], 0)
    sel = is_obj
    return InstanceOutcomes(cls_of[sel], rng_m[sel], inst_n[sel].astype(np.int64), outcome[sel].astype(np.int64),
                            best_iou[sel], false_cls.astype(np.int64),
                            np.linalg.norm(ccen[false] / np.maximum(clu_n[false], 1)[:, None], axis=1))


def _scores(o: InstanceOutcomes, sel: np.ndarray, fsel: np.ndarray) -> dict:
    counts = {name: int((o.outcome[sel] == i).sum()) for i, name in enumerate(OUTCOMES)}
    total = int(sel.sum())
    tp, fn, fp = counts["matched"], total - counts["matched"], int(fsel.sum())
    iou_sum = float(o.iou[sel].sum())
    out: dict = {"instances": total, **counts, "false_clusters": fp}
    out["under_rate"] = counts["under"] / total if total else None
    out["over_rate"] = counts["over"] / total if total else None
    out["missed_rate"] = counts["missed"] / total if total else None
    denom = tp + fp / 2 + fn / 2
    out["sq"] = iou_sum / tp if tp else None
    out["rq"] = tp / denom if denom else None
    out["pq"] = iou_sum / denom if denom else None
    return out


def summarise(o: InstanceOutcomes, class_names: dict[int, str], range_bins: tuple[float, ...] = (0, 10, 20, 30, 50, 120),
              min_points: int = 1) -> dict:
    """Scores overall, per class and per range bin (counts summed, then ratios).

    Parameters
    ----------
    o : InstanceOutcomes
    class_names : dict of int to str
    range_bins : bin edges, m
    min_points : int
        Instances with fewer points are left out (they cannot form a cluster of the minimum size).
    """
    keep = o.num_points >= min_points
    all_f = np.ones(len(o.false_clusters), bool)
    res = {"all": _scores(o, keep, all_f), "per_class": {}, "per_range": {}}
    for c in np.unique(o.class_id[keep]):
        res["per_class"][class_names.get(int(c), str(c))] = _scores(o, keep & (o.class_id == c), o.false_clusters == c)
    for lo, hi in zip(range_bins[:-1], range_bins[1:]):
        rb = (o.range_m >= lo) & (o.range_m < hi)
        fb = (o.false_range_m >= lo) & (o.false_range_m < hi)
        res["per_range"][f"{lo:g}-{hi:g}"] = _scores(o, keep & rb, fb)
    return res


def ground_scores(predicted: np.ndarray, truth: np.ndarray) -> dict:
    """Precision and recall of a ground mask against ground-labelled points (counts summed first)."""
    predicted, truth = np.asarray(predicted, bool), np.asarray(truth, bool)
    tp = int((predicted & truth).sum())
    fp = int((predicted & ~truth).sum())
    fn = int((~predicted & truth).sum())
    return {"tp": tp, "fp": fp, "fn": fn, "precision": tp / (tp + fp) if tp + fp else None,
            "recall": tp / (tp + fn) if tp + fn else None}
