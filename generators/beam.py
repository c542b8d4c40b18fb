"""The beam's footprint: where a firing's sub-rays lie, and their share of its energy.

A real beam diverges (the HDL-64E's by about 2 mrad, full angle: 4 cm at 20 m), so a small or edge-on
target can be partly inside its footprint. As HELIOS++ does, a firing is cast as ``K`` sub-rays
over the footprint; each keeps its own nearest hit, and :mod:`.returns` merges them into echoes.
"""

from __future__ import annotations

import numpy as np


def footprint_pattern(subrays: int, divergence_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where a beam's sub-rays lie in its footprint, and their share of its energy.

    A Vogel (sunflower) spiral over the footprint disc, whose edge is the beam's 1/e^2 radius
    (half the full-angle ``divergence_rad``); with ``subrays`` <= 1, the one sub-ray is the beam's
    axis (the spiral's innermost sub-ray lies off it, at sqrt(1 / 2K) of the radius).

    Returns
    -------
    offset_rad : (K,) angle of each sub-ray off the beam's axis
    phase_rad : (K,) its direction around the axis
    weight : (K,) Gaussian energy share, summing to 1
    """
    if subrays <= 1:
        return np.zeros(1), np.zeros(1), np.ones(1)
    k = np.arange(subrays)
    u = np.sqrt((k + 0.5) / subrays)  # fraction of the footprint radius
    offset = u * divergence_rad / 2
    weight = np.exp(-2 * u**2)
    return offset, k * np.pi * (3 - np.sqrt(5)), weight / weight.sum()


def subray_directions(directions: np.ndarray, subrays: int, divergence_rad: float):
    """The sub-rays of every beam.

    Parameters
    ----------
    directions : (N, 3)
        Unit beam axes (none vertical).
    subrays : int
    divergence_rad : float
        Full angle of the footprint.

    Returns
    -------
    sub : float64 (N * K, 3)
        Unit sub-ray directions, beam-major (sub-ray k of beam i at ``i * K + k``).
    weight : (K,)
        Energy share of each sub-ray.
    spread_rad : float
        Largest angle of a sub-ray off its beam.
    """
    d = np.asarray(directions, np.float64)
    offset, phase, weight = footprint_pattern(subrays, divergence_rad)
    # two unit vectors across each beam: horizontal, and up along the beam's face
    u = np.cross(d, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(u, d)
    tan = np.tan(offset)
    sub = (d[:, None, :] + (tan * np.cos(phase))[None, :, None] * u[:, None, :]
           + (tan * np.sin(phase))[None, :, None] * v[:, None, :])
    sub /= np.linalg.norm(sub, axis=2, keepdims=True)
    return sub.reshape(-1, 3), weight, float(offset.max())
