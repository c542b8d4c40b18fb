"""Ground removal: a RANSAC plane near the horizontal, refined by least squares.

RBNN joins everything that touches the ground into one cluster, so frames with ground
(``scene.ground: true``, and every real scan) lose it first. The paper's scenes had no ground.

Steps (:func:`fit_ground_plane`):

1. the sensor's up direction comes from the frame's pose (world z in the sensor frame), so a tilted
   mount works;
2. ``iterations`` random point triples (from a seeded generator) give candidate planes; those whose
   normal is more than ``max_slope_deg`` from up are rejected; each is scored by its inliers
   (distance < ``threshold``) on a random subsample, and candidates are favoured low (the ground
   is under the objects): ties in inliers go to the lower plane;
3. the best plane is refit by least squares (SVD) on its inliers in the full cloud.

A point is ground when it lies within ``threshold`` of the plane, or below it (below-ground returns
are noise). One plane is the right model for the generator's flat ground; sloped or stepped real
terrain needs a local model (a grid of planes or a range-image method), which is left for later.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rbnn import SegmentationError, check_points


@dataclass(frozen=True)
class Plane:
    """The plane ``normal · x + offset = 0``, sensor frame; ``normal`` is a unit vector pointing up.

    Attributes
    ----------
    normal : float64 (3,)
    offset : float, m
    inliers : int
        Points within the threshold when it was fitted.
    """

    normal: np.ndarray
    offset: float
    inliers: int

    def height(self, xyz: np.ndarray) -> np.ndarray:
        """Signed height of each point above the plane, m (N,)."""
        return np.asarray(xyz, np.float64) @ self.normal + self.offset


def up_in_sensor(sensor_pose: np.ndarray) -> np.ndarray:
    """World +z expressed in the sensor frame, (3,), for a pose world <- sensor."""
    rot = np.asarray(sensor_pose, np.float64)[:3, :3]
    up = rot.T @ np.array([0.0, 0.0, 1.0])
    return up / np.linalg.norm(up)


def fit_ground_plane(xyz: np.ndarray, up: np.ndarray, *, threshold: float = 0.15,
                     max_slope_deg: float = 10.0, iterations: int = 200, sample: int = 20_000,
                     min_inliers: int = 50, seed: int = 0) -> Plane | None:
    """The dominant near-horizontal plane of ``xyz``, or None where there is none.

    Parameters
    ----------
    xyz : float (N, 3), m, sensor frame
    up : float (3,)
        Unit up direction in the sensor frame (:func:`up_in_sensor`).
    threshold : float, m
        Inlier distance.
    max_slope_deg : float, degrees
        Largest angle between a candidate's normal and ``up``.
    iterations : int
        RANSAC hypotheses.
    sample : int
        Points the hypotheses are scored on (a seeded random subsample).
    min_inliers : int
        Fewer inliers in the full cloud than this: no ground.
    seed : int
        Seeds the sampling; the same seed gives the same plane.
    """
    if threshold <= 0 or iterations < 1:
        raise SegmentationError(f"ground threshold must be > 0 and iterations >= 1, got {threshold}, {iterations}")
    pts = check_points(xyz)
    if len(pts) < 3:
        return None
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    rng = np.random.default_rng(seed)
    sub = pts[rng.choice(len(pts), min(sample, len(pts)), replace=False)]
    tri = sub[rng.integers(0, len(sub), (iterations, 3))]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(normals, axis=1)
    ok = norm > 1e-9
    normals[ok] /= norm[ok, None]
    normals *= np.sign(normals @ up)[:, None]  # point them up
    ok &= normals @ up >= np.cos(np.radians(max_slope_deg))
    if not ok.any():
        return None
    normals, tri = normals[ok], tri[ok]
    offsets = -np.einsum("ij,ij->i", normals, tri[:, 0])
    # hypotheses x points: fine for a 20 k subsample and a few hundred hypotheses, in chunks
    scores = np.concatenate([(np.abs(sub @ normals[i:i + 32].T + offsets[i:i + 32]) < threshold).sum(axis=0)
                             for i in range(0, len(normals), 32)])
    # favour the lowest of equally supported planes: height of the sensor above each candidate
    best = np.lexsort((-offsets, -scores))[0]
    normal, offset = normals[best], offsets[best]
    for _ in range(2):  # least-squares refits on the full cloud's inliers
        inl = pts[np.abs(pts @ normal + offset) < threshold]
        if len(inl) < max(3, min_inliers):
            return None
        centre = inl.mean(axis=0)
        normal = np.linalg.svd(inl - centre, full_matrices=False)[2][-1]
        normal *= np.sign(normal @ up) or 1.0
        offset = -float(normal @ centre)
    inliers = int((np.abs(pts @ normal + offset) < threshold).sum())
    return Plane(normal, offset, inliers)


def ground_mask(xyz: np.ndarray, sensor_pose: np.ndarray, *, threshold: float = 0.15,
                seed: int = 0, **kwargs) -> np.ndarray:
    """True for ground points of one frame (bool (N,)); all False where no plane is found.

    Parameters
    ----------
    xyz : float (N, 3), m, sensor frame
    sensor_pose : float (4, 4)
        World <- sensor; gives the up direction.
    threshold : float, m
        Points closer to the plane than this, or below it, are ground.
    seed : int
    **kwargs
        Passed to :func:`fit_ground_plane`.
    """
    plane = fit_ground_plane(xyz, up_in_sensor(sensor_pose), threshold=threshold, seed=seed, **kwargs)
    if plane is None:
        return np.zeros(len(xyz), bool)
    return plane.height(xyz) < threshold
