"""Voxel descriptors: hand-placed points, an analytic Gaussian ratio, range-dependent blur."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.methods.voxels import DescriptorError, VoxelConfig, describe, rasterise, sigma_voxels, smooth


def test_rasterise_by_hand_with_owners_and_outside_points():
    pts = np.array([[0.5, 0.5, 0.5], [1.5, 0.2, 1.9], [2.1, 0.0, 0.0], [-0.1, 0.5, 0.5], [10.5, 10.5, 10.5]])
    owner = np.array([0, 0, 0, 0, 1])
    g = rasterise(pts, np.array([[0.0, 0, 0], [10.0, 10, 10]]), 1.0, (2, 2, 2), owner, 2)
    assert g.shape == (2, 2, 2, 2) and g.dtype == np.float32
    want0 = np.zeros((2, 2, 2))
    want0[0, 0, 0] = want0[1, 0, 1] = 1
    np.testing.assert_array_equal(g[0], want0)
    want1 = np.zeros((2, 2, 2))
    want1[0, 0, 0] = 1
    np.testing.assert_array_equal(g[1], want1)
    # a grid of unequal sides (the correlation's search regions may be): each point in its voxel
    pts = np.array([[1.5, 2.5, 3.5], [0.5, 0.5, 0.5], [1.5, 0.5, 2.5], [0.5, 2.9, 0.1]])
    g = rasterise(pts, np.zeros(3), 1.0, (2, 3, 4))[0]
    assert g.shape == (2, 3, 4)
    np.testing.assert_array_equal(np.argwhere(g), [[0, 0, 0], [0, 2, 0], [1, 0, 2], [1, 2, 3]])


def test_smooth_matches_the_analytic_gaussian_ratio():
    grids = np.zeros((2, 9, 9, 9), np.float32)
    grids[:, 4, 4, 4] = 1
    smooth(grids, np.array([1.0, 0.0]))
    assert grids[0, 4, 4, 4] == pytest.approx(1.0)
    assert grids[0, 5, 4, 4] == pytest.approx(np.exp(-0.5), rel=1e-5)
    assert grids[0, 5, 5, 4] == pytest.approx(np.exp(-1.0), rel=1e-5)
    assert grids[1].sum() == 1.0  # sigma 0 leaves the grid alone


def test_sigma_grows_with_range():
    np.testing.assert_allclose(sigma_voxels(np.array([0.0, 10.0, 50.0]), 0.1, 0.05, 0.004), [0.5, 0.9, 2.5])
    rng = np.random.default_rng(0)
    blob = rng.normal(0, 0.2, (60, 3))
    pts = np.concatenate([blob + [5, 0, 0], blob + [50, 0, 0]])
    g = describe(pts, np.repeat([0, 1], 60), 2, np.array([5.0, 50.0]), VoxelConfig(sigma_per_m=0.004))
    assert (g[1] > 0.05).sum() > 1.5 * (g[0] > 0.05).sum()
    flat = describe(pts, np.repeat([0, 1], 60), 2, np.array([5.0, 50.0]),
                    VoxelConfig(sigma0_m=0.0, sigma_per_m=0.0))
    assert flat[0].sum() == flat[1].sum()  # same shape, no blur: same occupancy
    assert set(np.unique(flat)) <= {0.0, 1.0}


def test_metric_and_unit_cube_scaling_by_hand():
    pts = np.array([[9.3, 2.0, 1.0], [10.7, 2.0, 1.0]])  # 1.4 m apart along x, centre (10, 2, 1)
    cfg = VoxelConfig(size=32, voxel_m=0.15, sigma0_m=0, sigma_per_m=0)
    g = describe(pts, np.zeros(2, int), 1, np.array([10.0]), cfg)[0]
    # origin = centre - 16 * 0.15 = centre - 2.4; (2.4 -+ 0.7) / 0.15 = 11.33 and 20.67
    assert set(zip(*np.nonzero(g))) == {(11, 16, 16), (20, 16, 16)}
    u = describe(pts, np.zeros(2, int), 1, np.array([10.0]), VoxelConfig(scaling="unit", sigma0_m=0, sigma_per_m=0))[0]
    # the largest extent spans voxels 0 .. 31 (y and z sit on the central voxel boundary)
    assert sorted(np.nonzero(u)[0]) == [0, 31]


def test_world_frame_rotation_turns_the_grid():
    pts = np.array([[9.3, 2.0, 1.0], [10.7, 2.0, 1.0]])
    cfg = VoxelConfig(sigma0_m=0, sigma_per_m=0)
    quarter = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # 90 deg about z: x -> y
    g = describe(pts, np.zeros(2, int), 1, np.array([10.0]), cfg, rotation=quarter)[0]
    assert set(zip(*np.nonzero(g))) == {(16, 11, 16), (16, 20, 16)}


def test_empty_batches_empty_clusters_huge_cluster_and_bad_config():
    assert describe(np.zeros((0, 3)), np.zeros(0, int), 0, np.zeros(0)).shape == (0, 32, 32, 32)
    g = describe(np.zeros((0, 3)), np.zeros(0, int), 2, np.array([1.0, 2.0]))
    assert g.shape == (2, 32, 32, 32) and g.sum() == 0
    rng = np.random.default_rng(1)
    huge = rng.uniform(-40, 40, (100_000, 3))
    g = describe(huge, np.zeros(len(huge), int), 1, np.array([30.0]))
    assert g.shape == (1, 32, 32, 32) and g.max() == pytest.approx(1.0)
    for bad in [dict(size=2), dict(voxel_m=0.0), dict(scaling="cube"), dict(sigma_per_m=-1.0)]:
        with pytest.raises(DescriptorError):
            VoxelConfig(**bad)
    with pytest.raises(DescriptorError, match="owner"):
        describe(np.zeros((3, 3)), np.zeros(2, int), 1, np.array([1.0]))


def test_smooth_equals_scipy_gaussian_filter():
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(4)
    grids = (rng.random((3, 12, 12, 12)) > 0.9).astype(np.float32)
    for i, s in enumerate([0.7, 1.3, 2.05]):
        want = gaussian_filter(grids[i].astype(np.float64), s, mode="constant", truncate=3.0)
        got = smooth(grids[i:i + 1].copy(), np.array([s]))[0]
        np.testing.assert_allclose(got, want / want.max(), rtol=1e-5, atol=1e-6)


def test_the_blur_matrix_is_scipys_gaussian_filter1d_at_every_quantised_sigma():
    """Every σ that :func:`smooth` can use (multiples of 0.05 voxels, up to 4), against SciPy's
    ``gaussian_filter1d`` on an impulse at each position and on a random signal: the kernel's
    truncation radius ``int(3 σ + 0.5)`` is SciPy's, so near-integer radii cannot differ."""
    from scipy.ndimage import gaussian_filter1d

    from skyscan.methods.voxels import gaussian_matrix

    n = 16
    signal = np.random.default_rng(7).random(n)
    for level in range(1, 81):
        s = level * 0.05
        k = gaussian_matrix(n, s).astype(np.float64)
        want = np.stack([gaussian_filter1d(np.eye(n)[i], s, mode="constant", truncate=3.0) for i in range(n)])
        np.testing.assert_allclose(k, want, rtol=1e-6, atol=1e-7, err_msg=f"sigma {s}")
        np.testing.assert_allclose(signal @ k, gaussian_filter1d(signal, s, mode="constant", truncate=3.0),
                                   rtol=1e-6, atol=1e-7, err_msg=f"sigma {s}")
    assert rasterise(np.zeros((1, 3)), np.full(3, -0.5), 1.0, (2, 2, 2)).shape == (1, 2, 2, 2)  # one grid
