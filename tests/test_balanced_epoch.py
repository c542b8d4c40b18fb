"""The epoch sampler VoxNet and PointNet train with: every drone, fresh negatives each epoch."""

import numpy as np

from skyscan.methods.voxnet import balanced_epoch


def test_every_positive_and_twice_as_many_fresh_negatives():
    y = np.array([1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0])  # 3 drones, 17 others
    rng = np.random.default_rng(0)
    chosen = []
    for _ in range(6):
        idx = balanced_epoch(y, 2.0, rng)
        assert len(idx) == 3 + 6 and len(set(idx.tolist())) == 9
        assert set(np.flatnonzero(y == 1)) <= set(idx.tolist())
        chosen.append(frozenset(i for i in idx.tolist() if y[i] == 0))
    # redrawn each epoch: six draws of 6 of 17 negatives are not all the same set,
    # and between them they reach beyond the first six negatives
    assert len(set(chosen)) > 1
    assert set().union(*chosen) - set(np.flatnonzero(y == 0)[:6].tolist())


def test_all_negatives_without_a_ratio_or_without_drones():
    y = np.array([0, 1, 0, 0, 1])
    assert sorted(balanced_epoch(y, 0.0, np.random.default_rng(1)).tolist()) == [0, 1, 2, 3, 4]
    none = np.zeros(5, int)
    assert sorted(balanced_epoch(none, 2.0, np.random.default_rng(1)).tolist()) == [0, 1, 2, 3, 4]
    assert sorted(balanced_epoch(y, 10.0, np.random.default_rng(1)).tolist()) == [0, 1, 2, 3, 4]
