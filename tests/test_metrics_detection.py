"""Detection metrics against hand-computed ROC/PR values and the Hanley-McNeil figure in facts.md."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.metrics.detection import aggregate, bootstrap_aucs, hanley_mcneil_se, scores, tpr_at_fpr

Y = np.array([0, 0, 1, 1])
S = np.array([0.1, 0.4, 0.35, 0.8])


def test_scores_by_hand():
    r = scores(Y, S, ranges=np.array([5.0, 15.0, 5.0, 15.0]), range_bins=(0, 10, 20, 30))
    assert r["roc_auc"] == pytest.approx(0.75)  # 3 of the 4 positive-negative pairs ordered right
    assert r["pr_auc"] == pytest.approx(0.5 * 1 + 0.5 * 2 / 3)
    assert r["tpr_at_1pct_fpr"] == pytest.approx(0.5)
    assert r["roc_auc_per_range"]["0-10"]["roc_auc"] == 1.0  # 0.35 > 0.1
    assert r["roc_auc_per_range"]["10-20"]["roc_auc"] == 1.0  # 0.8 > 0.4
    assert r["roc_auc_per_range"]["20-30"] == {"n": 0, "positives": 0, "roc_auc": None}
    assert tpr_at_fpr(Y, S, 0.5) == 1.0
    assert scores(np.zeros(3), np.zeros(3))["roc_auc"] is None
    with pytest.raises(ValueError):
        scores(Y, np.array([0.1, np.nan, 0.2, 0.3]))


def test_hanley_mcneil_matches_the_reference_figure():
    assert hanley_mcneil_se(0.99, 100, 900) == pytest.approx(0.007, abs=0.001)


def test_bootstrap_and_aggregate():
    b = bootstrap_aucs(Y, S, n=200, seed=1)
    assert b.shape == (200,) and b.min() >= 0.0 and b.max() <= 1.0
    np.testing.assert_array_equal(b, bootstrap_aucs(Y, S, n=200, seed=1))
    assert (bootstrap_aucs(Y, Y.astype(float), n=20) == 1.0).all()
    per = [{"roc_auc": 0.8, "pr_auc": 0.5, "tpr_at_1pct_fpr": 0.1, "n": 10, "positives": 2},
           {"roc_auc": 0.9, "pr_auc": 0.7, "tpr_at_1pct_fpr": 0.3, "n": 10, "positives": 2}]
    a = aggregate(per, np.array([[0.7, 0.8, 0.9], [0.9, 1.0, 0.9]]))
    assert a["roc_auc"]["mean"] == pytest.approx(0.85)
    assert a["roc_auc"]["std"] == pytest.approx(np.std([0.8, 0.9], ddof=1))
    # replicate means 0.8, 0.9, 0.9 -> percentiles
    assert a["roc_auc"]["bootstrap_95"] == pytest.approx([np.percentile([0.8, 0.9, 0.9], 2.5),
                                                          np.percentile([0.8, 0.9, 0.9], 97.5)])
