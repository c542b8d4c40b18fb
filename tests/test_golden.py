"""The committed format-1.0.0 dataset still reads, exactly (see tests/golden/make_golden.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skyscan.format import Dataset, validate_dataset

from conftest import make_frames

GOLDEN = Path(__file__).parent / "golden" / "v1"


def test_golden_v1_dataset_reads_exactly():
    assert validate_dataset(GOLDEN, checksums=True).ok
    ds = Dataset(GOLDEN)
    assert ds.manifest.format_version == "1.0.0"
    for k, sid in enumerate(ds.sequence_ids):
        want = make_frames(seed=k, n_frames=2, n_points=40)
        got = list(ds.frames(sid))
        assert len(got) == 2
        for g, w in zip(got, want, strict=True):
            assert g.timestamp_ns == w.timestamp_ns
            assert g.points.equals(w.points) and g.objects == w.objects
            np.testing.assert_allclose(g.sensor_pose, w.sensor_pose, atol=1e-12)
