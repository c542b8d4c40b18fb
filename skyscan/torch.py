"""Map-style torch Datasets over a skyscan dataset, and a collate function for ragged point sets.

:class:`FrameDataset` gives one item per frame, :class:`ObjectDataset` one per labelled object with
enough points (its points and its class). Both hold only the dataset path and their item list, and
open the files lazily in the process that reads them, so ``DataLoader(num_workers=N)`` gives every
worker its own file handles (none is shared across a fork). :func:`collate_ragged` concatenates the
point sets of a batch and adds the index of the item each point came from.

Requires PyTorch (``pip install torch==2.13.0``); the rest of skyscan does not.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

try:
    import torch
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("skyscan.torch needs PyTorch: pip install torch==2.13.0") from e

from .api import Dataset, open as open_dataset
from .errors import SkyscanError
from .frame import Frame, Points
from .labels import yaw_from_quat
from .taxonomy import is_drone

#: Per-point keys of an item (concatenated by :func:`collate_ragged`): name -> torch dtype.
POINT_KEYS = {"xyz": torch.float32, "intensity": torch.float32, "ring": torch.int32,
              "t_offset_ns": torch.int64, "instance": torch.int64, "class_id": torch.int64}
#: Per-box keys of a frame item (concatenated by :func:`collate_ragged`).
BOX_KEYS = ("boxes", "box_class", "box_track", "box_points")


def point_tensors(points: Points, keys=POINT_KEYS) -> dict[str, torch.Tensor]:
    """The fields of ``points`` as tensors of the dtypes in :data:`POINT_KEYS`."""
    return {k: torch.from_numpy(np.asarray(getattr(points, k))).to(POINT_KEYS[k]) for k in keys}


class _Lazy(torch.utils.data.Dataset):
    """Opens the skyscan dataset on first use in each process, never across a fork."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._ds: Dataset | None = None
        self._pid = -1
        self._last: tuple[str, int, Frame] | None = None  # objects of one frame come in a run

    @property
    def dataset(self) -> Dataset:
        if self._ds is None or self._pid != os.getpid():
            self._ds = open_dataset(self.root)  # a forked worker drops the parent's handles
            self._pid = os.getpid()
            if not isinstance(self._ds, Dataset):
                raise SkyscanError(f"{self.root}: give a dataset folder, not a sequence file")
        return self._ds

    def close(self) -> None:
        """Close this process's files (they reopen on the next item)."""
        if self._ds is not None:
            self._ds.close()
        self._last = None

    def __enter__(self) -> "_Lazy":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_ds": None, "_pid": -1, "_last": None}

    def _frame(self, sequence: str, i: int) -> Frame:
        if self._last is None or self._last[:2] != (sequence, i) or self._pid != os.getpid():
            self._last = (sequence, i, self.dataset[sequence][i])
        return self._last[2]


class FrameDataset(_Lazy):
    """One item per frame.

    Parameters
    ----------
    root : path of a dataset folder
    split : str, optional
        Only the frames of this split's sequences.

    An item is a dict: the :data:`POINT_KEYS` tensors of the frame's points (sensor frame, N rows);
    ``pose`` float64 (4, 4) world <- sensor; ``boxes`` float32 (M, 7) (cx, cy, cz, sx, sy, sz, yaw;
    m, rad, sensor frame), ``box_class``, ``box_track``, ``box_points`` int64 (M,); ``sequence``
    (str), ``frame`` (int), ``timestamp_ns`` (int).
    """

    def __init__(self, root: str | Path, split: str | None = None):
        super().__init__(root)
        ds = self.dataset
        seqs = ds.split(split) if split else ds.sequences
        self.items = [(s.id, i) for s in seqs for i in range(len(s))]

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, k: int) -> dict:
        sequence, i = self.items[k]
        f = self._frame(sequence, i)
        objs = f.objects
        boxes = np.array([(*o.center, *o.size) for o in objs], dtype=np.float64).reshape(-1, 6)
        yaw = yaw_from_quat(np.array([o.orientation for o in objs], dtype=np.float64).reshape(-1, 4))
        return {
            **point_tensors(f.points),
            "pose": torch.from_numpy(np.asarray(f.sensor_pose, dtype=np.float64)),
            "boxes": torch.from_numpy(np.column_stack([boxes, yaw]).astype(np.float32)),
            "box_class": torch.tensor([o.class_id for o in objs], dtype=torch.int64),
            "box_track": torch.tensor([o.track_id for o in objs], dtype=torch.int64),
            "box_points": torch.tensor([o.num_points for o in objs], dtype=torch.int64),
            "sequence": sequence, "frame": i, "timestamp_ns": f.timestamp_ns,
        }


