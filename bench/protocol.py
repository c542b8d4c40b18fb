"""``skyscan protocol``: the paper's detection protocol and the honest ones beside it.

``paper``
    Every cluster of the dataset (train and test scenes pooled, as the paper's shuffles did) is a
    sample; ``shuffles`` random draws of 2 700 train / 1 000 test samples (the paper's sizes; scaled
    down where the pool is smaller); per shuffle and method: ROC-AUC, PR-AUC, TPR at 1 % FPR,
    ROC-AUC per range bin; then mean ± std over shuffles and a bootstrap interval.
``held-out``
    Train on the dataset's train split, test on its test split, whose scenes use trees and
    airframes never seen in training; ``repeats`` training seeds.
``ablation``
    The ``paper`` protocol for rbnn-voxnet with range-dependent σ off, and with the unit cube; the
    same draws and seeds as ``paper``'s first ``shuffles``, so compare with those.
``segmentation``
    RBNN radius and minimum size against the segmentation metrics (and ground removal's precision
    and recall on frames with ground).

Segmentation runs once per parameter set; each method describes every sample once; only the
classifier is trained per split.
"""

from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skyscan.errors import SkyscanError
from skyscan.format import Dataset
from skyscan.registry import methods as registry
from skyscan.taxonomy import CLASSES
from skyscan.version import __version__

from ..methods.samples import ClusterBatch, ClusterLabels
from ..metrics import detection

PAPER_TRAIN, PAPER_TEST = 2700, 1000
RANGE_BINS = (0.0, 10.0, 20.0, 30.0, 50.0)
DEFAULT_METHODS = ("rbnn-voxnet", "rbnn-features", "rbnn-pointnet")
#: The paper's ablation: rbnn-voxnet with the range-dependent blur off, and with the authors'
#: unit-cube scaling instead of metric voxels (each beside the unchanged detector).
ABLATION_VARIANTS = {"sigma-off": {"sigma0_m": 0.0, "sigma_per_m": 0.0}, "unit-cube": {"scaling": "unit"}}


class ProtocolError(SkyscanError):
    """A protocol cannot run on this dataset (too few samples, one class only, a bad parameter)."""


@dataclass(frozen=True, eq=False)
class SamplePool:
    """Every cluster of a dataset with its label, split and frame."""

    batch: ClusterBatch
    labels: ClusterLabels
    split: np.ndarray  # str (M,): "train" / "test"
    seconds: float


def _split_of(ds: Dataset) -> dict[str, str]:
    return {sid: name for name, ids in ds.manifest.splits.items() for sid in ids}


def has_ground(ds: Dataset) -> bool:
    """Whether any group of the dataset's resolved config scans the ground."""
    cfg = ds.manifest.config or {}
    groups = cfg.get("groups", []) if isinstance(cfg, dict) else []
    return any(bool((g.get("scene") or {}).get("ground", False)) for g in groups if isinstance(g, dict))


def collect(ds: Dataset, method, progress: bool = False) -> SamplePool:
    """Segment every frame of ``ds`` with ``method``'s segmenter; label every cluster."""
    t0 = time.perf_counter()
    split_of = _split_of(ds)
    batches, labels, splits = [], [], []
    for sid in ds.sequence_ids:
        frames = list(ds.frames(sid))
        b, lab = method.samples(frames)
        batches.append(b)
        labels.append(lab)
        splits.append(np.full(len(b), split_of.get(sid, "train"), dtype=object))
    lab = ClusterLabels(*(np.concatenate([getattr(x, k) for x in labels])
                          for k in ("instance", "class_id", "purity", "is_drone")))
    return SamplePool(ClusterBatch.concat(batches), lab, np.concatenate(splits) if splits else np.zeros(0, object),
                      time.perf_counter() - t0)


def create(name: str, params: dict):
    """The registered method ``name`` with ``params``; a bad parameter is a ProtocolError."""
    try:
        return registry.create(name, **params)
    except TypeError as e:
        raise ProtocolError(f"method {name!r}: {e}") from None


def _seg_key(params: dict) -> tuple:
    return tuple(params.get(k) for k in ("radius", "min_size", "remove_ground"))


def _evaluate_split(method, X: np.ndarray, pool: SamplePool, train: np.ndarray, test: np.ndarray,
                    boot: int, seed: int) -> tuple[dict, np.ndarray]:
    y = pool.labels.is_drone
    t0 = time.perf_counter()
    method.fit_descriptors(X[train], y[train])
    t1 = time.perf_counter()
    s = method.classify(X[test])
    t2 = time.perf_counter()
    res = detection.scores(y[test], s, pool.batch.range[test], RANGE_BINS)
    res["train_s"], res["test_s"] = t1 - t0, t2 - t1
    res["train_samples"], res["train_positives"] = int(len(train)), int(y[train].sum())
    res["test_classes"] = {c.name: int((pool.labels.class_id[test] == c.id).sum()) for c in CLASSES
                           if (pool.labels.class_id[test] == c.id).any()}
    return res, detection.bootstrap_aucs(y[test], s, boot, seed)


