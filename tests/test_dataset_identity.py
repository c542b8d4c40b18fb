"""Sequences of a generated dataset: their own start times and track ids; licence and datasheet."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import skyscan
from skyscan.generators.dataset import generate_dataset
from skyscan.generators.presets import resolve
from skyscan.generators.sequence import EPOCH_NS

GOLDEN = Path(__file__).parent / "golden" / "v1"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    cfg, preset = resolve("tiny")
    root = tmp_path_factory.mktemp("tiny") / "tiny"
    generate_dataset(cfg, root, preset=preset, workers=1)
    return root


def test_sequences_start_apart_and_have_their_own_track_ids(tiny: Path):
    ds = skyscan.open(tiny)
    assert [s.id for s in ds] == [f"scene-{j:05d}" for j in range(4)] + ["linear-00000"]
    # one-frame scenes take 0.1 s, rounded up to a second, plus a second apart
    assert [s[0].timestamp_ns for s in ds] == [EPOCH_NS + j * 2_000_000_000 for j in range(5)]
    flight = ds["linear-00000"]
    assert [f.timestamp_ns for f in flight] == [EPOCH_NS + 8_000_000_000 + i * 100_000_000 for i in range(5)]
    for j, seq in enumerate(ds):
        for f in seq:
            ids = {o.track_id for o in f.objects}
            assert ids and all(1000 * j < t < 1000 * (j + 1) for t in ids), (seq.id, ids)
            assert set(np.unique(f.points.instance)) <= ids | {0}
            for o in f.objects:
                assert o.num_points == int((f.points.instance == o.track_id).sum())


def test_manifest_carries_licence_and_datasheet(tiny: Path):
    m = skyscan.open(tiny).manifest
    assert m.labelled and m.licence == "CC-BY-4.0"
    assert set(m.datasheet) == {"what", "how", "limits"} and "single (nearest) return" in m.datasheet["limits"]
    assert "4 x 1 frame(s) static (hdl64e)" in m.datasheet["what"]
    old = skyscan.open(GOLDEN).manifest  # written before these fields: the defaults
    assert (old.labelled, old.licence, old.datasheet) == (True, "", {})
