"""``grid-gauss``: segment -> describe -> classify, each one call."""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np
from skyscan.frame import Frame
from skyscan.method import MethodBase
from skyscan.results import Detections, FrameResult
from skyscan.taxonomy import DRONE_ID

from .rule import cluster_features, drone_probability, fit_gaussians
from .segment import grid_segment


def describe(xyz: np.ndarray, clusters: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre (mean), axis-aligned extent and point count of every cluster 0 .. M-1."""
    m = int(clusters.max(initial=-1)) + 1
    center = np.zeros((m, 3), np.float32)
    extent = np.zeros((m, 3), np.float32)
    for k in range(m):
        p = xyz[clusters == k]
        center[k] = p.mean(axis=0)
        extent[k] = p.max(axis=0) - p.min(axis=0)
    return center, extent, np.bincount(clusters[clusters >= 0], minlength=m).astype(np.int32)


class GridGauss(MethodBase):
    """Voxel-grid connected components, then a per-class Gaussian rule on size and point count.

    Parameters
    ----------
    cell_m : float, m
        Grid cell edge of the segmenter.
    min_points : int
        Smallest cluster.
    """

    def __init__(self, cell_m: float = 0.5, min_points: int = 5):
        self.cell_m = cell_m
        self.min_points = min_points

    def _check(self) -> None:
        if not self.cell_m > 0:
            raise ValueError(f"cell_m must be > 0, got {self.cell_m}")
        if int(self.min_points) < 1:
            raise ValueError(f"min_points must be >= 1, got {self.min_points}")

    def fit(self, frames: Iterable[Frame]) -> "GridGauss":
        self._check()
        feats, drone = [], []
        for frame in frames:
            xyz = frame.points.xyz
            clusters = grid_segment(xyz, self.cell_m, self.min_points)
            _, extent, n = describe(xyz, clusters)
            if len(n) == 0:
                continue
            # a cluster is a drone if most of its points are drone returns
            drone_pts = np.bincount(clusters[clusters >= 0],
                                    weights=(frame.points.class_id[clusters >= 0] == DRONE_ID),
                                    minlength=len(n))
            feats.append(cluster_features(extent, n))
            drone.append(drone_pts * 2 > n)
        if not feats:
            raise ValueError("grid-gauss needs training frames with clusters; got none")
        f, d = np.concatenate(feats), np.concatenate(drone)
        if d.all() or not d.any():
            raise ValueError(f"grid-gauss needs drone and non-drone training clusters; got "
                             f"{int(d.sum())} drones of {len(d)}")
        self.model_ = fit_gaussians(f, d)
        return self

    def reset(self) -> None:
        self._check()

    def step(self, frame: Frame) -> FrameResult:
        xyz = frame.points.xyz
        t0 = time.perf_counter()
        clusters = grid_segment(xyz, self.cell_m, self.min_points)
        t1 = time.perf_counter()
        center, extent, n = describe(xyz, clusters)
        t2 = time.perf_counter()
        score = drone_probability(cluster_features(extent, n), self.model_) if len(n) else \
            np.zeros(0, np.float32)
        t3 = time.perf_counter()
        return FrameResult(timestamp_ns=frame.timestamp_ns, clusters=clusters,
                           detections=Detections(center=center, extent=extent, num_points=n, score=score),
                           timings={"segment": t1 - t0, "describe": t2 - t1, "classify": t3 - t2})
