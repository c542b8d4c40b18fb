"""ROS 2 bags: export with rosbags, read back with mcap-ros2-support; import bags rosbags wrote."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import skyscan
from skyscan.bench.interop import ros2
from skyscan.errors import FormatError
from skyscan.generators.dataset import generate_dataset
from skyscan.generators.presets import resolve
from skyscan.rotations import matrix_from_quat

# PointField datatypes (sensor_msgs/msg/PointField): UINT8 2, UINT16 4, UINT32 6, FLOAT32 7
WANT_FIELDS = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("t_offset_ns", 16, 6),
               ("instance", 20, 6), ("ring", 24, 4), ("class_id", 26, 2), ("return", 27, 2)]
WANT_DTYPE = np.dtype({"names": ["x", "y", "z", "intensity", "t_offset_ns", "instance", "ring", "class_id",
                                 "return"],
                       "formats": ["<f4", "<f4", "<f4", "<f4", "<u4", "<u4", "<u2", "u1", "u1"],
                       "offsets": [0, 4, 8, 12, 16, 20, 24, 26, 27], "itemsize": 28})


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("ros2")
    cfg, preset = resolve("tiny")
    generate_dataset(cfg, root / "tiny", preset=preset, workers=1)
    ros2.export_dataset(root / "tiny", root / "bags")
    return root / "tiny", root / "bags"


def _decoded(mcap_path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        for schema, ch, _, msg in reader.iter_decoded_messages():
            assert (schema.encoding, ch.message_encoding) == ("ros2msg", "cdr")
            out.setdefault(ch.topic, []).append((schema.name, msg))
    return out


def test_export_reads_back_with_mcap_ros2_field_by_field(exported):
    data, bags = exported
    seq = skyscan.open(data)["linear-00000"]
    meta = yaml.safe_load((bags / seq.id / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["message_count"] == 4 * len(seq)
    msgs = _decoded(bags / seq.id / meta["relative_file_paths"][0])
    assert len(msgs["/lidar/points"]) == len(seq) == 5
    for i, frame in enumerate(seq):
        name, cloud = msgs["/lidar/points"][i]
        assert name == "sensor_msgs/msg/PointCloud2"
        assert [(f.name, f.offset, f.datatype) for f in cloud.fields] == WANT_FIELDS
        assert cloud.header.stamp.sec * 10**9 + cloud.header.stamp.nanosec == frame.timestamp_ns
        assert cloud.header.frame_id == "lidar" and cloud.width == len(frame.points) > 0
        packed = np.frombuffer(cloud.data, dtype=WANT_DTYPE)
        p = frame.points
        for k, col in enumerate("xyz"):
            np.testing.assert_array_equal(packed[col], p.xyz[:, k])
        for col in ("intensity", "t_offset_ns", "instance", "ring", "class_id"):
            np.testing.assert_array_equal(packed[col], getattr(p, col))
            assert packed[col].dtype == getattr(p, col).dtype
        np.testing.assert_array_equal(packed["return"], p.return_id)
        (tr,) = msgs["/tf"][i][1].transforms
        assert (tr.header.frame_id, tr.child_frame_id) == ("world", "lidar")
        q, t = tr.transform.rotation, tr.transform.translation
        np.testing.assert_allclose(matrix_from_quat((q.x, q.y, q.z, q.w)), frame.sensor_pose[:3, :3], atol=1e-12)
        assert (t.x, t.y, t.z) == tuple(frame.sensor_pose[:3, 3])
        markers = msgs["/labels/boxes"][i][1].markers
        assert [(m.id, m.ns, m.type) for m in markers] == [
            (o.track_id, skyscan.taxonomy.class_by_id(o.class_id).name, 1) for o in frame.objects]
        assert [(m.scale.x, m.scale.y, m.scale.z) for m in markers] == [o.size for o in frame.objects]
        labels = json.loads(msgs["/labels/objects"][i][1].data)["objects"]
        assert [skyscan.ObjectLabel.from_json(o) for o in labels] == list(frame.objects)


def test_exported_sequence_imports_back_to_the_same_points(exported, tmp_path: Path):
    data, bags = exported
    ros2.import_bags(bags, "/lidar/points", tmp_path / "back")
    src, back = skyscan.open(data), skyscan.open(tmp_path / "back")
    assert not back.labelled and back.manifest.licence == "NOASSERTION"
    assert [s.id for s in back] == sorted(s.id for s in src)
    for seq in back:
        for a, b in zip(src[seq.id], seq, strict=True):
            assert a.timestamp_ns == b.timestamp_ns
            for col in ("xyz", "intensity", "ring", "t_offset_ns"):
                np.testing.assert_array_equal(getattr(a.points, col), getattr(b.points, col))
            assert not b.points.instance.any() and not b.points.class_id.any() and b.objects == ()
            np.testing.assert_allclose(b.sensor_pose, a.sensor_pose, atol=1e-12)  # from /tf


def _velodyne_style_bag(path: Path, cut: int | None = None) -> None:
    """A bag as velodyne_pointcloud writes it: an organized cloud, float32 ``time`` in seconds
    (the second message's bytes cut to ``cut`` where given)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    dtype = np.dtype({"names": ["x", "y", "z", "intensity", "ring", "time"],
                      "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
                      "offsets": [0, 4, 8, 16, 20, 24], "itemsize": 32})
    pf = T["sensor_msgs/msg/PointField"]
    fields = [pf(name="x", offset=0, datatype=7, count=1), pf(name="y", offset=4, datatype=7, count=1),
              pf(name="z", offset=8, datatype=7, count=1), pf(name="intensity", offset=16, datatype=7, count=1),
              pf(name="ring", offset=20, datatype=4, count=1), pf(name="time", offset=24, datatype=7, count=1)]
    with Writer(path, version=9) as w:  # sqlite3 storage, the rosbag2 default
        conn = w.add_connection("/velodyne_points", "sensor_msgs/msg/PointCloud2", typestore=ts)
        for k in range(2):
            pts = np.zeros((2, 3), dtype=dtype)  # 2 rings x 3 columns
            pts["x"] = [[1, 2, np.nan], [4, 5, 6]]
            pts["y"], pts["z"] = k, 0.5
            pts["intensity"] = [[10, 20, 0], [40, 50, 60]]
            pts["ring"] = [[0, 0, 0], [1, 1, 1]]
            pts["time"] = [[0.0, 0.05, 0.1], [0.000001, 0.05, 0.099]]
            stamp = 1_700_000_000_000_000_000 + k * 100_000_000
            msg = T["sensor_msgs/msg/PointCloud2"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                    sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="velodyne"),
                height=2, width=3, fields=fields, is_bigendian=False, point_step=32, row_step=96,
                data=np.frombuffer(pts.tobytes(), np.uint8), is_dense=False)
            raw = ts.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2")
            w.write(conn, stamp, raw[:cut] if k == 1 and cut is not None else raw)


