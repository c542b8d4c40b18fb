"""The correlation filter: the tracker's observation model (the paper's section 5, after Morris et
al. 2017).

A tracked drone's **template** is a voxel grid of its points around its centre, in the world frame
(gravity-aligned, so a template does not depend on how the sensor is mounted). In a new frame the
points in a **search region** around where the drone is expected are voxelised on the same lattice,
and a 3-D cross-correlation over every shift of the template within the region (by FFT,
``scipy.fft``) finds where it fits best. The correlation is normalised by the energy under the
template at each shift, so that a dense patch of leaves does not win by mass alone. At the best
shifts, the **similarity** is the Bhattacharyya coefficient between the template and the window it
covers, both normalised to unit mass; below ``threshold`` there is no measurement.

Template update rule: the template is blended with the matched window only when the match is
confident (similarity >= ``update_threshold``): ``T <- (1 - update_rate) T + update_rate W``, both at
unit mass. A drone half hidden by leaves thus does not teach the template leaves.

Grids are occupancy smoothed by a Gaussian of ``blur_vox`` voxels, so that the similarity
degrades smoothly with a voxel of misalignment instead of dropping to zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
from scipy.ndimage import gaussian_filter

from .voxels import rasterise as occupancy

EPS = 1e-12


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """A block of voxels: ``values`` float32 (X, Y, Z); voxel (i, j, k) covers
    ``origin + (i, j, k) * voxel_m`` to one voxel further, world frame, m."""

    values: np.ndarray
    origin: np.ndarray
    voxel_m: float


@dataclass(frozen=True)
class Match:
    """One candidate position of the template in a search region.

    Attributes
    ----------
    position : float64 (3,), m, world
        Where the template's centre lands (sub-voxel, by a parabola through the peak).
    similarity : float
        Bhattacharyya coefficient of template and window, in [0, 1].
    response : float
        The normalised cross-correlation at the shift, in [0, 1].
    window : float32 (X, Y, Z)
        The search grid under the template at the (integer) shift.
    """

    position: np.ndarray
    similarity: float
    response: float
    window: np.ndarray


def rasterise(points: np.ndarray, center: np.ndarray, shape: tuple[int, int, int], voxel_m: float,
              blur_vox: float) -> VoxelGrid:
    """Occupancy of world points (N, 3) in a grid of ``shape`` centred on ``center`` (3,), smoothed.

    The occupancy is the detector's (:func:`skyscan.methods.voxels.rasterise`), so that templates
    and descriptors see points alike.
    """
    origin = np.asarray(center, float) - np.array(shape) * voxel_m / 2
    values = occupancy(points, origin, voxel_m, shape)[0]
    if blur_vox > 0:
        values = gaussian_filter(values, blur_vox, mode="constant", truncate=3.0)
    return VoxelGrid(values, origin, float(voxel_m))


def cross_correlate(search: np.ndarray, template: np.ndarray) -> np.ndarray:
    """``c[u] = sum_x search[x + u] * template[x]`` for every shift that keeps the template inside.

    Returns (S - T + 1) per axis. Computed as a circular correlation by FFT of the search grid's
    size (padded to fast lengths): no valid shift wraps around.
    """
    fshape = [scipy.fft.next_fast_len(int(n), real=True) for n in search.shape]
    fs = scipy.fft.rfftn(search, fshape)
    ft = scipy.fft.rfftn(template, fshape)
    full = scipy.fft.irfftn(fs * np.conj(ft), fshape)
    valid = tuple(slice(0, s - t + 1) for s, t in zip(search.shape, template.shape))
    return full[valid]


def window_sums(values: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Sum of ``values`` under a box of ``shape`` at every valid shift (a summed-volume table)."""
    c = np.pad(values.astype(np.float64), [(1, 0)] * values.ndim).cumsum(0).cumsum(1).cumsum(2)
    X, Y, Z = (n - s + 1 for n, s in zip(values.shape, shape))
    a, b, d = shape
    return (c[a:a + X, b:b + Y, d:d + Z] - c[:X, b:b + Y, d:d + Z] - c[a:a + X, :Y, d:d + Z]
            - c[a:a + X, b:b + Y, :Z] + c[:X, :Y, d:d + Z] + c[:X, b:b + Y, :Z]
            + c[a:a + X, :Y, :Z] - c[:X, :Y, :Z])


def normalised_correlation(search: np.ndarray, template: np.ndarray) -> np.ndarray:
    """Cosine similarity of the template and the window at every valid shift, in [0, 1]."""
    num = cross_correlate(search, template)
    energy = window_sums(search ** 2, template.shape)
    # FFT round-off is ~1e-7 of the largest values: windows with (next to) nothing in them score 0
    filled = energy > 1e-6 * max(float(energy.max()), EPS)
    den = np.sqrt(np.where(filled, energy, 1.0)) * float(np.linalg.norm(template))
    return np.where(filled, np.clip(num / np.maximum(den, EPS), 0.0, 1.0), 0.0)


