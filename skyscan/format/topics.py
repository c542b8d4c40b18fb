"""Topics, schemas and the packed point layout of format version 1."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.descriptor_pb2 import FileDescriptorSet

POINTS_TOPIC = "/lidar/points"
BOXES_TOPIC = "/labels/boxes"
OBJECTS_TOPIC = "/labels/objects"
TF_TOPIC = "/tf"
REQUIRED_TOPICS = (POINTS_TOPIC, BOXES_TOPIC, OBJECTS_TOPIC, TF_TOPIC)

WORLD_FRAME = "world"
SENSOR_FRAME = "lidar"

METADATA_NAME = "skyscan"
CONFIG_ATTACHMENT = "config.yaml"

OBJECT_LABELS_SCHEMA = "skyscan.ObjectLabels"

#: Packed layout of one point on ``/lidar/points``: (field, numpy dtype, byte offset, Foxglove type).
#: 4-byte fields first so every one is aligned; one pad byte makes the stride 28.
POINT_LAYOUT: tuple[tuple[str, str, int, int], ...] = (
    ("x", "<f4", 0, PackedElementField.FLOAT32),
    ("y", "<f4", 4, PackedElementField.FLOAT32),
    ("z", "<f4", 8, PackedElementField.FLOAT32),
    ("intensity", "<f4", 12, PackedElementField.FLOAT32),
    ("t_offset_ns", "<u4", 16, PackedElementField.UINT32),
    ("instance", "<u4", 20, PackedElementField.UINT32),
    ("ring", "<u2", 24, PackedElementField.UINT16),
    ("class_id", "u1", 26, PackedElementField.UINT8),
)
POINT_STRIDE = 28

#: The same layout as one numpy record; ``xyz`` overlays x, y, z as a (3,) sub-array.
POINT_DTYPE = np.dtype(
    {
        "names": ["xyz", "intensity", "t_offset_ns", "instance", "ring", "class_id"],
        "formats": [("<f4", (3,)), "<f4", "<u4", "<u4", "<u2", "u1"],
        "offsets": [0, 12, 16, 20, 24, 26],
        "itemsize": POINT_STRIDE,
    }
)

OBJECT_LABELS_JSONSCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": OBJECT_LABELS_SCHEMA,
    "description": "Ground-truth object labels of one frame, in the sensor frame (see skyscan.frame).",
    "type": "object",
    "required": ["timestamp_ns", "frame_id", "objects"],
    "properties": {
        "timestamp_ns": {"type": "integer", "description": "sweep start, ns"},
        "frame_id": {"type": "string"},
        "objects": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["track_id", "class_id", "class", "center", "size", "orientation",
                             "velocity", "t_offset_ns", "num_points", "visible"],
                "properties": {
                    "track_id": {"type": "integer", "minimum": 1},
                    "class_id": {"type": "integer", "minimum": 0, "maximum": 255},
                    "class": {"type": "string"},
                    "center": {"type": "array", "items": {"type": "number"}, "minItems": 3,
                               "maxItems": 3,
                               "description": "box centre, m, sensor frame, where the object is at "
                                              "its label time (t_offset_ns)"},
                    "size": {"type": "array", "items": {"type": "number"}, "minItems": 3,
                             "maxItems": 3, "description": "m"},
                    "orientation": {"type": "array", "items": {"type": "number"}, "minItems": 4,
                                    "maxItems": 4,
                                    "description": "quaternion x, y, z, w rotating box axes into "
                                                   "the sensor frame, at the label time"},
                    "velocity": {"type": "array", "items": {"type": "number"}, "minItems": 3,
                                 "maxItems": 3, "description": "m/s, sensor frame, at the label time"},
                    "t_offset_ns": {"type": "integer", "minimum": 0,
                                    "description": "label time, ns after the sweep start "
                                                   "(timestamp_ns): the median firing time of the "
                                                   "object's points, or mid-sweep when it has none. "
                                                   "A moving object's center is where it was then; "
                                                   "a viewer drawing the box at timestamp_ns shows "
                                                   "it there"},
                    "num_points": {"type": "integer", "minimum": 0},
                    "visible": {"type": "boolean"},
                },
            },
        },
    },
}


@lru_cache(maxsize=None)
def file_descriptor_set(message_class) -> bytes:
    """The serialized FileDescriptorSet of ``message_class`` and its imports (MCAP protobuf schema)."""
    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(fd) -> None:
        for dep in fd.dependencies:
            if dep.name not in seen:
                seen.add(dep.name)
                add(dep)
        fd.CopyToProto(fds.file.add())

    add(message_class.DESCRIPTOR.file)
    return fds.SerializeToString()


PROTO_SCHEMAS = {
    POINTS_TOPIC: PointCloud,
    BOXES_TOPIC: SceneUpdate,
    TF_TOPIC: FrameTransform,
}
