"""The example plugin's voxel-grid segmentation, against SciPy's connected-component labelling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from skyscan_grid.segment import grid_segment


def _partition(labels: np.ndarray) -> set[frozenset[int]]:
    return {frozenset(np.nonzero(labels == k)[0].tolist()) for k in np.unique(labels) if k >= 0}


def _scipy_partition(xyz: np.ndarray, cell_m: float, min_points: int) -> set[frozenset[int]]:
    """Occupied cells on a dense grid, labelled with 26-connectivity by ndimage."""
    cells = np.floor(xyz / cell_m).astype(np.int64)
    cells -= cells.min(axis=0)
    grid = np.zeros(cells.max(axis=0) + 1, dtype=bool)
    grid[tuple(cells.T)] = True
    lab, _ = ndimage.label(grid, structure=np.ones((3, 3, 3)))
    per_point = lab[tuple(cells.T)]
    groups = {}
    for i, k in enumerate(per_point):
        groups.setdefault(k, []).append(i)
    return {frozenset(g) for g in groups.values() if len(g) >= min_points}


@pytest.mark.parametrize("seed", range(5))
def test_components_are_scipys(seed):
    rng = np.random.default_rng(seed)
    xyz = np.concatenate([rng.normal(c, 0.6, (80, 3)) for c in rng.uniform(-6, 6, (6, 3))])
    assert _partition(grid_segment(xyz, 0.4, 3)) == _scipy_partition(xyz, 0.4, 3)


def test_a_point_a_million_metres_out_changes_nothing_else():
    """Its cell index overflowed the grid's linear index ('dimensions are too large'), found by a
    sweep of odd sweeps through every registered method."""
    rng = np.random.default_rng(0)
    xyz = np.concatenate([rng.normal([5, 0, 1], 0.3, (60, 3)), rng.normal([-5, 2, 1], 0.3, (60, 3))])
    near = grid_segment(xyz, 0.4, 3)
    far = grid_segment(np.concatenate([xyz, [[1e6, -1e6, 3e5]], rng.uniform(-1e6, 1e6, (50, 3))]), 0.4, 3)
    np.testing.assert_array_equal(far[:120], near)
    assert (far[120:] == -1).all() and len(_partition(near)) == 2