def test_import_a_driver_style_bag(tmp_path: Path):
    _velodyne_style_bag(tmp_path / "drive")
    ros2.import_bags(tmp_path / "drive", "/velodyne_points", tmp_path / "ds", sensor="vlp16")
    ds = skyscan.open(tmp_path / "ds")
    (seq,) = ds.sequences
    assert seq.id == "drive" and seq.info.sensor == "vlp16" and len(seq) == 2
    f = seq[1]
    assert f.timestamp_ns == 1_700_000_000_100_000_000
    np.testing.assert_array_equal(f.points.xyz[:, 0], [1, 2, 4, 5, 6])  # the NaN return dropped
    np.testing.assert_array_equal(f.points.xyz[:, 1], 1.0)
    np.testing.assert_array_equal(f.points.intensity, [10, 20, 40, 50, 60])
    np.testing.assert_array_equal(f.points.ring, [0, 0, 1, 1, 1])
    seconds = np.float32([0.0, 0.05, 0.000001, 0.05, 0.099]).astype(np.float64)  # as stored
    np.testing.assert_array_equal(f.points.t_offset_ns, np.round(seconds * 1e9))
    assert abs(int(f.points.t_offset_ns[4]) - 99_000_000) < 10  # float32 s resolution near 0.1 s
    np.testing.assert_array_equal(f.sensor_pose, np.eye(4))  # no /tf in the bag


