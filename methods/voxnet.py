"""VoxNet (Maturana & Scherer, IROS 2015) with the paper's two-class head, on CPU.

Architecture (``facts.md``; 916 834 parameters for a 32³ input and two classes): conv 32 filters 5³
stride 2 -> leaky ReLU 0.1 -> dropout 0.2 -> conv 32 filters 3³ -> leaky ReLU -> max-pool 2³ ->
dropout 0.3 -> fully connected 128 -> leaky ReLU -> dropout 0.4 -> 2 logits (softmax).

:class:`VoxNetClassifier` follows scikit-learn's estimator contract on grids (``fit(X, y)``,
``predict_proba(X)``). Training:

- augmentation by rotations about the vertical axis in quarter turns (exact on the grid, no
  resampling) and shifts of up to ``max_shift`` voxels, drawn per sample and epoch;
- class balance: each epoch sees every drone and ``negatives_per_positive`` times as many
  non-drones drawn afresh (the paper's pool is 9:1; this also bounds an epoch's cost on 2 cores);
- seeded and deterministic on CPU: ``torch.use_deterministic_algorithms``, a fixed thread count,
  and a forked global RNG so that fitting leaves the caller's torch RNG untouched;
- checkpoints hold the constructor parameters and the weights, and load with ``weights_only=True``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch
from torch import nn

from skyscan.errors import SkyscanError

from .values import is_real, is_whole

CHECKPOINT_FORMAT = 1


class ClassifierError(SkyscanError):
    """A classifier used before ``fit``, given bad data, or a checkpoint that does not fit."""


class VoxNet(nn.Module):
    """The network: (B, 1, N, N, N) occupancy -> (B, classes) logits."""

    def __init__(self, size: int = 32, classes: int = 2):
        super().__init__()
        s1 = (size - 5) // 2 + 1
        s2 = (s1 - 2) // 2
        if s2 < 1:
            raise ClassifierError(f"VoxNet needs a grid of at least 10 voxels per edge, got {size}")
        self.features = nn.Sequential(
            nn.Conv3d(1, 32, 5, stride=2), nn.LeakyReLU(0.1), nn.Dropout(0.2),
            nn.Conv3d(32, 32, 3), nn.LeakyReLU(0.1), nn.MaxPool3d(2), nn.Dropout(0.3))
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(32 * s2 ** 3, 128), nn.LeakyReLU(0.1),
                                  nn.Dropout(0.4), nn.Linear(128, classes))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


@contextmanager
def deterministic_torch(seed: int, threads: int) -> Iterator[torch.Generator]:
    """Seeded, deterministic CPU torch for the duration; global settings restored afterwards."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        torch.set_num_threads(threads)
        torch.use_deterministic_algorithms(True)
        try:
            yield torch.Generator().manual_seed(seed)
        finally:
            torch.use_deterministic_algorithms(old_det)
            torch.set_num_threads(old_threads)


def thread_budget(threads: int) -> int:
    """``threads``, at most the process's budget where one is set (``OMP_NUM_THREADS``: a bench or
    generate worker runs with 1, one worker per core; a classifier's own 2 threads there only
    fight the other workers for the cores)."""
    budget = os.environ.get("OMP_NUM_THREADS", "")
    return min(threads, int(budget)) if budget.isdigit() and int(budget) >= 1 else threads


@contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """torch's intra-op thread count set to ``threads`` inside (at most the process's
    :func:`thread_budget`), restored after (inference)."""
    old = torch.get_num_threads()
    torch.set_num_threads(thread_budget(threads))
    try:
        yield
    finally:
        torch.set_num_threads(old)


#: Default of the classifiers' ``min_steps``. Below the steps of every protocol and suite the
#: README reported before it (VoxNet: 51-75 on the ``paper`` and ``hard`` protocols, PointNet
#: 60-70), so it changed none of them; enough on the small training sets of the robustness sweep
#: (a few dozen drones), whose scores otherwise stayed below 0.5.
MIN_STEPS = 45


