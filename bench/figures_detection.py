"""The figures' data and detector (made once in a work folder), and the ROC figure.

The detector is trained the way the tracking protocol trains it (:func:`.track_protocol.train_detector`):
once, on the ``train`` split of a ``paper`` dataset of another seed than the preset's, with
world-frame voxel grids, and saved as a checkpoint. The ROC scores the clusters of that dataset's
``test`` split (scenes, trees and airframes never seen in training) with it, beside the
hand-crafted-features baseline ``rbnn-features`` trained on the same split.
"""

from __future__ import annotations

import sys
from pathlib import Path

from matplotlib.figure import Figure
from sklearn.metrics import roc_curve

from skyscan.format import Dataset
from ..generators.dataset import generate_dataset
from ..generators.presets import resolve
from ..methods.pipelines import RbnnFeatures, RbnnVoxNet
from ..metrics.detection import scores as detection_scores
from .progress import progress
from .track_protocol import train_detector

#: The detector's training data: the ``paper`` preset with another seed than its own (2019).
TRAIN_PRESET, TRAIN_SEED = "paper", 2020


def dataset(work: Path, preset: str, seed: int | None = None) -> Path:
    """``work/<preset>-<seed>``, generated on first use."""
    cfg, name = resolve(preset, seed=seed)
    root = Path(work) / f"{preset}-{cfg.seed}"
    if not (root / "dataset.yaml").is_file():
        bar = progress(sum(g.count for g in cfg.groups), f"generate {preset} (seed {cfg.seed})")

        def on_progress(done: int, total: int) -> None:
            bar.n = done
            bar.refresh()

        try:
            generate_dataset(cfg, root, preset=name, mode="resume" if root.exists() else "new",
                             on_progress=on_progress)
        finally:
            bar.close()
    return root


def detector(work: Path) -> Path:
    """The tracking protocol's detector checkpoint, trained on first use."""
    path = Path(work) / f"detector-{TRAIN_PRESET}-{TRAIN_SEED}.pt"
    if not path.is_file():
        data = dataset(work, TRAIN_PRESET, TRAIN_SEED)
        print(f"figures: training the tracking protocol's detector on {data} -> {path} (once)",
              file=sys.stderr)
        train_detector(data, path, seed=0)
    return path


def _frames(ds: Dataset, split: str):
    for sid in ds.split(split):
        yield from ds.frames(sid)


def roc_data(work: Path) -> dict[str, dict]:
    """Per method: labels, scores and :func:`skyscan.metrics.detection.scores` on the test clusters."""
    ds = Dataset(dataset(work, TRAIN_PRESET, TRAIN_SEED))
    cnn = RbnnVoxNet.from_checkpoint(detector(work))
    batch, labels = cnn.samples(_frames(ds, "test"))
    out = {"rbnn-voxnet": cnn.classify(cnn.describe(batch))}
    features = RbnnFeatures()
    train, train_labels = features.samples(_frames(ds, "train"))
    features.fit_descriptors(features.describe(train), train_labels.is_drone)
    out["rbnn-features"] = features.classify(features.describe(batch))
    y = labels.is_drone
    return {name: {"y": y, "s": s, "scores": detection_scores(y, s, batch.range)} for name, s in out.items()}


def plot_roc(data: dict[str, dict]) -> Figure:
    fig = Figure(figsize=(5.6, 4.6), layout="constrained")
    ax = fig.subplots()
    for name, d in data.items():
        fpr, tpr, _ = roc_curve(d["y"], d["s"])
        sc = d["scores"]
        ax.plot(fpr, tpr, label=f"{name}: AUC {sc['roc_auc']:.3f}, TPR {sc['tpr_at_1pct_fpr']:.2f} at 1 % FPR")
    ax.plot([0, 1], [0, 1], ls=":", c="grey", lw=0.8)
    ax.set_xscale("symlog", linthresh=0.01)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.01)
    ax.set_xlabel("false-positive rate (log above 0.01)")
    ax.set_ylabel("true-positive rate")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    d = next(iter(data.values()))["scores"]
    ax.set_title(f"ROC, drone vs not: {TRAIN_PRESET} seed {TRAIN_SEED}, test split "
                 f"({d['n']} clusters, {d['positives']} drones)", fontsize=9)
    return fig
