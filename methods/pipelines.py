"""Detection pipelines: segment -> describe -> classify, the paper's sections 3 and 4.

Registered methods (entry-point group ``skyscan.methods``):

``rbnn-voxnet``    RBNN clusters, range-smoothed 32³ voxel grids, VoxNet (the paper's detector);
``rbnn-features``  RBNN clusters, hand-crafted shape features, gradient boosting (the baseline);
``rbnn-pointnet``  RBNN clusters, resampled points, a small PointNet.

How a tracker composes the stages (each one call, each timed by the caller if it wants)::

    det = RbnnVoxNet(**params).fit(train_frames)     # or RbnnVoxNet.from_checkpoint(...)
    clusters = det.segment(frame)                     # int32 (N,), -1 = ground / noise
    batch = det.clusters(frame, clusters)             # ClusterBatch: points, centre, extent, range
    X = det.describe(batch)                           # the classifier's input (voxel grids here)
    scores = det.classify(X)                          # float32 (M,), drone score in [0, 1]
    dets = det.detections(batch, scores)              # skyscan.results.Detections

or the first four at once, timed: ``clusters, batch, scores, t = det.detect_timed(frame)``.

For its correlation search region a tracker rasterises any points with
:func:`skyscan.methods.voxels.rasterise` / :func:`~skyscan.methods.voxels.smooth` and the same
:attr:`voxel_config`, so that its templates and this detector's grids agree.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from skyscan.frame import Frame
from skyscan.method import MethodBase
from skyscan.results import Detections, FrameResult

from .features import FeatureGBM, cluster_features
from .ground import ground_mask
from .pointnet import PointNetClassifier, point_sets
from .rbnn import rbnn
from .samples import ClusterBatch, ClusterLabels, label_clusters
from .voxels import VoxelConfig, describe
from .voxnet import MIN_STEPS, ClassifierError, VoxNetClassifier

#: Segmentation defaults, chosen on the ``paper`` preset with seed 7 (see the README).
DEFAULT_RADIUS_M = 1.0
DEFAULT_MIN_SIZE = 5


class DetectionPipeline(MethodBase):
    """Shared stages of the RBNN detectors; subclasses supply :meth:`describe` and the classifier.

    Parameters (common to all)
    --------------------------
    radius : float, m
        RBNN radius.
    min_size : int
        Smallest cluster kept.
    remove_ground : bool
        Remove a RANSAC ground plane before clustering (frames with ground).
    seed : int
    threads : int
        torch CPU threads (for inference at most ``OMP_NUM_THREADS`` where that is set, as in a
        bench worker: see :func:`~skyscan.methods.voxnet.thread_budget`).
    """

    radius: float
    min_size: int
    remove_ground: bool
    seed: int

    # -- the stages -------------------------------------------------------------------------
    def segment(self, frame: Frame) -> np.ndarray:
        """Cluster id per point, int32 (N,); -1 = ground or a cluster below ``min_size``."""
        xyz = frame.points.xyz
        if not self.remove_ground:
            return rbnn(xyz, self.radius, self.min_size)
        out = np.full(len(xyz), -1, np.int32)
        keep = np.flatnonzero(~ground_mask(xyz, frame.sensor_pose, seed=self.seed))
        out[keep] = rbnn(xyz[keep], self.radius, self.min_size)
        return out

    @staticmethod
    def clusters(frame: Frame, clusters: np.ndarray) -> ClusterBatch:
        """The frame's clusters with their points and geometry."""
        return ClusterBatch.from_labels(frame.points.xyz, clusters, frame.sensor_pose)

    def describe(self, batch: ClusterBatch) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def classify(self, X: np.ndarray) -> np.ndarray:
        """Drone score per cluster, float32 (M,)."""
        if not hasattr(self, "classifier_"):
            raise ClassifierError(f"{type(self).__name__}: classify before fit")
        if len(X) == 0:
            return np.zeros(0, np.float32)
        return self.classifier_.predict_proba(X)[:, 1].astype(np.float32)

    @staticmethod
    def detections(batch: ClusterBatch, scores: np.ndarray) -> Detections:
        return Detections(center=batch.center.astype(np.float32), extent=batch.extent.astype(np.float32),
                          num_points=batch.num_points.astype(np.int32), score=np.asarray(scores, np.float32))

    # -- the Method protocol ----------------------------------------------------------------
    def samples(self, frames: Iterable[Frame]) -> tuple[ClusterBatch, ClusterLabels]:
        """Every cluster of ``frames`` with its ground-truth label (the training samples)."""
        batches, labels = [], []
        for frame in frames:
            c = self.segment(frame)
            batches.append(self.clusters(frame, c))
            labels.append(label_clusters(c, frame.points.instance, frame.points.class_id))
        cat = lambda k: np.concatenate([getattr(lab, k) for lab in labels]) if labels else np.zeros(0)  # noqa: E731
        return ClusterBatch.concat(batches), ClusterLabels(*(cat(k) for k in ("instance", "class_id",
                                                                              "purity", "is_drone")))

    def fit_descriptors(self, X: np.ndarray, is_drone: np.ndarray) -> "DetectionPipeline":
        """Train the classifier on descriptors from :meth:`describe` (the protocols call this, so
        that one set of descriptors serves every split)."""
        self.classifier_ = self._make_classifier().fit(X, np.asarray(is_drone).astype(int))
        return self

    def check(self) -> None:
        """The classifier's parameters, before any work (``fit`` runs it before minutes of
        segmenting the training frames); the networks' pipelines check their training ranges."""

    def fit(self, frames: Iterable[Frame]) -> "DetectionPipeline":
        self.check()
        batch, labels = self.samples(frames)
        if len(np.unique(labels.is_drone)) < 2:
            raise ClassifierError(f"{type(self).__name__}.fit: the training frames need clusters of both "
                                  f"classes; got {int(labels.is_drone.sum())} drone(s) in {len(batch)} clusters")
        return self.fit_descriptors(self.describe(batch), labels.is_drone)

    def reset(self) -> None:
        """Detection-only: nothing per sequence."""

    def step(self, frame: Frame) -> FrameResult:
        clusters, batch, scores, t = self.detect_timed(frame)
        timings = dict(zip(("segment", "describe", "classify"), np.diff(t).tolist()))
        return FrameResult(frame.timestamp_ns, clusters.astype(np.int32), self.detections(batch, scores),
                           timings=timings)

    def detect_timed(self, frame: Frame) -> tuple[np.ndarray, ClusterBatch, np.ndarray, list[float]]:
        """Segment, describe, classify one frame: (cluster labels, clusters, drone scores, and the
        ``time.perf_counter()`` before, between and after the three stages)."""
        t = [time.perf_counter()]
        clusters = self.segment(frame)
        t.append(time.perf_counter())
        batch = self.clusters(frame, clusters)
        X = self.describe(batch)
        t.append(time.perf_counter())
        scores = self.classify(X)
        t.append(time.perf_counter())
        return clusters, batch, scores, t

    def _make_classifier(self):  # pragma: no cover - abstract
        raise NotImplementedError