class ObjectDataset(_Lazy):
    """One item per object-frame with at least ``min_points`` points: its points and its label.

    The objects are the ground-truth instances (a point's ``instance`` is its object's track id),
    so the set is what a perfect segmenter would cut out: the training set of a classifier.

    Parameters
    ----------
    root : path of a labelled dataset folder
    split : str, optional
    min_points : int
        Fewer points than this and an object is left out (5: RBNN's minimum cluster).

    An item is a dict: ``xyz`` float32 (K, 3) m, ``intensity`` float32 (K,), ``ring``,
    ``t_offset_ns`` (the object's points, sensor frame); ``label`` (class id, int), ``drone``
    (bool), ``track_id``, ``sequence``, ``frame``.
    """

    POINTS = ("xyz", "intensity", "ring", "t_offset_ns")

    def __init__(self, root: str | Path, split: str | None = None, min_points: int = 5):
        super().__init__(root)
        ds = self.dataset
        if not ds.labelled:
            raise SkyscanError(f"{self.root}: an unlabelled dataset has no objects to cut out")
        if isinstance(min_points, bool) or not isinstance(min_points, int) or min_points < 0:
            raise ValueError(f"min_points must be an integer >= 0, got {min_points!r}")
        if split:
            ds.split(split)  # an unknown split is an error, as for FrameDataset, not zero items
        df = ds.labels()
        if split:
            df = df[df["split"] == split]
        df = df[df["points"] >= min_points]
        self.items = list(zip(df["sequence"].astype(str), df["frame"].tolist(),
                              df["track_id"].tolist(), df["class_id"].tolist()))
        self.min_points = min_points

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, k: int) -> dict:
        sequence, i, track, cls = self.items[k]
        pts = self._frame(sequence, i).points
        obj = pts.select(pts.instance == track)
        return {**point_tensors(obj, self.POINTS), "label": cls, "drone": bool(is_drone(cls)),
                "track_id": track, "sequence": sequence, "frame": i}


def collate_ragged(batch: list[dict]) -> dict:
    """Collate items whose point (and box) counts differ.

    Point keys (:data:`POINT_KEYS`) and box keys (:data:`BOX_KEYS`) are concatenated along their
    first axis; ``batch`` (int64, total points) and ``box_batch`` (int64, total boxes) give the
    item each row came from, ``offsets`` (int64, B + 1) where each item's points start. Tensors of
    equal shape are stacked, numbers become a tensor, anything else a list.
    """
    out: dict = {}
    n_points = None
    for key in batch[0]:
        values = [item[key] for item in batch]
        if key in POINT_KEYS or key in BOX_KEYS:
            out[key] = torch.cat(values)
            if key in POINT_KEYS and n_points is None:
                n_points = torch.tensor([len(v) for v in values])
            if key == "boxes":
                out["box_batch"] = torch.repeat_interleave(torch.arange(len(batch)),
                                                           torch.tensor([len(v) for v in values]))
        elif isinstance(values[0], torch.Tensor):
            out[key] = torch.stack(values)
        elif isinstance(values[0], (bool, int, float)):
            out[key] = torch.tensor(values)
        else:
            out[key] = values
    if n_points is not None:
        out["batch"] = torch.repeat_interleave(torch.arange(len(batch)), n_points)
        out["offsets"] = torch.cat([torch.zeros(1, dtype=torch.int64), n_points.cumsum(0)])
    return out
