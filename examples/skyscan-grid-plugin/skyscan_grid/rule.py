"""A learned rule: one diagonal Gaussian per class over three cluster features."""

from __future__ import annotations

import numpy as np


def cluster_features(extent: np.ndarray, num_points: np.ndarray) -> np.ndarray:
    """float64 (M, 3): log horizontal extent (m), log vertical extent (m), log point count."""
    e = np.asarray(extent, np.float64)
    horizontal = np.hypot(e[:, 0], e[:, 1])
    return np.stack([np.log(horizontal + 0.05), np.log(e[:, 2] + 0.05),
                     np.log(np.asarray(num_points, np.float64))], axis=1)


def fit_gaussians(features: np.ndarray, is_drone: np.ndarray, min_std: float = 0.05) -> dict:
    """Per-class mean and standard deviation (floored at ``min_std``) and the drone prior."""
    out = {}
    for name, mask in (("drone", is_drone), ("other", ~is_drone)):
        f = features[mask]
        out[name] = (f.mean(axis=0), np.maximum(f.std(axis=0), min_std))
    out["prior"] = float(np.mean(is_drone))
    return out


def drone_probability(features: np.ndarray, model: dict) -> np.ndarray:
    """Posterior P(drone | features), float32 (M,)."""
    def loglik(mean, std):
        z = (features - mean) / std
        return -0.5 * np.sum(z * z, axis=1) - np.sum(np.log(std))

    prior = model["prior"]
    logit = loglik(*model["drone"]) - loglik(*model["other"]) + np.log(prior / (1 - prior))
    return (1.0 / (1.0 + np.exp(-np.clip(logit, -50, 50)))).astype(np.float32)
