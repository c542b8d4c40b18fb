"""``skyscan evaluate RUN_DIR``: score a run folder against its dataset's ground truth.

Writes ``metrics.json`` (a ``meta`` block declaring the run, its inputs and versions, then one
section per kind of metric: detection, segmentation, tracking, timing; each metric with its value,
direction and unit) and per-sequence detail tables under ``tables/`` (CSV, through pandas).

The harness only gathers arrays and hands them to :mod:`skyscan.metrics`; the numbers are computed
there. Sections are pluggable (:data:`SECTIONS`): one whose metrics module is not installed is
reported as unavailable, not silently dropped.
"""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from skyscan.errors import SkyscanError
from skyscan.format import Dataset
from skyscan.format.atomic import write_text
from skyscan.format.predictions import PREDICTIONS_DIR, read_predictions
from skyscan.taxonomy import DRONE_ID, class_by_id
from skyscan.version import __version__

from .run import TIMINGS_FILE, load_run, plain

METRICS_FILE = "metrics.json"
TABLES_DIR = "tables"
METRICS_SCHEMA = "skyscan.metrics/1"

#: Protocol defaults (a suite overrides them through ``run.yaml``'s protocol block).
DEFAULT_PROTOCOL = {"match_threshold_m": 1.0, "min_points": 5, "sensor_rate_hz": 10.0,
                    "range_bins_m": [0.0, 10.0, 20.0, 30.0, 50.0, 120.0]}


class EvaluationError(SkyscanError):
    """A run's predictions do not line up with its dataset (other frames, other points)."""


@dataclass
class SequenceTruth:
    """Ground truth and predictions of one sequence, as arrays (what metrics modules see).

    Attributes
    ----------
    sequence_id : str
    timestamps_ns : int64 (F,)
    gt : list of F dicts
        ``track_id`` int (K,), ``class_id`` int (K,), ``center_world`` float (K, 3) m,
        ``num_points`` int (K,) per frame (every labelled object, seen or not).
    tracks : list of F dicts
        ``track_id`` int (T,), ``position`` float (T, 3) m world, ``status`` str (T,).
    point_instance, point_class, clusters : list of F arrays (N_f,)
        Per point: ground-truth instance (0 = none), its class, and the predicted cluster (-1 = none).
    """

    sequence_id: str
    timestamps_ns: np.ndarray
    gt: list[dict] = field(default_factory=list)
    tracks: list[dict] = field(default_factory=list)
    point_instance: list[np.ndarray] = field(default_factory=list)
    point_class: list[np.ndarray] = field(default_factory=list)
    clusters: list[np.ndarray] = field(default_factory=list)


@dataclass
class EvalInputs:
    """Everything the sections see.

    Attributes
    ----------
    samples : DataFrame
        One row per predicted cluster: ``sequence``, ``frame``, ``cluster``, ``score``,
        ``num_points``, ``range_m`` (centre distance from the sensor), ``instance`` (the ground-truth
        object most of its points hit; 0 = clutter), ``class`` and ``is_drone``.
    sequences : list of SequenceTruth
    timings : DataFrame
        ``timings.csv`` of the run.
    protocol : dict
    """

    samples: pd.DataFrame
    sequences: list[SequenceTruth]
    timings: pd.DataFrame
    protocol: dict


@dataclass
class SectionResult:
    """One section of ``metrics.json`` and its detail tables."""

    metrics: dict[str, dict]
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    extra: dict = field(default_factory=dict)


def metric(value: float, direction: str, unit: str, **extra) -> dict:
    """One entry of a section: value, direction (``higher``/``lower`` is better), unit."""
    v = float(value)
    return {"value": v if np.isfinite(v) else None, "direction": direction, "unit": unit,
            **plain(extra)}


def majority_instance(instance: np.ndarray, clusters: np.ndarray, m: int) -> np.ndarray:
    """uint32 (m,): the ground-truth instance most points of each cluster 0 .. m-1 belong to.

    Ties go to the smaller instance id; instance 0 (no object) takes part, so a cluster that is
    mostly unlabelled points is clutter.
    """
    out = np.zeros(m, dtype=np.uint32)
    inside = clusters >= 0
    if m == 0 or not inside.any():
        return out
    pairs = np.stack([clusters[inside].astype(np.int64), instance[inside].astype(np.int64)], axis=1)
    uniq, counts = np.unique(pairs, axis=0, return_counts=True)
    # per cluster: the highest count, smallest instance first (np.unique sorts by cluster, instance)
    order = np.lexsort((uniq[:, 1], -counts, uniq[:, 0]))
    uniq = uniq[order]
    first = np.r_[True, uniq[1:, 0] != uniq[:-1, 0]]
    out[uniq[first, 0]] = uniq[first, 1]
    return out


