"""Voxel descriptors: occupancy grids around clusters, smoothed with a range-dependent Gaussian.

The paper feeds VoxNet an N³ occupancy grid of each cluster, convolved with a Gaussian "with σ
proportional to the distance from the sensor origin", so that the CNN learns how sparsely an
object at that range is sampled. The pieces are pure functions, usable on their own (the tracker
rasterises its correlation search region with :func:`rasterise` and :func:`smooth`):

- :func:`rasterise`: points -> occupancy in a grid of given origin, voxel size and shape;
- :func:`sigma_voxels`: σ(r) = ``sigma0_m + sigma_per_m · r`` metres, in voxels;
- :func:`smooth`: per-grid Gaussian blur, batched by equal σ;
- :func:`describe`: one grid per cluster, batched, in ``metric`` voxels (fixed ``voxel_m``, centred
  on the cluster's box centre) or the authors' ``unit`` cube (each cluster scaled so that its
  largest extent fills the grid, which hides its size); optionally in the gravity-aligned world
  orientation (``rotation`` = the sensor pose's rotation), so that a tilted mount looks upright.

A huge cluster (a ground remnant of 100 k points) costs one ``bincount`` pass, like any other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from skyscan.errors import SkyscanError


class DescriptorError(SkyscanError):
    """Bad descriptor parameters or inputs."""


@dataclass(frozen=True)
class VoxelConfig:
    """How clusters become grids.

    Attributes
    ----------
    size : int
        Voxels per edge (N of the N³ grid).
    voxel_m : float, m
        Edge of a voxel in ``metric`` scaling.
    scaling : ``"metric"`` or ``"unit"``
        Fixed metric voxels around the box centre, or the authors' unit cube (largest extent fills
        the grid).
    sigma0_m, sigma_per_m : float, m and m per m of range
        σ(r) = sigma0_m + sigma_per_m · r, in voxels of ``voxel_m`` (in ``unit`` scaling too, so
        that the blur per range is the same number of voxels). Both 0: no blur.
    """

    size: int = 32
    voxel_m: float = 0.15
    scaling: Literal["metric", "unit"] = "metric"
    sigma0_m: float = 0.0
    sigma_per_m: float = 0.004

    def __post_init__(self) -> None:
        if int(self.size) != self.size or self.size < 4:
            raise DescriptorError(f"voxel grid size must be an integer >= 4, got {self.size!r}")
        if not np.isfinite(self.voxel_m) or self.voxel_m <= 0:
            raise DescriptorError(f"voxel_m must be > 0 m, got {self.voxel_m!r}")
        if self.scaling not in ("metric", "unit"):
            raise DescriptorError(f"voxel scaling must be 'metric' or 'unit', got {self.scaling!r}")
        if self.sigma0_m < 0 or self.sigma_per_m < 0:
            raise DescriptorError(f"sigma0_m and sigma_per_m must be >= 0, got {self.sigma0_m}, {self.sigma_per_m}")


def rasterise(points: np.ndarray, origin: np.ndarray, voxel_m: float | np.ndarray, shape: tuple[int, int, int],
              owner: np.ndarray | None = None, count: int = 1) -> np.ndarray:
    """Occupancy (1 where any point falls) of grids with corner ``origin``; points outside are dropped.

    Parameters
    ----------
    points : float (P, 3), m
    origin : float (3,) or (count, 3), m
        The low corner of voxel (0, 0, 0) of each grid.
    voxel_m : float or float (count,), m
        Voxel edge of each grid.
    shape : (nx, ny, nz)
    owner : int (P,), optional
        Which grid each point goes to (0 .. count-1); all to grid 0 when omitted.
    count : int
        Number of grids.

    Returns
    -------
    float32 (count, nx, ny, nz); a single grid is ``[0]`` of it.
    """
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    owner = np.zeros(len(pts), np.int64) if owner is None else np.asarray(owner, np.int64)
    origin = np.broadcast_to(np.asarray(origin, np.float64), (count, 3))
    vox = np.broadcast_to(np.asarray(voxel_m, np.float64), (count,))
    dims = np.asarray(shape, np.int64)
    ijk = np.floor((pts - origin[owner]) / vox[owner, None]).astype(np.int64)
    inside = ((ijk >= 0) & (ijk < dims)).all(axis=1)
    ijk, own = ijk[inside], owner[inside]
    flat = ((own * dims[0] + ijk[:, 0]) * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    occ = np.zeros(count * int(dims.prod()), np.float32)
    occ[flat] = 1.0
    return occ.reshape(count, *shape)


def sigma_voxels(ranges: np.ndarray, voxel_m: np.ndarray | float, sigma0_m: float, sigma_per_m: float) -> np.ndarray:
    """σ(r) in voxels of each grid: ``(sigma0_m + sigma_per_m · r) / voxel_m``, float64 (M,)."""
    return (sigma0_m + sigma_per_m * np.asarray(ranges, np.float64)) / np.asarray(voxel_m, np.float64)


def gaussian_matrix(n: int, sigma: float, truncate: float = 3.0) -> np.ndarray:
    """The (n, n) matrix that blurs a length-n signal with a normalised Gaussian of ``sigma``
    samples, truncated at ``truncate`` σ and zero outside (SciPy's ``gaussian_filter1d`` with
    ``mode="constant"``), float32."""
    radius = int(truncate * sigma + 0.5)
    x = np.arange(-radius, radius + 1)
    w = np.exp(-0.5 * (x / sigma) ** 2)
    w /= w.sum()
    d = np.arange(n)[None, :] - np.arange(n)[:, None]  # column - row
    k = np.zeros((n, n))
    band = np.abs(d) <= radius
    k[band] = w[d[band] + radius]
    return k.astype(np.float32)


def smooth(grids: np.ndarray, sigma_vox: np.ndarray, step: float = 0.05) -> np.ndarray:
    """Blur each grid with its own isotropic Gaussian (σ in voxels, 0 = unchanged), in place.

    Separable: one banded-matrix product per axis (BLAS), for all grids whose σ round to the same
    multiple of ``step`` voxels at once; equal to SciPy's ``gaussian_filter`` with
    ``mode="constant", truncate=3`` (the tests use it as the oracle).

    Parameters
    ----------
    grids : float32 (M, nx, ny, nz), cubic (nx = ny = nz)
    sigma_vox : float (M,)
    step : float
        σ quantum, voxels.

    Returns
    -------
    ``grids``, blurred; each grid's peak is rescaled to 1 so that the occupancy scale stays.
    """
    n = grids.shape[1]
    if grids.shape[1:] != (n, n, n):
        raise DescriptorError(f"smooth needs cubic grids, got {grids.shape[1:]}")
    q = np.round(np.asarray(sigma_vox, np.float64) / step).astype(np.int64)
    for level in np.unique(q):
        if level <= 0:
            continue
        idx = np.flatnonzero(q == level)
        kt = gaussian_matrix(n, level * step).T  # symmetric, but say what multiplies what
        g = grids[idx]
        for _ in range(3):  # blur the last axis with one large GEMM, then rotate the axes (z, y, x)
            g = np.ascontiguousarray((g.reshape(-1, n) @ kt).reshape(g.shape).transpose(0, 3, 1, 2))
        peak = g.reshape(len(idx), -1).max(axis=1)
        grids[idx] = g / np.where(peak > 0, peak, 1.0)[:, None, None, None]
    return grids


def cluster_boxes(points: np.ndarray, owner: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (low corner, high corner) of each cluster's points, float64 (count, 3) each."""
    lo = np.full((count, 3), np.inf)
    hi = np.full((count, 3), -np.inf)
    for ax in range(3):
        np.minimum.at(lo[:, ax], owner, points[:, ax])
        np.maximum.at(hi[:, ax], owner, points[:, ax])
    return lo, hi


