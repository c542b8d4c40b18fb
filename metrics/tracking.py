"""Tracking metrics: continuity of ground-truth drone time, plus the MOT scores of :mod:`.mot`.

A sequence is a list of :class:`TrackingFrame` (ground-truth drones and predicted tracks, world
frame). Ground truth and tracks are matched per frame by 3-D centre distance (``threshold_m``, 1 m
by default) with CLEAR MOT's continuity-preferring assignment; everything below is computed from
those matches. Time comes from the frames' real timestamps: frame ``k`` lasts until frame ``k + 1``
starts (the last frame lasts the median frame interval).

Continuity, per ground-truth drone (hidden frames included: getting through a canopy means being
right while the drone cannot be seen):

- **coverage**: the share of its time in matched frames;
- **TID**, track initialisation duration: from its first frame to its first matched frame, s;
- **LGD**, longest gap duration: the longest run of unmatched frames after the first match, s
  (a drone never matched has TID = LGD = its whole time, as in the nuScenes devkit);
- **fragmentations**: how often its matching resumes after an interruption;
- **occlusions** are maximal runs of hidden frames entered while it was matched; one is **kept**
  when the first match from the end of the occlusion on carries the id it was matched to before.

:func:`evaluate_sequence` returns sums (:class:`SequenceScores`); :func:`summarize` adds sequences
and recomputes the ratios, as :data:`METRICS` declares.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from skyscan.errors import SkyscanError

from .mot import HotaCounts, clear_matches, hota_counts, identity_tp


class TrackingInputError(SkyscanError, ValueError):
    """Tracking ground truth or predictions that cannot be scored (shapes, ids, timestamps)."""


@dataclass(frozen=True, eq=False)
class TrackingFrame:
    """Ground truth and predictions of one frame, world frame.

    Attributes
    ----------
    timestamp_ns : int, ns
    gt_ids : int64 (G,), ground-truth track ids of the drones in the frame
    gt_positions : float64 (G, 3), m, their centres
    gt_hidden : bool (G,), whether each is hidden (fewer than the detector's minimum points)
    pred_ids : int64 (P,), the method's track ids
    pred_positions : float64 (P, 3), m, its estimated centres
    """

    timestamp_ns: int
    gt_ids: np.ndarray
    gt_positions: np.ndarray
    gt_hidden: np.ndarray
    pred_ids: np.ndarray
    pred_positions: np.ndarray

    def __post_init__(self) -> None:
        g, p = len(self.gt_ids), len(self.pred_ids)
        if np.shape(self.gt_positions) != (g, 3) or np.shape(self.gt_hidden) != (g,):
            raise TrackingInputError(f"TrackingFrame at {self.timestamp_ns} ns: gt_positions must be ({g}, 3) "
                             f"and gt_hidden ({g},)")
        if np.shape(self.pred_positions) != (p, 3):
            raise TrackingInputError(f"TrackingFrame at {self.timestamp_ns} ns: pred_positions must be ({p}, 3)")
        if len(set(map(int, self.pred_ids))) != p or len(set(map(int, self.gt_ids))) != g:
            raise TrackingInputError(f"TrackingFrame at {self.timestamp_ns} ns: ids must be unique per frame")


#: name -> (direction, unit, how sequences combine)
METRICS: dict[str, tuple[str, str, str]] = {
    "coverage": ("higher", "1", "covered time / ground-truth time, summed over drones"),
    "longest_gap_s": ("lower", "s", "maximum over drones"),
    "mean_longest_gap_s": ("lower", "s", "mean over drones"),
    "mean_tid_s": ("lower", "s", "mean over drones"),
    "id_switches": ("lower", "-", "sum"),
    "fragmentations": ("lower", "-", "sum"),
    "occlusions": ("-", "-", "sum"),
    "same_id_after_occlusion": ("higher", "1", "kept occlusions / occlusions"),
    "rmse_m": ("lower", "m", "sqrt(summed squared error / matches)"),
    "mota": ("higher", "1", "(TP - FP - IDSW) / GT, from summed counts"),
    "motp_m": ("lower", "m", "summed match distance / matches"),
    "idf1": ("higher", "1", "2 IDTP / (GT + predictions), from summed counts"),
    "hota": ("higher", "1", "TrackEval's combination of summed counts, mean over alphas"),
    "hota_det_a": ("higher", "1", "HOTA's detection accuracy, summed counts, mean over alphas"),
    "hota_ass_a": ("higher", "1", "HOTA's association accuracy, summed counts, mean over alphas"),
    "hota_loc_a": ("higher", "1", "HOTA's localisation accuracy, summed counts, mean over alphas"),
}


@dataclass(frozen=True)
class SequenceScores:
    """The sums of one sequence (or of several, added)."""

    gt_time_s: float = 0.0
    covered_s: float = 0.0
    longest_gaps_s: tuple[float, ...] = ()
    tids_s: tuple[float, ...] = ()
    fragmentations: int = 0
    occlusions: int = 0
    occlusions_kept: int = 0
    gt_count: int = 0
    pred_count: int = 0
    tp: int = 0
    id_switches: int = 0
    sq_error_sum: float = 0.0
    distance_sum: float = 0.0
    idtp: int = 0
    hota: HotaCounts | None = None

    def __add__(self, other: "SequenceScores") -> "SequenceScores":
        out = {}
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name == "hota":
                out[f.name] = a if b is None else b if a is None else HotaCounts.combine([a, b])
            else:
                out[f.name] = a + b
        return SequenceScores(**out)


def frame_durations(timestamps_ns: np.ndarray) -> np.ndarray:
    """Seconds (F,) each frame lasts: to the next frame's start; the last, the median interval."""
    t = np.asarray(timestamps_ns, np.int64)
    if len(t) < 2:
        raise TrackingInputError("tracking metrics need at least two frames to tell time")
    dt = np.diff(t) / 1e9
    if np.any(dt <= 0):
        raise TrackingInputError("frame timestamps must increase")
    return np.append(dt, np.median(dt))


def _continuity(matched: list[int | None], hidden: list[bool], dur: np.ndarray):
    """TID, LGD, fragmentations, occlusions and kept occlusions of one ground-truth drone."""
    is_m = np.array([m is not None for m in matched])
    if not is_m.any():
        total = float(dur.sum())
        return total, total, 0, 0, 0
    first = int(np.argmax(is_m))
    tid = float(dur[:first].sum())
    lgd, run, frag = 0.0, 0.0, 0
    for k in range(first, len(matched)):
        if is_m[k]:
            frag += int(k > first and not is_m[k - 1])
            run = 0.0
        else:
            run += dur[k]
            lgd = max(lgd, run)
    occ = kept = 0
    k = 1
    while k < len(matched):
        if hidden[k] and not hidden[k - 1]:
            end = k
            while end < len(matched) and hidden[end]:
                end += 1
            if matched[k - 1] is not None and end < len(matched):
                occ += 1
                after = next((m for m in matched[end:] if m is not None), None)
                kept += int(after == matched[k - 1])
            k = end
        k += 1
    return tid, lgd, frag, occ, kept


def evaluate_sequence(frames: Sequence[TrackingFrame], threshold_m: float = 1.0) -> SequenceScores:
    """All tracking sums of one sequence; see the module docstring for the definitions."""
    if threshold_m <= 0:
        raise TrackingInputError(f"threshold_m must be > 0, got {threshold_m}")
    dur = frame_durations(np.array([f.timestamp_ns for f in frames]))
    args = ([f.gt_ids for f in frames], [f.gt_positions for f in frames],
            [f.pred_ids for f in frames], [f.pred_positions for f in frames], threshold_m)
    cm = clear_matches(*args)
    gt_ids = sorted({int(g) for f in frames for g in f.gt_ids})
    covered, lgds, tids, frag, occ, kept, gt_time = 0.0, [], [], 0, 0, 0, 0.0
    for g in gt_ids:
        ks = [k for k, f in enumerate(frames) if g in f.gt_ids]
        pair_of = [dict(map(tuple, cm.pairs[k].tolist())) for k in ks]
        matched = [p.get(g) for p in pair_of]
        hidden = [bool(frames[k].gt_hidden[list(frames[k].gt_ids).index(g)]) for k in ks]
        d = dur[ks]
        gt_time += float(d.sum())
        covered += float(sum(dk for dk, m in zip(d, matched) if m is not None))
        tid, lgd, fr, oc, ke = _continuity(matched, hidden, d)
        tids.append(tid)
        lgds.append(lgd)
        frag, occ, kept = frag + fr, occ + oc, kept + ke
    dist = np.concatenate(cm.distance) if cm.distance else np.zeros(0)
    return SequenceScores(
        gt_time_s=gt_time, covered_s=covered, longest_gaps_s=tuple(lgds), tids_s=tuple(tids),
        fragmentations=frag, occlusions=occ, occlusions_kept=kept,
        gt_count=sum(len(f.gt_ids) for f in frames), pred_count=sum(len(f.pred_ids) for f in frames),
        tp=len(dist), id_switches=cm.idsw, sq_error_sum=float((dist ** 2).sum()),
        distance_sum=float(dist.sum()), idtp=identity_tp(*args), hota=hota_counts(*args))


def summarize(scores: SequenceScores | Sequence[SequenceScores]) -> dict[str, float]:
    """The metrics of :data:`METRICS` from summed counts (NaN where undefined, e.g. no occlusion)."""
    if not isinstance(scores, SequenceScores):
        total = SequenceScores()
        for s in scores:
            total = total + s
        scores = total
    s = scores
    nan = float("nan")
    fp = s.pred_count - s.tp
    fn = s.gt_count - s.tp
    return {
        "coverage": s.covered_s / s.gt_time_s if s.gt_time_s else nan,
        "longest_gap_s": max(s.longest_gaps_s, default=nan),
        "mean_longest_gap_s": float(np.mean(s.longest_gaps_s)) if s.longest_gaps_s else nan,
        "mean_tid_s": float(np.mean(s.tids_s)) if s.tids_s else nan,
        "id_switches": float(s.id_switches),
        "fragmentations": float(s.fragmentations),
        "occlusions": float(s.occlusions),
        "same_id_after_occlusion": s.occlusions_kept / s.occlusions if s.occlusions else nan,
        "rmse_m": float(np.sqrt(s.sq_error_sum / s.tp)) if s.tp else nan,
        "mota": (s.tp - fp - s.id_switches) / max(1, s.tp + fn),
        "motp_m": s.distance_sum / s.tp if s.tp else nan,
        "idf1": 2 * s.idtp / max(1, s.gt_count + s.pred_count),
        "hota": s.hota.hota() if s.hota is not None else nan,
        "hota_det_a": s.hota.det_a() if s.hota is not None else nan,
        "hota_ass_a": s.hota.ass_a() if s.hota is not None else nan,
        "hota_loc_a": s.hota.loc_a() if s.hota is not None else nan,
    }