def test_import_errors_are_one_clear_line(tmp_path: Path, exported):
    _, bags = exported
    with pytest.raises(FormatError, match=r"no topic '/points' \(topics: /labels/boxes, /labels/objects"):
        ros2.import_bags(bags, "/points", tmp_path / "a")
    with pytest.raises(FormatError, match="carries tf2_msgs/msg/TFMessage"):
        ros2.import_bags(bags, "/tf", tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    (tmp_path / "empty").mkdir()
    with pytest.raises(FormatError, match="not a rosbag2 folder"):
        ros2.import_bags(tmp_path / "empty", "/points", tmp_path / "c")


def test_a_message_that_does_not_decode_is_one_clear_line(tmp_path: Path):
    """A cloud cut short (a recorder killed mid-write, a bad copy): rosbags' own error said only
    "Missing string terminator at offset 160." from deep inside; now the bag and message are named,
    and nothing is written."""
    _velodyne_style_bag(tmp_path / "drive", cut=40)  # inside the header's frame_id
    with pytest.raises(FormatError, match=r"drive: /velodyne_points: message 2 does not read \(AnyReaderError: "):
        ros2.import_bags(tmp_path / "drive", "/velodyne_points", tmp_path / "ds", sensor="vlp16")
    assert not (tmp_path / "ds").exists()  # so the same command can be rerun
    # into an empty folder of the user's: the folder stays, empty; the good bag then imports there
    (tmp_path / "mine").mkdir()
    with pytest.raises(FormatError, match="message 2 does not read"):
        ros2.import_bags(tmp_path / "drive", "/velodyne_points", tmp_path / "mine")
    assert list((tmp_path / "mine").iterdir()) == []
    _velodyne_style_bag(tmp_path / "good")
    ros2.import_bags(tmp_path / "good", "/velodyne_points", tmp_path / "mine")
    assert len(skyscan.open(tmp_path / "mine").sequences) == 1


def test_an_import_replaces_an_earlier_one_only_with_overwrite(tmp_path: Path, capsys):
    from skyscan.bench.cli import main

    _velodyne_style_bag(tmp_path / "drive")
    argv = ["import", "ros2", str(tmp_path / "drive"), "--topic", "/velodyne_points", "--out", str(tmp_path / "ds")]
    assert main(argv) == 0
    assert main(argv) == 1  # refused: it says to pass --overwrite, which import has
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith("ds: holds a skyscan dataset; pass --overwrite to replace it"), err
    assert main([*argv, "--overwrite"]) == 0
    assert skyscan.open(tmp_path / "ds").sequences[0].id == "drive"
    # a failing --overwrite leaves no dataset that looks complete (the old one was replaced)
    _velodyne_style_bag(tmp_path / "cut", cut=40)
    argv[2] = str(tmp_path / "cut")
    assert main([*argv, "--overwrite"]) == 1
    assert list((tmp_path / "ds").iterdir()) == []  # the folder was there before: it stays, empty


def test_cloud_layouts_drivers_use():
    """Big-endian float64 coordinates, uint16 intensity, absolute float64 ``timestamp``, padded rows."""
    from rosbags.typesys import Stores, get_typestore

    from skyscan.bench.interop.pointcloud2 import frame_from_cloud

    T = get_typestore(Stores.ROS2_HUMBLE).types
    dtype = np.dtype({"names": ["x", "y", "z", "intensity", "timestamp"],
                      "formats": [">f8", ">f8", ">f8", ">u2", ">f8"],
                      "offsets": [0, 8, 16, 24, 26], "itemsize": 34})
    stamp = 1_700_000_000_500_000_000
    pts = np.zeros((2, 2), dtype)
    pts["x"] = [[1.5, 2.5], [3.5, 4.5]]
    pts["intensity"] = [[0, 65535], [13107, 32768]]
    pts["timestamp"] = stamp / 1e9 + np.array([[0.0, 0.025], [0.05, 0.075]])
    rows = np.zeros((2, 2 * 34 + 4), np.uint8)  # 4 bytes of padding after each row
    rows[:, :68] = np.frombuffer(pts.tobytes(), np.uint8).reshape(2, 68)
    pf = T["sensor_msgs/msg/PointField"]
    msg = T["sensor_msgs/msg/PointCloud2"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="os_sensor"),
        height=2, width=2, is_bigendian=True, point_step=34, row_step=72, is_dense=True,
        fields=[pf(name=n, offset=o, datatype=d, count=1) for n, o, d in
                [("x", 0, 8), ("y", 8, 8), ("z", 16, 8), ("intensity", 24, 4), ("timestamp", 26, 8)]],
        data=rows.reshape(-1))
    f = frame_from_cloud(msg, np.eye(4))
    assert f.timestamp_ns == stamp
    np.testing.assert_array_equal(f.points.xyz[:, 0], [1.5, 2.5, 3.5, 4.5])
    np.testing.assert_allclose(f.points.intensity, [0, 1, 0.2, 32768 / 65535], rtol=1e-6)
    # float64 seconds since 1970 resolve about 0.24 us
    np.testing.assert_allclose(f.points.t_offset_ns, [0, 25e6, 50e6, 75e6], atol=500)
    assert not f.points.ring.any() and f.points.xyz.dtype == np.float32


