"""``skyscan track``: the tracking protocol (the paper's section 5.1 and past it).

1. **Detector.** Tracking presets have no training split (``canopy-pass`` has ``train_fraction``
   0), so the detector is trained once on the training split of another dataset (by default a
   ``paper``-style one of another seed: an upright HDL-64E) with its voxel grids in the
   gravity-aligned world orientation, saved as a checkpoint, and loaded by every tracker. The
   tracked scenes (a tilted or dome sensor) are thus never seen in training.
2. **Tracking.** Each method runs online over every sequence of two or more frames of the given
   datasets (single-frame scenes, such as a mixed dataset's static ones, are skipped and counted).
3. **Scoring.** Per sequence, the drones' ground truth (label centres moved to the world frame;
   hidden = fewer than ``--min-points`` returns) against the confirmed and coasting tracks, by
   :mod:`skyscan.metrics.tracking`; sequences combine by summing counts.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from skyscan.errors import SkyscanError
from skyscan.format import Dataset
from skyscan.format.atomic import write_text
from skyscan.frame import Frame
from skyscan.registry import methods as registry
from skyscan.taxonomy import DRONE_ID

from ..metrics.tracking import METRICS, SequenceScores, TrackingFrame, evaluate_sequence, summarize
from ..methods.pipelines import RbnnVoxNet
from ..methods.track_pipelines import TrackingPipeline
from .checks import at_least, key_values, output_file, positive_finite
from .progress import progress

#: the track statuses scored (a tentative track is not yet a claim that a drone is there)
SCORED = ("confirmed", "coasting")


class ProtocolError(SkyscanError):
    """A tracking-protocol input is missing or wrong."""


def ground_truth(frame: Frame, min_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frame's drones: ids (G,), world centres (G, 3), hidden flags (G,)."""
    drones = [o for o in frame.objects if o.class_id == DRONE_ID]
    pose = np.asarray(frame.sensor_pose, float)
    ids = np.array([o.track_id for o in drones], np.int64)
    centres = np.array([o.center for o in drones], float).reshape(-1, 3) @ pose[:3, :3].T + pose[:3, 3]
    hidden = np.array([o.num_points < min_points for o in drones], bool)
    return ids, centres, hidden


def tracking_frame(frame: Frame, tracks, min_points: int) -> TrackingFrame:
    ids, centres, hidden = ground_truth(frame, min_points)
    scored = [t for t in tracks if t.status in SCORED]
    return TrackingFrame(frame.timestamp_ns, ids, centres, hidden,
                         np.array([t.track_id for t in scored], np.int64),
                         np.array([t.position for t in scored], float).reshape(-1, 3))


def train_detector(dataset: Path, out: Path, seed: int = 0, **params: Any) -> Path:
    """Train the world-frame RbnnVoxNet on the ``train`` split of ``dataset``; save to ``out``."""
    ds = Dataset(dataset)
    ids = ds.split("train") if "train" in ds.manifest.splits else ds.sequence_ids

    class _Frames:  # re-iterable, as Method.fit asks
        def __iter__(self):
            for sid in ids:
                yield from ds.frames(sid)

    det = RbnnVoxNet(frame="world", seed=seed, **params).fit(_Frames())
    out.parent.mkdir(parents=True, exist_ok=True)
    det.save(out)
    return out


def run_sequence(method, ds: Dataset, sid: str, min_points: int) -> tuple[list[TrackingFrame], list[float]]:
    """One sequence, online; its scoring frames and the per-frame wall times (s)."""
    method.reset()
    out, times = [], []
    for frame in ds.frames(sid):
        t0 = time.perf_counter()
        res = method.step(frame)
        times.append(time.perf_counter() - t0)
        out.append(tracking_frame(frame, res.tracks, min_points))
    return out, times


def tracked_sequences(sets: list[Dataset]) -> list[list[str]]:
    """Per dataset, the sequences of two or more frames: the ones tracking can be scored on (a
    single-frame scene has no motion to follow). :class:`ProtocolError` if there are none."""
    frames = [{s.id: s.frames for s in ds.manifest.sequences} for ds in sets]
    out = [[sid for sid in ds.sequence_ids if n[sid] >= 2] for ds, n in zip(sets, frames)]
    if not any(out):
        raise ProtocolError(f"{', '.join(str(ds.root) for ds in sets)}: no sequence of two or more frames "
                            "to track (single-frame scenes only; a tracking preset such as canopy-pass, "
                            "maneuver or crossing has them)")
    return out


def dataset_labels(sets: list[Dataset]) -> list[str]:
    """What names each dataset's sequences in the per-sequence results: its folder's name, or its
    path where two datasets share a folder name (``a/data`` and ``b/data``), so that no sequence's
    scores overwrite another's. :class:`ProtocolError` for a dataset given twice."""
    seen: dict[Path, Path] = {}
    for ds in sets:
        real = ds.root.resolve()
        if real in seen:
            raise ProtocolError(f"{ds.root}: given twice (as {seen[real]} too); its sequences would be "
                                "scored twice")
        seen[real] = ds.root
    names = [ds.root.name for ds in sets]
    return names if len(set(names)) == len(names) else [str(ds.root) for ds in sets]


