"""Test-local methods and a shared tiny dataset for the bench tests.

``GroundTruthOracle`` reads the frame's ground truth (what no real method may do), so the scores it
gets are known by hand: its clusters are the labelled instances, its drone scores 1 and 0, its
tracks the drones' true centres plus ``offset_m``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skyscan.method import MethodBase
from skyscan.registry import methods
from skyscan.results import Detections, FrameResult, TrackState
from skyscan.taxonomy import DRONE_ID


class GroundTruthOracle(MethodBase):
    def __init__(self, offset_m: float = 0.0, invert: bool = False, seed: int = 0):
        self.offset_m = offset_m
        self.invert = invert
        self.seed = seed

    def fit(self, frames):
        self.frames_seen_ = sum(1 for _ in frames)
        return self

    def reset(self):
        pass

    def step(self, frame):
        inst = frame.points.instance
        ids = np.unique(inst[inst > 0])
        clusters = np.full(len(inst), -1, np.int32)
        for k, i in enumerate(ids):
            clusters[inst == i] = k
        xyz = frame.points.xyz
        m = len(ids)
        center = np.array([xyz[clusters == k].mean(0) for k in range(m)], np.float32).reshape(m, 3)
        extent = np.array([np.ptp(xyz[clusters == k], 0) for k in range(m)], np.float32).reshape(m, 3)
        drone = np.array([frame.points.class_id[clusters == k][0] == DRONE_ID for k in range(m)], bool)
        pose = np.asarray(frame.sensor_pose)
        tracks = tuple(
            TrackState(o.track_id, pose[:3, :3] @ np.array(o.center) + pose[:3, 3] + [self.offset_m, 0, 0],
                       np.zeros(3), np.eye(6) * 0.01, "confirmed", 1.0)
            for o in frame.objects if o.class_id == DRONE_ID)
        det = Detections(center=center, extent=extent,
                         num_points=np.bincount(clusters[clusters >= 0], minlength=m).astype(np.int32),
                         score=(drone != self.invert).astype(np.float32))
        return FrameResult(frame.timestamp_ns, clusters, det, tracks, {"segment": 0.001, "track": 0.002})


class Crashes(MethodBase):
    """Fits, then raises on its third frame."""

    def __init__(self, after: int = 2):
        self.after = after

    def fit(self, frames):
        return self

    def reset(self):
        self.n_ = 0

    def step(self, frame):
        self.n_ += 1
        if self.n_ > self.after:
            raise RuntimeError("boom")
        n = len(frame.points)
        return FrameResult(frame.timestamp_ns, np.full(n, -1, np.int32), Detections.empty())


class WrongLength(Crashes):
    def step(self, frame):
        return FrameResult(frame.timestamp_ns, np.full(len(frame.points) + 1, -1, np.int32),
                           Detections.empty())


TEST_METHODS = {"test-oracle": GroundTruthOracle, "test-crashes": Crashes, "test-wrong-length": WrongLength}


def register_test_methods() -> None:
    for name, factory in TEST_METHODS.items():
        methods.register(name, factory)


def unregister_test_methods() -> None:
    for name in TEST_METHODS:
        methods._entries.pop(name, None)


def generate_tiny(out: Path) -> Path:
    from skyscan.generators.dataset import generate_dataset
    from skyscan.generators.presets import resolve

    cfg, preset = resolve("tiny")
    generate_dataset(cfg, out, preset=preset, workers=1)
    return out