def check_training(epochs, batch_size, lr, negatives_per_positive, min_steps, threads) -> None:
    """:class:`ClassifierError` naming the first training parameter out of range (before any work:
    a pipeline checks its classifier's before segmenting its training frames)."""
    for name, value, least in (("epochs", epochs, 1), ("batch_size", batch_size, 1), ("min_steps", min_steps, 0),
                               ("threads", threads, 1)):
        if not (is_whole(value) and value >= least):
            raise ClassifierError(f"{name} must be an integer >= {least}, got {value!r}")
    if not (is_real(lr) and lr > 0):
        raise ClassifierError(f"lr must be a finite number > 0, got {lr!r}")
    if not (is_real(negatives_per_positive) and negatives_per_positive >= 0):
        raise ClassifierError(f"negatives_per_positive must be a finite number >= 0 (0: every sample), got "
                              f"{negatives_per_positive!r}")


def negatives_drawn(positives: int, negatives: int, negatives_per_positive: float) -> int | None:
    """How many negatives a balanced epoch draws: ``negatives_per_positive`` times the positives, at
    most all of them; None where it takes every negative undrawn (a ratio of 0, or no positive)."""
    if negatives_per_positive > 0 and positives:
        return min(negatives, int(round(negatives_per_positive * positives)))
    return None


def balanced_epoch(y: np.ndarray, negatives_per_positive: float, rng: np.random.Generator) -> np.ndarray:
    """One epoch's sample order: every positive, plus ``negatives_per_positive`` times as many
    negatives drawn afresh without replacement (all of them when it is 0 or there is no positive),
    shuffled."""
    pos, neg = np.flatnonzero(y == 1), np.flatnonzero(y == 0)
    k = negatives_drawn(len(pos), len(neg), negatives_per_positive)
    if k is not None:
        neg = rng.choice(neg, k, replace=False)
    return rng.permutation(np.concatenate([pos, neg]))


