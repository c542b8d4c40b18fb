"""Format 1.1's ``return`` point field, and 1.0 point clouds read by the 1.1 decoder."""

from __future__ import annotations

import numpy as np
import pytest
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField as F
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

from skyscan.format.codec import decode_points, encode_points
from skyscan.frame import Points

from conftest import make_points

# the 1.0 layout as the README states it: x y z intensity @0,4,8,12, t_offset_ns @16, instance @20,
# ring @24, class_id @26, stride 28
_V10 = [("x", 0, F.FLOAT32), ("y", 4, F.FLOAT32), ("z", 8, F.FLOAT32), ("intensity", 12, F.FLOAT32),
        ("t_offset_ns", 16, F.UINT32), ("instance", 20, F.UINT32), ("ring", 24, F.UINT16),
        ("class_id", 26, F.UINT8)]


def _pack_by_hand(p: Points, stride: int, fields: list) -> bytes:
    """Bytes of ``p`` per ``fields`` (name, offset, type), written one column at a time."""
    buf = np.zeros((len(p), stride), np.uint8)
    cols = {"x": p.xyz[:, 0], "y": p.xyz[:, 1], "z": p.xyz[:, 2], "intensity": p.intensity,
            "t_offset_ns": p.t_offset_ns, "instance": p.instance, "ring": p.ring, "class_id": p.class_id,
            "return": p.return_id}
    for name, off, _ in fields:
        col = np.ascontiguousarray(cols.get(name, np.full(len(p), 7, np.uint32)))
        raw = col.view(np.uint8).reshape(len(p), -1)
        buf[:, off:off + raw.shape[1]] = raw
    return buf.tobytes()


def _cloud(data: bytes, stride: int, fields: list) -> bytes:
    return PointCloud(point_stride=stride, data=data,
                      fields=[F(name=n, offset=o, type=t) for n, o, t in fields]).SerializeToString()


def test_return_is_byte_27_of_each_point():
    p = make_points(np.random.default_rng(0), 50)
    ret = (np.arange(50) % 3 == 0).astype(np.uint8)
    p = Points(p.xyz, p.intensity, p.ring, p.t_offset_ns, p.instance, p.class_id, ret)
    msg = PointCloud()
    msg.ParseFromString(encode_points(p, 0))
    assert msg.point_stride == 28
    assert ("return", 27, F.UINT8) in [(f.name, f.offset, f.type) for f in msg.fields]
    np.testing.assert_array_equal(np.frombuffer(msg.data, np.uint8).reshape(50, 28)[:, 27], ret)
    assert decode_points(msg.SerializeToString()).equals(p)


def test_a_format_1_0_cloud_reads_with_every_return_0():
    p = make_points(np.random.default_rng(1), 40)
    got = decode_points(_cloud(_pack_by_hand(p, 28, _V10), 28, _V10))
    assert got.equals(p) and got.return_id.dtype == np.uint8 and not got.return_id.any()


def test_fields_of_a_later_minor_version_are_ignored():
    p = make_points(np.random.default_rng(2), 30)
    p = Points(p.xyz, p.intensity, p.ring, p.t_offset_ns, p.instance, p.class_id, np.ones(30, np.uint8))
    fields = _V10 + [("return", 27, F.UINT8), ("ambient", 28, F.UINT32)]
    assert decode_points(_cloud(_pack_by_hand(p, 32, fields), 32, fields)).equals(p)


def test_a_missing_or_moved_field_is_refused():
    p = make_points(np.random.default_rng(3), 5)
    no_ring = [f for f in _V10 if f[0] != "ring"]
    with pytest.raises(ValueError, match="format v1 needs"):
        decode_points(_cloud(_pack_by_hand(p, 28, no_ring), 28, no_ring))
    moved = _V10 + [("return", 24, F.UINT8)]
    with pytest.raises(ValueError, match="'return' is at offset 24"):
        decode_points(_cloud(_pack_by_hand(p, 28, _V10), 28, moved))


def test_points_without_return_default_to_0_and_a_bad_dtype_is_refused():
    p = make_points(np.random.default_rng(4), 6)
    assert p.return_id.dtype == np.uint8 and p.return_id.tolist() == [0] * 6
    assert Points.empty().return_id.shape == (0,)
    with pytest.raises(TypeError, match="return_id must have dtype uint8"):
        Points(p.xyz, p.intensity, p.ring, p.t_offset_ns, p.instance, p.class_id, np.zeros(6, np.int64))
