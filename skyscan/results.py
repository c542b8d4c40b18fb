"""The output contract of methods: what a method returns for one frame.

Methods produce these; the run harness stores them (``predictions/<sequence>.mcap``) and metrics read
them. Like :mod:`skyscan.frame`, every field is documented here, once.

Frames of reference
-------------------
Detections are in the **sensor** frame of their frame, like the points they come from. Tracks are in
the **world** frame (gravity-aligned, ``Frame.sensor_pose`` maps sensor to world), because a track
outlives the frame it was measured in and a tilted or moving mount must not bend its motion model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Per-detection arrays of :class:`Detections`: name -> (dtype, trailing shape, unit, meaning).
DETECTION_FIELDS: dict[str, tuple[np.dtype, tuple[int, ...], str, str]] = {
    "center": (np.dtype(np.float32), (3,), "m", "centroid of the cluster's points, sensor frame"),
    "extent": (np.dtype(np.float32), (3,), "m", "axis-aligned size of the cluster's points, sensor frame"),
    "num_points": (np.dtype(np.int32), (), "-", "points in the cluster"),
    "score": (np.dtype(np.float32), (), "1", "drone score in [0, 1] (higher: more likely a drone)"),
}

#: Track states, in the order a track normally passes through them.
TRACK_STATUSES = ("tentative", "confirmed", "coasting")


@dataclass(frozen=True, eq=False)
class Detections:
    """The scored clusters of one frame, column-wise; row ``k`` is cluster id ``k``.

    Attributes
    ----------
    center : float32 (M, 3), m, sensor frame
    extent : float32 (M, 3), m, sensor frame
    num_points : int32 (M,)
    score : float32 (M,), drone score in [0, 1]
    """

    center: np.ndarray
    extent: np.ndarray
    num_points: np.ndarray
    score: np.ndarray

    def __post_init__(self) -> None:
        n = None
        for name, (dtype, tail, _, _) in DETECTION_FIELDS.items():
            value = getattr(self, name)
            if not isinstance(value, np.ndarray) or value.dtype != dtype:
                got = getattr(value, "dtype", type(value).__name__)
                raise TypeError(f"Detections.{name} must be a numpy array of {dtype}, got {got}")
            if value.ndim != 1 + len(tail) or value.shape[1:] != tail:
                raise ValueError(f"Detections.{name} has shape {value.shape}, want (M, *{tail})")
            if n is not None and value.shape[0] != n:
                raise ValueError(f"Detections.{name} has {value.shape[0]} rows, center has {n}")
            n = value.shape[0]

    def __len__(self) -> int:
        return int(self.center.shape[0])

    @classmethod
    def empty(cls) -> "Detections":
        return cls(**{k: np.zeros((0, *tail), dtype) for k, (dtype, tail, _, _) in DETECTION_FIELDS.items()})


@dataclass(frozen=True, eq=False)
class TrackState:
    """One track's estimate at one frame, world frame.

    Attributes
    ----------
    track_id : int
        Stable over the sequence, > 0; never reused within a sequence.
    position : float64 (3,), m, world frame
    velocity : float64 (3,), m/s, world frame
    covariance : float64 (6, 6)
        Covariance of (position, velocity), m² and (m/s)².
    status : str
        One of :data:`TRACK_STATUSES`; ``coasting`` means no measurement this frame (predicted only).
    score : float
        The tracker's confidence in [0, 1] (e.g. the last match similarity or detection score).
    """

    track_id: int
    position: np.ndarray
    velocity: np.ndarray
    covariance: np.ndarray
    status: str
    score: float

    def __post_init__(self) -> None:
        if int(self.track_id) <= 0:
            raise ValueError(f"TrackState.track_id must be > 0, got {self.track_id}")
        if np.shape(self.position) != (3,) or np.shape(self.velocity) != (3,):
            raise ValueError("TrackState.position and velocity must have shape (3,)")
        if np.shape(self.covariance) != (6, 6):
            raise ValueError(f"TrackState.covariance must be (6, 6), got {np.shape(self.covariance)}")
        if self.status not in TRACK_STATUSES:
            raise ValueError(f"TrackState.status must be one of {TRACK_STATUSES}, got {self.status!r}")


@dataclass(frozen=True, eq=False)
class FrameResult:
    """What a method returns for one frame.

    Attributes
    ----------
    timestamp_ns : int, ns
        The frame's ``timestamp_ns``.
    clusters : int32 (N,)
        Cluster id per point of the frame (row ``k`` of ``detections``); -1 = noise, ground or
        otherwise not in any cluster.
    detections : Detections
        One row per cluster id ``0 .. M-1``.
    tracks : tuple of TrackState
        The tracks alive after this frame (empty for detection-only methods).
    timings : dict of str to float, s
        Wall time per stage (``segment``, ``describe``, ``classify``, ``track``, ...).
    """

    timestamp_ns: int
    clusters: np.ndarray
    detections: Detections
    tracks: tuple[TrackState, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.clusters, np.ndarray) or self.clusters.dtype != np.int32 \
                or self.clusters.ndim != 1:
            raise TypeError("FrameResult.clusters must be an int32 array of shape (N,)")
        if len(self.clusters) and int(self.clusters.max(initial=-1)) >= len(self.detections):
            raise ValueError(f"FrameResult.clusters names cluster {int(self.clusters.max())}, "
                             f"but there are {len(self.detections)} detections")