class RbnnVoxNet(DetectionPipeline):
    """RBNN + range-smoothed voxel grids + VoxNet: the paper's detector.

    Parameters
    ----------
    radius, min_size, remove_ground, seed, threads
        See :class:`DetectionPipeline`.
    grid : int
        Voxels per edge.
    voxel_m : float, m
    scaling : ``"metric"`` or ``"unit"``
        Fixed metric voxels, or the authors' unit cube.
    sigma0_m, sigma_per_m : float
        σ(r) = sigma0_m + sigma_per_m · r (both 0: no smoothing).
    frame : ``"sensor"`` or ``"world"``
        Orientation of the grids: the sensor's axes, or gravity-aligned (tilted mounts).
    epochs, batch_size, lr, negatives_per_positive, min_steps
        VoxNet training (:class:`~skyscan.methods.voxnet.VoxNetClassifier`).
    """

    def __init__(self, radius: float = DEFAULT_RADIUS_M, min_size: int = DEFAULT_MIN_SIZE,
                 remove_ground: bool = False, grid: int = 32, voxel_m: float = 0.15, scaling: str = "metric",
                 sigma0_m: float = 0.0, sigma_per_m: float = 0.004, frame: str = "sensor", epochs: int = 3,
                 batch_size: int = 32, lr: float = 1e-3, negatives_per_positive: float = 2.0, seed: int = 0,
                 threads: int = 2, min_steps: int = MIN_STEPS):
        self.radius = radius
        self.min_size = min_size
        self.remove_ground = remove_ground
        self.grid = grid
        self.voxel_m = voxel_m
        self.scaling = scaling
        self.sigma0_m = sigma0_m
        self.sigma_per_m = sigma_per_m
        self.frame = frame
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.negatives_per_positive = negatives_per_positive
        self.seed = seed
        self.threads = threads
        self.min_steps = min_steps

    @property
    def voxel_config(self) -> VoxelConfig:
        return VoxelConfig(self.grid, self.voxel_m, self.scaling, self.sigma0_m, self.sigma_per_m)

    def describe(self, batch: ClusterBatch) -> np.ndarray:
        """Voxel grids float32 (M, grid, grid, grid)."""
        if self.frame not in ("sensor", "world"):
            raise ClassifierError(f"frame must be 'sensor' or 'world', got {self.frame!r}")
        rot = batch.rotation if self.frame == "world" else None
        return describe(batch.points, batch.owner, len(batch), batch.range, self.voxel_config, rot)

    def check(self) -> None:
        """:class:`~skyscan.methods.voxnet.ClassifierError` for a training parameter out of range."""
        self._make_classifier().check()

    def _make_classifier(self) -> VoxNetClassifier:
        return VoxNetClassifier(epochs=self.epochs, batch_size=self.batch_size, lr=self.lr,
                                negatives_per_positive=self.negatives_per_positive, seed=self.seed,
                                threads=self.threads, min_steps=self.min_steps)

    def save(self, path: Path) -> None:
        """The trained VoxNet with its config and the pipeline's parameters."""
        if not hasattr(self, "classifier_"):
            raise ClassifierError("RbnnVoxNet.save before fit")
        self.classifier_.save(Path(path), extra={"pipeline": self.get_params()})

    @classmethod
    def from_checkpoint(cls, path: Path) -> "RbnnVoxNet":
        """A trained detector from :meth:`save` (``weights_only=True`` loading)."""
        params = VoxNetClassifier.read_extra(Path(path)).get("pipeline")
        if not isinstance(params, dict):
            raise ClassifierError(f"{path}: a VoxNet checkpoint without pipeline parameters")
        det = cls(**params)
        det.classifier_ = VoxNetClassifier.load(Path(path))
        return det


