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


def test_epochs_for_counts_the_batches_of_a_balanced_epoch():
    from skyscan.methods.voxnet import epochs_for

    y = np.r_[np.ones(13, int), np.zeros(310, int)]
    # 13 drones + 26 negatives = 39 samples: 2 batches of 32 an epoch; 45 steps need 23 epochs
    assert epochs_for(y, 3, 32, 2.0, 45) == 23
    assert epochs_for(y, 30, 32, 2.0, 45) == 30          # epochs already give more steps
    assert epochs_for(y, 3, 32, 2.0, 0) == 3             # no floor
    assert epochs_for(y, 3, 32, 0.0, 45) == 5            # every sample: 323 -> 11 batches, 5 epochs
    few = np.r_[np.ones(10, int), np.zeros(5, int)]      # fewer negatives than asked for: all 15
    assert epochs_for(few, 3, 32, 2.0, 45) == 45
    assert epochs_for(np.r_[np.ones(300, int), np.zeros(700, int)], 3, 32, 2.0, 45) == 3  # 900: 29 a epoch


def _plates_and_columns():
    """10 plates (drones) among 30 columns: one batch of 30 an epoch at two negatives per drone."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_voxnet_pipeline import _toy_grids

    X, y = _toy_grids(60, seed=1)
    keep = np.r_[np.flatnonzero(y == 0), np.flatnonzero(y == 1)[:10]]
    return X[keep], y[keep], *_toy_grids(40, seed=9)


def test_a_small_training_set_trains_for_min_steps_and_its_drones_then_pass_half():
    """Three epochs of one batch leave every score at about the same value below 0.5 (nothing
    would be detected); with a floor of 90 steps every held-out plate scores >= 0.5 and no column does."""
    from skyscan.methods.voxnet import VoxNetClassifier

    X, y, Xt, yt = _plates_and_columns()
    kw = dict(epochs=3, batch_size=32, negatives_per_positive=2.0, threads=1, seed=0)
    short = VoxNetClassifier(**kw, min_steps=0).fit(X, y)
    assert short.epochs_trained_ == 3 and len(short.loss_history_) == 3
    assert (short.predict_proba(Xt)[:, 1] < 0.5).all()
    long = VoxNetClassifier(**kw, min_steps=90).fit(X, y)
    assert long.epochs_trained_ == 90 and len(long.loss_history_) == 90
    p = long.predict_proba(Xt)[:, 1]
    assert (p[yt == 1] >= 0.5).all() and (p[yt == 0] < 0.5).all()


def test_pointnet_trains_for_min_steps_too():
    from skyscan.methods.pointnet import PointNetClassifier

    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 16, 5)).astype(np.float32)
    y = np.r_[np.ones(10, int), np.zeros(30, int)]
    clf = PointNetClassifier(epochs=2, batch_size=64, negatives_per_positive=2.0, threads=1, min_steps=7).fit(X, y)
    assert clf.epochs_trained_ == 7 and len(clf.loss_history_) == 7   # 30 samples: one batch an epoch