def describe(points: np.ndarray, owner: np.ndarray, count: int, ranges: np.ndarray,
             config: VoxelConfig = VoxelConfig(), rotation: np.ndarray | None = None) -> np.ndarray:
    """One smoothed occupancy grid per cluster, batched.

    Parameters
    ----------
    points : float (P, 3), m, sensor frame
        The points of all clusters together.
    owner : int (P,)
        Cluster of each point, 0 .. count-1.
    count : int
        Number of clusters (M); a cluster without points gets an empty grid.
    ranges : float (M,), m
        Range of each cluster from the sensor (drives σ).
    config : VoxelConfig
    rotation : float (3, 3) or (M, 3, 3), optional
        Rotation applied to the points first (one for all, or one per cluster), e.g. the sensor
        pose's world <- sensor rotation to describe clusters gravity-aligned.

    Returns
    -------
    float32 (M, N, N, N)
    """
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    owner = np.asarray(owner, np.int64)
    if len(owner) != len(pts):
        raise DescriptorError(f"owner has {len(owner)} entries for {len(pts)} points")
    n = config.size
    if count == 0:
        return np.zeros((0, n, n, n), np.float32)
    if rotation is not None:
        rot = np.asarray(rotation, np.float64)
        pts = pts @ rot.T if rot.ndim == 2 else np.einsum("pij,pj->pi", rot[owner], pts)
    lo, hi = cluster_boxes(pts, owner, count)
    empty = ~np.isfinite(lo[:, 0])
    lo[empty], hi[empty] = 0.0, 0.0
    centre = (lo + hi) / 2
    if config.scaling == "metric":
        vox = np.full(count, config.voxel_m)
    else:  # the largest extent spans the grid (a point-size cluster gets the metric voxel)
        vox = np.maximum((hi - lo).max(axis=1) / (n - 1), 1e-6)
        vox[(hi - lo).max(axis=1) == 0] = config.voxel_m
    origin = centre - vox[:, None] * (n / 2)
    grids = rasterise(pts, origin, vox, (n, n, n), owner, count)
    if config.sigma0_m > 0 or config.sigma_per_m > 0:
        # σ in voxels of the metric grid in both scalings: the unit cube sees the same blur per range
        smooth(grids, sigma_voxels(ranges, config.voxel_m, config.sigma0_m, config.sigma_per_m))
    return grids
