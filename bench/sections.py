"""The sections of ``metrics.json``: each gathers arrays from :class:`~.evaluate.EvalInputs` and
calls one module of :mod:`skyscan.metrics` (detection, segmentation, tracking, timing).

A section returns a :class:`NotApplicable` saying why where it does not apply (a run that reports
no track; a run with drones only has no negatives); :func:`.evaluate.evaluate_run` records that,
and a section whose metrics module is missing, as unavailable.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from skyscan.taxonomy import CLASSES, DRONE_ID

from .records import EvalInputs, SectionResult, SequenceTruth, metric


class NotApplicable(str):
    """Why a section does not apply to a run (``metrics.json`` records it as the reason)."""


def timing_section(inputs: EvalInputs) -> SectionResult | NotApplicable | None:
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


def tracking_section(inputs: EvalInputs) -> SectionResult | NotApplicable | None:
    """Continuity and MOT scores over the multi-frame sequences with drones (skyscan.metrics.tracking).

    Not applicable when no sequence has drones, or the method reports no track at all and does not
    declare ``tracker = True`` (a detector); a declared tracker that started none scores 0.
    """
    from ..metrics import tracking

    seqs = [s for s in inputs.sequences if len(s.timestamps_ns) >= 2
            and any((g["class_id"] == DRONE_ID).any() for g in s.gt)]
    if not seqs:
        return NotApplicable("no test sequence of two or more frames has a drone")
    if not inputs.tracker and not any(len(t["track_id"]) for s in inputs.sequences for t in s.tracks):
        return NotApplicable(f"the method reported no track in any of the {len(seqs)} sequences with "
                             "drones (a detection-only method, or a tracker that started none and does "
                             "not declare tracker = True)")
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


def detection_section(inputs: EvalInputs) -> SectionResult | NotApplicable | None:
    """ROC-AUC (with a stratified bootstrap interval), PR-AUC, TPR at 1 % FPR, ROC-AUC per range bin,
    over every predicted cluster of the run (skyscan.metrics.detection). Not applicable without
    both drone and non-drone clusters."""
    from ..metrics import detection

    samples = inputs.samples
    y = samples["is_drone"].to_numpy(bool)
    s = samples["score"].to_numpy(np.float64)
    if not detection.both_classes(y):
        return NotApplicable(f"the {len(y)} predicted clusters are not both drones and non-drones "
                             f"({int(y.sum())} drones): ROC-AUC needs both")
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


def segmentation_section(inputs: EvalInputs) -> SectionResult | NotApplicable | None:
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


def outputs_section(inputs: EvalInputs) -> SectionResult | NotApplicable | None:
    """What the method put out, needing no ground truth (skyscan.metrics.outputs): the one section
    besides timing that a run on an unlabelled recording can report."""
    from ..metrics import outputs

    samples = inputs.samples
    scores = []
    for seq in inputs.sequences:
        part = samples[samples["sequence"] == seq.sequence_id]
        by_frame = dict(tuple(part.groupby("frame")))
        scores += [by_frame[i]["score"].to_numpy(np.float64) if i in by_frame else np.zeros(0)
                   for i in range(len(seq.timestamps_ns))]
    values = outputs.output_summary(scores, [[t["track_id"] for t in s.tracks] for s in inputs.sequences],
                                    [s.timestamps_ns for s in inputs.sequences])
    return SectionResult({k: metric(v, *outputs.OUTPUT_METRICS[k][:2]) for k, v in values.items()}, {}, {})


#: (section name, metrics module it needs, function). Sections run in this order.
SECTIONS: list[tuple[str, str, Callable[[EvalInputs], SectionResult | NotApplicable | None]]] = [
    ("detection", "skyscan.metrics.detection", detection_section),
    ("segmentation", "skyscan.metrics.segmentation", segmentation_section),
    ("tracking", "skyscan.metrics.tracking", tracking_section),
    ("timing", "skyscan.metrics.timing", timing_section),
    ("outputs", "skyscan.metrics.outputs", outputs_section),
]

#: Sections that compare against ground truth: unavailable on an unlabelled dataset.
NEEDS_GROUND_TRUTH = ("detection", "segmentation", "tracking")
