"""Detection scores of drone-vs-not classifiers (pure functions over labels and scores, no I/O).

Declared: ``roc_auc``, ``pr_auc`` (average precision) and ``tpr_at_fpr`` are higher-is-better and
unitless; ROC and PR from scikit-learn. Aggregation over random splits: mean ± std over splits
(:func:`aggregate`) plus a stratified bootstrap interval of the mean (:func:`bootstrap_aucs`).
Shuffles of one pool are correlated, so their spread understates the uncertainty; the Hanley–McNeil
standard error (:func:`hanley_mcneil_se`) is given beside it.
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import average_precision_score, roc_auc_score, roc_curve


def _check(y: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(y).astype(bool)
    s = np.asarray(s, np.float64)
    if y.shape != s.shape or y.ndim != 1:
        raise ValueError(f"labels {y.shape} and scores {s.shape} must be 1-D of one length")
    if not np.isfinite(s).all():
        raise ValueError("scores must be finite")
    return y, s


def both_classes(y: np.ndarray) -> bool:
    y = np.asarray(y).astype(bool)
    return bool(y.any() and (~y).any())


def tpr_at_fpr(y: np.ndarray, s: np.ndarray, fpr: float = 0.01) -> float | None:
    """The largest true-positive rate at a false-positive rate of at most ``fpr`` (None: one class)."""
    y, s = _check(y, s)
    if not both_classes(y):
        return None
    f, t, _ = roc_curve(y, s)
    return float(t[f <= fpr + 1e-12].max())


def scores(y: np.ndarray, s: np.ndarray, ranges: np.ndarray | None = None,
           range_bins: tuple[float, ...] = (0, 10, 20, 30, 50, 120)) -> dict:
    """ROC-AUC, PR-AUC, TPR at 1 % FPR, counts, and ROC-AUC per range bin (None where one class).

    Parameters
    ----------
    y : bool (M,), True = drone
    s : float (M,), drone score
    ranges : float (M,), m, optional
    range_bins : bin edges, m
    """
    y, s = _check(y, s)
    ok = both_classes(y)
    out = {"n": int(len(y)), "positives": int(y.sum()),
           "roc_auc": float(roc_auc_score(y, s)) if ok else None,
           "pr_auc": float(average_precision_score(y, s)) if ok else None,
           "tpr_at_1pct_fpr": tpr_at_fpr(y, s, 0.01)}
    if ranges is not None:
        r = np.asarray(ranges, np.float64)
        per = {}
        for lo, hi in zip(range_bins[:-1], range_bins[1:]):
            b = (r >= lo) & (r < hi)
            per[f"{lo:g}-{hi:g}"] = {"n": int(b.sum()), "positives": int(y[b].sum()),
                                     "roc_auc": float(roc_auc_score(y[b], s[b])) if both_classes(y[b]) else None}
        out["roc_auc_per_range"] = per
    return out


def bootstrap_aucs(y: np.ndarray, s: np.ndarray, n: int = 500, seed: int = 0) -> np.ndarray:
    """ROC-AUC of ``n`` stratified bootstrap resamples (positives and negatives resampled apart)."""
    y, s = _check(y, s)
    if not both_classes(y):
        return np.full(n, np.nan)
    rng = np.random.default_rng(seed)
    pos, neg = np.flatnonzero(y), np.flatnonzero(~y)
    out = np.empty(n)
    for i in range(n):
        idx = np.concatenate([rng.choice(pos, len(pos)), rng.choice(neg, len(neg))])
        out[i] = roc_auc_score(y[idx], s[idx])
    return out


def hanley_mcneil_se(auc: float, positives: int, negatives: int) -> float:
    """Hanley & McNeil (1982) standard error of an ROC-AUC."""
    q1, q2 = auc / (2 - auc), 2 * auc * auc / (1 + auc)
    var = (auc * (1 - auc) + (positives - 1) * (q1 - auc ** 2) + (negatives - 1) * (q2 - auc ** 2)) / (
        positives * negatives)
    return float(np.sqrt(max(var, 0.0)))


def aggregate(per_split: list[dict], boot: np.ndarray | None = None) -> dict:
    """Mean, std (ddof 1), min and max over splits of every scalar score; bootstrap interval.

    Parameters
    ----------
    per_split : list of :func:`scores` results
    boot : float (splits, B), optional
        Bootstrap AUCs per split; the interval is the 2.5 / 97.5 percentiles of their mean over
        splits, replicate by replicate.
    """
    out: dict = {}
    for key in ("roc_auc", "pr_auc", "tpr_at_1pct_fpr"):
        v = np.array([p[key] for p in per_split if p[key] is not None], np.float64)
        out[key] = {"mean": float(v.mean()) if len(v) else None,
                    "std": float(v.std(ddof=1)) if len(v) > 1 else None,
                    "min": float(v.min()) if len(v) else None, "max": float(v.max()) if len(v) else None,
                    "splits": int(len(v))}
    bins = per_split[0].get("roc_auc_per_range", {}) if per_split else {}
    out["roc_auc_per_range"] = {}
    for b in bins:
        v = np.array([p["roc_auc_per_range"][b]["roc_auc"] for p in per_split
                      if p["roc_auc_per_range"][b]["roc_auc"] is not None], np.float64)
        out["roc_auc_per_range"][b] = {
            "mean": float(v.mean()) if len(v) else None, "std": float(v.std(ddof=1)) if len(v) > 1 else None,
            "splits": int(len(v)),
            "positives_mean": float(np.mean([p["roc_auc_per_range"][b]["positives"] for p in per_split])),
            "n_mean": float(np.mean([p["roc_auc_per_range"][b]["n"] for p in per_split]))}
    if boot is not None and np.isfinite(boot).all():
        m = np.asarray(boot).mean(axis=0)
        out["roc_auc"]["bootstrap_95"] = [float(np.percentile(m, 2.5)), float(np.percentile(m, 97.5))]
    if per_split and out["roc_auc"]["mean"] is not None:
        pos = np.mean([p["positives"] for p in per_split])
        neg = np.mean([p["n"] - p["positives"] for p in per_split])
        out["roc_auc"]["hanley_mcneil_se"] = hanley_mcneil_se(out["roc_auc"]["mean"], int(pos), int(neg))
    return out
