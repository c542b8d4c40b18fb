"""From geometric hits to LiDAR returns: echoes of a beam's footprint, range noise, dropout, range
limits and intensity."""

from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True)
class Echoes:
    """What the footprints of a sweep's beams return, one row per echo reported.

    Attributes
    ----------
    ray : int64 (E,)
        The beam (index into the sweep's rays), ascending; a beam's strongest echo first.
    t : float64 (E,), m
        Energy-weighted mean distance of the echo's sub-ray hits.
    strength : float32 (E,)
        Footprint energy on the echo: sum over its sub-rays of weight x albedo x cos(incidence).
    track_id : uint32 (E,), class_id : uint8 (E,)
        The object whose surface returns most of the echo's energy.
    return_id : uint8 (E,)
        0 = the strongest echo of its beam, 1 = its second (the last, or the second strongest
        when the strongest is the last).
    """

    ray: np.ndarray
    t: np.ndarray
    strength: np.ndarray
    track_id: np.ndarray
    class_id: np.ndarray
    return_id: np.ndarray


def footprint_echoes(t: np.ndarray, strength: np.ndarray, track_id: np.ndarray, class_id: np.ndarray,
                     separation_m: float, dual: bool) -> Echoes:
    """Merge each beam's sub-ray hits into echoes and pick the ones a sensor reports.

    Parameters
    ----------
    t : (N, K) m
        Distance of each sub-ray's nearest hit, inf where it hit nothing.
    strength : (N, K)
        Each sub-ray's weight x albedo x cos(incidence) (0 where it hit nothing).
    track_id, class_id : (N, K)
        What each sub-ray hit.
    separation_m : float
        Hits of one beam closer than this in range (sorted) form one echo.
    dual : bool
        Report the second echo of a beam too (see :class:`Echoes`).
    """
    rows = np.flatnonzero(np.isfinite(t).any(axis=1))
    T = t[rows]
    order = np.argsort(T, axis=1, kind="stable")
    T = np.take_along_axis(T, order, 1).astype(np.float64)
    S = np.take_along_axis(strength[rows], order, 1).astype(np.float64)
    TR = np.take_along_axis(track_id[rows], order, 1)
    CL = np.take_along_axis(class_id[rows], order, 1)
    M, K = T.shape
    valid = np.isfinite(T)
    new = valid.copy()
    with np.errstate(invalid="ignore"):  # inf - inf past the last hit
        new[:, 1:] &= np.diff(T, axis=1) > separation_m
    echo = np.cumsum(new, axis=1) - 1  # echo number of each sub-ray hit, by range
    energy, moment, weight = np.zeros((M, K)), np.zeros((M, K)), np.zeros((M, K))
    best = np.full((M, K), -1.0)
    e_track, e_class = np.zeros((M, K), TR.dtype), np.zeros((M, K), CL.dtype)
    for k in range(K):
        r = np.flatnonzero(valid[:, k])
        g = echo[r, k]
        s = S[r, k]
        energy[r, g] += s
        moment[r, g] += (s + 1e-12) * T[r, k]
        weight[r, g] += s + 1e-12
        better = s > best[r, g]
        rb, gb = r[better], g[better]
        best[rb, gb], e_track[rb, gb], e_class[rb, gb] = s[better], TR[rb, k], CL[rb, k]
    count = new.sum(axis=1)
    exists = np.arange(K)[None, :] < count[:, None]
    ranked = np.where(exists, energy, -1.0)
    strongest = np.argmax(ranked, axis=1)
    picks = [(np.arange(M), strongest, 0)]
    if dual:
        last = count - 1
        ranked[np.arange(M), strongest] = -np.inf
        second = np.where(last != strongest, last, np.argmax(ranked, axis=1))
        two = np.flatnonzero(count >= 2)
        picks.append((two, second[two], 1))
    m = np.concatenate([p[0] for p in picks])
    g = np.concatenate([p[1] for p in picks])
    ret = np.concatenate([np.full(len(p[0]), p[2], np.uint8) for p in picks])
    o = np.lexsort((ret, m))
    m, g, ret = m[o], g[o], ret[o]
    return Echoes(ray=rows[m], t=moment[m, g] / weight[m, g], strength=energy[m, g].astype(np.float32),
                  track_id=e_track[m, g], class_id=e_class[m, g], return_id=ret)
