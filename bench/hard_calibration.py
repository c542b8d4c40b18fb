"""How far plain geometry gets: gradient boosting on ground-truth segments, drone vs not-drone.

An independent check of a dataset's difficulty (used to calibrate the ``hard`` preset). Every
object of every frame with at least ``min_points`` points is a segment (its points grouped by
instance); its ten features are plain geometry: the extents along its three principal axes, its
vertical extent, log point count, range and height of its centroid, and the PCA shape values
(linearity, planarity, scattering). scikit-learn's GradientBoostingClassifier (defaults) is trained
and scored over ``shuffles`` random splits of 2700 / 1000 segments (or the available count in
those proportions); the report is the ROC-AUC mean ± std, the same on drones and confusers alone (no trees,
primitives or poles), the AUC of single features, and points per object against range for drones
and birds.

Run: ``python -m skyscan.bench.hard_calibration DATASET [DATASET ...] [--json OUT]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from skyscan.format import Dataset
from skyscan.taxonomy import CONFUSER_NAMES, DRONE_ID, class_by_id, class_by_name

FEATURES = ("extent_1", "extent_2", "extent_3", "vertical_extent", "log_points", "range",
            "height", "linearity", "planarity", "scattering")
RANGE_BINS_M = (0.0, 10.0, 20.0, 30.0, 40.0, np.inf)
N_TRAIN, N_TEST = 2700, 1000


def segment_features(xyz_world: np.ndarray, sensor_origin: np.ndarray) -> np.ndarray:
    """The ten features of one segment.

    Parameters
    ----------
    xyz_world : (N, 3) m, world frame (z up, the ground at z = 0), N >= 3
    sensor_origin : (3,) m, world

    Returns
    -------
    (10,) in the order of :data:`FEATURES`: extents (m) along the principal axes, largest first;
    the vertical extent (m); log(N); the centroid's horizontal range from the sensor (m) and its
    height (m); linearity (l1 - l2) / l1, planarity (l2 - l3) / l1, scattering l3 / l1 of the
    covariance eigenvalues l1 >= l2 >= l3.
    """
    c = xyz_world.mean(axis=0)
    centred = xyz_world - c
    evals, evecs = np.linalg.eigh(np.cov(centred.T))
    evals, evecs = np.maximum(evals[::-1], 0.0), evecs[:, ::-1]
    proj = centred @ evecs
    extents = proj.max(axis=0) - proj.min(axis=0)
    l1 = max(evals[0], 1e-12)
    return np.array([*extents, np.ptp(xyz_world[:, 2]), np.log(len(xyz_world)),
                     float(np.hypot(*(c[:2] - sensor_origin[:2]))), c[2],
                     (evals[0] - evals[1]) / l1, (evals[1] - evals[2]) / l1, evals[2] / l1])


def segments(roots: list[Path], min_points: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Features (S, 10), class ids (S,) and point counts (S,) of every segment of the datasets."""
    feats, classes, counts = [], [], []
    for root in roots:
        ds = Dataset(root)
        for sid in ds.sequence_ids:
            for frame in ds.frames(sid):
                p = frame.points
                R, o = frame.sensor_pose[:3, :3], frame.sensor_pose[:3, 3]
                world = p.xyz.astype(np.float64) @ R.T + o
                inst = p.instance
                order = np.argsort(inst, kind="stable")
                ids, starts, n = np.unique(inst[order], return_index=True, return_counts=True)
                for k, tid in enumerate(ids):
                    if tid == 0 or n[k] < min_points:
                        continue
                    idx = order[starts[k]:starts[k] + n[k]]
                    feats.append(segment_features(world[idx], o))
                    classes.append(int(np.bincount(p.class_id[idx]).argmax()))
                    counts.append(int(n[k]))
    return np.array(feats).reshape(-1, len(FEATURES)), np.array(classes, int), np.array(counts, int)


def boosted_auc(X: np.ndarray, y: np.ndarray, shuffles: int = 10, seed: int = 0) -> np.ndarray:
    """ROC-AUC of gradient boosting over ``shuffles`` random 2700/1000 splits: (shuffles,)."""
    from sklearn.ensemble import GradientBoostingClassifier
    from sklearn.metrics import roc_auc_score

    n = min(len(y), N_TRAIN + N_TEST)
    n_train = int(round(n * N_TRAIN / (N_TRAIN + N_TEST)))
    out = []
    for k in range(shuffles):
        perm = np.random.default_rng([seed, k]).permutation(len(y))[:n]
        tr, te = perm[:n_train], perm[n_train:]
        clf = GradientBoostingClassifier(random_state=k).fit(X[tr], y[tr])
        out.append(roc_auc_score(y[te], clf.predict_proba(X[te])[:, 1]))
    return np.array(out)


