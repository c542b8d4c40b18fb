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
    # by hand, AUC 0.8 with 10 positives and 20 negatives: Q1 = 0.8 / 1.2 = 2/3, Q2 = 1.28 / 1.8;
    # var = (0.16 + 9 (2/3 - 0.64) + 19 (1.28 / 1.8 - 0.64)) / 200 = 1.751111 / 200
    assert hanley_mcneil_se(0.8, 10, 20) == pytest.approx(np.sqrt(1.7511111111 / 200), rel=1e-9)
    assert hanley_mcneil_se(1.0, 5, 5) == 0.0  # Q1 = Q2 = 1: every term vanishes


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


def test_mismatched_or_two_dimensional_inputs_are_refused_by_name():
    for y, s in ((Y, S[:3]), (Y.reshape(2, 2), S.reshape(2, 2))):
        with pytest.raises(ValueError, match=r"must be 1-D of one length"):
            scores(y, s)


def test_default_range_bins_are_the_leaderboards():
    r = scores(Y, S, ranges=np.array([5.0, 25.0, 49.9, 50.0]))
    per = r["roc_auc_per_range"]
    assert list(per) == ["0-10", "10-20", "20-30", "30-50", "50-120"]
    assert [per[b]["n"] for b in per] == [1, 0, 1, 1, 1]  # 49.9 in 30-50, 50.0 in 50-120 (half-open)


def test_bootstrap_resamples_positives_and_negatives_apart():
    """One positive among four negatives: a plain bootstrap would often draw no positive (and no
    AUC); the stratified one keeps one in every resample, whose AUC is then the share of the
    resampled negatives scored below it: a multiple of 1/4, with mean 2/4 (binomial, 4 draws)."""
    y = np.array([1, 0, 0, 0, 0])
    s = np.array([0.5, 0.1, 0.2, 0.6, 0.7])
    b = bootstrap_aucs(y, s, n=1000, seed=3)
    assert np.isfinite(b).all() and set(np.unique(b)) <= {0.0, 0.25, 0.5, 0.75, 1.0}
    assert b.mean() == pytest.approx(0.5, abs=0.03)  # 4 sd: sqrt(4 / 4) / 4 / sqrt(1000) = 0.008
    assert np.mean(b == 0.0) == pytest.approx(1 / 16, abs=0.03)  # all four draws above it (4 sd)
    assert np.isnan(bootstrap_aucs(np.zeros(4), S, n=5)).all()  # one class: no AUC


def test_aggregate_by_hand_with_missing_scores_and_range_bins():
    """Splits whose score is None (one class) are left out of that score's mean, per range bin
    too; the Hanley-McNeil error uses the mean ROC-AUC and the mean class counts."""
    def split(auc, pr, tpr, n, pos, near, far):
        return {"roc_auc": auc, "pr_auc": pr, "tpr_at_1pct_fpr": tpr, "n": n, "positives": pos,
                "roc_auc_per_range": {"0-10": {"n": 4, "positives": 1, "roc_auc": near},
                                      "10-20": {"n": n - 4, "positives": pos - 1, "roc_auc": far}}}

    per = [split(0.8, 0.5, None, 20, 4, 0.6, None), split(0.9, 0.7, 0.2, 30, 6, None, None),
           split(1.0, 0.9, 0.4, 40, 8, 0.9, 0.7)]
    a = aggregate(per)
    assert a["roc_auc"] == {"mean": pytest.approx(0.9), "std": pytest.approx(0.1), "min": 0.8, "max": 1.0,
                            "splits": 3, "hanley_mcneil_se": pytest.approx(hanley_mcneil_se(0.9, 6, 24))}
    assert a["tpr_at_1pct_fpr"] == {"mean": pytest.approx(0.3), "std": pytest.approx(np.sqrt(0.02)),
                                    "min": 0.2, "max": 0.4, "splits": 2}
    near, far = a["roc_auc_per_range"]["0-10"], a["roc_auc_per_range"]["10-20"]
    assert near == {"mean": pytest.approx(0.75), "std": pytest.approx(np.std([0.6, 0.9], ddof=1)),
                    "splits": 2, "positives_mean": 1.0, "n_mean": 4.0}
    assert far == {"mean": 0.7, "std": None, "splits": 1, "positives_mean": 5.0, "n_mean": 26.0}
    assert "bootstrap_95" not in a["roc_auc"]
    assert aggregate(per, np.array([[0.5, np.nan]]))["roc_auc"].get("bootstrap_95") is None
    one = aggregate(per[:1])  # one split: no spread to speak of
    assert one["roc_auc"]["std"] is None and one["roc_auc_per_range"]["0-10"]["std"] is None
    none = aggregate([split(None, None, None, 5, 0, None, None)])
    assert none["roc_auc"] == {"mean": None, "std": None, "min": None, "max": None, "splits": 0}


def test_tpr_at_one_percent_fpr_allows_two_of_200_negatives_above():
    """200 negatives, 10 positives, ranked: 2 negatives, 4 positives, 1 negative, 6 positives, the
    other 197 negatives. At most 1 % false positives is 2 negatives above the cut: TPR 4/10 (the
    next negative would make 1.5 %, and then all 10 are found)."""
    s = np.concatenate([[1.0, 0.99], [0.98, 0.97, 0.96, 0.95], [0.94], np.linspace(0.93, 0.88, 6),
                        np.linspace(0.5, 0.0, 197)])
    y = np.concatenate([[0, 0], [1] * 4, [0], [1] * 6, [0] * 197])
    assert scores(y, s)["tpr_at_1pct_fpr"] == pytest.approx(0.4)
    assert tpr_at_fpr(y, s, 0.015) == 1.0 and tpr_at_fpr(y, s) == pytest.approx(0.4)