def test_exported_bags_carry_crcs_that_readers_check(exported, tmp_path: Path):
    """rosbags' writer records no CRC (0); the export writes them, so that a flipped byte in a
    chunk is an error in rosbags' and mcap's readers, not other points."""
    import shutil
    import zlib

    from mcap.records import Chunk, DataEnd
    from mcap.stream_reader import CRCValidationError, StreamReader

    _, bags = exported
    bag = bags / "linear-00000"
    (storage,) = bag.glob("*.mcap")
    raw = storage.read_bytes()
    records = list(StreamReader(open(storage, "rb"), skip_magic=False, emit_chunks=True,
                                validate_crcs=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    (end,) = [r for r in records if isinstance(r, DataEnd)]
    assert chunks and all(c.uncompressed_crc == zlib.crc32(c.data) != 0 for c in chunks)
    data_end_at = raw.rindex(b"\x0f" + (4).to_bytes(8, "little") + end.data_section_crc.to_bytes(4, "little"))
    assert end.data_section_crc == zlib.crc32(raw[:data_end_at])  # magic up to the DataEnd record
    # a flipped byte in the middle of the first chunk's records (the points of the first cloud)
    at = raw.index(chunks[0].data[len(chunks[0].data) // 2:][:64]) + 10
    bad = tmp_path / "bad" / bag.name
    shutil.copytree(bag, bad)
    flipped = bytearray(raw)
    flipped[at] ^= 0x01
    (bad / storage.name).write_bytes(bytes(flipped))
    with pytest.raises(CRCValidationError, match="crc validation failed in Chunk"):
        list(make_reader(open(bad / storage.name, "rb"), validate_crcs=True).iter_messages())
    with pytest.raises(FormatError, match=r"bad/linear-00000: .*"):
        ros2.import_bags(bad, ros2.POINTS, tmp_path / "ds")
    assert not (tmp_path / "ds").exists()


def test_an_export_that_fails_while_sealing_leaves_no_bag(exported, tmp_path: Path, monkeypatch):
    data, _ = exported

    def fail(path):
        raise FormatError(f"{path}: sealing failed")

    monkeypatch.setattr(ros2, "seal_crcs", fail)
    with pytest.raises(FormatError, match="sealing failed"):
        ros2.export_dataset(data, tmp_path / "bags")
    assert not (tmp_path / "bags").exists() or list((tmp_path / "bags").iterdir()) == []
