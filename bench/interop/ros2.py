"""ROS 2 bags both ways, with ``rosbags`` (pure Python, no ROS install).

Export writes one rosbag2 per sequence (``metadata.yaml`` + MCAP storage, CDR messages, the Humble
type definitions), because rosbag2 does not play skyscan's protobuf MCAP:

============== ================================= ===============================================
topic          type                              content
============== ================================= ===============================================
/lidar/points  sensor_msgs/msg/PointCloud2       every point field with its own dtype (x, y, z,
                                                 intensity float32; t_offset_ns, instance uint32;
                                                 ring uint16; class_id uint8), frame ``lidar``
/tf            tf2_msgs/msg/TFMessage            world -> lidar, the frame's sensor pose
/labels/boxes  visualization_msgs/msg/MarkerArray one CUBE per object: ns = class, id = track id
/labels/objects std_msgs/msg/String              the frame's object labels as skyscan's JSON
============== ================================= ===============================================

Boxes are a MarkerArray, not ``vision_msgs/Detection3DArray``: vision_msgs is not part of the core
ROS 2 message set (rosbags' type store has no definition for it, RViz needs a plugin for it),
while RViz and Foxglove draw markers as they are; the JSON topic keeps the labels machine-readable.

Import reads ``sensor_msgs/PointCloud2`` from any rosbag2 (sqlite3 or MCAP storage) into an
unlabelled dataset (:mod:`.recording`); the sensor pose comes from ``/tf`` or ``/tf_static`` where a
transform's child frame is the cloud's frame, else it is the identity.
"""

from __future__ import annotations

import bisect
import json
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from skyscan.errors import DatasetExistsError, FormatError
from skyscan.format.lean import ChunkError, seal_crcs
from skyscan.format.topics import POINT_DTYPE, POINT_LAYOUT, SENSOR_FRAME, WORLD_FRAME
from skyscan.frame import Frame
from skyscan.rotations import matrix_from_quat, quat_from_matrix
from skyscan.taxonomy import class_by_id

from .pointcloud2 import DTYPE_CODE, frame_from_cloud, pack_points
from .recording import sequence_id, write_recording

POINTS, TF, BOXES, OBJECTS = "/lidar/points", "/tf", "/labels/boxes", "/labels/objects"


def _typestore():
    return get_typestore(Stores.ROS2_HUMBLE)


def _stamp(ts, ns: int):
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class _Messages:
    """Builds the CDR messages of one frame."""

    def __init__(self, ts, box_lifetime_ns: int):
        self.ts, self.t = ts, ts.types
        self.lifetime_ns = box_lifetime_ns
        pf = self.t["sensor_msgs/msg/PointField"]
        self.fields = [pf(name=n, offset=o, datatype=DTYPE_CODE[d], count=1)
                       for n, d, o, _ in POINT_LAYOUT]

    def _header(self, ns: int, frame_id: str):
        return self.t["std_msgs/msg/Header"](stamp=_stamp(self.ts, ns), frame_id=frame_id)

    def points(self, f: Frame) -> bytes:
        n = len(f.points)
        msg = self.t["sensor_msgs/msg/PointCloud2"](
            header=self._header(f.timestamp_ns, SENSOR_FRAME), height=1, width=n,
            fields=self.fields, is_bigendian=False, point_step=POINT_DTYPE.itemsize,
            row_step=POINT_DTYPE.itemsize * n, data=pack_points(f.points), is_dense=True)
        return self.ts.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2")

    def tf(self, f: Frame) -> bytes:
        t = self.t
        pose = np.asarray(f.sensor_pose, dtype=np.float64)
        qx, qy, qz, qw = quat_from_matrix(pose[:3, :3])
        x, y, z = (float(v) for v in pose[:3, 3])
        tr = t["geometry_msgs/msg/TransformStamped"](
            header=self._header(f.timestamp_ns, WORLD_FRAME), child_frame_id=SENSOR_FRAME,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                rotation=t["geometry_msgs/msg/Quaternion"](x=float(qx), y=float(qy), z=float(qz),
                                                           w=float(qw))))
        return self.ts.serialize_cdr(t["tf2_msgs/msg/TFMessage"](transforms=[tr]),
                                     "tf2_msgs/msg/TFMessage")

    def boxes(self, f: Frame) -> bytes:
        t = self.t
        life = t["builtin_interfaces/msg/Duration"](sec=self.lifetime_ns // 1_000_000_000,
                                                   nanosec=self.lifetime_ns % 1_000_000_000)
        markers = []
        for o in f.objects:
            cls = class_by_id(o.class_id)
            r, g, b, a = cls.color
            markers.append(t["visualization_msgs/msg/Marker"](
                header=self._header(f.timestamp_ns, SENSOR_FRAME), ns=cls.name, id=int(o.track_id),
                type=1, action=0,  # CUBE, ADD
                pose=t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](**dict(zip("xyz", map(float, o.center)))),
                    orientation=t["geometry_msgs/msg/Quaternion"](
                        **dict(zip("xyzw", map(float, o.orientation))))),
                scale=t["geometry_msgs/msg/Vector3"](**dict(zip("xyz", map(float, o.size)))),
                color=t["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=a), lifetime=life,
                frame_locked=False, points=[], colors=[], texture_resource="",
                texture=t["sensor_msgs/msg/CompressedImage"](
                    header=self._header(0, ""), format="", data=np.zeros(0, np.uint8)),
                uv_coordinates=[], text="", mesh_resource="",
                mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
                mesh_use_embedded_materials=False))
        return self.ts.serialize_cdr(t["visualization_msgs/msg/MarkerArray"](markers=markers),
                                     "visualization_msgs/msg/MarkerArray")

    def objects(self, f: Frame) -> bytes:
        doc = {"timestamp_ns": int(f.timestamp_ns), "frame_id": SENSOR_FRAME,
               "objects": [o.to_json() for o in f.objects]}
        return self.ts.serialize_cdr(self.t["std_msgs/msg/String"](data=json.dumps(doc)),
                                     "std_msgs/msg/String")


