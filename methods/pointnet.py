"""A small PointNet (Qi et al., CVPR 2017) on each cluster's raw points, the second baseline.

Input per cluster (:func:`point_sets`): ``points`` points drawn from the cluster (all of them,
repeated cyclically, when it has fewer; a seeded uniform draw when it has more),
centred on the centroid, in metres (sizes stay visible) and in the gravity-aligned frame; plus the
cluster's range and log point count, concatenated after the max-pool so that the network knows how
densely the object was sampled. No input/feature transform nets (T-Net): the clusters are upright.

Network: shared MLP 3 -> 64 -> 128 -> 256 (1×1 convolutions, batch norm, ReLU), max-pool over
points, then 256 + 2 -> 128 -> 2 with dropout 0.3. Training: Adam, rotations about the vertical by
a random angle per sample and epoch, the same class balancing, determinism and thread handling as
:mod:`skyscan.methods.voxnet`.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from .samples import ClusterBatch
from .voxnet import MIN_STEPS, ClassifierError, _check_xy, check_training, deterministic_torch, epochs_for, \
    predict_softmax, train_epochs


def point_sets(batch: ClusterBatch, points: int = 128, seed: int = 0) -> np.ndarray:
    """float32 (M, points, 5): centred x, y, z (m, gravity-aligned), then range (m) and log(count)
    repeated on every row (the network reads them from row 0)."""
    m = len(batch)
    out = np.zeros((m, points, 5), np.float32)
    if m == 0:
        return out
    rng = np.random.default_rng(seed)
    count = batch.num_points.astype(np.int64)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    # per cluster: `points` indices into its own points
    k = np.arange(points)
    pick = np.where(count[:, None] >= points, (rng.random((m, points)) * count[:, None]).astype(np.int64),
                    k[None, :] % np.maximum(count[:, None], 1))
    pick = np.minimum(pick, count[:, None] - 1)
    idx = start[:, None] + pick
    pts = batch.points[idx].astype(np.float64)  # (M, points, 3)
    pts = np.einsum("mij,mpj->mpi", batch.rotation, pts)
    centre = np.einsum("mij,mj->mi", batch.rotation, batch.center.astype(np.float64))
    out[:, :, :3] = pts - centre[:, None, :]
    out[:, :, 3] = batch.range[:, None]
    out[:, :, 4] = np.log(np.maximum(count, 1))[:, None]
    return out


class PointNet(nn.Module):
    """(B, P, 5) point sets -> (B, 2) logits."""

    def __init__(self):
        super().__init__()
        self.mlp = nn.Sequential(nn.Conv1d(3, 64, 1), nn.BatchNorm1d(64), nn.ReLU(),
                                 nn.Conv1d(64, 128, 1), nn.BatchNorm1d(128), nn.ReLU(),
                                 nn.Conv1d(128, 256, 1), nn.BatchNorm1d(256), nn.ReLU())
        self.head = nn.Sequential(nn.Linear(258, 128), nn.ReLU(), nn.Dropout(0.3), nn.Linear(128, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        feat = self.mlp(x[:, :, :3].transpose(1, 2)).amax(dim=2)
        extra = torch.stack([x[:, 0, 3] / 50.0, x[:, 0, 4] / 5.0], dim=1)
        return self.head(torch.cat([feat, extra], dim=1))


def _rotate_z(x: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    a = torch.rand(len(x), generator=gen) * (2 * torch.pi)
    c, s = torch.cos(a)[:, None], torch.sin(a)[:, None]
    out = x.clone()
    out[:, :, 0] = c * x[:, :, 0] - s * x[:, :, 1]
    out[:, :, 1] = s * x[:, :, 0] + c * x[:, :, 1]
    return out


class PointNetClassifier:
    """Drone score from a point set (scikit-learn estimator contract).

    Parameters
    ----------
    epochs, batch_size, lr, weight_decay, negatives_per_positive, seed, threads, min_steps
        As :class:`~skyscan.methods.voxnet.VoxNetClassifier`.
    """

    def __init__(self, epochs: int = 30, batch_size: int = 32, lr: float = 1e-3, weight_decay: float = 1e-4,
                 negatives_per_positive: float = 3.0, seed: int = 0, threads: int = 2,
                 min_steps: int = MIN_STEPS):
        self.min_steps = min_steps
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.negatives_per_positive = negatives_per_positive
        self.seed = seed
        self.threads = threads

    def check(self) -> None:
        """:class:`ClassifierError` for a training parameter out of range."""
        check_training(self.epochs, self.batch_size, self.lr, self.negatives_per_positive, self.min_steps,
                       self.threads)

    def fit(self, X: np.ndarray, y: np.ndarray) -> "PointNetClassifier":
        """Train on point sets float32 (M, P, 5) and labels (M,) in {0, 1}."""
        self.check()
        X = np.ascontiguousarray(X, np.float32)
        if X.ndim != 3 or X.shape[2] != 5:
            raise ClassifierError(f"point sets must be (M, P, 5), got {X.shape}")
        _, y = _check_xy(np.zeros((len(X), 1, 1, 1), np.float32), y)
        rng = np.random.default_rng(self.seed)
        with deterministic_torch(self.seed, self.threads) as gen:
            net = PointNet()
            opt = torch.optim.Adam(net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
            xt, yt = torch.from_numpy(X), torch.from_numpy(y)
            self.epochs_trained_ = epochs_for(y, self.epochs, self.batch_size, self.negatives_per_positive,
                                              self.min_steps)
            self.loss_history_ = train_epochs(net, opt, xt, yt, y, self.epochs_trained_, self.batch_size,
                                              self.negatives_per_positive, rng,
                                              lambda xb: _rotate_z(xb, gen), min_batch=2)
        self.net_ = net
        return self

    def predict_proba(self, X: np.ndarray, batch_size: int = 512) -> np.ndarray:
        if not hasattr(self, "net_"):
            raise ClassifierError("PointNetClassifier.predict_proba before fit")
        X = np.asarray(X, np.float32)
        if len(X) == 0:
            return np.zeros((0, 2), np.float32)
        return predict_softmax(self.net_, torch.from_numpy(X), batch_size, self.threads)
