"""A preset's scenes change only with its dataset version.

A suite pins a preset's ``dataset_version`` (``leaderboards/*/suite.yaml``), and every published
figure names one; a generator change that moves a preset's points or labels under the same version
would silently make those figures unreproducible. So the content of a few frames of every preset
(the first three frames of the first train and the first test sequence of each group: points and
labels, not the file bytes, which also carry versions and config text) is pinned per
``preset@dataset_version`` in ``golden/preset_content.json``.

When this test fails, either the change was not meant to move the scenes (fix it), or it was: bump
the preset's ``dataset_version`` (and the suites that pin it: ``test_bench_configs`` says which),
then write the new digests with ``python tests/test_preset_content.py --write``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from skyscan.generators import dataset as gen
from skyscan.generators.presets import preset_names, resolve

PINNED = Path(__file__).parent / "golden" / "preset_content.json"
FRAMES = 3


def _frames_digest(frames) -> str:
    h = hashlib.sha256()
    for fr in frames:
        p = fr.points
        h.update(np.int64(fr.timestamp_ns).tobytes())
        for a in (p.xyz, p.intensity, p.ring, p.t_offset_ns, p.class_id, p.instance, p.return_id):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(np.asarray(fr.sensor_pose, np.float64).tobytes())
        for o in fr.objects:
            h.update(repr((o.track_id, o.class_id, o.center, o.size, o.orientation, o.velocity,
                           o.t_offset_ns, o.num_points, o.visible)).encode())
    return h.hexdigest()


def preset_content(name: str) -> tuple[str, dict[str, str]]:
    """``preset@version`` and the digest of the first ``FRAMES`` frames of the first train and the
    first test sequence of each group, made as ``skyscan generate`` makes them."""
    cfg, _ = resolve(name)
    split = gen.splits(cfg)
    test = set(split["test"])
    firsts: dict[tuple[str, bool], int] = {}
    plan = list(gen.iter_plan(cfg))
    for i, (sid, group) in enumerate(plan):
        firsts.setdefault((group.name, sid in test), i)
    starts = list(gen.iter_start_times(cfg))
    out = {}
    for (_, in_test), i in sorted(firsts.items(), key=lambda kv: kv[1]):
        sid, group = plan[i]
        if in_test and cfg.disjoint_pools:
            group = gen.test_pools(group)
        frames = gen.generate_frames(group, gen.sequence_seed(cfg, i), start_ns=starts[i],
                                     track_offset=i * gen.TRACK_STRIDE)
        with threadpool_limits(1):  # as skyscan generate runs every sequence
            out[sid] = _frames_digest(itertools.islice(frames, FRAMES))
    return f"{name}@{cfg.dataset_version}", out


PRESETS = preset_names()


def test_every_preset_is_pinned():
    pinned = json.loads(PINNED.read_text())
    keys = {k.split("@")[0] for k in pinned if not k.startswith("_")}
    assert keys == set(PRESETS), "pin the new or renamed presets: python tests/test_preset_content.py --write"


@pytest.mark.parametrize("name", PRESETS)
def test_a_preset_s_scenes_are_the_ones_pinned_for_its_dataset_version(name):
    key, got = preset_content(name)
    pinned = json.loads(PINNED.read_text())
    assert key in pinned, (f"{key}: no content pinned for this dataset version; after a deliberate "
                           "change, write it with python tests/test_preset_content.py --write")
    assert got == pinned[key], (f"{key}: the preset's scenes changed under the same dataset version; "
                                "bump its dataset_version (and the suites pinning it) if that was "
                                "meant, else the change moved the scenes")


def test_the_digest_sees_one_point_move_and_one_label_change():
    _, first = preset_content("tiny")
    cfg, _ = resolve("tiny")
    sid, group = next(gen.iter_plan(cfg))
    frames = list(itertools.islice(gen.generate_frames(group, gen.sequence_seed(cfg, 0),
                                                       start_ns=next(gen.iter_start_times(cfg))), FRAMES))
    assert _frames_digest(frames) == first[sid]
    moved = frames[0].points.xyz.copy()
    moved[0, 0] = np.nextafter(moved[0, 0], np.inf)
    object.__setattr__(frames[0].points, "xyz", moved)
    assert _frames_digest(frames) != first[sid]
    frames = list(itertools.islice(gen.generate_frames(group, gen.sequence_seed(cfg, 0),
                                                       start_ns=next(gen.iter_start_times(cfg))), FRAMES))
    import dataclasses

    label = frames[-1].objects[0]
    object.__setattr__(frames[-1], "objects",
                       (dataclasses.replace(label, num_points=label.num_points + 1),) + tuple(frames[-1].objects[1:]))
    assert _frames_digest(frames) != first[sid]


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    doc = {"_how": "sha256 of the points and labels of the first 3 frames of the first train and "
                   "test sequence of each group, per preset@dataset_version (tests/"
                   "test_preset_content.py); rewrite only with a dataset_version bump"}
    for name in PRESETS:
        key, digests = preset_content(name)
        doc[key] = digests
    PINNED.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"wrote {PINNED}: {len(PRESETS)} presets")
