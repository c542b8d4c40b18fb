"""Encode frames into the messages of format 1.1, and decode them back (1.0 too).

Pure functions over bytes: no files here (see :mod:`.writer` and :mod:`.reader`).
"""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np

try:  # ~10x faster than json.loads on a frame's labels (equal results); they dominate decoding
    from orjson import loads as _loads
except ImportError:  # a platform without an orjson wheel: the standard library, slower
    _loads = json.loads
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.KeyValuePair_pb2 import KeyValuePair
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.duration_pb2 import Duration
from google.protobuf.timestamp_pb2 import Timestamp

from ..frame import ObjectLabel, Points
from ..rotations import pose_from_quat, quat_from_matrix
from ..taxonomy import class_by_id
from .topics import POINT_DTYPE, POINT_LAYOUT, POINT_LAYOUT_1_0, POINT_STRIDE, SENSOR_FRAME, WORLD_FRAME

_FIELDS = [PackedElementField(name=n, offset=o, type=t) for n, _, o, t in POINT_LAYOUT]
_LAYOUT_1_0 = [(n, o, t) for n, _, o, t in POINT_LAYOUT_1_0]


def _timestamp(ns: int) -> Timestamp:
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _duration(ns: int) -> Duration:
    return Duration(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _identity_pose() -> Pose:
    return Pose(position=Vector3(x=0, y=0, z=0), orientation=Quaternion(x=0, y=0, z=0, w=1))


def encode_points(points: Points, timestamp_ns: int) -> bytes:
    """A ``foxglove.PointCloud`` holding every field of ``points`` packed per :data:`POINT_LAYOUT`."""
    packed = np.zeros(len(points), dtype=POINT_DTYPE)
    for name in POINT_DTYPE.names:
        packed[name] = getattr(points, name)
    msg = PointCloud(
        timestamp=_timestamp(timestamp_ns),
        frame_id=SENSOR_FRAME,
        pose=_identity_pose(),
        point_stride=POINT_STRIDE,
        fields=_FIELDS,
        data=packed.tobytes(),
    )
    return msg.SerializeToString()


def decode_points(data: bytes) -> Points:
    """Points from a ``foxglove.PointCloud`` of format 1.x.

    Format 1.0's fields must all be there, at 1.0's offsets and types; ``return`` (1.1) is read
    where present and is 0 where not (a 1.0 file); fields a later 1.x adds are ignored. Every
    array is a C-contiguous copy, independent of ``data``.
    """
    msg = PointCloud()
    msg.ParseFromString(data)
    dtype = _point_dtype(msg)
    raw = msg.data
    if len(raw) % msg.point_stride:
        raise ValueError(f"point data is {len(raw)} bytes, not a multiple of the stride {msg.point_stride}")
    packed = np.frombuffer(raw, dtype=dtype)
    # x, y and z one by one: numpy copies a strided (N, 3) block ~4x slower than three columns
    xyz = np.empty((len(packed), 3), np.float32)
    for k, axis in enumerate("xyz"):
        xyz[:, k] = packed[axis]
    fields = {name: packed[name].copy() for name in dtype.names[3:]}
    if "return_id" not in fields:  # a format 1.0 file: every point the strongest return
        fields["return_id"] = np.zeros(len(packed), np.uint8)
    # every array has its field's dtype and shape by construction (_point_dtype's record)
    return Points._unchecked(xyz=xyz, **fields)


#: (point stride, fields message, dtype) of point layouts already checked, newest last: files of
#: one writer all carry the same fields, so comparing with a checked copy replaces the checks.
_CHECKED_LAYOUTS: list[tuple[int, PointCloud, np.dtype]] = []


def _point_dtype(msg: PointCloud) -> np.dtype:
    """The numpy record of ``msg``'s packed points: x, y, z, then every other :class:`Points`
    field (``return_id`` only where the message has ``return``); ValueError if the fields are not
    format 1.x's."""
    stride = msg.point_stride
    for known_stride, known, dtype in _CHECKED_LAYOUTS:
        if stride == known_stride and msg.fields == known.fields:
            return dtype
    if stride < POINT_STRIDE:
        raise ValueError(f"point_stride is {stride}, format v1 has at least {POINT_STRIDE}")
    got = {f.name: (f.offset, f.type) for f in msg.fields}
    missing = [(n, o, t) for n, o, t in _LAYOUT_1_0 if got.get(n) != (o, t)]
    if missing:
        raise ValueError(f"point fields are {sorted((n, o, t) for n, (o, t) in got.items())}, format "
                         f"v1 needs {_LAYOUT_1_0}")
    ret = got.get("return")
    if ret is not None and ret != (27, PackedElementField.UINT8):
        raise ValueError(f"point field 'return' is at offset {ret[0]} with type {ret[1]}, format 1.1 has "
                         f"offset 27, UINT8")
    names = [n for n in POINT_DTYPE.names if n != "xyz" and (n != "return_id" or ret is not None)]
    dtype = np.dtype({"names": ["x", "y", "z", *names],
                      "formats": ["<f4"] * 3 + [POINT_DTYPE.fields[n][0] for n in names],
                      "offsets": [0, 4, 8] + [POINT_DTYPE.fields[n][1] for n in names],
                      "itemsize": stride})
    known = PointCloud()
    known.fields.extend(msg.fields)
    _CHECKED_LAYOUTS.append((stride, known, dtype))
    del _CHECKED_LAYOUTS[:-4]
    return dtype


def encode_tf(sensor_pose: np.ndarray, timestamp_ns: int) -> bytes:
    """A ``foxglove.FrameTransform`` world -> lidar from a 4x4 world <- sensor pose."""
    pose = np.asarray(sensor_pose, dtype=np.float64)
    qx, qy, qz, qw = quat_from_matrix(pose[:3, :3])
    t = pose[:3, 3]
    msg = FrameTransform(
        timestamp=_timestamp(timestamp_ns),
        parent_frame_id=WORLD_FRAME,
        child_frame_id=SENSOR_FRAME,
        translation=Vector3(x=float(t[0]), y=float(t[1]), z=float(t[2])),
        rotation=Quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw)),
    )
    return msg.SerializeToString()


