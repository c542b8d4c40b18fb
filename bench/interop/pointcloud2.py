"""``sensor_msgs/PointCloud2`` to and from skyscan's points, field by field.

A cloud's fields are read by name, offset and datatype (any layout, either byte order, organized or
not); skyscan's own layout is written as :data:`skyscan.format.topics.POINT_LAYOUT`.
"""

from __future__ import annotations

import numpy as np

from skyscan.format.topics import POINT_DTYPE
from skyscan.frame import Frame, Points

from .recording import unlabelled_points

#: numpy dtype -> sensor_msgs/PointField datatype, and back
DTYPE_CODE = {"<f4": 7, "<f8": 8, "<u4": 6, "<i4": 5, "<u2": 4, "<i2": 3, "u1": 2, "i1": 1}
CODE_DTYPE = {7: "f4", 8: "f8", 6: "u4", 5: "i4", 4: "u2", 3: "i2", 2: "u1", 1: "i1"}


def pack_points(points: Points) -> np.ndarray:
    """Every field of ``points`` in skyscan's packed layout, as uint8 bytes (N * 28,)."""
    packed = np.zeros(len(points), dtype=POINT_DTYPE)
    for name in POINT_DTYPE.names:
        packed[name] = getattr(points, name)
    return np.frombuffer(packed.tobytes(), np.uint8)


def cloud_fields(msg) -> dict[str, np.ndarray]:
    """Every field of a ``sensor_msgs/PointCloud2`` as a flat array, in point order."""
    if msg.point_step <= 0:
        raise ValueError(f"point_step is {msg.point_step}")
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in msg.fields:
        if f.datatype not in CODE_DTYPE:
            raise ValueError(f"field {f.name!r} has unknown datatype {f.datatype}")
        names.append(f.name)
        base = order + CODE_DTYPE[f.datatype]
        formats.append((base, (f.count,)) if f.count > 1 else base)
        offsets.append(f.offset)
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets,
                      "itemsize": msg.point_step})
    data = np.asarray(msg.data, dtype=np.uint8)
    rows = data[: msg.height * msg.row_step].reshape(msg.height, msg.row_step)
    packed = np.ascontiguousarray(rows[:, : msg.width * msg.point_step]).reshape(-1).view(dtype)
    return {n: packed[n] for n in names}


def _intensity(fields: dict[str, np.ndarray], n: int) -> np.ndarray:
    """Intensity as float32; integer fields are scaled to [0, 1] by their type's maximum."""
    v = fields.get("intensity")
    if v is None:
        return np.zeros(n, np.float32)
    if np.issubdtype(v.dtype, np.integer):
        return v.astype(np.float32) / np.float32(np.iinfo(v.dtype).max)
    return v.astype(np.float32)


def _t_offset_ns(fields: dict[str, np.ndarray], stamp_ns: int, n: int) -> np.ndarray:
    """Firing time after the sweep start, from the field names drivers use.

    ``t_offset_ns`` (skyscan), ``t`` (Ouster, uint32 ns), ``time`` (velodyne_pointcloud, float32 s
    after the first firing) or ``timestamp`` (float64 s, absolute): whichever comes first.
    """
    if "t_offset_ns" in fields:
        return fields["t_offset_ns"].astype(np.int64)
    if "t" in fields:
        return fields["t"].astype(np.int64)
    if "time" in fields:
        return np.round(fields["time"].astype(np.float64) * 1e9).astype(np.int64)
    if "timestamp" in fields:
        return np.round(fields["timestamp"].astype(np.float64) * 1e9).astype(np.int64) - stamp_ns
    return np.zeros(n, np.int64)


def frame_from_cloud(msg, pose: np.ndarray) -> Frame:
    """A :class:`Frame` from one ``sensor_msgs/PointCloud2``; points with a non-finite x, y or z
    (an organized cloud's missing returns) are dropped."""
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    fields = cloud_fields(msg)
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise ValueError(f"cloud has no field {missing[0]!r} (fields: {', '.join(fields)})")
    xyz = np.stack([fields[c].astype(np.float64) for c in "xyz"], axis=1)
    n = len(xyz)
    keep = np.isfinite(xyz).all(axis=1)
    t = np.clip(_t_offset_ns(fields, stamp, n), 0, np.iinfo(np.uint32).max)
    ring = fields["ring"] if "ring" in fields else np.zeros(n, np.uint16)
    pts = unlabelled_points(xyz[keep], _intensity(fields, n)[keep], ring[keep], t[keep])
    return Frame(timestamp_ns=stamp, sensor_pose=pose, points=pts)
