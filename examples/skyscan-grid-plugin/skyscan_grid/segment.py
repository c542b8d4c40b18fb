"""Voxel-grid connected components: touching occupied cells form one cluster."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

# 13 of the 26 neighbour offsets: each undirected cell pair is found once.
_HALF_OFFSETS = np.array([o for o in itertools.product((-1, 0, 1), repeat=3) if o > (0, 0, 0)])


def _compressed(cells: np.ndarray) -> np.ndarray:
    """Each axis' cell indices renumbered 1, 2, ... over the occupied values and their neighbours,
    so that a stray point a million metres out does not make the grid's index overflow. Cells that
    touched still touch (``v + 1`` is the next value after ``v``), and no others do."""
    out = np.empty_like(cells)
    for ax in range(3):
        v = cells[:, ax]
        axis = np.unique(np.concatenate([v - 1, v, v + 1]))
        out[:, ax] = np.searchsorted(axis, v)  # >= 1: v - 1 lies below every v
    return out


def grid_segment(xyz: np.ndarray, cell_m: float, min_points: int) -> np.ndarray:
    """Cluster id per point.

    Parameters
    ----------
    xyz : float32 (N, 3), m
    cell_m : float, m
        Cell edge; points in cells that share a face, edge or corner are one cluster.
    min_points : int
        Clusters with fewer points are noise.

    Returns
    -------
    int32 (N,)
        0 .. M-1 numbered by each cluster's first point, -1 = noise.
    """
    n = len(xyz)
    labels = np.full(n, -1, dtype=np.int32)
    if n == 0:
        return labels
    cells = _compressed(np.floor(np.asarray(xyz, np.float64) / cell_m).astype(np.int64))
    dims = cells.max(axis=0) + 2
    if float(dims.prod()) >= 2.0 ** 62:
        raise ValueError(f"grid_segment: {n} points span too many distinct cells to index")
    keys = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
    uniq, cell_of_point = np.unique(keys, return_inverse=True)
    ucells = np.stack(np.unravel_index(uniq, tuple(dims)), axis=1)
    rows, cols = [], []
    for off in _HALF_OFFSETS:
        nb = ucells + off
        nkeys = np.ravel_multi_index(nb.T, tuple(dims))
        pos = np.searchsorted(uniq, nkeys).clip(max=len(uniq) - 1)
        hit = uniq[pos] == nkeys
        rows.append(np.nonzero(hit)[0])
        cols.append(pos[hit])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r), np.int8), (r, c)), shape=(len(uniq), len(uniq)))
    _, comp_of_cell = connected_components(graph, directed=False)
    comp = comp_of_cell[cell_of_point]
    sizes = np.bincount(comp)
    keep = sizes[comp] >= min_points
    # number the kept components by their first point, so the ids do not depend on cell order
    first = np.full(len(sizes), n, dtype=np.int64)
    np.minimum.at(first, comp, np.arange(n))
    kept = np.unique(comp[keep])
    order = kept[np.argsort(first[kept], kind="stable")]
    new_id = np.full(len(sizes), -1, dtype=np.int32)
    new_id[order] = np.arange(len(order), dtype=np.int32)
    labels[keep] = new_id[comp[keep]]
    return labels
