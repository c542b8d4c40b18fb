"""The in-memory data contract between the format, generators, methods and metrics.

Methods and metrics never see MCAP; they see these objects. Every field is documented here, once.

Frames of reference
-------------------
``sensor``
    The LiDAR's own frame: origin at the optical centre, x forward (azimuth 0), y left, z up along
    the spin axis. Points and object labels of a frame are in this frame.
``world``
    A fixed frame of the scene; the ground, where present, is the plane z = ``-mount height``
    in an untilted mount. ``Frame.sensor_pose`` maps sensor coordinates to world coordinates.

Times are integer nanoseconds. A frame's ``timestamp_ns`` is the start of its sweep; each point's
``t_offset_ns`` is its firing time after that start. An object's label refers to its *label time*,
``ObjectLabel.t_offset_ns`` after the sweep start (the median firing time of its points).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import itemgetter

import numpy as np

#: Per-point arrays of :class:`Points`: name -> (dtype, trailing shape, unit, meaning).
POINT_FIELDS: dict[str, tuple[np.dtype, tuple[int, ...], str, str]] = {
    "xyz": (np.dtype(np.float32), (3,), "m", "position in the sensor frame"),
    "intensity": (np.dtype(np.float32), (), "1", "return strength as apparent reflectivity in [0, 1]"),
    "ring": (np.dtype(np.uint16), (), "-", "laser index (0 .. lasers-1, the calibration's laser_id)"),
    "t_offset_ns": (np.dtype(np.uint32), (), "ns", "firing time after the sweep start"),
    "instance": (np.dtype(np.uint32), (), "-", "ground-truth object (its track id); 0 = no object"),
    "class_id": (np.dtype(np.uint8), (), "-", "ground-truth class (skyscan.taxonomy); 0 = none"),
    "return_id": (np.dtype(np.uint8), (), "-",
                  "which return of its firing (format field `return`): 0 = the strongest (the only "
                  "one in single-return mode), 1 = the last (dual-return mode)"),
}

#: Fields a :class:`Points` may be built without; they default to zeros (format 1.0 has none).
OPTIONAL_POINT_FIELDS: tuple[str, ...] = ("return_id",)


def _check_array(name: str, value: np.ndarray, n: int | None) -> int:
    dtype, tail, _, _ = POINT_FIELDS[name]
    if not isinstance(value, np.ndarray):
        raise TypeError(f"Points.{name} must be a numpy array, got {type(value).__name__}")
    if value.dtype != dtype:
        raise TypeError(f"Points.{name} must have dtype {dtype}, got {value.dtype}")
    if value.ndim != 1 + len(tail) or value.shape[1:] != tail:
        want = "(N, " + ", ".join(map(str, tail)) + ")" if tail else "(N,)"
        raise ValueError(f"Points.{name} must have shape {want}, got {value.shape}")
    if n is not None and value.shape[0] != n:
        raise ValueError(f"Points.{name} has {value.shape[0]} rows, xyz has {n}")
    return value.shape[0]


@dataclass(frozen=True, eq=False)
class Points:
    """The points of one sweep, column-wise; see :data:`POINT_FIELDS` for every field.

    Attributes
    ----------
    xyz : float32 (N, 3), m, sensor frame
    intensity : float32 (N,), apparent reflectivity in [0, 1]
    ring : uint16 (N,), laser index
    t_offset_ns : uint32 (N,), ns after the sweep start
    instance : uint32 (N,), track id of the object hit; 0 = none
    class_id : uint8 (N,), class of the object hit; 0 = none
    return_id : uint8 (N,), 0 = strongest return, 1 = last return of a dual-return firing;
        zeros when not given
    """

    xyz: np.ndarray
    intensity: np.ndarray
    ring: np.ndarray
    t_offset_ns: np.ndarray
    instance: np.ndarray
    class_id: np.ndarray
    return_id: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.return_id is None:
            n0 = self.xyz.shape[0] if isinstance(self.xyz, np.ndarray) and self.xyz.ndim else 0
            object.__setattr__(self, "return_id", np.zeros(n0, np.uint8))
        n = _check_array("xyz", self.xyz, None)
        for name in POINT_FIELDS:
            if name != "xyz":
                _check_array(name, getattr(self, name), n)

    @classmethod
    def _unchecked(cls, **fields: np.ndarray) -> "Points":
        """Points from arrays that are known to have every field's dtype and shape, all of them
        given (the format's decoder builds them so): the constructor's checks, which cost more
        than decoding a small sweep, skipped. Not for arrays from anywhere else."""
        points = object.__new__(cls)
        for name in POINT_FIELDS:
            object.__setattr__(points, name, fields[name])
        return points

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def __repr__(self) -> str:
        return f"Points({len(self)} points)"

    @classmethod
    def empty(cls) -> "Points":
        """A sweep with no returns."""
        return cls(**{k: np.zeros((0, *tail), dtype) for k, (dtype, tail, _, _) in POINT_FIELDS.items()})

    def select(self, mask: np.ndarray) -> "Points":
        """The points where ``mask`` (bool (N,) or an index array) holds."""
        return Points(**{k: getattr(self, k)[mask] for k in POINT_FIELDS})

    def equals(self, other: "Points") -> bool:
        """Field-by-field equality, dtypes included."""
        return all(
            getattr(self, k).dtype == getattr(other, k).dtype
            and np.array_equal(getattr(self, k), getattr(other, k))
            for k in POINT_FIELDS
        )


#: The keys of a label's JSON form, in :class:`ObjectLabel`'s field order.
_LABEL_KEYS = itemgetter("track_id", "class_id", "center", "size", "orientation", "velocity",
                         "t_offset_ns", "num_points", "visible")


@dataclass(frozen=True)
class ObjectLabel:
    """Ground truth for one object in one frame, in the sensor frame.

    Attributes
    ----------
    track_id : int
        Persistent over a sequence, > 0; equals the ``instance`` of the object's points.
    class_id : int
        Row of :mod:`skyscan.taxonomy`.
    center : tuple of 3 float, m
        Centre of the oriented box.
    size : tuple of 3 float, m
        Box extent along its own x, y, z axes.
    orientation : tuple of 4 float
        Unit quaternion (x, y, z, w) rotating box axes into the sensor frame.
    velocity : tuple of 3 float, m/s
        Linear velocity of the centre, sensor frame.
    t_offset_ns : int, ns
        The instant within the sweep that ``center`` and ``orientation`` refer to: the median firing
        time of the object's points, or the middle of the sweep when it has none.
    num_points : int
        Returns from this object in this frame.
    visible : bool
        Whether the object is seen at all (``num_points > 0``).
    """

    track_id: int
    class_id: int
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    velocity: tuple[float, float, float]
    t_offset_ns: int
    num_points: int
    visible: bool

    def to_json(self) -> dict:
        """The label as stored on the ``/labels/objects`` topic."""
        from .taxonomy import class_by_id

        return {
            "track_id": int(self.track_id),
            "class_id": int(self.class_id),
            "class": class_by_id(self.class_id).name,
            "center": [float(v) for v in self.center],
            "size": [float(v) for v in self.size],
            "orientation": [float(v) for v in self.orientation],
            "velocity": [float(v) for v in self.velocity],
            "t_offset_ns": int(self.t_offset_ns),
            "num_points": int(self.num_points),
            "visible": bool(self.visible),
        }

    @classmethod
    def from_json(cls, d: dict, _new=object.__new__, _set=object.__setattr__) -> "ObjectLabel":
        """The label from its ``/labels/objects`` form (:meth:`to_json`), every value converted; a
        vector of the wrong length is a ValueError."""
        track, cls_id, (cx, cy, cz), (sx, sy, sz), (qx, qy, qz, qw), (vx, vy, vz), t_offset, points, \
            visible = _LABEL_KEYS(d)
        label = _new(cls)
        # the generated __init__ only sets the fields (there is no __post_init__): setting them at
        # once is equal and faster, which counts at a dozen labels a frame
        _set(label, "__dict__", {
            "track_id": int(track), "class_id": int(cls_id), "center": (float(cx), float(cy), float(cz)),
            "size": (float(sx), float(sy), float(sz)),
            "orientation": (float(qx), float(qy), float(qz), float(qw)),
            "velocity": (float(vx), float(vy), float(vz)), "t_offset_ns": int(t_offset),
            "num_points": int(points), "visible": bool(visible)})
        return label


@dataclass(frozen=True, eq=False)
class Frame:
    """One sensor sweep.

    Attributes
    ----------
    timestamp_ns : int, ns
        Start of the sweep (the log time of every message of the frame).
    sensor_pose : float64 (4, 4)
        Homogeneous transform world <- sensor.
    points : Points
        Returns of the sweep, sensor frame.
    objects : tuple of ObjectLabel
        One label per object in the scene, seen or not.
    """

    timestamp_ns: int
    sensor_pose: np.ndarray
    points: Points
    objects: tuple[ObjectLabel, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        pose = np.asarray(self.sensor_pose)
        if pose.shape != (4, 4):
            raise ValueError(f"Frame.sensor_pose must be (4, 4), got {pose.shape}")
        if self.timestamp_ns < 0:
            raise ValueError(f"Frame.timestamp_ns must be >= 0, got {self.timestamp_ns}")

    def __repr__(self) -> str:
        return (f"Frame(timestamp_ns={self.timestamp_ns}, {len(self.points)} points, "
                f"{len(self.objects)} objects)")

    def points_world(self) -> np.ndarray:
        """The points' positions in the world frame: float64 (N, 3), m (``sensor_pose`` applied)."""
        pose = np.asarray(self.sensor_pose, dtype=np.float64)
        return self.points.xyz.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]


@dataclass(frozen=True)
class SequenceInfo:
    """What a sequence file says about itself (its ``skyscan`` metadata record).

    Attributes
    ----------
    sequence_id : str
        File stem under ``sequences/``; unique in a dataset.
    format_version : str
        Semver of the format the file was written in.
    skyscan_version : str
    generator : str
        Name of what wrote it (``skyscan.generators`` or a user tool).
    preset : str
    seed : int
        The sequence's own seed (spawned from the dataset seed).
    config_sha256 : str
        sha256 of the resolved config attached as ``config.yaml``.
    sensor : str
        Sensor model name.
    """

    sequence_id: str
    format_version: str
    skyscan_version: str
    generator: str
    preset: str
    seed: int
    config_sha256: str
    sensor: str
