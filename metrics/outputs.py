"""What a method put out, with no ground truth needed: detections per frame and track lengths.

The metrics a run on an unlabelled recording (an imported ROS 2 bag or Velodyne capture) can still
report. Pure functions over arrays; each metric declared with its direction (``none``: more is not
better or worse without ground truth) and unit.

Aggregation: counts are summed over all frames of all sequences before they are divided; a track is
one id within one sequence, its length the time from its first to its last frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: name -> (direction, unit, meaning)
OUTPUT_METRICS: dict[str, tuple[str, str, str]] = {
    "frames": ("none", "-", "frames the method processed"),
    "detections_per_frame": ("none", "-", "clusters scored per frame, mean"),
    "drone_detections_per_frame": ("none", "-", "clusters scored >= the threshold per frame, mean"),
    "tracks": ("none", "-", "distinct track ids, summed over sequences"),
    "track_length_mean_s": ("none", "s", "first to last frame of a track, mean over tracks"),
    "track_length_max_s": ("none", "s", "the longest track"),
}


def output_summary(scores: Sequence[np.ndarray], track_ids: Sequence[Sequence[np.ndarray]],
                   timestamps_ns: Sequence[np.ndarray], threshold: float = 0.5) -> dict[str, float]:
    """Ground-truth-free counts of a run.

    Parameters
    ----------
    scores : list of float (M_f,)
        The drone score of every detection, one array per frame (all sequences, in order).
    track_ids : list over sequences of lists over frames of int (T_f,)
        The ids of the tracks reported at each frame.
    timestamps_ns : list over sequences of int64 (F,)
        Frame times of each sequence, ns.
    threshold : float
        Score from which a detection counts as a drone.

    Returns
    -------
    dict
        The metrics of :data:`OUTPUT_METRICS`; track lengths are 0 where there is no track.
    """
    frames = len(scores)
    n_det = sum(len(s) for s in scores)
    n_drone = sum(int(np.count_nonzero(np.asarray(s) >= threshold)) for s in scores)
    lengths = []
    for ids_per_frame, t in zip(track_ids, timestamps_ns, strict=True):
        first: dict[int, int] = {}
        last: dict[int, int] = {}
        for ids, ts in zip(ids_per_frame, np.asarray(t, np.int64), strict=True):
            for tid in np.asarray(ids, np.int64).tolist():
                first.setdefault(tid, int(ts))
                last[tid] = int(ts)
        lengths += [(last[k] - first[k]) * 1e-9 for k in first]
    return {
        "frames": float(frames),
        "detections_per_frame": n_det / frames if frames else 0.0,
        "drone_detections_per_frame": n_drone / frames if frames else 0.0,
        "tracks": float(len(lengths)),
        "track_length_mean_s": float(np.mean(lengths)) if lengths else 0.0,
        "track_length_max_s": float(np.max(lengths)) if lengths else 0.0,
    }
