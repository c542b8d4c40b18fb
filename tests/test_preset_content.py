"""A preset's scenes change only with its dataset version.

A suite pins a preset's ``dataset_version`` (``leaderboards/*/suite.yaml``), and every published
figure names one; a generator change that moves a preset's points or labels under the same version
would silently make those figures unreproducible. So the first three frames of the first train and
the first test sequence of each group of every preset (points and labels, not the file bytes,
which also carry versions and config text) are pinned per ``preset@dataset_version`` in
``golden/preset_content.json``, twice:

- **content**, on every machine: the integer fields exactly (point count, rings, firing times,
  classes, instances, returns, the labels' ids, times and point counts), the floats within float
  rounding (per block of points the sums of the coordinates and intensities, every label value, the
  sensor pose). Machines differ in the last bits of those floats (:mod:`skyscan.bench.numerics`);
- **bits**, per numeric platform where pinned: the sha256 of every field, so that on those machines
  a float that moves by one unit in its last place fails too.

When this test fails, either the change was not meant to move the scenes (fix it), or it was: bump
the preset's ``dataset_version`` (and the suites that pin it: ``test_bench_configs`` says which),
then write the new pins with ``python tests/test_preset_content.py --write`` (on a machine of each
pinned platform for its bits; elsewhere the content alone).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from skyscan.generators import dataset as gen
from skyscan.generators.presets import preset_names, resolve
from skyscan.bench.numerics import _embree_isa, numeric_platform


PINNED = Path(__file__).parent / "golden" / "preset_content.json"
FRAMES = 3
BLOCKS = 8  # point blocks (in firing order) whose sums are pinned


def xyz_tolerance(n: int) -> float:
    """How far a block of ``n`` points' coordinate sum (m) may move between machines: measured at
    most 4.2e-4 m over the pinned blocks (Embree's SSE kernels against its AVX-512 ones), ~2e-5 m
    times sqrt(n); a single point moved by a few mm exceeds it."""
    return 1e-3 + 1e-4 * math.sqrt(n)


def intensity_tolerance(n: int) -> float:
    """The same for a block's intensity sum: measured at most 1.3e-6."""
    return 1e-5 + 1e-6 * math.sqrt(n)


LABEL_TOLERANCE = 1e-9  # label values (m, m/s, quaternion): measured at most 1.8e-15 apart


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


def _frame_content(fr) -> dict:
    """What a frame must keep on every machine: the exact integer fields (their sha256) and the
    floats as block sums and values, to be compared within the tolerances above."""
    p = fr.points
    h = hashlib.sha256(np.int64(fr.timestamp_ns).tobytes())
    for a in (p.ring, p.t_offset_ns, p.class_id, p.instance, p.return_id):
        h.update(np.ascontiguousarray(a).tobytes())
    for o in fr.objects:
        h.update(repr((o.track_id, o.class_id, o.t_offset_ns, o.num_points, o.visible)).encode())
    xyz, inten = p.xyz.astype(np.float64), p.intensity.astype(np.float64)
    blocks = np.array_split(np.arange(len(xyz)), BLOCKS)
    return {
        "points": len(xyz),
        "integers": h.hexdigest(),
        "block_points": [len(b) for b in blocks],
        "xyz_sums": [[round(float(v), 6) for v in xyz[b].sum(axis=0)] for b in blocks],
        "intensity_sums": [round(float(inten[b].sum()), 8) for b in blocks],
        "sensor_pose": [round(float(v), 12) for v in np.asarray(fr.sensor_pose, np.float64)[:3].ravel()],
        "labels": [[round(float(v), 12) for v in (*o.center, *o.size, *o.orientation, *o.velocity)]
                   for o in fr.objects],
    }


def content_differences(got: list[dict], pinned: list[dict]) -> list[str]:
    """Where the frames ``got`` leave the ``pinned`` content (empty: the same scenes)."""
    if len(got) != len(pinned):
        return [f"{len(got)} frames, pinned {len(pinned)}"]
    out = []
    for i, (g, p) in enumerate(zip(got, pinned)):
        if g["points"] != p["points"] or g["integers"] != p["integers"]:
            out.append(f"frame {i}: points {g['points']} (pinned {p['points']}) or their rings, "
                       "times, classes, instances, returns or the labels' ids and counts differ")
            continue
        for k, (n, a, b) in enumerate(zip(p["block_points"], g["xyz_sums"], p["xyz_sums"])):
            d = float(np.max(np.abs(np.subtract(a, b))))
            if d > xyz_tolerance(n):
                out.append(f"frame {i}: block {k}'s coordinate sums moved {d:.3g} m (tolerance "
                           f"{xyz_tolerance(n):.3g})")
        for k, (n, a, b) in enumerate(zip(p["block_points"], g["intensity_sums"], p["intensity_sums"])):
            if abs(a - b) > intensity_tolerance(n):
                out.append(f"frame {i}: block {k}'s intensity sum moved {abs(a - b):.3g}")
        if np.max(np.abs(np.subtract(g["sensor_pose"], p["sensor_pose"]))) > LABEL_TOLERANCE:
            out.append(f"frame {i}: the sensor pose moved")
        for j, (a, b) in enumerate(zip(g["labels"], p["labels"])):
            if np.max(np.abs(np.subtract(a, b))) > LABEL_TOLERANCE:
                out.append(f"frame {i}: label {j} moved by {np.max(np.abs(np.subtract(a, b))):.3g}")
    return out


def _pinned_sequences(name: str):
    """``preset@version`` and, for the first train and the first test sequence of each group, its
    id and its first ``FRAMES`` frames, made as ``skyscan generate`` makes them."""
    cfg, _ = resolve(name)
    split = gen.splits(cfg)
    test = set(split["test"])
    firsts: dict[tuple[str, bool], int] = {}
    plan = list(gen.iter_plan(cfg))
    for i, (sid, group) in enumerate(plan):
        firsts.setdefault((group.name, sid in test), i)
    starts = list(gen.iter_start_times(cfg))
    out = []
    for (_, in_test), i in sorted(firsts.items(), key=lambda kv: kv[1]):
        sid, group = plan[i]
        if in_test and cfg.disjoint_pools:
            group = gen.test_pools(group)
        frames = gen.generate_frames(group, gen.sequence_seed(cfg, i), start_ns=starts[i],
                                     track_offset=i * gen.TRACK_STRIDE)
        with threadpool_limits(1):  # as skyscan generate runs every sequence
            out.append((sid, list(itertools.islice(frames, FRAMES))))
    return f"{name}@{cfg.dataset_version}", out


def preset_content(name: str) -> tuple[str, dict[str, str], dict[str, list[dict]]]:
    """``preset@version``, the bit digests and the content of its pinned sequences."""
    key, seqs = _pinned_sequences(name)
    return (key, {sid: _frames_digest(frames) for sid, frames in seqs},
            {sid: [_frame_content(f) for f in frames] for sid, frames in seqs})


PRESETS = preset_names()


def test_every_preset_is_pinned():
    pinned = json.loads(PINNED.read_text())
    keys = {k.split("@")[0] for k in pinned["content"]}
    assert keys == set(PRESETS), "pin the new or renamed presets: python tests/test_preset_content.py --write"
    for platform_key, bits in pinned["bits"].items():  # a platform may lack a version's bits
        assert set(bits) <= set(pinned["content"]), f"{platform_key}: bits of presets without content"


def pin_failures(key: str, digests: dict, content: dict, pinned: dict, platform: str) -> list[str]:
    """Why ``key``'s sequences are not the pinned ones (empty: they are): their content on any
    machine, and their bits where ``platform`` has bits pinned."""
    if key not in pinned["content"]:
        return [f"{key}: no content pinned for this dataset version; after a deliberate change, "
                "write it with python tests/test_preset_content.py --write"]
    if set(content) != set(pinned["content"][key]):
        return [f"{key}: sequences {sorted(content)} made, {sorted(pinned['content'][key])} pinned"]
    out = []
    for sid, frames in content.items():
        moved = content_differences(frames, pinned["content"][key][sid])
        if moved:
            out.append(f"{key} {sid}: the preset's scenes changed under the same dataset version "
                       f"({'; '.join(moved[:3])}); bump its dataset_version (and the suites pinning "
                       "it) if that was meant, else the change moved the scenes")
    bits = pinned["bits"].get(platform, {}).get(key)
    if not out and bits is not None and digests != bits:  # floats computed as a pinned machine did
        out.append(f"{key}: the preset's floats moved in their last bits on {platform}, under the "
                   "same dataset version")
    return out


@pytest.mark.parametrize("name", PRESETS)
def test_a_preset_s_scenes_are_the_ones_pinned_for_its_dataset_version(name):
    key, digests, content = preset_content(name)
    assert pin_failures(key, digests, content, json.loads(PINNED.read_text()), numeric_platform()) == []


def test_bits_are_checked_only_on_their_platform():
    key, digests, content = preset_content("tiny")
    pinned = {"content": {key: content}, "bits": {"here": {key: digests}}}
    assert pin_failures(key, digests, content, pinned, "here") == []
    moved = {sid: "0" * 64 for sid in digests}  # one bit anywhere moves the sha256
    assert pin_failures(key, moved, content, pinned, "here") == [
        f"{key}: the preset's floats moved in their last bits on here, under the same dataset version"]
    assert pin_failures(key, moved, content, pinned, "elsewhere") == []
    assert pin_failures(key, moved, content, {**pinned, "bits": {"here": {}}}, "here") == []
    assert pin_failures("tiny@99", digests, content, pinned, "here")[0].startswith(
        "tiny@99: no content pinned")


def test_the_numeric_platform_names_embree_s_isa_and_the_blas_kernel():
    avx2 = {"SSE42": True, "AVX": True, "AVX2": True, "FMA3": True, "BMI2": True, "LZCNT": True}
    assert _embree_isa({**avx2, "AVX512_SKX": True}) == "avx512"
    assert _embree_isa(avx2) == "avx2"
    assert _embree_isa({**avx2, "FMA3": False}) == "avx"  # Embree's AVX2 kernels need FMA too
    assert _embree_isa({"SSE42": True, "AVX": False}) == "sse4.2"
    assert _embree_isa({}) == "sse2"
    machine, isa, simd, blas = numeric_platform().split("/")
    assert machine and isa and simd and blas != "none"  # NumPy here links OpenBLAS


def test_writing_keeps_another_platform_s_bits_only_where_the_content_is_unchanged(tmp_path: Path):
    key, digests, content = preset_content("tiny")
    sid = next(iter(content))
    path = tmp_path / "pins.json"
    moved = json.loads(json.dumps(content))
    moved[sid][0]["points"] += 1
    path.write_text(json.dumps({"content": {key: content, "range-sweep@1": moved},
                                "bits": {"intel": {key: {sid: "a" * 64}, "range-sweep@1": {}},
                                         "arm": {"tiny@0": {}},
                                         numeric_platform(): {key: {sid: "b" * 64}}}}))
    _write(path, ["tiny"])
    doc = json.loads(path.read_text())
    assert set(doc["content"]) == {key} and doc["bits"][numeric_platform()] == {key: digests}  # new
    assert doc["bits"]["intel"] == {key: {sid: "a" * 64}}  # the same content: its bits stay
    assert "arm" not in doc["bits"]  # bits of a version no longer pinned go
    path.write_text(json.dumps({"content": {key: moved}, "bits": {"intel": {key: {sid: "a" * 64}}}}))
    _write(path, ["tiny"])
    assert "intel" not in json.loads(path.read_text())["bits"]  # other content: other bits


def _tiny_frames():
    cfg, _ = resolve("tiny")
    sid, group = next(gen.iter_plan(cfg))
    frames = gen.generate_frames(group, gen.sequence_seed(cfg, 0), start_ns=next(gen.iter_start_times(cfg)))
    return list(itertools.islice(frames, FRAMES))


def _replace_points(frame, **fields) -> None:
    import dataclasses

    object.__setattr__(frame, "points", dataclasses.replace(frame.points, **fields))


def _replace_label(frame, j: int, **fields) -> None:
    import dataclasses

    labels = list(frame.objects)
    labels[j] = dataclasses.replace(labels[j], **fields)
    object.__setattr__(frame, "objects", tuple(labels))


def test_the_content_pin_forgives_float_rounding_and_nothing_more():
    frames = _tiny_frames()
    pinned = [_frame_content(f) for f in frames]
    digest = _frames_digest(frames)
    n = len(frames[0].points.xyz)
    assert n > 8 * BLOCKS and frames[0].objects, "the check needs points in every block and a label"
    # what machines differ by: every coordinate and intensity one float32 unit up, labels by 1e-15
    for f in frames:
        _replace_points(f, xyz=np.nextafter(f.points.xyz, np.float32(np.inf)),
                        intensity=np.nextafter(f.points.intensity, np.float32(np.inf)))
        for j, o in enumerate(f.objects):
            _replace_label(f, j, center=tuple(v + 1e-15 for v in o.center))
    assert _frames_digest(frames) != digest  # the bits see it
    assert content_differences([_frame_content(f) for f in frames], pinned) == []  # the content not

    def moved(change) -> list[str]:
        fs = _tiny_frames()
        change(fs[0])
        return content_differences([_frame_content(f) for f in fs], pinned)

    def shift_point(f, dx):  # one point of block 0, 1 cm along x
        xyz = f.points.xyz.copy()
        xyz[0, 0] += dx
        _replace_points(f, xyz=xyz)

    # a block holds n / 8 points: its tolerance is 1e-3 + 1e-4 sqrt(n / 8), under 1 cm below 6 000
    assert len(pinned[0]["block_points"]) == BLOCKS and xyz_tolerance(n / BLOCKS) < 0.01
    assert moved(lambda f: shift_point(f, 0.01))[0].startswith("frame 0: block 0's coordinate sums")
    assert moved(lambda f: shift_point(f, 1e-4)) == []  # a tenth of a millimetre: rounding's order

    def brighten(f):
        inten = f.points.intensity.copy()
        inten[-1] += 1e-3
        _replace_points(f, intensity=inten)

    assert moved(brighten)[0].startswith(f"frame 0: block {BLOCKS - 1}'s intensity sum")

    def ring(f):
        r = f.points.ring.copy()
        r[5] += 1
        _replace_points(f, ring=r)

    assert "rings" in moved(ring)[0]
    assert "labels' ids and counts" in moved(
        lambda f: _replace_label(f, 0, num_points=f.objects[0].num_points + 1))[0]
    assert moved(lambda f: _replace_label(f, 0, velocity=(f.objects[0].velocity[0] + 1e-6,
                                                           *f.objects[0].velocity[1:])))[0] \
        == "frame 0: label 0 moved by 1e-06"
    assert content_differences(pinned + pinned, pinned) == [f"{2 * len(pinned)} frames, pinned {len(pinned)}"]


def _write(path: Path = PINNED, presets=PRESETS) -> None:
    old = json.loads(path.read_text()) if path.exists() else {"content": {}, "bits": {}}
    here = numeric_platform()
    doc = {"_how": "per preset@dataset_version, the first 3 frames of the first train and test "
                   "sequence of each group (tests/test_preset_content.py): their content, compared "
                   "within float rounding on every machine, and the sha256 of their bits per numeric "
                   "platform (bench/numerics.py); rewrite only with a dataset_version bump",
           "content": {}, "bits": {here: {}}}
    for name in presets:
        key, digests, content = preset_content(name)
        doc["content"][key] = content
        doc["bits"][here][key] = digests
        for other, bits in old.get("bits", {}).items():  # another platform's bits stay while valid
            if other != here and key in bits and old["content"].get(key) is not None and all(
                    not content_differences(content[s], old["content"][key][s]) for s in content):
                doc["bits"].setdefault(other, {})[key] = bits[key]
    path.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"wrote {path}: {len(presets)} presets, bits for {', '.join(sorted(doc['bits']))}")


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    _write()