def _draws(n: int, shuffles: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random train/test index draws in the paper's proportions."""
    scale = min(1.0, n / (PAPER_TRAIN + PAPER_TEST))
    n_train, n_test = int(PAPER_TRAIN * scale), int(PAPER_TEST * scale)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(shuffles):
        perm = rng.permutation(n)
        out.append((perm[:n_train], perm[n_train:n_train + n_test]))
    return out


def meta(dataset: Path, ds: Dataset, protocol: str, extra: dict) -> dict:
    man = ds.manifest
    return {"protocol": protocol, "dataset": str(dataset), "dataset_name": man.name,
            "dataset_version": man.dataset_version, "dataset_seed": man.seed, "preset": man.preset,
            "skyscan_version": __version__, "host": platform.node(), "cpus": os.cpu_count(),
            "load_average_start": list(os.getloadavg()), "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            **extra}


def run(protocol: str, dataset: Path, out: Path, method_names: list[str], params: dict[str, dict],
        shuffles: int = 10, repeats: int = 3, seed: int = 0, boot: int = 500, log=print) -> dict:
    """Run ``protocol`` (``paper``, ``held-out`` or ``ablation``) and write ``out`` (JSON)."""
    t_start = time.perf_counter()
    ds = Dataset(dataset)
    if protocol == "ablation":
        # the unchanged rbnn-voxnet is the paper protocol's run: same draws, same seeds (the first
        # `shuffles` of them), so it is not trained again here
        runs = [(name, "rbnn-voxnet", {**params.get("rbnn-voxnet", {}), **v})
                for name, v in ABLATION_VARIANTS.items()]
    else:
        runs = [(name, name, params.get(name, {})) for name in method_names]
    pools: dict[tuple, SamplePool] = {}
    results: dict = {"meta": meta(dataset, ds, protocol, {"shuffles": shuffles, "repeats": repeats, "seed": seed,
                                                          "bootstrap": boot, "range_bins": list(RANGE_BINS)}),
                     "methods": {}}
    ground = has_ground(ds)
    for label, name, p in runs:
        p = {"remove_ground": ground, **p}
        method = create(name, p)
        key = _seg_key(method.get_params())
        if key not in pools:
            log(f"segmenting {dataset} with radius={key[0]} min_size={key[1]} remove_ground={key[2]} ...")
            pools[key] = collect(ds, method)
            pool = pools[key]
            log(f"  {len(pool.batch)} clusters, {int(pool.labels.is_drone.sum())} drones, "
                f"{pool.seconds:.1f} s")
        pool = pools[key]
        y = pool.labels.is_drone
        t0 = time.perf_counter()
        X = method.describe(pool.batch)
        t_desc = time.perf_counter() - t0
        entry: dict = {"method": name, "params": method.get_params(), "samples": int(len(y)),
                       "drones": int(y.sum()), "describe_s": t_desc, "splits": []}
        boots = []
        if protocol in ("paper", "ablation"):
            runs = [(f"shuffle {i}", train, test) for i, (train, test) in enumerate(_draws(len(y), shuffles, seed))]
            for tag, train, test in runs:
                if not (detection.both_classes(y[train]) and detection.both_classes(y[test])):
                    raise ProtocolError(f"{dataset}: {tag} draws {int(y[train].sum())} drones among "
                                        f"{len(train)} training and {int(y[test].sum())} among {len(test)} "
                                        f"test clusters ({len(y)} clusters, {int(y.sum())} drones in all); "
                                        "the protocol needs drones and non-drones on both sides")
        elif protocol == "held-out":
            train = np.flatnonzero(pool.split == "train")
            test = np.flatnonzero(pool.split == "test")
            if not (detection.both_classes(y[train]) and detection.both_classes(y[test])):
                raise ProtocolError(f"{dataset}: held-out needs drones and non-drones in both splits")
            runs = [(f"seed {seed + i}", train, test) for i in range(repeats)]
        else:
            raise ProtocolError(f"unknown protocol {protocol!r}; known: paper, held-out, ablation")
        for i, (tag, train, test) in enumerate(runs):
            method = create(name, {**p, "seed": seed + i})
            res, b = _evaluate_split(method, X, pool, train, test, boot, seed + i)
            entry["splits"].append(res)
            boots.append(b)
            log(f"  {label} {tag}: ROC-AUC {res['roc_auc']:.4f} PR-AUC {res['pr_auc']:.4f} "
                f"TPR@1%FPR {res['tpr_at_1pct_fpr']:.3f} train {res['train_s']:.1f} s")
        entry["summary"] = detection.aggregate(entry["splits"], np.array(boots))
        results["methods"][label] = entry
        _write(out, results, complete=False)  # what is done so far, marked incomplete
        s = entry["summary"]["roc_auc"]
        ci = s.get("bootstrap_95")
        ci_text = f"[{ci[0]:.4f}, {ci[1]:.4f}]" if ci else "none"
        log(f"{label}: ROC-AUC {s['mean']:.4f} ± {s['std'] or 0:.4f} (bootstrap 95 % {ci_text})")
    results["meta"]["load_average_end"] = list(os.getloadavg())
    results["meta"]["wall_s"] = time.perf_counter() - t_start
    _write(out, results, complete=True)
    return results


def _write(out: Path, results: dict, complete: bool) -> None:
    """Write the results JSON atomically; ``complete`` is false until every method has run."""
    results["complete"] = complete
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(results, indent=2))
    tmp.replace(out)
