"""skyscan.open: datasets, sequences, random access through the frame index, label tables."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType

import skyscan
from skyscan.errors import FormatError, ManifestError, NotMcapError
from skyscan.format import SequenceReader
from skyscan.format import index as index_mod

from conftest import make_frames, resave_mcap, write_dataset

BIG = 60_000  # points per frame: 1.7 MB, so a 4 MiB chunk holds two or three frames and some straddle


@pytest.fixture(scope="module")
def big(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("big") / "ds", n_sequences=1, n_frames=9, n_points=BIG)


def _same(a, b) -> bool:
    return (a.timestamp_ns == b.timestamp_ns and a.points.equals(b.points) and a.objects == b.objects
            and np.array_equal(a.sensor_pose, b.sensor_pose))


def test_random_access_equals_the_source_frames(big: Path):
    want = make_frames(seed=0, n_frames=9, n_points=BIG)
    with skyscan.open(big) as ds:
        seq = ds[0]
        assert len(seq) == 9
        spans = [len(c) for c in seq.reader.index.chunks]
        assert max(spans) == 2, spans  # some frame straddles two chunks
        for i in (7, 0, 8, 3, 2, -1, -9):
            assert _same(seq[i], want[i]), i
        assert [f.timestamp_ns for f in seq[2:5]] == [w.timestamp_ns for w in want[2:5]]
        assert all(_same(g, w) for g, w in zip(seq.frames(4, 7), want[4:7], strict=True))
        with pytest.raises(IndexError, match="frame 9 out of range"):
            seq[9]


def test_a_sequence_out_of_range_names_the_dataset_and_its_count(dataset: Path):
    with skyscan.open(dataset) as ds:
        with pytest.raises(IndexError, match=r"sequence 5 out of range \(2 sequences\)") as e:
            ds[5]
        assert str(dataset) in str(e.value)
        with pytest.raises(TypeError, match="an id \\(str\\) or a position \\(int\\), got float"):
            ds[1.5]
        assert [s.info.sequence_id for s in ds[0:2]] == [s.info.sequence_id for s in ds]


def test_fetching_a_frame_decompresses_only_its_chunks(big: Path, monkeypatch):
    calls: list[list] = []
    real = index_mod.iter_chunk_messages

    def counting(f, chunks, channels=None):
        calls.append(list(chunks))
        return real(f, chunks, channels)

    monkeypatch.setattr(index_mod, "iter_chunk_messages", counting)
    seq = skyscan.open(big / "sequences" / "seq000.mcap")
    assert calls == []  # the index comes from the message indexes, not from the chunks
    frame = seq[6]
    assert [c for call in calls for c in call] == list(seq.reader.index.chunks[6])
    assert frame.timestamp_ns == 1_000_000_000 + 6 * 100_000_000
    seq.close()


def test_file_without_message_indexes_is_indexed_by_one_pass(tmp_path: Path, big: Path):
    src = big / "sequences" / "seq000.mcap"
    dst = tmp_path / "noindex.mcap"
    resave_mcap(src, dst, compression=CompressionType.ZSTD, chunk_size=4 * 1024 * 1024,
                index_types=IndexType.ALL & ~IndexType.MESSAGE)
    want = list(SequenceReader(src))
    with skyscan.open(dst) as seq:
        assert not any(seq.reader._summary.message_indexes.values())
        assert _same(seq[5], want[5]) and _same(seq[0], want[0])


def test_points_world_applies_the_sensor_pose():
    f = make_frames(seed=3, n_frames=1, n_points=4)[0]
    pose = np.eye(4)
    pose[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90 degrees about z
    pose[:3, 3] = [1.0, 2.0, 3.0]
    f = skyscan.Frame(f.timestamp_ns, pose, f.points, f.objects)
    x, y, z = f.points.xyz.astype(np.float64).T
    np.testing.assert_allclose(f.points_world(), np.stack([1 - y, 2 + x, 3 + z], axis=1))
    assert repr(f) == "Frame(timestamp_ns=1000000000, 4 points, 2 objects)"  # not every array


def test_dataset_is_a_list_of_sequences(dataset: Path):
    with skyscan.open(dataset) as ds:
        assert len(ds) == 2 and ds.num_frames == 6 and ds.labelled
        assert [s.id for s in ds] == ["seq000", "seq001"]
        assert [s.id for s in ds.split("test")] == ["seq001"]
        assert ds["seq001"] is ds[1]
        assert _same(ds["seq001"][2], make_frames(seed=1)[2])
        with pytest.raises(KeyError, match="seq009"):
            ds["seq009"]
        with pytest.raises(ManifestError, match="no split 'val'"):
            ds.split("val")


def test_open_files_are_bounded_and_closed(tmp_path: Path):
    root = write_dataset(tmp_path / "ds", n_sequences=3, n_frames=2, n_points=10)
    ds = skyscan.open(root, max_open=2)
    for seq in ds.sequences:
        seq[0]
    assert [s.is_open for s in ds.sequences] == [False, True, True]
    assert _same(ds[0][1], make_frames(seed=0, n_frames=2, n_points=10)[1])  # reopens on demand
    assert [s.is_open for s in ds.sequences] == [True, False, True]
    files = [s.reader._file for s in ds.sequences if s.is_open]
    ds.close()
    assert all(f.closed for f in files) and not any(s.is_open for s in ds.sequences)


def test_open_reports_foreign_and_missing_files(tmp_path: Path, dataset: Path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(NotMcapError, match="junk.mcap: not an MCAP file"):
        skyscan.open(junk)
    with pytest.raises(ManifestError, match="no such dataset folder"):
        skyscan.open(tmp_path / "nowhere")
    (dataset / "sequences" / "seq001.mcap").unlink()
    ds = skyscan.open(dataset)
    with pytest.raises(FormatError, match="names sequences/seq001.mcap, which does not exist"):
        ds[1][0]


def test_labels_table_by_hand(dataset: Path):
    df = skyscan.open(dataset).labels()
    assert len(df) == 2 * 3 * 2  # sequences x frames x objects
    drone = df[(df.sequence == "seq000") & (df.frame == 1) & (df.track_id == 1)].iloc[0]
    assert drone["class"] == "drone" and drone.split == "train"
    assert drone.timestamp_ns == 1_100_000_000
    assert (drone.cx, drone.cy, drone.cz) == (11.0, 2.0, 3.5)
    assert drone.yaw == pytest.approx(math.pi / 4)  # quaternion (0, 0, sin 22.5, cos 22.5)
    assert drone.range == pytest.approx(math.sqrt(11**2 + 2**2 + 3.5**2))
    assert (drone.vx, drone.points, drone.visible) == (10.0, 42, True)
    assert (drone.sx, drone.sy, drone.sz, drone.vy, drone.vz, drone.t_offset_ns) == (0.6, 0.6, 0.2, 0.0, 0.0, 12_345)
    tree = df[(df["class"] == "tree")]
    assert set(tree.split) == {"train", "test"} and not tree.visible.any()
    assert (tree.sx.iloc[0], tree.sy.iloc[0], tree.sz.iloc[0], tree.cy.iloc[0]) == (3.0, 3.0, 6.0, 7.0)
    from skyscan.labels import LABEL_COLUMNS

    assert {k: str(t) for k, t in df.dtypes.items()} == {k: d for k, (d, _, _) in LABEL_COLUMNS.items()}


def test_summary_table_by_hand(dataset: Path):
    s = skyscan.open(dataset).summary(min_points=43)
    assert list(s.index) == ["drone", "tree"]
    assert s.loc["drone"].to_dict() == {"tracks": 2, "labels": 6, "visible": 6, "scanned": 0,
                                        "points": 6 * 42}
    assert s.loc["tree"].to_dict() == {"tracks": 2, "labels": 6, "visible": 0, "scanned": 0,
                                       "points": 0}
    assert skyscan.open(dataset).summary(min_points=42).loc["drone", "scanned"] == 6
    from skyscan.labels import summary_table

    df = skyscan.open(dataset).labels()
    fewer_drones = df[(df["class"] == "tree") | (df.frame == 0)]  # 2 drone labels, 6 tree labels
    assert list(summary_table(fewer_drones).index) == ["tree", "drone"]  # most labels first


def test_an_unlabelled_dataset_has_empty_tables(tmp_path: Path):
    from skyscan.bench.interop.recording import unlabelled_points, write_recording
    from skyscan.labels import LABEL_COLUMNS

    pts = unlabelled_points(np.ones((4, 3)), np.zeros(4), np.zeros(4), np.zeros(4))
    frames = [skyscan.Frame(10 + i, np.eye(4), pts) for i in range(2)]
    write_recording(tmp_path / "rec", [("r", frames)], source={"test": True}, sensor="unknown",
                    generator="tests", datasheet={})
    ds = skyscan.open(tmp_path / "rec")
    assert not ds.labelled and len(ds[0]) == 2
    df = ds.labels()
    assert df.empty and list(df.columns) == list(LABEL_COLUMNS)
    assert ds.summary().empty and list(ds.summary().columns) == ["tracks", "labels", "visible",
                                                                 "scanned", "points"]


def test_importing_skyscan_loads_neither_numpy_nor_the_reader():
    # the package's public names load on first use, so `import skyscan` (every plugin and every
    # command does it) costs milliseconds; a fresh interpreter, as a user's would be
    import subprocess
    import sys

    code = ("import sys, skyscan; heavy = [m for m in ('numpy', 'mcap', 'google.protobuf', "
            "'skyscan.format', 'skyscan.frame') if m in sys.modules]; print(','.join(heavy))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""


def test_the_lazy_names_are_the_modules_own_objects():
    import subprocess
    import sys

    from skyscan import api, frame

    for name, module in (("open", api), ("Frame", frame), ("ObjectLabel", frame), ("Points", frame),
                         ("SequenceInfo", frame), ("POINT_FIELDS", frame)):
        assert getattr(skyscan, name) is getattr(module, name)
        assert name in dir(skyscan)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        skyscan.nope  # noqa: B018
    # `from skyscan import X` in a fresh interpreter resolves through the same hook
    code = "from skyscan import Points, open; import skyscan.frame as f; print(Points is f.Points)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "True"


def test_the_command_lines_help_loads_neither_numpy_nor_the_reader():
    # `skyscan --help` builds every command's parser (the preset names, the Velodyne models): none
    # of that may need NumPy, protobuf or the MCAP reader
    import subprocess
    import sys

    code = ("import contextlib, io, sys\nfrom skyscan.bench.cli import main\n"
            "try:\n    with contextlib.redirect_stdout(io.StringIO()):\n        main(['--help'])\n"
            "except SystemExit:\n    pass\n"
            "print(','.join(m for m in ('numpy', 'mcap', 'google.protobuf', 'skyscan.format') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""