def export_sequence(seq, bag: Path) -> int:
    """Write one sequence (a :class:`skyscan.api.Sequence`) as the rosbag2 folder ``bag``."""
    ts = _typestore()
    stamps = seq.reader.index.timestamps_ns if seq.reader.index is not None else None
    period = int(np.median(np.diff(stamps))) if stamps is not None and len(stamps) > 1 else 100_000_000
    build = _Messages(ts, box_lifetime_ns=period * 3 // 2)
    staging = bag.with_name(f".{bag.name}.partial")  # rosbags names the MCAP after the folder
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    tmp = staging / bag.name
    n = 0
    try:
        n = _write_bag(seq, tmp, ts, build)
        for storage in tmp.glob("*.mcap"):  # rosbags' writer records no CRCs (0)
            try:
                seal_crcs(storage)
            except ChunkError as e:
                raise FormatError(f"{storage}: {e}") from None
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    tmp.rename(bag)  # a bag folder appears only once its metadata.yaml is written
    staging.rmdir()
    return n


def _write_bag(seq, tmp: Path, ts, build: _Messages) -> int:
    n = 0
    with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {
            POINTS: (w.add_connection(POINTS, "sensor_msgs/msg/PointCloud2", typestore=ts), build.points),
            TF: (w.add_connection(TF, "tf2_msgs/msg/TFMessage", typestore=ts), build.tf),
            BOXES: (w.add_connection(BOXES, "visualization_msgs/msg/MarkerArray", typestore=ts),
                    build.boxes),
            OBJECTS: (w.add_connection(OBJECTS, "std_msgs/msg/String", typestore=ts), build.objects),
        }
        for frame in seq:
            for conn, make in conns.values():
                w.write(conn, frame.timestamp_ns, make(frame))
            n += 1
    return n


def export_dataset(dataset: Path, out: Path, on_sequence: Callable[[str], None] | None = None) -> list[Path]:
    """``skyscan export ros2``: one bag folder per sequence under ``out``."""
    from skyscan.api import Dataset

    out = Path(out)
    with Dataset(dataset) as ds:
        taken = [s.id for s in ds if (out / s.id).exists()]
        if taken:
            raise DatasetExistsError(f"{out / taken[0]}: exists; export into an empty folder")
        out.mkdir(parents=True, exist_ok=True)
        bags = []
        for seq in ds:
            export_sequence(seq, out / seq.id)
            bags.append(out / seq.id)
            if on_sequence:
                on_sequence(seq.id)
    return bags


class _Poses:
    """World <- sensor poses from a bag's TF messages, looked up by time."""

    def __init__(self):
        self._by_child: dict[str, tuple[list[int], list[np.ndarray]]] = {}

    def add(self, msg) -> None:
        for tr in msg.transforms:
            ns = int(tr.header.stamp.sec) * 1_000_000_000 + int(tr.header.stamp.nanosec)
            q, p = tr.transform.rotation, tr.transform.translation
            pose = np.eye(4)
            pose[:3, :3] = matrix_from_quat((q.x, q.y, q.z, q.w))
            pose[:3, 3] = (p.x, p.y, p.z)
            times, poses = self._by_child.setdefault(tr.child_frame_id, ([], []))
            k = bisect.bisect_right(times, ns)
            times.insert(k, ns)
            poses.insert(k, pose)

    def at(self, frame_id: str, ns: int) -> np.ndarray:
        """The latest pose of ``frame_id`` at or before ``ns`` (the first one before any)."""
        if frame_id not in self._by_child:
            return np.eye(4)
        times, poses = self._by_child[frame_id]
        return poses[max(bisect.bisect_right(times, ns) - 1, 0)]


def bag_dirs(path: Path) -> list[Path]:
    """``path`` itself if it is a rosbag2 folder, else the rosbag2 folders directly inside it."""
    path = Path(path)
    if (path / "metadata.yaml").is_file():
        return [path]
    if not path.is_dir():
        raise FormatError(f"{path}: no such rosbag2 folder")
    bags = sorted(p for p in path.iterdir() if (p / "metadata.yaml").is_file())
    if not bags:
        raise FormatError(f"{path}: not a rosbag2 folder (no metadata.yaml) and holds none")
    return bags


def _cloud_connections(reader, bag: Path, topic: str) -> list:
    clouds = [c for c in reader.connections if c.topic == topic]
    if not clouds:
        topics = sorted({c.topic for c in reader.connections})
        raise FormatError(f"{bag}: no topic {topic!r} (topics: {', '.join(topics)})")
    bad = [c.msgtype for c in clouds if c.msgtype != "sensor_msgs/msg/PointCloud2"]
    if bad:
        raise FormatError(f"{bag}: topic {topic} carries {bad[0]}, not sensor_msgs/msg/PointCloud2")
    return clouds


def _reader(bag: Path) -> AnyReader:
    try:
        reader = AnyReader([bag], default_typestore=_typestore())
        reader.open()
    except Exception as e:  # rosbags raises its own error types for foreign or broken bags
        raise FormatError(f"{bag}: not a readable rosbag2 ({type(e).__name__}: {e})") from None
    return reader


def check_bag(bag: Path, topic: str) -> None:
    """Raise :class:`FormatError` unless ``bag`` opens and carries clouds on ``topic``."""
    reader = _reader(bag)
    try:
        if not sum(c.msgcount for c in _cloud_connections(reader, bag, topic)):
            raise FormatError(f"{bag}: no messages on {topic}")
    finally:
        reader.close()


def _messages(reader: AnyReader, bag: Path, connections: list, what: str) -> Iterator:
    """The messages of ``connections``, deserialized; a chunk or a message that does not read is
    one :class:`FormatError` naming the bag and the message (rosbags raises its own types)."""
    it = reader.messages(connections=connections)
    n = 0
    while True:
        try:
            item = next(it, None)
            if item is None:
                return
            conn, _, raw = item
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as e:
            raise FormatError(f"{bag}: {what}: message {n + 1} does not read ({type(e).__name__}: "
                              f"{e})") from None
        n += 1
        yield msg


def iter_bag_frames(bag: Path, topic: str) -> Iterator[Frame]:
    """The clouds on ``topic`` of one bag as frames, streamed in the bag's order."""
    reader = _reader(bag)
    try:
        clouds = _cloud_connections(reader, bag, topic)
        poses = _Poses()
        tf = [c for c in reader.connections if c.topic in ("/tf", "/tf_static")]
        for msg in _messages(reader, bag, tf, "/tf") if tf else ():  # [] would mean all
            poses.add(msg)
        last = -1
        for msg in _messages(reader, bag, clouds, topic):
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            if stamp <= last:
                raise FormatError(f"{bag}: {topic}: cloud stamped {stamp} ns after one stamped "
                                  f"{last} ns; stamps must increase")
            last = stamp
            try:
                yield frame_from_cloud(msg, poses.at(msg.header.frame_id, stamp))
            except ValueError as e:
                raise FormatError(f"{bag}: {topic} at {stamp} ns: {e}") from None
    finally:
        reader.close()


def import_bags(path: Path, topic: str, out: Path, sensor: str = "unknown",
                on_sequence: Callable[[str], None] | None = None, overwrite: bool = False):
    """``skyscan import ros2``: the clouds on ``topic`` of each bag as one unlabelled sequence."""
    bags = bag_dirs(path)
    for b in bags:  # every problem we can see is reported before anything is written
        check_bag(b, topic)
    datasheet = {
        "what": f"A real recording: the sensor_msgs/PointCloud2 messages on {topic} of "
                f"{len(bags)} ROS 2 bag(s), one sequence per bag.",
        "how": "Imported by skyscan import ros2 (rosbags); sensor pose from /tf where present.",
        "limits": "Unlabelled (instance and class_id are 0, no object labels); intensity as "
                  "recorded (integer fields scaled to [0, 1]); points with non-finite x, y or z "
                  "dropped.",
    }
    seqs = ((sequence_id(b.name), iter_bag_frames(b, topic)) for b in bags)
    return write_recording(out, seqs, source={"format": "ros2", "source": str(path), "topic": topic},
                           sensor=sensor, generator="skyscan.bench.interop.ros2",
                           datasheet=datasheet, on_sequence=on_sequence, overwrite=overwrite)
