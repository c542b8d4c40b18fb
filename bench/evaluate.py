"""``skyscan evaluate RUN_DIR``: score a run folder against its dataset's ground truth.

Writes ``metrics.json`` (a ``meta`` block declaring the run, its inputs and versions, then one
section per kind of metric: detection, segmentation, tracking, timing, and the ground-truth-free
outputs (detections per frame, track lengths), each metric with its value, direction and unit; on
an unlabelled dataset only timing and outputs) and per-sequence detail tables under ``tables/`` (CSV, through pandas).

The harness only gathers arrays (:mod:`.records`) and hands them to the sections
(:mod:`.sections`), which call :mod:`skyscan.metrics`; the numbers are computed there. Sections are
pluggable (``SECTIONS``): one whose metrics module is not installed is reported as unavailable, not
silently dropped.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd

from skyscan.errors import SkyscanError
from skyscan.format import Dataset
from skyscan.format.atomic import write_text
from skyscan.format.predictions import PREDICTIONS_DIR, read_predictions
from skyscan.taxonomy import class_by_id
from skyscan.version import __version__

from ..methods.samples import label_clusters
from .records import EvalInputs, SequenceTruth
from .plain import plain
from .run import TIMINGS_FILE, dataset_mismatch, load_run
from .sections import NEEDS_GROUND_TRUTH, SECTIONS, NotApplicable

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


def _available(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def read_timings(path: Path) -> pd.DataFrame:
    """A run's ``timings.csv``: sequence and frame, then seconds per frame and per stage (numbers,
    or empty for a stage a frame skipped); one clear error if it is missing or damaged."""
    try:
        table = pd.read_csv(path, dtype={"sequence": str})
        if not isinstance(table.index, pd.RangeIndex):  # pandas' reading of rows longer than the header
            raise ValueError("rows with more fields than the header")
        for col in ("sequence", "frame", "timestamp_ns", "frame_s"):
            if col in table and table[col].isna().any():
                raise ValueError(f"an empty {col} in row {int(table[col].isna().argmax()) + 1}")
        odd = [c for c in table.columns[4:] if not str(c).endswith("_s")]
        if list(table.columns[:4]) != ["sequence", "frame", "timestamp_ns", "frame_s"] or odd:
            raise ValueError(f"columns {', '.join(map(str, table.columns))}, not sequence, frame, "
                             "timestamp_ns, frame_s and the stages' <stage>_s")
        for col in table.columns[1:]:
            table[col] = pd.to_numeric(table[col], errors="raise")
    except FileNotFoundError:
        raise EvaluationError(f"{path}: missing; rerun 'skyscan run'") from None
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise EvaluationError(f"{path}: damaged ({' '.join(str(e).split())}); rerun 'skyscan run'") from None
    return table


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
    problem = dataset_mismatch(ds, run, run_dir)
    if problem:
        raise EvaluationError(problem)
    protocol = {**DEFAULT_PROTOCOL, **(run.get("protocol") or {})}
    samples, sequences = gather(run, ds, run_dir)
    timings = read_timings(run_dir / TIMINGS_FILE)
    inputs = EvalInputs(samples, sequences, timings, protocol,
                        tracker=(run["method"] or {}).get("tracker") is True)

    doc: dict = {"meta": {
        "schema": METRICS_SCHEMA, "skyscan_version": __version__,
        "method": run["method"], "dataset": run["dataset"] | {"sequences": len(run["dataset"]["sequences"])},
        "train": {k: run["train"][k] for k in ("name", "dataset_version", "sha256", "seed")}
        | {"sequences": len(run["train"]["sequences"])},
        "seeds": run.get("seeds"), "protocol": protocol, "host": run.get("host"),
        "load_avg_1m": run.get("load_avg_1m"), "code": run.get("code"),
        "run": {"started": run.get("started"), "finished": run.get("finished"), "frames": run.get("frames")},
        "inputs": {"samples": len(samples), "drone_samples": int(samples["is_drone"].sum()),
                   "frames": int(sum(len(s.timestamps_ns) for s in sequences))},
    }}
    tables_dir = run_dir / TABLES_DIR
    tables_dir.mkdir(exist_ok=True)
    write_text(tables_dir / "samples.csv", samples.to_csv(index=False))
    extras = {}
    for name, module, fn in SECTIONS:
        if name in NEEDS_GROUND_TRUTH and not ds.manifest.labelled:
            doc[name] = {"available": False, "reason": f"{ds.root} is unlabelled (no ground truth)"}
            continue
        if not _available(module):
            doc[name] = {"available": False, "reason": f"{module} is not installed"}
            continue
        result = fn(inputs)
        if result is None or isinstance(result, NotApplicable):
            doc[name] = {"available": False, "reason": str(result or "not applicable to this run")}
            continue
        doc[name] = result.metrics
        if result.extra:
            extras[name] = plain(result.extra)
        for tname, table in result.tables.items():
            write_text(tables_dir / f"{tname}.csv", table.to_csv(index=False))
    doc["curves"] = extras
    write_text(run_dir / METRICS_FILE, json.dumps(plain(doc), indent=1, allow_nan=False) + "\n")
    return doc
