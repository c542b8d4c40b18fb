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
from skyscan.taxonomy import CLASSES, DRONE_ID, class_by_id
from skyscan.version import __version__

from ..methods.samples import label_clusters
from .run import TIMINGS_FILE, dataset_sha256, load_run, plain

METRICS_FILE = "metrics.json"
TABLES_DIR = "tables"
METRICS_SCHEMA = "skyscan.metrics/1"

#: Protocol defaults (a suite overrides them through ``run.yaml``'s protocol block).
DEFAULT_PROTOCOL = {"match_threshold_m": 1.0, "min_points": 5, "sensor_rate_hz": 10.0,
                    "range_bins_m": [0.0, 10.0, 20.0, 30.0, 50.0, 120.0],
                    "track_statuses": ["confirmed", "coasting"], "per_range": False,
                    "bootstrap": 200}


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
        ``num_points`` int (K,), ``range_m`` float (K,) m from the sensor, per frame (every labelled
        object, seen or not).
    tracks : list of F dicts
        ``track_id`` int (T,), ``position`` float (T, 3) m world, ``status`` str (T,).
    xyz : list of F float32 arrays (N_f, 3), m, sensor frame
    point_instance, point_class, clusters : list of F arrays (N_f,)
        Per point: ground-truth instance (0 = none), its class, and the predicted cluster (-1 = none).
    """

    sequence_id: str
    timestamps_ns: np.ndarray
    gt: list[dict] = field(default_factory=list)
    tracks: list[dict] = field(default_factory=list)
    xyz: list[np.ndarray] = field(default_factory=list)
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
            lab = label_clusters(result.clusters, pts.instance, pts.class_id)
            rows.append(pd.DataFrame({
                "sequence": sid, "frame": i, "cluster": np.arange(len(det)),
                "score": det.score.astype(np.float64), "num_points": det.num_points,
                "range_m": np.linalg.norm(det.center.astype(np.float64), axis=1),
                "instance": lab.instance, "purity": lab.purity,
                "class": [class_by_id(int(c)).name for c in lab.class_id],
                "is_drone": lab.is_drone}))
            pose = np.asarray(frame.sensor_pose, np.float64)
            centers = np.array([o.center for o in frame.objects], np.float64).reshape(-1, 3)
            truth.gt.append({
                "track_id": np.array([o.track_id for o in frame.objects], np.int64),
                "class_id": np.array([o.class_id for o in frame.objects], np.int64),
                "center_world": centers @ pose[:3, :3].T + pose[:3, 3],
                "num_points": np.array([o.num_points for o in frame.objects], np.int64),
                "range_m": np.linalg.norm(centers, axis=1)})
            truth.tracks.append({
                "track_id": np.array([t.track_id for t in result.tracks], np.int64),
                "position": np.array([t.position for t in result.tracks], np.float64).reshape(-1, 3),
                "status": np.array([t.status for t in result.tracks], dtype=object)})
            truth.xyz.append(pts.xyz)
            truth.point_instance.append(pts.instance)
            truth.point_class.append(pts.class_id)
            truth.clusters.append(result.clusters)
        sequences.append(truth)
    columns = ["sequence", "frame", "cluster", "score", "num_points", "range_m", "instance", "purity",
               "class", "is_drone"]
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


def _tracking_frames(seq: SequenceTruth, protocol: dict, range_bin: tuple[float, float] | None = None) -> list:
    """The sequence as TrackingFrames: drones as truth (only those within ``range_bin`` m, if given),
    the tracks of the protocol's statuses as predictions."""
    from ..metrics.tracking import TrackingFrame

    statuses = set(protocol["track_statuses"])
    frames = []
    for t, gt, tr in zip(seq.timestamps_ns, seq.gt, seq.tracks):
        drone = gt["class_id"] == DRONE_ID
        if range_bin is not None:
            drone &= (gt["range_m"] >= range_bin[0]) & (gt["range_m"] < range_bin[1])
        keep = np.array([s in statuses for s in tr["status"]], dtype=bool)
        frames.append(TrackingFrame(
            timestamp_ns=int(t), gt_ids=gt["track_id"][drone], gt_positions=gt["center_world"][drone],
            gt_hidden=gt["num_points"][drone] < protocol["min_points"],
            pred_ids=tr["track_id"][keep], pred_positions=tr["position"][keep]))
    return frames