def run_protocol(datasets: list[Path], method_names: list[str], detector: Path, params: dict[str, Any],
                 threshold_m: float = 1.0, min_points: int = 5) -> dict:
    """Every method over every sequence of two or more frames; per-sequence and combined metrics."""
    if not detector.is_file():
        raise ProtocolError(f"detector checkpoint {detector} not found (train one with --train DATASET)")
    sets = [Dataset(d) for d in datasets]
    labels = dataset_labels(sets)
    tracked = tracked_sequences(sets)
    result: dict[str, Any] = {"datasets": [str(d) for d in datasets], "detector": str(detector),
                              "params": params, "threshold_m": threshold_m, "min_points": min_points,
                              "metrics": {k: {"direction": v[0], "unit": v[1], "combine": v[2]}
                                          for k, v in METRICS.items()},
                              "sequences": sum(map(len, tracked)),
                              "skipped_single_frame": sum(len(d.sequence_ids) for d in sets)
                              - sum(map(len, tracked)),
                              "methods": {}}
    total = result["sequences"] * len(method_names)
    bar = progress(total, "track")
    for name in method_names:
        method = _create(name, detector, params)
        method.fit([])
        per_seq, scores, frame_times = {}, [], []
        for ds, label, sids in zip(sets, labels, tracked):
            for sid in sids:
                frames, times = run_sequence(method, ds, sid, min_points)
                s: SequenceScores = evaluate_sequence(frames, threshold_m)
                scores.append(s)
                frame_times += times
                per_seq[f"{label}/{sid}"] = summarize(s)
                bar.update(1)
        result["methods"][name] = {"combined": summarize(scores), "sequences": per_seq,
                                   "frame_ms_p50": float(np.percentile(frame_times, 50) * 1e3),
                                   "frame_ms_p95": float(np.percentile(frame_times, 95) * 1e3)}
    bar.close()
    return result


COLUMNS = ("coverage", "longest_gap_s", "mean_longest_gap_s", "mean_tid_s", "same_id_after_occlusion",
           "occlusions", "id_switches", "fragmentations", "rmse_m", "mota", "idf1", "hota")


def format_table(result: dict) -> str:
    """The combined scores, a row per method; every column as wide as its name needs, one space
    apart at least."""
    first = max([len("method"), *map(len, result["methods"])])
    widths = [max(8, len(c)) for c in COLUMNS]
    lines = [f"{'method':<{first}}" + "".join(f" {c:>{w}}" for c, w in zip(COLUMNS, widths))]
    for name, r in result["methods"].items():
        c = r["combined"]
        lines.append(f"{name:<{first}}" + "".join(f" {c[k]:>{w}.3f}" for k, w in zip(COLUMNS, widths)))
    return "\n".join(lines)


def _parse_params(items: list[str]) -> dict[str, Any]:
    return key_values(items, "--param")


def _create(name: str, detector: Path, params: dict[str, Any]):
    """The tracker ``name`` with ``params`` (:class:`ProtocolError` for a parameter it does not take)."""
    try:
        return registry.create(name, detector_checkpoint=str(detector), **params)
    except TypeError as e:  # one its constructor raises (an unknown parameter is the registry's error)
        raise ProtocolError(f"{name}: {e}") from None


def check_inputs(args: argparse.Namespace, params: dict[str, Any]) -> None:
    """Everything the protocol will need, checked before the detector trains (minutes): the
    methods and their parameters, the datasets, and the folder of ``--json``."""
    positive_finite("--threshold-m", args.threshold_m)
    at_least("--min-points", args.min_points, 0)
    at_least("--seed", args.seed, 0)
    output_file("--json", args.json)
    if not args.detector.is_file() and args.train is None:
        raise ProtocolError(f"detector checkpoint {args.detector} not found (train one with --train "
                            "DATASET)")
    if args.train is not None:  # a mistyped --train fails even where the checkpoint exists
        Dataset(args.train)
    twice = sorted(m for m, n in Counter(args.methods).items() if n > 1)
    if twice:
        raise ProtocolError(f"--methods: {', '.join(twice)} given twice")
    for name in args.methods:
        method = _create(name, args.detector, params)
        if isinstance(method, TrackingPipeline):  # the trackers' own ranges, before the detector trains
            method.check()
    sets = [Dataset(d) for d in args.datasets]
    dataset_labels(sets)
    tracked_sequences(sets)


def run_track(args: argparse.Namespace) -> int:
    params = _parse_params(args.param)
    check_inputs(args, params)
    if not args.detector.is_file():
        print(f"track: training the detector on {args.train} -> {args.detector} ...", file=sys.stderr)
        train_detector(args.train, args.detector, seed=args.seed)
    elif args.train is not None:
        print(f"track: {args.detector} exists, so it is used and --train {args.train} is not (delete "
              "it to train again)", file=sys.stderr)
    res = run_protocol(args.datasets, args.methods, args.detector, params, args.threshold_m,
                       args.min_points)
    if res["skipped_single_frame"]:
        print(f"track: scored {res['sequences']} sequences of two or more frames; skipped "
              f"{res['skipped_single_frame']} single-frame scenes", file=sys.stderr)
    print(format_table(res))
    if args.json:
        write_text(Path(args.json), json.dumps(res, indent=2) + "\n")
    return 0
