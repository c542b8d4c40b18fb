"""The boxes message is the SceneUpdate the Foxglove schema describes, field for field.

The reference builds every message with its constructor, the way the schema's documentation shows
it; the encoder copies per-class templates and sets the rest. The bytes must be the same, for
zero-valued fields too (proto3 leaves them out, but an empty sub-message still counts as set).
"""

from __future__ import annotations

import numpy as np
import pytest
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.KeyValuePair_pb2 import KeyValuePair
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.duration_pb2 import Duration
from google.protobuf.timestamp_pb2 import Timestamp

from skyscan.format.codec import encode_boxes
from skyscan.format.topics import SENSOR_FRAME
from skyscan.frame import ObjectLabel
from skyscan.taxonomy import CLASSES, class_by_id


def _reference(objects, t_ns: int, lifetime_ns: int) -> bytes:
    out = SceneUpdate()
    for o in objects:
        cls = class_by_id(o.class_id)
        r, g, b, a = cls.color
        cx, cy, cz = o.center
        sx, sy, sz = o.size
        qx, qy, qz, qw = o.orientation
        out.entities.append(SceneEntity(
            timestamp=Timestamp(seconds=t_ns // 10**9, nanos=t_ns % 10**9),
            frame_id=SENSOR_FRAME, id=str(o.track_id),
            lifetime=Duration(seconds=lifetime_ns // 10**9, nanos=lifetime_ns % 10**9),
            frame_locked=False,
            metadata=[KeyValuePair(key="class", value=cls.name),
                      KeyValuePair(key="num_points", value=str(o.num_points)),
                      KeyValuePair(key="visible", value="true" if o.visible else "false")],
            cubes=[CubePrimitive(pose=Pose(position=Vector3(x=cx, y=cy, z=cz),
                                           orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
                                 size=Vector3(x=sx, y=sy, z=sz), color=Color(r=r, g=g, b=b, a=a))],
            texts=[TextPrimitive(pose=Pose(position=Vector3(x=cx, y=cy, z=cz + sz / 2 + 0.3),
                                           orientation=Quaternion(x=0, y=0, z=0, w=1)),
                                 billboard=True, font_size=14, scale_invariant=True,
                                 color=Color(r=1, g=1, b=1, a=1), text=f"{cls.name} #{o.track_id}")]))
    return out.SerializeToString()


def _label(rng, class_id: int, zero: bool = False) -> ObjectLabel:
    if zero:  # every number zero: the sub-messages are empty, but still there
        return ObjectLabel(track_id=0, class_id=class_id, center=(0.0, 0.0, 0.0), size=(0.0, 0.0, 0.0),
                           orientation=(0.0, 0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), t_offset_ns=0,
                           num_points=0, visible=False)
    return ObjectLabel(track_id=int(rng.integers(1, 10**7)), class_id=class_id,
                       center=tuple(float(v) for v in rng.normal(0, 20, 3)),
                       size=tuple(float(v) for v in rng.uniform(0.1, 9, 3)),
                       orientation=tuple(float(v) for v in rng.normal(size=4)), velocity=(0.0, 0.0, 0.0),
                       t_offset_ns=int(rng.integers(0, 10**8)), num_points=int(rng.integers(0, 900)),
                       visible=bool(rng.random() < 0.7))


@pytest.mark.parametrize("t_ns,lifetime_ns", [(1_700_000_000_123_456_789, 150_000_000), (0, 0),
                                              (999, 2_000_000_000), (5_000_000_000, 1)])
def test_the_boxes_are_the_constructors_bytes(t_ns, lifetime_ns):
    rng = np.random.default_rng(t_ns % 1000 + lifetime_ns % 997)
    ids = [c.id for c in CLASSES if c.id > 0]
    for n in (0, 1, 6, 20):
        objects = tuple(_label(rng, int(rng.choice(ids))) for _ in range(n))
        assert encode_boxes(objects, t_ns, lifetime_ns) == _reference(objects, t_ns, lifetime_ns)
    zeros = tuple(_label(rng, c, zero=True) for c in ids[:3])
    assert encode_boxes(zeros, t_ns, lifetime_ns) == _reference(zeros, t_ns, lifetime_ns)


def test_a_frame_does_not_leak_into_the_next():
    # the per-class templates are copied, never changed: a later frame carries nothing of an
    # earlier one's objects
    rng = np.random.default_rng(1)
    first = tuple(_label(rng, 1) for _ in range(3))
    encode_boxes(first, 10, 5)
    second = (_label(rng, 1, zero=True),)
    assert encode_boxes(second, 10, 5) == _reference(second, 10, 5)
