"""The canopy pass tracked two ways (the paper's Fig. 4).

The ``canopy-pass`` dataset (its preset seed) and the tracking protocol's detector are made once in
the work folder (:mod:`.figures_detection`); both trackers load that detector.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from skyscan.format import Dataset
from skyscan.frame import Frame
from skyscan.registry import methods as registry
from skyscan.taxonomy import DRONE_ID
from ..metrics.tracking import evaluate_sequence, summarize
from .figures_detection import dataset, detector
from .track_protocol import SCORED, tracking_frame

TRACKERS = {"rbnn-voxnet-kf": ("Kalman filter + correlation (the paper's)", "tab:blue"),
            "rbnn-voxnet-corr": ("correlation filter only (the ablation)", "tab:orange")}
#: Returns a drone needs to count as seen (RBNN's minimum cluster size).
MIN_POINTS = 5


@dataclass(frozen=True)
class TrackedPass:
    """One canopy pass: its frames, and per tracker the scored tracks of every frame and the metrics."""

    sequence_id: str
    frames: list[Frame]
    tracks: dict[str, list[tuple]]
    metrics: dict[str, dict[str, float]]


def track_canopy_pass(work: Path, sequence: int = 0) -> TrackedPass:
    """Run both trackers online over sequence ``sequence`` of the ``canopy-pass`` preset."""
    ds = Dataset(dataset(work, "canopy-pass"))
    sid = ds.sequence_ids[sequence]
    frames = list(ds.frames(sid))
    ckpt = detector(work)
    tracks, metrics = {}, {}
    for name in TRACKERS:
        method = registry.create(name, detector_checkpoint=str(ckpt)).fit([])
        method.reset()
        per_frame = [tuple(t for t in method.step(f).tracks if t.status in SCORED) for f in frames]
        tracks[name] = per_frame
        scores = evaluate_sequence([tracking_frame(f, ts, MIN_POINTS) for f, ts in zip(frames, per_frame)])
        metrics[name] = summarize(scores)
    return TrackedPass(sid, frames, tracks, metrics)


def _world(frame: Frame, xyz: np.ndarray) -> np.ndarray:
    pose = np.asarray(frame.sensor_pose, float)
    return np.asarray(xyz, float).reshape(-1, 3) @ pose[:3, :3].T + pose[:3, 3]


def plot_canopy_tracks(tp: TrackedPass) -> Figure:
    """Fig. 4: every frame overlapped, from above and from the side, both along the drone's path,
    with each tracker's track box per frame (hollow when coasting) and the drone's true path."""
    gt = np.vstack([_world(f, [o.center for o in f.objects if o.class_id == DRONE_ID][:1]) for f in tp.frames])
    size = next(o.size for o in tp.frames[0].objects if o.class_id == DRONE_ID)
    u = gt[-1, :2] - gt[0, :2]
    u /= np.linalg.norm(u)
    v = np.array([-u[1], u[0]])
    along = lambda p: (p[:, :2] - gt[0, :2]) @ u  # noqa: E731, m along the path
    across = lambda p: (p[:, :2] - gt[0, :2]) @ v  # noqa: E731, m to its left
    pts = np.vstack([_world(f, f.points.xyz) for f in tp.frames])
    cls = np.concatenate([f.points.class_id for f in tp.frames])
    fig = Figure(figsize=(10, 6.2), layout="constrained")
    top, side = fig.subplots(2, 1, sharex=True)
    views = ((top, lambda p: np.c_[along(p), across(p)], (size[0], size[1]), "across the path (m)"),
             (side, lambda p: np.c_[along(p), p[:, 2]], (size[0], size[2]), "height (m)"))
    for ax, proj, (w, h), ylabel in views:
        p = proj(pts)
        ax.scatter(*p[cls != DRONE_ID].T, s=0.3, c="0.72", linewidths=0, rasterized=True, label="other returns")
        ax.scatter(*p[cls == DRONE_ID].T, s=1.5, c="tab:red", linewidths=0, label="drone returns")
        ax.plot(*proj(gt).T, ls="--", c="k", lw=0.8, label="true path")
        for name, (label, color) in TRACKERS.items():
            first = True
            for ts in tp.tracks[name]:
                for t in ts:
                    c = proj(np.asarray(t.position, float)[None])[0]
                    ax.add_patch(Rectangle((c[0] - w / 2, c[1] - h / 2), w, h, lw=0.9, ec=color,
                                           fc=color if t.status == "confirmed" else "none", alpha=0.55,
                                           label=f"{label}: coverage {tp.metrics[name]['coverage']:.0%}"
                                           if first else None))
                    first = False
        ax.set_aspect("equal")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    margin = 2.5
    top.set_xlim(along(gt).min() - margin, along(gt).max() + margin)
    top.set_ylim(across(gt).min() - margin, across(gt).max() + margin)
    side.set_ylim(gt[:, 2].min() - margin, gt[:, 2].max() + margin)
    side.set_xlabel("along the drone's path (m)")
    top.set_title("from above", fontsize=9)
    side.set_title("from the side", fontsize=9)
    top.legend(fontsize=7, loc="upper right", ncols=2)
    hidden = sum(o.num_points < MIN_POINTS for f in tp.frames for o in f.objects if o.class_id == DRONE_ID)
    fig.suptitle(f"Fig. 4: the {len(tp.frames)} frames of canopy-pass/{tp.sequence_id} overlapped (the drone "
                 f"has < {MIN_POINTS} returns in {hidden} of them)\none box per frame per track, filled when "
                 "measured, hollow when coasting; coverage of the drone's time by confirmed or coasting "
                 "tracks", fontsize=9)
    return fig