def decode_tf(data: bytes) -> np.ndarray:
    """The 4x4 world <- sensor pose from a ``foxglove.FrameTransform``."""
    msg = FrameTransform()
    msg.ParseFromString(data)
    q, t = msg.rotation, msg.translation
    return pose_from_quat((q.x, q.y, q.z, q.w), (t.x, t.y, t.z))


def encode_boxes(objects: tuple[ObjectLabel, ...], timestamp_ns: int, lifetime_ns: int) -> bytes:
    """A ``foxglove.SceneUpdate`` with one cube per object, entity id = track id.

    ``lifetime_ns`` makes a box vanish once its track stops being updated (0 = forever). Each
    entity starts as a copy of its class's template (the fields that do not change from frame to
    frame), and only the rest is set: about 4x faster than building every sub-message anew, and
    the same bytes (``tests/test_codec_boxes.py``).
    """
    update = SceneUpdate()
    seconds, nanos = timestamp_ns // 1_000_000_000, timestamp_ns % 1_000_000_000
    for obj in objects:
        e = update.entities.add()
        e.CopyFrom(_entity_template(obj.class_id, lifetime_ns))
        e.timestamp.seconds, e.timestamp.nanos = seconds, nanos
        e.id = str(obj.track_id)
        e.metadata[1].value = str(obj.num_points)
        e.metadata[2].value = str(obj.visible).lower()
        cube = e.cubes[0]
        cx, cy, cz = obj.center
        p, q, size = cube.pose.position, cube.pose.orientation, cube.size
        p.x, p.y, p.z = cx, cy, cz
        q.x, q.y, q.z, q.w = obj.orientation
        size.x, size.y, size.z = obj.size
        text = e.texts[0]
        tp = text.pose.position
        tp.x, tp.y, tp.z = cx, cy, cz + obj.size[2] / 2 + 0.3
        text.text = f"{class_by_id(obj.class_id).name} #{obj.track_id}"
    return update.SerializeToString()


@lru_cache(maxsize=256)
def _entity_template(class_id: int, lifetime_ns: int) -> SceneEntity:
    """A class's box entity with everything but the object's own fields set."""
    cls = class_by_id(class_id)
    r, g, b, a = cls.color
    return SceneEntity(
        frame_id=SENSOR_FRAME,
        lifetime=_duration(lifetime_ns),
        frame_locked=False,
        metadata=[KeyValuePair(key="class", value=cls.name), KeyValuePair(key="num_points", value=""),
                  KeyValuePair(key="visible", value="")],
        cubes=[CubePrimitive(pose=Pose(position=Vector3(), orientation=Quaternion()), size=Vector3(),
                             color=Color(r=r, g=g, b=b, a=a))],
        texts=[TextPrimitive(pose=Pose(position=Vector3(), orientation=Quaternion(x=0, y=0, z=0, w=1)),
                             billboard=True, font_size=14, scale_invariant=True,
                             color=Color(r=1, g=1, b=1, a=1))],
    )


def encode_objects(objects: tuple[ObjectLabel, ...], timestamp_ns: int) -> bytes:
    """The ``skyscan.ObjectLabels`` JSON message of a frame."""
    doc = {"timestamp_ns": int(timestamp_ns), "frame_id": SENSOR_FRAME,
           "objects": [o.to_json() for o in objects]}
    return json.dumps(doc, separators=(",", ":")).encode()


def decode_objects(data: bytes) -> tuple[ObjectLabel, ...]:
    """Object labels from a ``skyscan.ObjectLabels`` JSON message."""
    doc = _loads(data if _loads is not json.loads else bytes(data))  # orjson reads a view itself
    return tuple(map(ObjectLabel.from_json, doc["objects"]))