def gather(run: dict, dataset: Dataset, run_dir: Path) -> tuple[pd.DataFrame, list[SequenceTruth]]:
    """Read every test sequence and its predictions side by side."""
    rows: list[pd.DataFrame] = []
    sequences = []
    for sid in run["dataset"]["sequences"]:
        path = run_dir / PREDICTIONS_DIR / f"{sid}.mcap"
        _, results = read_predictions(path)
        frames = list(dataset.frames(sid))
        if [f.timestamp_ns for f in frames] != [r.timestamp_ns for r in results]:
            raise EvaluationError(f"{path}: its frames are not those of {dataset.root} sequence {sid}")
        truth = SequenceTruth(sid, np.array([f.timestamp_ns for f in frames], dtype=np.int64))
        for i, (frame, result) in enumerate(zip(frames, results)):
            pts = frame.points
            if len(result.clusters) != len(pts):
                raise EvaluationError(f"{path}: frame {i} has {len(result.clusters)} cluster ids for "
                                      f"{len(pts)} points")
            det = result.detections
            inst = majority_instance(pts.instance, result.clusters, len(det))
            cls_of = {o.track_id: o.class_id for o in frame.objects}
            classes = np.array([cls_of.get(int(k), 0) for k in inst], dtype=np.int64)
            rows.append(pd.DataFrame({
                "sequence": sid, "frame": i, "cluster": np.arange(len(det)),
                "score": det.score.astype(np.float64), "num_points": det.num_points,
                "range_m": np.linalg.norm(det.center.astype(np.float64), axis=1),
                "instance": inst.astype(np.int64),
                "class": [class_by_id(int(c)).name for c in classes],
                "is_drone": classes == DRONE_ID}))
            pose = np.asarray(frame.sensor_pose, np.float64)
            centers = np.array([o.center for o in frame.objects], np.float64).reshape(-1, 3)
            truth.gt.append({
                "track_id": np.array([o.track_id for o in frame.objects], np.int64),
                "class_id": np.array([o.class_id for o in frame.objects], np.int64),
                "center_world": centers @ pose[:3, :3].T + pose[:3, 3],
                "num_points": np.array([o.num_points for o in frame.objects], np.int64)})
            truth.tracks.append({
                "track_id": np.array([t.track_id for t in result.tracks], np.int64),
                "position": np.array([t.position for t in result.tracks], np.float64).reshape(-1, 3),
                "status": np.array([t.status for t in result.tracks], dtype=object)})
            truth.point_instance.append(pts.instance)
            truth.point_class.append(pts.class_id)
            truth.clusters.append(result.clusters)
        sequences.append(truth)
    columns = ["sequence", "frame", "cluster", "score", "num_points", "range_m", "instance", "class",
               "is_drone"]
    samples = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=columns)
    return samples[columns], sequences


def timing_section(inputs: EvalInputs) -> SectionResult | None:
    from ..metrics import timing

    t = inputs.timings
    stages = [c[: -len("_s")] for c in t.columns if c.endswith("_s") and c != "frame_s"]
    values = timing.timing_summary(t["frame_s"].to_numpy(), {s: t[f"{s}_s"].to_numpy() for s in stages},
                                   inputs.protocol["sensor_rate_hz"])
    metrics = {}
    for name, v in values.items():
        spec = timing.spec_of(name)
        metrics[name] = metric(v, spec.direction, spec.unit)
    per_seq = t.groupby("sequence", sort=False).agg(
        frames=("frame_s", "size"), frame_p50_ms=("frame_s", lambda s: timing.percentile_ms(s, 50)),
        frame_p95_ms=("frame_s", lambda s: timing.percentile_ms(s, 95))).reset_index()
    stage_p50 = {s: values[f"{s}_p50_ms"] for s in stages}
    return SectionResult(metrics, {"timing_per_sequence": per_seq}, {"stage_p50_ms": stage_p50})


#: (section name, metrics module it needs, function). Sections run in this order.
SECTIONS: list[tuple[str, str, Callable[[EvalInputs], SectionResult | None]]] = [
    ("timing", "skyscan.metrics.timing", timing_section),
]


def _available(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def evaluate_run(run_dir: Path, dataset: Path | None = None) -> dict:
    """Evaluate ``run_dir``; write ``metrics.json`` and ``tables/``, and return the metrics.

    Parameters
    ----------
    dataset : Path, optional
        The test dataset, if it moved since the run (default: the path in ``run.yaml``).
    """
    run_dir = Path(run_dir)
    run = load_run(run_dir)
    ds = Dataset(dataset or run["dataset"]["path"])
    from .run import dataset_sha256

    if dataset_sha256(ds) != run["dataset"]["sha256"]:
        raise EvaluationError(f"{ds.root}: is not the dataset {run_dir} ran on (sha256 "
                              f"{dataset_sha256(ds)[:12]}…, the run says {run['dataset']['sha256'][:12]}…)")
    protocol = {**DEFAULT_PROTOCOL, **(run.get("protocol") or {})}
    samples, sequences = gather(run, ds, run_dir)
    timings = pd.read_csv(run_dir / TIMINGS_FILE)
    inputs = EvalInputs(samples, sequences, timings, protocol)

    doc: dict = {"meta": {
        "schema": METRICS_SCHEMA, "skyscan_version": __version__,
        "method": run["method"], "dataset": run["dataset"] | {"sequences": len(run["dataset"]["sequences"])},
        "train": {k: run["train"][k] for k in ("name", "dataset_version", "sha256", "seed")}
        | {"sequences": len(run["train"]["sequences"])},
        "seeds": run.get("seeds"), "protocol": protocol, "host": run.get("host"),
        "run": {"started": run.get("started"), "finished": run.get("finished"), "frames": run.get("frames")},
        "inputs": {"samples": len(samples), "drone_samples": int(samples["is_drone"].sum()),
                   "frames": int(sum(len(s.timestamps_ns) for s in sequences))},
    }}
    tables_dir = run_dir / TABLES_DIR
    tables_dir.mkdir(exist_ok=True)
    write_text(tables_dir / "samples.csv", samples.to_csv(index=False))
    extras = {}
    for name, module, fn in SECTIONS:
        if not _available(module):
            doc[name] = {"available": False, "reason": f"{module} is not installed"}
            continue
        result = fn(inputs)
        if result is None:
            doc[name] = {"available": False, "reason": "not applicable to this run"}
            continue
        doc[name] = result.metrics
        if result.extra:
            extras[name] = plain(result.extra)
        for tname, table in result.tables.items():
            write_text(tables_dir / f"{tname}.csv", table.to_csv(index=False))
    doc["curves"] = extras
    write_text(run_dir / METRICS_FILE, json.dumps(plain(doc), indent=1, allow_nan=False) + "\n")
    return doc