def points_vs_range(feats: np.ndarray, classes: np.ndarray, counts: np.ndarray) -> dict:
    """Per class (drone, bird) and range bin: segments and their median/10th-90th percentile points."""
    rng_m = feats[:, FEATURES.index("range")]
    out = {}
    for name in ("drone", "bird"):
        cid = class_by_name(name).id
        rows = []
        for lo, hi in zip(RANGE_BINS_M[:-1], RANGE_BINS_M[1:]):
            m = (classes == cid) & (rng_m >= lo) & (rng_m < hi)
            c = counts[m]
            rows.append({"range_m": [lo, None if np.isinf(hi) else hi], "segments": int(m.sum()),
                         "points_median": float(np.median(c)) if len(c) else None,
                         "points_p10_p90": [float(v) for v in np.percentile(c, [10, 90])] if len(c) else None})
        out[name] = rows
    return out


def calibrate(roots: list[Path], shuffles: int = 10, min_points: int = 5) -> dict:
    """The whole report for the datasets at ``roots`` (pooled)."""
    from sklearn.metrics import roc_auc_score

    X, classes, counts = segments(roots, min_points)
    y = (classes == DRONE_ID).astype(int)
    if y.sum() < 10 or (1 - y).sum() < 10:
        raise SystemExit(f"too few drone ({y.sum()}) or other ({(1 - y).sum()}) segments to score")
    aucs = boosted_auc(X, y, shuffles)
    # the same, on drones and confusers only (no trees, primitives or poles)
    hard = (y == 1) | np.isin(classes, [class_by_name(n).id for n in CONFUSER_NAMES])
    hard_aucs = boosted_auc(X[hard], y[hard], shuffles) if (1 - y[hard]).sum() >= 10 else None
    single = {}
    for j, name in enumerate(FEATURES):  # the better of the feature and its negation
        a = roc_auc_score(y, X[:, j])
        single[name] = round(float(max(a, 1 - a)), 4)
    per_class = {class_by_id(int(c)).name: int((classes == c).sum()) for c in np.unique(classes)}
    return {"datasets": [str(r) for r in roots], "segments": int(len(y)), "drones": int(y.sum()),
            "per_class": per_class, "min_points": min_points, "shuffles": shuffles,
            "gbm_auc_mean": float(aucs.mean()), "gbm_auc_std": float(aucs.std()),
            "gbm_auc": [round(float(a), 4) for a in aucs], "single_feature_auc": single,
            "confuser_segments": int(hard.sum() - y.sum()),
            "gbm_auc_vs_confusers_mean": None if hard_aucs is None else float(hard_aucs.mean()),
            "gbm_auc_vs_confusers_std": None if hard_aucs is None else float(hard_aucs.std()),
            "points_vs_range": points_vs_range(X, classes, counts)}


def format_report(r: dict) -> str:
    lines = [f"{', '.join(r['datasets'])}: {r['segments']} segments (>= {r['min_points']} points), "
             f"{r['drones']} drones",
             "  " + ", ".join(f"{k} {v}" for k, v in sorted(r["per_class"].items(), key=lambda kv: -kv[1])),
             f"gradient boosting, 10 plain features, {r['shuffles']} shuffles: ROC-AUC "
             f"{r['gbm_auc_mean']:.4f} ± {r['gbm_auc_std']:.4f}",
             f"  drones vs confusers only ({r['confuser_segments']} confuser segments): " + (
                 "too few confusers to score" if r["gbm_auc_vs_confusers_mean"] is None else
                 f"ROC-AUC {r['gbm_auc_vs_confusers_mean']:.4f} ± {r['gbm_auc_vs_confusers_std']:.4f}"),
             "single features: " + ", ".join(f"{k} {v:.3f}" for k, v in r["single_feature_auc"].items()),
             "points per object vs range (median [p10, p90], segments):"]
    for name, rows in r["points_vs_range"].items():
        cells = []
        for row in rows:
            lo, hi = row["range_m"]
            span = f"{lo:g}-{hi:g} m" if hi is not None else f">{lo:g} m"
            if row["segments"]:
                p10, p90 = row["points_p10_p90"]
                cells.append(f"{span}: {row['points_median']:g} [{p10:g}, {p90:g}] n={row['segments']}")
            else:
                cells.append(f"{span}: -")
        lines.append(f"  {name:<6} " + "; ".join(cells))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skyscan.bench.hard_calibration", description=__doc__.split("\n")[0])
    ap.add_argument("datasets", nargs="+", type=Path, help="dataset folders (pooled)")
    ap.add_argument("--shuffles", type=int, default=10)
    ap.add_argument("--min-points", type=int, default=5)
    ap.add_argument("--json", type=Path, help="also write the report here")
    args = ap.parse_args(argv)
    report = calibrate(args.datasets, args.shuffles, args.min_points)
    print(format_report(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