def bhattacharyya(p: np.ndarray, q: np.ndarray) -> float:
    """Bhattacharyya coefficient of two non-negative grids taken as distributions (unit mass)."""
    sp, sq = float(p.sum()), float(q.sum())
    if sp <= 0 or sq <= 0:
        return 0.0
    return float(np.sqrt(np.maximum(p, 0) * np.maximum(q, 0)).sum() / np.sqrt(sp * sq))


def peaks(response: np.ndarray, k: int, min_separation: int) -> list[tuple[int, int, int]]:
    """The ``k`` highest local peaks, each at least ``min_separation`` voxels from a higher one."""
    r = response.copy()
    out = []
    for _ in range(k):
        i = np.unravel_index(int(np.argmax(r)), r.shape)
        if r[i] <= 0:
            break
        out.append(tuple(int(v) for v in i))
        lo = [max(0, v - min_separation) for v in i]
        r[lo[0]:i[0] + min_separation + 1, lo[1]:i[1] + min_separation + 1,
          lo[2]:i[2] + min_separation + 1] = -1.0
    return out


def subvoxel(response: np.ndarray, peak: tuple[int, int, int]) -> np.ndarray:
    """The peak refined per axis by the vertex of the parabola through it and its neighbours."""
    out = np.array(peak, float)
    for ax in range(3):
        if 0 < peak[ax] < response.shape[ax] - 1:
            lo, hi = list(peak), list(peak)
            lo[ax] -= 1
            hi[ax] += 1
            a, b, c = response[tuple(lo)], response[peak], response[tuple(hi)]
            den = a - 2 * b + c
            if den < 0:
                out[ax] += float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return out


@dataclass(frozen=True)
class CorrelationFilter:
    """Template matching by normalised FFT cross-correlation with a Bhattacharyya similarity.

    Parameters
    ----------
    voxel_m : float, m
        Edge of a voxel, for templates and search regions alike.
    template_size_m : float, m
        Edge of the (cubic) template; a drone of up to this span fits.
    search_margin_m : float, m
        How far beyond the template the search region reaches on every side.
    blur_vox : float, voxels
        Gaussian smoothing of every grid.
    threshold : float
        Similarity below which a match is no measurement.
    update_threshold : float
        Similarity from which the template learns from the match.
    update_rate : float
        Weight of the matched window in a template update.
    candidates : int
        How many peaks of the response are scored per search.
    """

    voxel_m: float = 0.15
    template_size_m: float = 1.5
    search_margin_m: float = 1.2
    blur_vox: float = 1.0
    threshold: float = 0.8
    update_threshold: float = 0.9
    update_rate: float = 0.3
    candidates: int = 3

    @property
    def template_shape(self) -> tuple[int, int, int]:
        n = max(3, int(round(self.template_size_m / self.voxel_m)))
        return (n, n, n)

    @property
    def search_shape(self) -> tuple[int, int, int]:
        n = self.template_shape[0] + 2 * max(1, int(round(self.search_margin_m / self.voxel_m)))
        return (n, n, n)

    def template(self, points: np.ndarray, center: np.ndarray) -> np.ndarray:
        """A new template from world points (N, 3) around ``center`` (3,), unit mass."""
        g = rasterise(points, center, self.template_shape, self.voxel_m, self.blur_vox).values
        return g / max(float(g.sum()), EPS)

    def search(self, template: np.ndarray, points: np.ndarray, center: np.ndarray) -> list[Match]:
        """Candidate positions of ``template`` among world points (N, 3) in the region around
        ``center`` (3,), best response first; similarities not yet thresholded."""
        grid = rasterise(points, center, self.search_shape, self.voxel_m, self.blur_vox)
        if not grid.values.any():
            return []
        resp = normalised_correlation(grid.values, template)
        t = template.shape
        sep = max(1, t[0] // 4)
        out = []
        for p in peaks(resp, self.candidates, sep):
            window = grid.values[p[0]:p[0] + t[0], p[1]:p[1] + t[1], p[2]:p[2] + t[2]]
            pos = grid.origin + (subvoxel(resp, p) + np.array(t) / 2) * self.voxel_m
            out.append(Match(pos, bhattacharyya(template, window), float(resp[p]), window))
        return out

    def accepts(self, match: Match) -> bool:
        return match.similarity >= self.threshold

    def updated(self, template: np.ndarray, match: Match) -> np.ndarray:
        """The template after a match: blended if the match is confident, else unchanged."""
        if match.similarity < self.update_threshold or match.window.sum() <= 0:
            return template
        w = match.window / match.window.sum()
        return (1 - self.update_rate) * template + self.update_rate * w
