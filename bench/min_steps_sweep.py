"""What VoxNet's ``min_steps`` floor does on small training sets: the README's table.

For each config (``bench/configs/sweep/*.yaml``: random sensors, mounts, rates, canopies and
confusers, 60-120 static scenes each), the dataset is generated into ``--data-dir`` (or reused),
then the world-frame ``rbnn-voxnet`` the trackers use is fitted on its train split twice, with
``min_steps=0`` (3 epochs, as before the floor) and with the default floor, and scored on the test
split's clusters: ROC-AUC (scikit-learn) and the share of drones and of non-drones scoring >= 0.5
(where a tracker starts tracks). The summary lines give min / median / max per config family (the
name up to its number: ``sweep``, ``exotic``).

Run: ``python -m skyscan.bench.min_steps_sweep bench/configs/sweep/sweep[0-3].yaml
bench/configs/sweep/exotic[0-7].yaml --data-dir data/sweep [--json OUT]``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

from skyscan.errors import SkyscanError
from skyscan.format import Dataset
from skyscan.format.atomic import write_text

from ..methods.pipelines import RbnnVoxNet
from ..methods.samples import label_clusters
from ..methods.voxnet import MIN_STEPS
from ..metrics import detection
from ..generators.presets import resolve
from .run import SequenceFrames

THRESHOLD = 0.5


def dataset_of(config: Path, data_dir: Path) -> Path:
    """The dataset of ``config`` under ``data_dir`` (named by the config's file), generated once."""
    from ..generators.dataset import generate_dataset

    out = data_dir / config.stem
    if not (out / "dataset.yaml").is_file():
        cfg, preset = resolve(config)
        print(f"min_steps_sweep: generating {config} into {out} ...", file=sys.stderr)
        generate_dataset(cfg, out, preset=preset, mode="resume" if out.exists() else "new")
    return out


def score(ds: Dataset, min_steps: int) -> dict:
    """Fit on the train split with ``min_steps``; ROC-AUC and shares >= 0.5 on the test split."""
    det = RbnnVoxNet(frame="world", min_steps=min_steps, threads=1).fit(SequenceFrames(ds, ds.split("train")))
    s, y = [], []
    for sid in ds.split("test"):
        for frame in ds.frames(sid):
            r = det.step(frame)
            s.append(r.detections.score)
            y.append(label_clusters(r.clusters, frame.points.instance, frame.points.class_id).is_drone)
    s, y = np.concatenate(s), np.concatenate(y).astype(bool)
    return {"min_steps": min_steps, "epochs_trained": det.classifier_.epochs_trained_,
            "roc_auc": detection.scores(y, s)["roc_auc"], "drones": int(y.sum()),
            "drones_at_threshold": float((s[y] >= THRESHOLD).mean()) if y.any() else None,
            "others_at_threshold": float((s[~y] >= THRESHOLD).mean()) if (~y).any() else None}


def _spread(values: list) -> str:
    v = [x for x in values if x is not None]
    return " / ".join(f"{f(v):.4f}" for f in (np.min, np.median, np.max)) if v else "n/a"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m skyscan.bench.min_steps_sweep", description=__doc__.split("\n")[0])
    p.add_argument("configs", nargs="+", type=Path)
    p.add_argument("--data-dir", type=Path, required=True, help="where the datasets are generated or reused")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    try:
        for config in args.configs:  # every config read before minutes of training on the first
            resolve(config)
        rows = []
        for config in args.configs:
            ds = Dataset(dataset_of(config, args.data_dir))
            before, after = score(ds, 0), score(ds, MIN_STEPS)
            rows.append({"config": config.stem, "before": before, "after": after})
            print(f"{config.stem:<10} epochs {before['epochs_trained']} -> {after['epochs_trained']}  "
                  f"ROC-AUC {before['roc_auc']} -> {after['roc_auc']}  drones >= {THRESHOLD} "
                  f"{before['drones_at_threshold']} -> {after['drones_at_threshold']}  others >= {THRESHOLD} "
                  f"{before['others_at_threshold']} -> {after['others_at_threshold']}", flush=True)
        for family in sorted({re.sub(r"\d+$", "", r["config"]) for r in rows}):
            mine = [r for r in rows if re.sub(r"\d+$", "", r["config"]) == family]
            for key in ("roc_auc", "drones_at_threshold", "others_at_threshold"):
                print(f"{family} ({len(mine)}) {key}: {_spread([r['before'][key] for r in mine])} -> "
                      f"{_spread([r['after'][key] for r in mine])} (min / median / max)")
        if args.json:
            write_text(args.json, json.dumps(rows, indent=2) + "\n")
    except SkyscanError as e:
        print(f"min_steps_sweep: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