class RbnnFeatures(DetectionPipeline):
    """RBNN + hand-crafted features + gradient boosting: the baseline a CNN must beat.

    Parameters
    ----------
    radius, min_size, remove_ground, seed
        See :class:`DetectionPipeline`.
    max_iter, learning_rate, max_leaf_nodes, min_samples_leaf
        :class:`~skyscan.methods.features.FeatureGBM`.
    """

    def __init__(self, radius: float = DEFAULT_RADIUS_M, min_size: int = DEFAULT_MIN_SIZE,
                 remove_ground: bool = False, max_iter: int = 200, learning_rate: float = 0.1,
                 max_leaf_nodes: int = 31, min_samples_leaf: int = 20, seed: int = 0):
        self.radius = radius
        self.min_size = min_size
        self.remove_ground = remove_ground
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_leaf_nodes = max_leaf_nodes
        self.min_samples_leaf = min_samples_leaf
        self.seed = seed

    def describe(self, batch: ClusterBatch) -> np.ndarray:
        """Feature vectors float64 (M, F)."""
        return cluster_features(batch)

    def _make_classifier(self) -> FeatureGBM:
        return FeatureGBM(self.max_iter, self.learning_rate, self.max_leaf_nodes, self.min_samples_leaf, self.seed)


class RbnnPointNet(DetectionPipeline):
    """RBNN + a small PointNet on each cluster's points.

    Parameters
    ----------
    radius, min_size, remove_ground, seed, threads
        See :class:`DetectionPipeline`.
    points : int
        Points per cluster fed to the network.
    epochs, batch_size, lr, negatives_per_positive, min_steps
        :class:`~skyscan.methods.pointnet.PointNetClassifier`.
    """

    def __init__(self, radius: float = DEFAULT_RADIUS_M, min_size: int = DEFAULT_MIN_SIZE,
                 remove_ground: bool = False, points: int = 128, epochs: int = 5, batch_size: int = 64,
                 lr: float = 1e-3, negatives_per_positive: float = 3.0, seed: int = 0, threads: int = 2,
                 min_steps: int = MIN_STEPS):
        self.min_steps = min_steps
        self.radius = radius
        self.min_size = min_size
        self.remove_ground = remove_ground
        self.points = points
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.negatives_per_positive = negatives_per_positive
        self.seed = seed
        self.threads = threads

    def describe(self, batch: ClusterBatch) -> np.ndarray:
        """Point sets float32 (M, points, 5)."""
        return point_sets(batch, self.points, self.seed)

    def check(self) -> None:
        """:class:`~skyscan.methods.voxnet.ClassifierError` for a training parameter out of range."""
        self._make_classifier().check()

    def _make_classifier(self) -> PointNetClassifier:
        return PointNetClassifier(epochs=self.epochs, batch_size=self.batch_size, lr=self.lr,
                                  negatives_per_positive=self.negatives_per_positive, seed=self.seed,
                                  threads=self.threads, min_steps=self.min_steps)
