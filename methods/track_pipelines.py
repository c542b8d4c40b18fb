"""Tracking pipelines: segment -> describe -> classify -> track, the paper's sections 3 to 5.

Registered methods (entry-point group ``skyscan.methods``):

``rbnn-voxnet-kf``    the paper's tracker: nearly-constant-velocity Kalman filter, correlation filter
                      as the observation model, searching around the prediction;
``rbnn-voxnet-corr``  the paper's ablation: the correlation filter alone, searching around the last
                      match, no motion model;
``rbnn-voxnet-ukf``   an unscented Kalman filter with a coordinated-turn model (the paper's named
                      future work);
``rbnn-voxnet-imm``   an IMM of constant-velocity and constant-acceleration Kalman filters.

Detection is :class:`~skyscan.methods.pipelines.RbnnVoxNet` (the detector's own stages), with its
voxel grids in the gravity-aligned world orientation by default, so that a detector trained on an
upright mount works on a tilted one. ``fit`` trains it on the given frames, unless
``detector_checkpoint`` names a trained one (tracking presets have no training split: the tracking
protocol trains the detector once on a ``paper``-style dataset and hands its checkpoint to every
tracker). Tracks, templates and searches are in the world frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from skyscan.frame import Frame
from skyscan.method import MethodBase
from skyscan.results import FrameResult

from .association import Lifecycle, TrackingError
from .correlation import CorrelationFilter
from .imm import IMMFilter
from .kalman import NCVFilter
from .pipelines import RbnnVoxNet
from .tracker import Detected, NoMotion, Tracker
from .ukf import UKFCoordinatedTurn
from .values import is_real


class TrackingPipeline(MethodBase):
    """RBNN + VoxNet detections, tracked by :class:`~skyscan.methods.tracker.Tracker`.

    Parameters
    ----------
    detector_checkpoint : str or None
        A trained :class:`RbnnVoxNet` (:meth:`RbnnVoxNet.save`); None: ``fit`` trains one.
    detector : dict or None
        Parameters of a detector that ``fit`` trains (default: RbnnVoxNet's, ``frame="world"``).
    detection_threshold : float
        Drone score from which a cluster may start or feed a track.
    voxel_m, template_size_m, search_margin_m, blur_vox : float
        The correlation filter's lattice, template, search region (m) and smoothing (voxels).
    similarity_threshold, update_threshold, update_rate : float
        Its Bhattacharyya threshold, template-update threshold and update weight.
    confirm_hits, confirm_window : int
        m-of-n confirmation of new tracks.
    max_coast_s : float, s
        How long a track may coast without a measurement.
    measurement_sigma_m : float, m
        Position noise of a measurement, per axis.
    accel_psd : float, m²/s³
        White acceleration noise (NCV; the UKF's and the IMM's CV model).
    turn_psd : float, rad²/s³
        Turn-rate random walk (UKF).
    jerk_psd : float, m²/s⁵
        White jerk noise of the IMM's constant-acceleration model.
    switch_prob : float
        The IMM's model switching probability per frame.
    seed : int
        For a detector that ``fit`` trains.
    threads : int
        torch threads of the classifier at run time (1: on a busy machine more threads mostly wait
        for each other - measured 4-10x slower with 2 than with 1 at a load of 15 on 2 cores).
    """

    #: which motion model a subclass tracks with
    motion_model = "ncv"
    #: it reports tracks: the evaluation scores tracking even where it started none
    tracker = True

    def __init__(self, detector_checkpoint: str | None = None, detector: dict | None = None,
                 detection_threshold: float = 0.5, voxel_m: float = 0.15, template_size_m: float = 1.5,
                 search_margin_m: float = 1.2, blur_vox: float = 1.0, similarity_threshold: float = 0.8,
                 update_threshold: float = 0.9, update_rate: float = 0.3, confirm_hits: int = 3,
                 confirm_window: int = 5, max_coast_s: float = 2.0, measurement_sigma_m: float = 0.15,
                 accel_psd: float = 2.0, turn_psd: float = 0.5, jerk_psd: float = 20.0,
                 switch_prob: float = 0.05, seed: int = 0, threads: int = 1):
        self.detector_checkpoint = detector_checkpoint
        self.detector = detector
        self.detection_threshold = detection_threshold
        self.voxel_m = voxel_m
        self.template_size_m = template_size_m
        self.search_margin_m = search_margin_m
        self.blur_vox = blur_vox
        self.similarity_threshold = similarity_threshold
        self.update_threshold = update_threshold
        self.update_rate = update_rate
        self.confirm_hits = confirm_hits
        self.confirm_window = confirm_window
        self.max_coast_s = max_coast_s
        self.measurement_sigma_m = measurement_sigma_m
        self.accel_psd = accel_psd
        self.turn_psd = turn_psd
        self.jerk_psd = jerk_psd
        self.switch_prob = switch_prob
        self.seed = seed
        self.threads = threads

    # -- building ------------------------------------------------------------------------------
    def _motion(self) -> Any:
        if self.motion_model == "ncv":
            return NCVFilter(accel_psd=self.accel_psd)
        if self.motion_model == "none":
            # the gate of a track that stays put spans its search region (99 % chi-square, 3 dof)
            return NoMotion(position_sigma_m=self.search_margin_m / 3.37)
        if self.motion_model == "ukf":
            return UKFCoordinatedTurn(accel_psd=self.accel_psd, turn_psd=self.turn_psd)
        if self.motion_model == "imm":
            return IMMFilter(accel_psd=self.accel_psd, jerk_psd=self.jerk_psd, switch_prob=self.switch_prob)
        raise TrackingError(f"unknown motion model {self.motion_model!r}")

    def _build_tracker(self) -> Tracker:
        cf = CorrelationFilter(voxel_m=self.voxel_m, template_size_m=self.template_size_m,
                               search_margin_m=self.search_margin_m, blur_vox=self.blur_vox,
                               threshold=self.similarity_threshold, update_threshold=self.update_threshold,
                               update_rate=self.update_rate)
        life = Lifecycle(self.confirm_hits, self.confirm_window, self.max_coast_s)
        return Tracker(self._motion(), cf, life, detection_threshold=self.detection_threshold,
                       measurement_sigma_m=self.measurement_sigma_m)

    #: Parameters and their ranges: (low, high, low included); high is included, and every value
    #: must be finite.
    RANGES = {"detection_threshold": (0.0, 1.0, True), "similarity_threshold": (0.0, 1.0, False),
              "update_threshold": (0.0, 1.0, True), "update_rate": (0.0, 1.0, True),
              "switch_prob": (0.0, 1.0, True), "voxel_m": (0.0, math.inf, False),
              "template_size_m": (0.0, math.inf, False), "measurement_sigma_m": (0.0, math.inf, False),
              "accel_psd": (0.0, math.inf, False), "jerk_psd": (0.0, math.inf, False),
              "turn_psd": (0.0, math.inf, True), "search_margin_m": (0.0, math.inf, True),
              "blur_vox": (0.0, math.inf, True), "max_coast_s": (0.0, math.inf, True)}

    def check(self) -> None:
        """:class:`TrackingError` naming the first parameter out of its range (:data:`RANGES`), or a
        template smaller than one voxel; the lifecycle's counts are checked where they live."""
        for name, (lo, hi, closed) in self.RANGES.items():
            v = getattr(self, name)
            ok = is_real(v) and (v >= lo if closed else v > lo) and v <= hi
            if not ok:
                bounds = f"{'[' if closed else '('}{lo:g}, {'inf)' if hi == math.inf else f'{hi:g}]'}"
                raise TrackingError(f"{name} must be a number in {bounds}, got {v!r}")
        if self.template_size_m < self.voxel_m:
            raise TrackingError(f"template_size_m ({self.template_size_m} m) must be at least one voxel "
                                f"(voxel_m {self.voxel_m} m)")

    def fit(self, frames: Iterable[Frame]) -> "TrackingPipeline":
        """Load the detector checkpoint, or train a detector on ``frames``; build the tracker.
        The tracker's parameters are checked first, before the detector trains."""
        self.check()
        tracker = self._build_tracker()  # its own checks (the lifecycle's counts) before training too
        if self.detector_checkpoint is not None:
            self.detector_ = RbnnVoxNet.from_checkpoint(Path(self.detector_checkpoint))
        else:
            self.detector_ = RbnnVoxNet(**{"frame": "world", "seed": self.seed, **(self.detector or {})})
            self.detector_.fit(frames)
        self.detector_.classifier_.threads = self.threads
        self.tracker_ = tracker
        return self

    def reset(self) -> None:
        if hasattr(self, "tracker_"):
            self.tracker_.reset()

    # -- one frame -----------------------------------------------------------------------------
    def step(self, frame: Frame) -> FrameResult:
        """Segment, describe, classify, track; timings per stage."""
        if not hasattr(self, "tracker_"):
            raise TrackingError(f"{type(self).__name__}: step before fit")
        det = self.detector_
        clusters, batch, scores, t = det.detect_timed(frame)
        tracks = self.tracker_.step(frame.timestamp_ns, *world_detections(frame, clusters, batch, scores))
        t.append(time.perf_counter())
        timings = dict(zip(("segment", "describe", "classify", "track"), np.diff(t).tolist()))
        return FrameResult(frame.timestamp_ns, clusters.astype(np.int32), det.detections(batch, scores),
                           tracks, timings)


def world_detections(frame: Frame, clusters: np.ndarray, batch: Any,
                     scores: np.ndarray) -> tuple[np.ndarray, Detected]:
    """The frame's clustered points (N, 3) and its detections, moved to the world frame."""
    pose = np.asarray(frame.sensor_pose, float)
    rot, shift = pose[:3, :3], pose[:3, 3]
    points = frame.points.xyz[clusters >= 0].astype(float) @ rot.T + shift
    own = batch.points.astype(float) @ rot.T + shift
    members = tuple(np.split(own, np.cumsum(batch.num_points)[:-1])) if len(batch) else ()
    centers = batch.center.astype(float).reshape(-1, 3) @ rot.T + shift
    return points, Detected(centers, np.asarray(scores, float), members)


class RbnnVoxNetKF(TrackingPipeline):
    """``rbnn-voxnet-kf``: the paper's Kalman tracker (NCV, correlation-filter observations)."""

    motion_model = "ncv"


class RbnnVoxNetCorr(TrackingPipeline):
    """``rbnn-voxnet-corr``: the correlation filter alone (the paper's ablation)."""

    motion_model = "none"


class RbnnVoxNetUKF(TrackingPipeline):
    """``rbnn-voxnet-ukf``: unscented Kalman filter, coordinated-turn motion."""

    motion_model = "ukf"


class RbnnVoxNetIMM(TrackingPipeline):
    """``rbnn-voxnet-imm``: IMM of constant velocity and constant acceleration."""

    motion_model = "imm"
