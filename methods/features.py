"""Hand-crafted cluster features and a gradient-boosting classifier: the baseline beside VoxNet.

A CNN's 0.99 means little if a plain size/height rule scores the same, so this one stands beside it.
Features per cluster (:data:`FEATURE_NAMES`), in the gravity-aligned frame of the cluster's frame
(the sensor pose's rotation), so that "height" and "vertical" mean what they say on a tilted mount:

- extents: the larger and smaller horizontal extent and the vertical extent of the axis-aligned box;
- point count (log), range, height of the centroid above the sensor, elevation angle;
- PCA of the points (eigenvalues λ1 ≥ λ2 ≥ λ3 of the covariance): their square roots, linearity
  (λ1-λ2)/λ1, planarity (λ2-λ3)/λ1, scattering λ3/λ1, and the |vertical component| of the first and
  last principal axes;
- points per square metre of the cluster's apparent size at its range (density relative to the
  sensor's sampling).

The classifier is scikit-learn's ``HistGradientBoostingClassifier`` (seeded).
"""

from __future__ import annotations

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier

from .samples import ClusterBatch

FEATURE_NAMES = ("extent_h_max", "extent_h_min", "extent_v", "log_points", "range", "height", "elevation",
                 "sqrt_l1", "sqrt_l2", "sqrt_l3", "linearity", "planarity", "scattering",
                 "vertical_axis1", "vertical_axis3", "points_per_m2_at_range")


def cluster_features(batch: ClusterBatch) -> np.ndarray:
    """Features float64 (M, len(FEATURE_NAMES)), batched over clusters."""
    m = len(batch)
    if m == 0:
        return np.zeros((0, len(FEATURE_NAMES)))
    own = batch.owner
    pts = np.einsum("pij,pj->pi", batch.rotation[own], batch.points.astype(np.float64))
    n = batch.num_points.astype(np.float64)
    first = np.concatenate([[0], np.cumsum(batch.num_points.astype(np.int64))[:-1]])
    lo = np.minimum.reduceat(pts, first, axis=0)
    hi = np.maximum.reduceat(pts, first, axis=0)
    ext = hi - lo
    mean = np.add.reduceat(pts, first, axis=0) / n[:, None]
    d = pts - mean[own]
    cov = np.add.reduceat(d[:, :, None] * d[:, None, :], first, axis=0) / n[:, None, None]
    evals, evecs = np.linalg.eigh(cov)  # ascending
    lam = np.clip(evals[:, ::-1], 0, None)
    l1 = np.maximum(lam[:, 0], 1e-12)
    rng = np.linalg.norm(mean, axis=1)
    apparent = np.maximum(np.maximum(ext[:, 0], ext[:, 1]) * np.maximum(ext[:, 2], 0.05), 1e-3)
    return np.column_stack([
        np.maximum(ext[:, 0], ext[:, 1]), np.minimum(ext[:, 0], ext[:, 1]), ext[:, 2],
        np.log(n), rng, mean[:, 2], np.arctan2(mean[:, 2], np.hypot(mean[:, 0], mean[:, 1])),
        np.sqrt(lam[:, 0]), np.sqrt(lam[:, 1]), np.sqrt(lam[:, 2]),
        (lam[:, 0] - lam[:, 1]) / l1, (lam[:, 1] - lam[:, 2]) / l1, lam[:, 2] / l1,
        np.abs(evecs[:, 2, 2]), np.abs(evecs[:, 2, 0]),
        n / apparent * (rng / 10.0) ** 2,
    ])


class FeatureGBM:
    """Gradient boosting on :func:`cluster_features` (scikit-learn estimator contract).

    Parameters
    ----------
    max_iter, learning_rate, max_leaf_nodes, min_samples_leaf : see ``HistGradientBoostingClassifier``
    seed : int
    """

    def __init__(self, max_iter: int = 200, learning_rate: float = 0.1, max_leaf_nodes: int = 31,
                 min_samples_leaf: int = 20, seed: int = 0):
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_leaf_nodes = max_leaf_nodes
        self.min_samples_leaf = min_samples_leaf
        self.seed = seed

    def fit(self, X: np.ndarray, y: np.ndarray) -> "FeatureGBM":
        self.model_ = HistGradientBoostingClassifier(max_iter=self.max_iter, learning_rate=self.learning_rate,
                                                     max_leaf_nodes=self.max_leaf_nodes,
                                                     min_samples_leaf=self.min_samples_leaf, random_state=self.seed,
                                                     early_stopping=False).fit(X, np.asarray(y).astype(int))
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self.model_.predict_proba(X).astype(np.float32)
