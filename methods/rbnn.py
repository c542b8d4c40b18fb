"""Radially bounded nearest-neighbour (RBNN) segmentation (Klasing, Wollherr & Buss, ICRA 2008).

Points that are transitively within ``radius`` of one another form one cluster; clusters with fewer
than ``min_size`` points are noise (-1). The partition is exactly that of scikit-learn's
``DBSCAN(eps=radius, min_samples=1)`` (the tests use it as the oracle), computed without a
neighbour list of every point:

1. hash the points into cubic cells of edge ``radius / sqrt(3)``: two points of one cell are always
   within ``radius``, so every cell is connected inside;
2. only cells at most two cells apart (per axis) can hold neighbours; for such a pair of occupied
   cells, test the point pairs between them (in float64, ``dx² + dy² + dz² <= radius²``, the test
   scikit-learn's KD-tree makes) and join the two cells if any pair is close enough;
3. cell pairs are visited nearest offsets first, and a pair whose cells are already joined is not
   tested again; each pair is first tried with one point pair (the points of the two cells
   farthest towards each other), and only the pairs that fails are tested in full, so a dense
   surface costs about one point test per cell pair;
4. connected components of the cell graph (SciPy) give the clusters, numbered by first point.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from skyscan.errors import SkyscanError

from .values import is_real

#: Point pairs tested per vectorised batch (bounds memory: ~ 60 bytes each).
_PAIR_BATCH = 2_000_000


class SegmentationError(SkyscanError):
    """Bad input to a segmenter (non-finite coordinates, bad radius or size)."""


def _offset_rounds() -> list[np.ndarray]:
    """Half of the 5³ - 1 neighbour offsets in three rounds, nearest first: the faces (squared cell
    distance 1), edges and corners (2, 3), then the rest; each round is one vectorised pass."""
    offsets = [o for o in itertools.product(range(-2, 3), repeat=3) if o > (0, 0, 0)]
    d2 = lambda o: sum(v * v for v in o)  # noqa: E731
    return [np.array([o for o in offsets if lo <= d2(o) <= hi], np.int64) for lo, hi in ((1, 1), (2, 3), (4, 12))]


_ROUNDS = _offset_rounds()


def check_points(xyz: np.ndarray, what: str = "xyz") -> np.ndarray:
    """``xyz`` as float64 (N, 3); a clear error for a wrong shape or non-finite coordinates."""
    arr = np.asarray(xyz)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise SegmentationError(f"{what} must have shape (N, 3), got {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SegmentationError(f"{what} has {int(bad.sum())} non-finite point(s), the first at row {i}: "
                                f"{arr[i].tolist()}")
    return arr


def _close_pairs(xyz: np.ndarray, start: np.ndarray, count: np.ndarray, a: np.ndarray, b: np.ndarray,
                 r2: float) -> np.ndarray:
    """Whether cells ``a[k]`` and ``b[k]`` (indices into sorted cells) hold a point pair within r."""
    out = np.zeros(len(a), bool)
    work = count[a] * count[b]
    done = np.concatenate([[0], np.cumsum(work)])  # point pairs before cell pair k
    lo = 0
    while lo < len(a):
        # as many cell pairs as fit one batch of point pairs (at least one)
        hi = max(lo + 1, int(np.searchsorted(done, done[lo] + _PAIR_BATCH, side="right")) - 1)
        w = work[lo:hi]
        pair = np.repeat(np.arange(hi - lo), w)
        k = np.arange(int(w.sum())) - np.repeat(done[lo:hi] - done[lo], w)  # index in the pair's grid
        nb = np.repeat(count[b[lo:hi]], w)
        ia = np.repeat(start[a[lo:hi]], w) + k // nb
        ib = np.repeat(start[b[lo:hi]], w) + k % nb
        d = xyz[ia] - xyz[ib]
        hit = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]) <= r2
        out[lo:hi] = np.bincount(pair[hit], minlength=hi - lo) > 0
        lo = hi
    return out


def _extremes_close(xyz: np.ndarray, start: np.ndarray, count: np.ndarray, a: np.ndarray, b: np.ndarray,
                    step: np.ndarray, r2: float) -> np.ndarray:
    """A sufficient test: the point of cell ``a[k]`` farthest towards ``b[k]`` (along the cell offset
    ``step[k]``) and the point of ``b[k]`` farthest back are within r. One test per pair instead of
    ``count[a] * count[b]``; on dense surfaces it settles almost every pair."""

    def extreme(cells: np.ndarray, sign: float) -> np.ndarray:
        w = count[cells]
        seg = np.cumsum(w) - w
        idx = np.repeat(start[cells], w) + (np.arange(int(w.sum())) - np.repeat(seg, w))
        proj = sign * np.einsum("ij,ij->i", xyz[idx], np.repeat(step, w, axis=0))
        best = np.maximum.reduceat(proj, seg)
        pick = np.where(proj == np.repeat(best, w), idx, -1)
        return np.maximum.reduceat(pick, seg)

    d = xyz[extreme(a, 1.0)] - xyz[extreme(b, -1.0)]
    return (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]) <= r2


def rbnn(xyz: np.ndarray, radius: float, min_size: int = 1) -> np.ndarray:
    """Cluster id per point: points transitively within ``radius`` share one.

    Parameters
    ----------
    xyz : float (N, 3), m
        Points in any Cartesian frame; every coordinate finite.
    radius : float, m
        Two points closer than or exactly at ``radius`` are neighbours (> 0).
    min_size : int
        Clusters with fewer points are noise (>= 1).

    Returns
    -------
    int32 (N,)
        ``0 .. K-1`` numbered in the order of each cluster's first point; -1 = noise.
    """
    if not is_real(radius) or radius <= 0:
        raise SegmentationError(f"radius must be a positive finite number of metres, got {radius!r}")
    if not is_real(min_size) or int(min_size) != min_size or min_size < 1:
        raise SegmentationError(f"min_size must be an integer >= 1, got {min_size!r}")
    pts = check_points(xyz)
    n = len(pts)
    if n == 0:
        return np.zeros(0, np.int32)
    # slightly under r/sqrt(3), so that rounding can never put two points of a cell beyond r
    cell = radius / np.sqrt(3.0) * (1.0 - 1e-9)
    ijk = np.floor((pts - pts.min(axis=0)) / cell).astype(np.int64) + 2
    dims = ijk.max(axis=0) + 3
    key = ijk[:, 0] + dims[0] * (ijk[:, 1] + dims[1] * ijk[:, 2])
    order = np.argsort(key, kind="stable")
    keys, start, count = np.unique(key[order], return_index=True, return_counts=True)
    sorted_pts = pts[order]
    m = len(keys)

    parent_a: list[np.ndarray] = []
    parent_b: list[np.ndarray] = []
    comp = np.arange(m)
    r2 = radius * radius
    for offsets in _ROUNDS:
        # every (cell, offset) of the round at once: the neighbour cell's key, looked up in the sorted keys
        step_key = offsets[:, 0] + dims[0] * (offsets[:, 1] + dims[1] * offsets[:, 2])
        nkey = (keys[:, None] + step_key[None, :]).ravel()
        pos = np.searchsorted(keys, nkey)
        pos[pos == m] = 0
        # a wrapped key (cell near a grid edge) cannot match thanks to the 2-cell padding
        hit = np.flatnonzero(keys[pos] == nkey)
        a, b, o = hit // len(offsets), pos[hit], hit % len(offsets)
        keep = comp[a] != comp[b]
        a, b, o = a[keep], b[keep], o[keep]
        if len(a) == 0:
            continue
        close = _extremes_close(sorted_pts, start, count, a, b, offsets[o].astype(np.float64), r2)
        rest = np.flatnonzero(~close)
        close[rest] = _close_pairs(sorted_pts, start, count, a[rest], b[rest], r2)
        parent_a.append(a[close])
        parent_b.append(b[close])
        ea, eb = np.concatenate(parent_a), np.concatenate(parent_b)
        graph = coo_matrix((np.ones(len(ea), np.int8), (ea, eb)), shape=(m, m))
        _, comp = connected_components(graph, directed=False)

    cell_of_point = np.empty(n, np.int64)
    cell_of_point[order] = np.repeat(np.arange(m), count)
    raw = comp[cell_of_point]
    return relabel(raw, min_size)


def relabel(raw: np.ndarray, min_size: int = 1) -> np.ndarray:
    """Renumber component ids ``0 .. K-1`` by first occurrence, sizes below ``min_size`` to -1.

    Parameters
    ----------
    raw : int (N,)
        Any non-negative component id per point.
    min_size : int
        Components with fewer points become -1.

    Returns
    -------
    int32 (N,)
    """
    raw = np.asarray(raw)
    if len(raw) == 0:
        return np.zeros(0, np.int32)
    uniq, first, inverse, sizes = np.unique(raw, return_index=True, return_inverse=True, return_counts=True)
    keep = sizes >= min_size
    rank = np.full(len(uniq), -1, np.int64)
    kept = np.flatnonzero(keep)
    rank[kept[np.argsort(first[kept], kind="stable")]] = np.arange(len(kept))
    return rank[inverse.ravel()].astype(np.int32)
