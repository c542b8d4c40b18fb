"""Clusters as samples: their points grouped, their geometry, and (from ground truth) their label.

A :class:`ClusterBatch` holds the clusters of one or many frames, points grouped by cluster; it is
what the describe and classify stages of a pipeline consume, at run time (one frame) and in the
protocols (every cluster of a dataset). :func:`label_clusters` gives each cluster the instance that
holds most of its points; a cluster whose majority is no object (0: clutter, ground remnants) is a
non-drone sample with class 0, kept, never dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyscan.taxonomy import DRONE_ID


@dataclass(frozen=True, eq=False)
class ClusterBatch:
    """Clusters with their points, column-wise; cluster ``k`` owns ``points[owner == k]``.

    Attributes
    ----------
    points : float32 (P, 3), m, sensor frame of each cluster's frame, grouped by cluster
    owner : int64 (P,), cluster of each point, non-decreasing
    center : float32 (M, 3), m, centroid
    extent : float32 (M, 3), m, axis-aligned size
    num_points : int32 (M,)
    range : float32 (M,), m, distance of the centroid from the sensor
    rotation : float64 (M, 3, 3), world <- sensor rotation of each cluster's frame
    """

    points: np.ndarray
    owner: np.ndarray
    center: np.ndarray
    extent: np.ndarray
    num_points: np.ndarray
    range: np.ndarray
    rotation: np.ndarray

    def __len__(self) -> int:
        return int(len(self.num_points))

    @classmethod
    def from_labels(cls, xyz: np.ndarray, clusters: np.ndarray, rotation: np.ndarray | None = None) -> "ClusterBatch":
        """The clusters ``0 .. max`` of one frame (-1 = not in a cluster).

        Parameters
        ----------
        xyz : float (N, 3), m, sensor frame
        clusters : int (N,), cluster id per point, ids ``0 .. M-1`` all present
        rotation : float (3, 3), optional, world <- sensor (identity when omitted)
        """
        clusters = np.asarray(clusters)
        m = int(clusters.max(initial=-1)) + 1
        keep = np.flatnonzero(clusters >= 0)
        order = keep[np.argsort(clusters[keep], kind="stable")]
        pts = np.asarray(xyz, np.float32)[order]
        owner = clusters[order].astype(np.int64)
        count = np.bincount(owner, minlength=m)
        p64 = pts.astype(np.float64)
        centre = np.zeros((m, 3))
        lo = np.zeros((m, 3))
        hi = np.zeros((m, 3))
        if m:
            first = np.concatenate([[0], np.cumsum(count)[:-1]])
            centre = np.add.reduceat(p64, first, axis=0) / count[:, None]
            lo = np.minimum.reduceat(p64, first, axis=0)
            hi = np.maximum.reduceat(p64, first, axis=0)
        rot = np.eye(3) if rotation is None else np.asarray(rotation, np.float64)[:3, :3]
        return cls(pts, owner, centre.astype(np.float32), (hi - lo).astype(np.float32), count.astype(np.int32),
                   np.linalg.norm(centre, axis=1).astype(np.float32), np.broadcast_to(rot, (m, 3, 3)).copy())

    @classmethod
    def concat(cls, batches: list["ClusterBatch"]) -> "ClusterBatch":
        """One batch of the clusters of several (numbered in order)."""
        if not batches:
            return cls.from_labels(np.zeros((0, 3)), np.zeros(0, int))
        shift = np.concatenate([[0], np.cumsum([len(b) for b in batches])[:-1]])
        return cls(np.concatenate([b.points for b in batches]),
                   np.concatenate([b.owner + s for b, s in zip(batches, shift)]),
                   *(np.concatenate([getattr(b, k) for b in batches])
                     for k in ("center", "extent", "num_points", "range", "rotation")))

    def subset(self, index: np.ndarray) -> "ClusterBatch":
        """The clusters ``index`` (in that order), renumbered ``0 .. len(index)-1``."""
        index = np.asarray(index, np.int64)
        count = self.num_points.astype(np.int64)
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        w = count[index]
        pts_idx = np.repeat(start[index], w) + (np.arange(int(w.sum())) - np.repeat(np.cumsum(w) - w, w))
        return ClusterBatch(self.points[pts_idx], np.repeat(np.arange(len(index)), w), self.center[index],
                            self.extent[index], self.num_points[index], self.range[index], self.rotation[index])


@dataclass(frozen=True, eq=False)
class ClusterLabels:
    """Ground truth of each cluster, by majority of its points.

    Attributes
    ----------
    instance : int64 (M,), majority instance (0 = no object: clutter)
    class_id : int64 (M,), that instance's class (0 for clutter)
    purity : float64 (M,), share of the cluster's points from that instance
    is_drone : bool (M,)
    """

    instance: np.ndarray
    class_id: np.ndarray
    purity: np.ndarray
    is_drone: np.ndarray


def label_clusters(clusters: np.ndarray, instance: np.ndarray, class_id: np.ndarray) -> ClusterLabels:
    """Majority instance and its class for each cluster ``0 .. M-1``.

    Parameters
    ----------
    clusters : int (N,), cluster per point, -1 = none
    instance : uint (N,), ground-truth instance per point (0 = no object)
    class_id : uint (N,), ground-truth class per point
    """
    clusters = np.asarray(clusters, np.int64)
    m = int(clusters.max(initial=-1)) + 1
    sel = clusters >= 0
    c, inst, cls = clusters[sel], np.asarray(instance, np.int64)[sel], np.asarray(class_id, np.int64)[sel]
    if m == 0:
        z = np.zeros(0, np.int64)
        return ClusterLabels(z, z, np.zeros(0), np.zeros(0, bool))
    # count (cluster, instance) pairs, over one int64 key per point ordered as the pairs are (by
    # cluster, then instance); the most frequent instance per cluster wins (lowest id on ties)
    ids, inv = np.unique(inst, return_inverse=True)
    keys, counts = np.unique(c * len(ids) + inv, return_counts=True)
    pc, pk = np.divmod(keys, len(ids))
    pi = ids[pk]
    order = np.lexsort((pi, -counts, pc))
    pc, pi, pk, pn = pc[order], pi[order], pk[order], counts[order]
    first = np.concatenate([[True], pc[1:] != pc[:-1]])
    major_inst = np.zeros(m, np.int64)
    major_n = np.zeros(m, np.int64)
    major_inst[pc[first]] = pi[first]
    major_n[pc[first]] = pn[first]
    # class of the majority instance: the class of one of its points (instance 0: class 0; a
    # cluster with no points: 0)
    inst_class = np.zeros(len(ids), np.int64)
    inst_class[inv] = cls
    major_cls = np.zeros(m, np.int64)
    major_cls[pc[first]] = np.where(pi[first] != 0, inst_class[pk[first]], 0)
    size = np.bincount(c, minlength=m)
    return ClusterLabels(major_inst, major_cls, major_n / np.maximum(size, 1), major_cls == DRONE_ID)