def _trajectory(seq: SequenceTruth) -> dict:
    """Top-view paths (x, y in m, world) of the drones and tracks of one sequence, for plots."""
    gt: dict[str, list] = {}
    pred: dict[str, list] = {}
    for g, tr in zip(seq.gt, seq.tracks):
        for k in np.flatnonzero(g["class_id"] == DRONE_ID):
            gt.setdefault(str(g["track_id"][k]), []).append(g["center_world"][k, :2].round(3).tolist())
        for k, tid in enumerate(tr["track_id"]):
            pred.setdefault(str(tid), []).append(tr["position"][k, :2].round(3).tolist())
    return {"sequence": seq.sequence_id, "gt": gt, "pred": pred}


def tracking_section(inputs: EvalInputs) -> SectionResult | None:
    """Continuity and MOT scores over the multi-frame sequences with drones (skyscan.metrics.tracking).

    Not applicable when the method reports no track at all (a detector) or no sequence has drones.
    """
    from ..metrics import tracking

    seqs = [s for s in inputs.sequences if len(s.timestamps_ns) >= 2
            and any((g["class_id"] == DRONE_ID).any() for g in s.gt)]
    if not seqs or not any(len(t["track_id"]) for s in inputs.sequences for t in s.tracks):
        return None
    scores, rows = [], []
    for seq in seqs:
        sc = tracking.evaluate_sequence(_tracking_frames(seq, inputs.protocol),
                                        threshold_m=inputs.protocol["match_threshold_m"])
        scores.append(sc)
        rows.append({"sequence": seq.sequence_id, "frames": len(seq.timestamps_ns),
                     **tracking.summarize(sc)})
    total = tracking.summarize(scores)
    metrics = {}
    for name, (direction, unit, aggregation) in tracking.METRICS.items():
        metrics[name] = metric(total[name], direction if direction in ("higher", "lower") else "none",
                               unit, aggregation=aggregation)
    metrics["sequences"] = metric(len(seqs), "none", "-")
    if inputs.protocol["per_range"]:  # coverage of the drone time spent within each range bin
        edges = inputs.protocol["range_bins_m"]
        for lo, hi in zip(edges[:-1], edges[1:]):
            part = [tracking.evaluate_sequence(_tracking_frames(s, inputs.protocol, (lo, hi)),
                                               threshold_m=inputs.protocol["match_threshold_m"])
                    for s in seqs]
            metrics[f"coverage_{lo:g}-{hi:g}m"] = metric(tracking.summarize(part)["coverage"], "higher", "1")
    return SectionResult(metrics, {"tracking_per_sequence": pd.DataFrame(rows)},
                         {"trajectory": _trajectory(seqs[0])})


def _roc_points(y: np.ndarray, s: np.ndarray, max_points: int = 200) -> dict:
    """The ROC curve (scikit-learn's, thinned to at most ``max_points`` vertices) for plots."""
    from sklearn.metrics import roc_curve

    fpr, tpr, _ = roc_curve(y, s)
    if len(fpr) > max_points:
        keep = np.unique(np.r_[np.linspace(0, len(fpr) - 1, max_points).round().astype(int)])
        fpr, tpr = fpr[keep], tpr[keep]
    return {"fpr": fpr.round(5).tolist(), "tpr": tpr.round(5).tolist()}


