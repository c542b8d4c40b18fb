"""RBNN against scikit-learn's DBSCAN(min_samples=1), the oracle, on adversarial and generated data."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.cluster import DBSCAN

from skyscan.methods import rbnn as rbnn_mod
from skyscan.methods.rbnn import SegmentationError, rbnn, relabel


def oracle(xyz: np.ndarray, radius: float, min_size: int = 1) -> np.ndarray:
    """DBSCAN's partition, renumbered by first point and size-filtered (a hand-checked relabel)."""
    if len(xyz) == 0:
        return np.zeros(0, np.int32)
    raw = DBSCAN(eps=radius, min_samples=1, algorithm="kd_tree").fit(np.asarray(xyz, np.float64)).labels_
    out = np.full(len(raw), -1, np.int32)
    next_id = 0
    seen: dict[int, int] = {}
    sizes = np.bincount(raw)
    for i, c in enumerate(raw):
        if sizes[c] < min_size:
            continue
        if c not in seen:
            seen[c] = next_id
            next_id += 1
        out[i] = seen[c]
    return out


def test_chain_just_under_radius_is_one_cluster():
    r = 0.5
    xyz = np.zeros((40, 3))
    xyz[:, 0] = np.arange(40) * r * (1 - 1e-6)
    assert (rbnn(xyz, r) == 0).all()


def test_chain_just_over_radius_is_all_singletons():
    r = 0.5
    xyz = np.zeros((40, 3))
    xyz[:, 0] = np.arange(40) * r * (1 + 1e-6)
    np.testing.assert_array_equal(rbnn(xyz, r), np.arange(40))


def test_diagonal_chains_and_exact_radius_match_oracle():
    # steps along the space diagonal cross cell corners; an exact-r step is a neighbour (<=)
    r = 0.75
    step = np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)
    under = np.arange(20)[:, None] * step * r * (1 - 1e-7)
    over = np.arange(20)[:, None] * step * r * (1 + 1e-7) + [50, 0, 0]
    exact = np.array([[0.0, 0.0, 100.0], [0.75, 0.0, 100.0], [1.5, 0.0, 100.0]])  # 0.75 is exact in binary
    xyz = np.concatenate([under, over, exact])
    got = rbnn(xyz, r)
    np.testing.assert_array_equal(got, oracle(xyz, r))
    assert got[0] == got[19] and len(set(got[20:40])) == 20 and got[40] == got[42]


def test_an_exact_radius_pair_behind_the_cells_extreme_points_is_found():
    """Two cells apart, the pair test's shortcut compares only the points farthest towards each other
    (here 0.76 m apart); the pair exactly r apart lies behind them, so the full test must count it."""
    r = 0.75  # 99.75 and 100.5 are exact in binary: the pair is exactly 0.75 m apart
    xyz = np.array([[99.75, 0.0, 0.0], [99.99, 0.4, 0.4], [100.5, 0.0, 0.0]])
    assert np.linalg.norm(xyz[1] - xyz[2]) > r and np.linalg.norm(xyz[0] - xyz[2]) == r
    np.testing.assert_array_equal(oracle(xyz, r), [0, 0, 0])
    np.testing.assert_array_equal(rbnn(xyz, r), [0, 0, 0])


def test_points_on_cell_boundaries_match_oracle():
    # a lattice at exactly the cell edge r/sqrt(3) and at half of it: every point sits on cell faces
    r = 1.0
    cell = r / np.sqrt(3.0)
    g = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    xyz = np.concatenate([g * cell * 1.8, g * cell * 0.5 + 30.0, g * 1.01 + 60.0])
    np.testing.assert_array_equal(rbnn(xyz, r), oracle(xyz, r))


def test_duplicates_single_point_and_empty():
    assert rbnn(np.zeros((0, 3)), 1.0).shape == (0,)
    np.testing.assert_array_equal(rbnn(np.array([[1.0, 2.0, 3.0]]), 1.0), [0])
    np.testing.assert_array_equal(rbnn(np.array([[1.0, 2.0, 3.0]]), 1.0, min_size=2), [-1])
    dup = np.repeat([[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]], [6, 3], axis=0)
    np.testing.assert_array_equal(rbnn(dup, 0.1), [0] * 6 + [1] * 3)
    np.testing.assert_array_equal(rbnn(dup, 0.1, min_size=5), [0] * 6 + [-1] * 3)


def test_numbering_is_by_first_point_and_min_size_filters():
    xyz = np.array([[10.0, 0, 0], [0, 0, 0], [10.2, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [50, 0, 0]])
    np.testing.assert_array_equal(rbnn(xyz, 0.3), [0, 1, 0, 1, 1, 2])
    np.testing.assert_array_equal(rbnn(xyz, 0.3, min_size=3), [-1, 0, -1, 0, 0, -1])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates_raise(bad):
    xyz = np.zeros((5, 3))
    xyz[3, 1] = bad
    with pytest.raises(SegmentationError, match="row 3"):
        rbnn(xyz, 1.0)


@pytest.mark.parametrize("radius, size", [(0.0, 1), (-1.0, 1), (np.nan, 1), (1.0, 0), (1.0, 2.5)])
def test_bad_parameters_raise(radius, size):
    with pytest.raises(SegmentationError):
        rbnn(np.zeros((3, 3)), radius, size)


def test_random_clouds_match_oracle_across_radii():
    rng = np.random.default_rng(7)
    for trial in range(6):
        n = int(rng.integers(50, 1500))
        blobs = rng.normal(size=(5, 3)) * 8
        xyz = blobs[rng.integers(0, 5, n)] + rng.normal(size=(n, 3)) * rng.uniform(0.2, 2.0)
        xyz = xyz.astype(np.float32)  # the frame contract's dtype
        r = float(rng.uniform(0.1, 1.5))
        size = int(rng.integers(1, 6))
        np.testing.assert_array_equal(rbnn(xyz, r, size), oracle(xyz, r, size), err_msg=f"trial {trial}")
        # and the same cloud far from the origin (where a sum of two points is never within r)
        far = xyz + np.float32([500.0, -300.0, 40.0])
        np.testing.assert_array_equal(rbnn(far, r, size), oracle(far, r, size), err_msg=f"trial {trial}, far")


def test_small_pair_batches_give_the_same_partition(monkeypatch):
    rng = np.random.default_rng(3)
    xyz = rng.uniform(0, 4, (800, 3))
    want = oracle(xyz, 0.3)
    monkeypatch.setattr(rbnn_mod, "_PAIR_BATCH", 7)
    np.testing.assert_array_equal(rbnn(xyz, 0.3), want)


def test_relabel_by_hand():
    np.testing.assert_array_equal(relabel(np.array([7, 3, 7, 9, 3, 3]), 2), [0, 1, 0, -1, 1, 1])


@pytest.fixture(scope="module")
def paper_frames():
    """One generated paper scene, without and with ground (about 1 k and 77 k points)."""
    import dataclasses

    from skyscan.generators.presets import resolve
    from skyscan.generators.sequence import generate_frames

    group = resolve("paper")[0].groups[0]
    grounded = dataclasses.replace(group, scene=dataclasses.replace(group.scene, ground=True))
    return [next(generate_frames(g, np.random.SeedSequence(5))) for g in (group, grounded)]


@pytest.mark.parametrize("which", [0, 1], ids=["no-ground", "ground"])
def test_generated_frames_match_oracle(paper_frames, which):
    xyz = paper_frames[which].points.xyz
    for r, size in [(0.5, 5), (1.0, 3)] if which == 0 else [(0.4, 5)]:
        np.testing.assert_array_equal(rbnn(xyz, r, size), oracle(xyz, r, size))
