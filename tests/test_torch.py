"""skyscan.torch: frame and object Datasets through a real DataLoader, and the ragged collate."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from skyscan.torch import FrameDataset, ObjectDataset, collate_ragged

from conftest import make_frames


class _Tagged(FrameDataset):
    """Also reports which process read the item and in which process its files were opened."""

    def __getitem__(self, k):
        item = super().__getitem__(k)
        return {**item, "pid": os.getpid(), "opened_in": self._pid}


def _source(sequence: str, frame: int):
    return make_frames(seed=int(sequence[-3:]))[frame]


def test_frame_items_carry_the_source_frame(dataset: Path):
    ds = FrameDataset(dataset)
    assert len(ds) == 6 and len(FrameDataset(dataset, split="test")) == 3
    item = ds[4]
    src = _source("seq001", 1)
    assert (item["sequence"], item["frame"], item["timestamp_ns"]) == ("seq001", 1, src.timestamp_ns)
    np.testing.assert_array_equal(item["xyz"].numpy(), src.points.xyz)
    np.testing.assert_array_equal(item["ring"].numpy(), src.points.ring)
    assert item["ring"].dtype == torch.int32 and item["instance"].dtype == torch.int64
    drone = item["boxes"][0].numpy()
    np.testing.assert_allclose(drone, [11.0, 2.0, 3.5, 0.6, 0.6, 0.2, np.pi / 4], rtol=1e-6)
    assert item["box_class"].tolist() == [1, 2] and item["box_points"].tolist() == [42, 0]
    with ds:
        files = [s.reader._file for s in ds.dataset.sequences if s.is_open]
    assert files and all(f.closed for f in files)


def test_dataloader_with_two_workers_reads_every_frame(dataset: Path):
    ds = _Tagged(dataset)
    ds[0]  # the parent opens its files first: workers must not inherit them
    loader = DataLoader(ds, batch_size=2, shuffle=True, num_workers=2, collate_fn=collate_ragged,
                        generator=torch.Generator().manual_seed(0))
    seen = []
    for batch in loader:
        for b, (sequence, frame) in enumerate(zip(batch["sequence"], batch["frame"].tolist())):
            lo, hi = batch["offsets"][b].item(), batch["offsets"][b + 1].item()
            assert (batch["batch"][lo:hi] == b).all()
            np.testing.assert_array_equal(batch["xyz"][lo:hi].numpy(), _source(sequence, frame).points.xyz)
            seen.append((sequence, frame))
        assert (batch["pid"] == batch["opened_in"]).all() and (batch["pid"] != os.getpid()).all()
    assert sorted(seen) == [(f"seq00{k}", i) for k in range(2) for i in range(3)]


def test_object_items_are_the_instance_points(dataset: Path):
    ds = ObjectDataset(dataset, split="train", min_points=1)
    assert len(ds) == 3  # seq000's drone in each of 3 frames; the tree has no points
    item = ds[2]
    src = _source("seq000", 2).points
    np.testing.assert_array_equal(item["xyz"].numpy(), src.xyz[src.instance == 1])
    assert (item["label"], item["drone"], item["track_id"]) == (1, True, 1)
    batch = collate_ragged([ds[0], ds[1]])
    assert batch["label"].tolist() == [1, 1] and batch["drone"].dtype == torch.bool
    assert len(ObjectDataset(dataset, min_points=43)) == 0


def test_object_dataset_refuses_an_unknown_split_and_a_negative_minimum(dataset: Path):
    import pytest

    from skyscan.errors import ManifestError

    with pytest.raises(ManifestError, match="no split 'tset'; has"):
        ObjectDataset(dataset, split="tset")  # it gave zero items, where FrameDataset raised
    with pytest.raises(ValueError, match="min_points must be an integer >= 0, got -3"):
        ObjectDataset(dataset, min_points=-3)


def test_collate_ragged_by_hand():
    a = {"xyz": torch.zeros(3, 3), "intensity": torch.ones(3), "boxes": torch.zeros(2, 7),
         "box_class": torch.tensor([1, 2]), "pose": torch.eye(4), "frame": 0, "sequence": "s"}
    b = {"xyz": torch.ones(1, 3), "intensity": torch.zeros(1), "boxes": torch.ones(0, 7),
         "box_class": torch.tensor([], dtype=torch.int64), "pose": torch.eye(4), "frame": 5,
         "sequence": "t"}
    out = collate_ragged([a, b])
    assert out["xyz"].shape == (4, 3) and out["batch"].tolist() == [0, 0, 0, 1]
    assert out["offsets"].tolist() == [0, 3, 4] and out["intensity"].tolist() == [1, 1, 1, 0]
    assert out["boxes"].shape == (2, 7) and out["box_batch"].tolist() == [0, 0]
    assert out["pose"].shape == (2, 4, 4) and out["frame"].tolist() == [0, 5]
    assert out["sequence"] == ["s", "t"]