def epochs_for(y: np.ndarray, epochs: int, batch_size: int, negatives_per_positive: float,
               min_steps: int) -> int:
    """How many balanced epochs to train: ``epochs``, or more where ``epochs`` of this training set
    would give fewer than ``min_steps`` optimizer steps (batches) in all.

    A small training set gives few batches an epoch (a few dozen drones: one or two), and a few
    updates leave the network's scores near the class prior of its epochs (1 / (1 +
    ``negatives_per_positive``)): clusters rank well, but none reaches 0.5, so a detector that
    thresholds at 0.5 finds nothing."""
    pos, neg = int((y == 1).sum()), int((y == 0).sum())
    drawn = negatives_drawn(pos, neg, negatives_per_positive)
    size = pos + (neg if drawn is None else drawn)  # the length of :func:`balanced_epoch`
    per_epoch = max(1, -(-size // batch_size))
    return max(epochs, -(-min_steps // per_epoch))


def train_epochs(net: nn.Module, opt: torch.optim.Optimizer, xt: torch.Tensor, yt: torch.Tensor,
                 y: np.ndarray, epochs: int, batch_size: int, negatives_per_positive: float,
                 rng: np.random.Generator, transform, min_batch: int = 1) -> list[float]:
    """Train ``net`` in place for ``epochs`` balanced epochs (:func:`balanced_epoch`) of
    ``batch_size`` samples, each batch through ``transform`` (augmentation) first and batches
    smaller than ``min_batch`` skipped (batch norm needs two), with a cosine learning-rate schedule
    over the ``epochs``; returns the mean loss of each epoch. Leaves ``net`` in eval mode."""
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, epochs))
    net.train()
    history = []
    for _ in range(epochs):
        idx = balanced_epoch(y, negatives_per_positive, rng)
        total = 0.0
        for b in range(0, len(idx), batch_size):
            sel = torch.from_numpy(idx[b:b + batch_size])
            if len(sel) < min_batch:
                continue
            xb = transform(xt[sel])
            opt.zero_grad()
            loss = nn.functional.cross_entropy(net(xb), yt[sel])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(sel)
        sched.step()
        history.append(total / max(1, len(idx)))
    net.eval()
    return history


def predict_softmax(net: nn.Module, xt: torch.Tensor, batch_size: int, threads: int) -> np.ndarray:
    """Class probabilities float32 (M, 2) of ``net`` on ``xt``, ``batch_size`` samples at a time."""
    with torch_threads(threads), torch.inference_mode():
        out = [torch.softmax(net(xt[i:i + batch_size]), 1) for i in range(0, len(xt), batch_size)]
    return torch.cat(out).numpy().astype(np.float32)


def augment(batch: torch.Tensor, gen: torch.Generator, max_shift: int) -> torch.Tensor:
    """Per sample: a quarter-turn rotation about z (grid axes x, y) and a shift in x, y, z."""
    out = torch.empty_like(batch)
    turns = torch.randint(0, 4, (len(batch),), generator=gen)
    shifts = torch.randint(-max_shift, max_shift + 1, (len(batch), 3), generator=gen)
    for i in range(len(batch)):
        g = torch.rot90(batch[i], int(turns[i]), dims=(1, 2))
        if max_shift:
            g = torch.roll(g, tuple(int(v) for v in shifts[i]), dims=(1, 2, 3))
        out[i] = g
    return out


class VoxNetClassifier:
    """Drone score from a voxel grid.

    Parameters
    ----------
    epochs : int
    batch_size : int
    lr : float
        Learning rate (Adam, or SGD with momentum 0.9 as VoxNet had).
    optimizer : ``"adam"`` or ``"sgd"``
    weight_decay : float
    negatives_per_positive : float
        Non-drones per drone in each epoch (drawn afresh); 0 = every sample every epoch.
    max_shift : int
        Largest augmentation shift, voxels.
    seed : int
    threads : int
        torch CPU threads (for inference at most ``OMP_NUM_THREADS`` where that is set, as in a
        bench worker: see :func:`~skyscan.methods.voxnet.thread_budget`).
    min_steps : int
        At least this many optimizer steps in all: more epochs than ``epochs`` on a training set
        too small to give them (:func:`epochs_for`); ``epochs_trained_`` says how many ran.
    """

    def __init__(self, epochs: int = 8, batch_size: int = 32, lr: float = 1e-3, optimizer: str = "adam",
                 weight_decay: float = 1e-3, negatives_per_positive: float = 3.0, max_shift: int = 1,
                 seed: int = 0, threads: int = 2, min_steps: int = MIN_STEPS):
        self.min_steps = min_steps
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.optimizer = optimizer
        self.weight_decay = weight_decay
        self.negatives_per_positive = negatives_per_positive
        self.max_shift = max_shift
        self.seed = seed
        self.threads = threads

    def get_params(self) -> dict:
        return {k: getattr(self, k) for k in ("epochs", "batch_size", "lr", "optimizer", "weight_decay",
                                              "negatives_per_positive", "max_shift", "seed", "threads",
                                              "min_steps")}

    def check(self) -> None:
        """:class:`ClassifierError` for a training parameter out of range (:func:`check_training`)."""
        check_training(self.epochs, self.batch_size, self.lr, self.negatives_per_positive, self.min_steps,
                       self.threads)

    def fit(self, X: np.ndarray, y: np.ndarray) -> "VoxNetClassifier":
        """Train on grids ``X`` float32 (M, N, N, N) and labels ``y`` (M,) in {0, 1}."""
        self.check()
        X, y = _check_xy(X, y)
        if self.optimizer not in ("adam", "sgd"):
            raise ClassifierError(f"optimizer must be 'adam' or 'sgd', got {self.optimizer!r}")
        rng = np.random.default_rng(self.seed)
        with deterministic_torch(self.seed, self.threads) as gen:
            net = VoxNet(X.shape[1])
            params = net.parameters()
            opt = (torch.optim.Adam(params, lr=self.lr, weight_decay=self.weight_decay)
                   if self.optimizer == "adam" else
                   torch.optim.SGD(params, lr=self.lr, momentum=0.9, weight_decay=self.weight_decay))
            xt, yt = torch.from_numpy(X).unsqueeze(1), torch.from_numpy(y.astype(np.int64))
            self.epochs_trained_ = epochs_for(y, self.epochs, self.batch_size, self.negatives_per_positive,
                                              self.min_steps)
            self.loss_history_ = train_epochs(net, opt, xt, yt, y, self.epochs_trained_, self.batch_size,
                                              self.negatives_per_positive, rng,
                                              lambda xb: augment(xb, gen, self.max_shift))
        self.net_ = net
        self.size_ = X.shape[1]
        return self

    def predict_proba(self, X: np.ndarray, batch_size: int = 256) -> np.ndarray:
        """Class probabilities float32 (M, 2); column 1 is the drone score."""
        if not hasattr(self, "net_"):
            raise ClassifierError("VoxNetClassifier.predict_proba before fit (or load)")
        X = np.asarray(X, np.float32)
        if len(X) == 0:
            return np.zeros((0, 2), np.float32)
        if X.ndim != 4 or X.shape[1:] != (self.size_,) * 3:
            raise ClassifierError(f"grids must be (M, {self.size_}, {self.size_}, {self.size_}), got {X.shape}")
        return predict_softmax(self.net_, torch.from_numpy(X).unsqueeze(1), batch_size, self.threads)

    def save(self, path: Path, extra: dict | None = None) -> None:
        """A checkpoint: format, parameters, grid size, weights and ``extra`` (plain values only)."""
        if not hasattr(self, "net_"):
            raise ClassifierError("VoxNetClassifier.save before fit")
        ckpt = {"format": CHECKPOINT_FORMAT, "kind": "voxnet", "params": self.get_params(),
                "size": int(self.size_), "state_dict": self.net_.state_dict(), "extra": extra or {}}
        torch.save(ckpt | {"sha256": _checkpoint_digest(ckpt)}, Path(path))

    @staticmethod
    def read_extra(path: Path) -> dict:
        """The ``extra`` dict stored by :meth:`save`."""
        return dict(_read_checkpoint(Path(path)).get("extra", {}))

    @classmethod
    def load(cls, path: Path) -> "VoxNetClassifier":
        """The classifier saved at ``path`` (loaded with ``weights_only=True``)."""
        ckpt = _read_checkpoint(Path(path))
        clf = cls(**ckpt["params"])
        net = VoxNet(ckpt["size"])
        net.load_state_dict(ckpt["state_dict"])
        net.eval()
        clf.net_, clf.size_ = net, ckpt["size"]
        return clf


def _checkpoint_digest(ckpt: dict) -> str:
    """sha256 of what a checkpoint holds: size, parameters, ``extra`` and every weight (name, dtype,
    shape, bytes). torch's file has no checksum of its own: a flipped byte in a weight loads."""
    h = hashlib.sha256(json.dumps({k: ckpt[k] for k in ("size", "params", "extra")}, sort_keys=True,
                                  default=str).encode())
    for name, t in ckpt["state_dict"].items():
        h.update(f"{name}:{t.dtype}:{tuple(t.shape)}".encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def _read_checkpoint(path: Path) -> dict:
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises several types for foreign or damaged files
        raise ClassifierError(f"{path}: not a readable checkpoint ({type(e).__name__}: {e})") from e
    if not isinstance(ckpt, dict) or ckpt.get("kind") != "voxnet" or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise ClassifierError(f"{path}: not a VoxNet checkpoint of format {CHECKPOINT_FORMAT}")
    # checkpoints saved before the digest have none; every one saved since is checked
    if "sha256" in ckpt and _checkpoint_digest(ckpt) != ckpt["sha256"]:
        raise ClassifierError(f"{path}: damaged: its weights or parameters do not match the sha256 "
                              "recorded when it was saved")
    return ckpt


def _check_xy(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X = np.ascontiguousarray(X, np.float32)
    y = np.asarray(y).astype(np.int64)
    if X.ndim != 4 or X.shape[1] != X.shape[2] or X.shape[2] != X.shape[3]:
        raise ClassifierError(f"grids must be (M, N, N, N), got {X.shape}")
    if len(X) != len(y):
        raise ClassifierError(f"{len(X)} grids but {len(y)} labels")
    if not np.isin(y, (0, 1)).all() or len(np.unique(y)) < 2:
        raise ClassifierError("labels must be 0/1 and hold both classes")
    return X, y
