"""From geometric hits to LiDAR returns: range noise, dropout, range limits and intensity."""

from __future__ import annotations

import numpy as np

from .config import NoiseConfig


def detection_probability(reflectivity: np.ndarray, cos_incidence: np.ndarray, range_m: np.ndarray,
                          cfg: NoiseConfig) -> np.ndarray:
    """Probability that a return is reported (see :class:`NoiseConfig`)."""
    q0 = cfg.detect_reflectivity / cfg.detect_range_m**2
    q = reflectivity * cos_incidence / np.maximum(range_m, 1e-3) ** 2
    with np.errstate(divide="ignore"):
        ratio = np.where(q > 0, q0 / np.maximum(q, 1e-30), np.inf)
    return 1.0 / (1.0 + ratio**cfg.detect_sharpness)


def returns(t: np.ndarray, reflectivity: np.ndarray, cos_incidence: np.ndarray, ring: np.ndarray,
            laser_bias_m: np.ndarray, cfg: NoiseConfig, min_range_m: float, max_range_m: float,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noisy ranges of the hits that are reported.

    Parameters
    ----------
    t : float32 (H,), m
        True distance of each geometric hit.
    reflectivity, cos_incidence : float32 (H,)
    ring : uint16 (H,)
    laser_bias_m : (L,) m
        Fixed range bias of each laser.

    Returns
    -------
    keep : bool (H,)
        Which hits become points.
    range_m : float32 (keep.sum(),)
    intensity : float32 (keep.sum(),)
    """
    n = len(t)
    r = t.astype(np.float64) + rng.normal(0.0, cfg.range_sigma_m, n) + laser_bias_m[ring]
    keep = (r >= min_range_m) & (r <= max_range_m)
    if cfg.dropout:
        p = detection_probability(reflectivity, cos_incidence, r, cfg) * (1.0 - cfg.base_dropout)
        keep &= rng.random(n) < p
    rk = r[keep]
    inten = reflectivity[keep] * cos_incidence[keep] * np.exp(-2 * cfg.attenuation_per_m * rk)
    inten = inten * (1.0 + rng.normal(0.0, cfg.intensity_sigma, len(rk)))
    return keep, rk.astype(np.float32), np.clip(inten, 0.0, 1.0).astype(np.float32)