def detection_section(inputs: EvalInputs) -> SectionResult | None:
    """ROC-AUC (with a stratified bootstrap interval), PR-AUC, TPR at 1 % FPR, ROC-AUC per range bin,
    over every predicted cluster of the run (skyscan.metrics.detection). Not applicable without
    both drone and non-drone clusters."""
    from ..metrics import detection

    samples = inputs.samples
    y = samples["is_drone"].to_numpy(bool)
    s = samples["score"].to_numpy(np.float64)
    if not detection.both_classes(y):
        return None
    bins = tuple(inputs.protocol["range_bins_m"])
    res = detection.scores(y, s, samples["range_m"].to_numpy(np.float64), bins)
    boot = detection.bootstrap_aucs(y, s, n=inputs.protocol["bootstrap"], seed=0)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    metrics = {"roc_auc": metric(res["roc_auc"], "higher", "1", interval=[lo, hi],
                                 interval_kind="stratified bootstrap 95 %"),
               "pr_auc": metric(res["pr_auc"], "higher", "1"),
               "tpr_at_1pct_fpr": metric(res["tpr_at_1pct_fpr"], "higher", "1"),
               "samples": metric(res["n"], "none", "-"), "drone_samples": metric(res["positives"], "none", "-")}
    for b, r in res["roc_auc_per_range"].items():
        metrics[f"roc_auc_{b}m"] = metric(r["roc_auc"] if r["roc_auc"] is not None else np.nan,
                                          "higher", "1", samples=r["n"], drone_samples=r["positives"])
    rows = []
    for sid, part in samples.groupby("sequence", sort=False):
        r = detection.scores(part["is_drone"].to_numpy(bool), part["score"].to_numpy(np.float64))
        rows.append({"sequence": sid, "samples": r["n"], "drone_samples": r["positives"],
                     "roc_auc": r["roc_auc"], "pr_auc": r["pr_auc"]})
    return SectionResult(metrics, {"detection_per_sequence": pd.DataFrame(rows)}, {"roc": _roc_points(y, s)})


def segmentation_section(inputs: EvalInputs) -> SectionResult | None:
    """Under/over-segmentation and panoptic quality of the clusters (skyscan.metrics.segmentation)."""
    from ..metrics import segmentation

    per_seq, parts = [], []
    names = {c.id: c.name for c in CLASSES}
    bins = tuple(inputs.protocol["range_bins_m"])
    for seq in inputs.sequences:
        outs = [segmentation.match_instances(c, i, k, x) for c, i, k, x in
                zip(seq.clusters, seq.point_instance, seq.point_class, seq.xyz)]
        o = segmentation.InstanceOutcomes.concat(outs)
        parts.append(o)
        per_seq.append({"sequence": seq.sequence_id, **segmentation.summarise(
            o, names, bins, min_points=inputs.protocol["min_points"])["all"]})
    res = segmentation.summarise(segmentation.InstanceOutcomes.concat(parts), names, bins,
                                 min_points=inputs.protocol["min_points"])
    metrics = {}
    for name, value in res["all"].items():
        if name.endswith("_rate"):
            metrics[name] = metric(value if value is not None else np.nan, "lower", "1")
        elif name in ("pq", "sq", "rq"):
            metrics[name] = metric(value if value is not None else np.nan, "higher", "1")
        else:
            metrics[name] = metric(value, "none", "-")
    drone = res["per_class"].get("drone")
    if drone:
        for name in ("pq", "under_rate", "over_rate", "missed_rate"):
            if drone[name] is not None:
                metrics[f"drone_{name}"] = metric(drone[name], "higher" if name == "pq" else "lower", "1")
    return SectionResult(metrics, {"segmentation_per_sequence": pd.DataFrame(per_seq)},
                         {"per_class": res["per_class"], "per_range": res["per_range"]})


#: (section name, metrics module it needs, function). Sections run in this order.
SECTIONS: list[tuple[str, str, Callable[[EvalInputs], SectionResult | None]]] = [
    ("detection", "skyscan.metrics.detection", detection_section),
    ("segmentation", "skyscan.metrics.segmentation", segmentation_section),
    ("tracking", "skyscan.metrics.tracking", tracking_section),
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
        "load_avg_1m": run.get("load_avg_1m"),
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
