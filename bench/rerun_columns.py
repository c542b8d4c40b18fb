"""Frames and method outputs as Rerun component columns, for ``rr.send_columns``.

Pure functions: a batch of frames (or of one method's per-frame outputs) in, the column lists of
one entity out, each partitioned into one row per frame. No recording stream here (see
:mod:`.view`).

Entities (one recording per sequence):

``world``                   view coordinates (right-handed, z up)
``world/lidar``             the sensor pose, world <- sensor, per frame
``world/lidar/points``      ``Points3D`` coloured by class through the annotation context, plus every
                            point field under the archetype ``skyscan.Point``
``world/lidar/labels``      ground-truth ``Boxes3D`` labelled ``class #track``, ``skyscan.ObjectLabel``
``world/lidar/detections``  the method's scored clusters (sensor frame), ``skyscan.Detection``
``world/tracks``            the method's tracks (world frame) as points, ``skyscan.Track``
``world/tracks/trails``     each track's last positions as a line strip
``world/tracks/covariance`` each track's one-sigma position ellipsoid
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyarrow as pa
import rerun as rr

from skyscan.frame import POINT_FIELDS, Frame
from skyscan.results import Detections, TrackState
from skyscan.rotations import quat_from_matrix
from skyscan.taxonomy import CLASSES, class_by_id

TIMELINE = "sensor_time"
FRAME_TIMELINE = "frame"

WORLD = "world"
SENSOR = "world/lidar"
POINTS = "world/lidar/points"
LABELS = "world/lidar/labels"
DETECTIONS = "world/lidar/detections"
TRACKS = "world/tracks"
TRAILS = "world/tracks/trails"
COVARIANCE = "world/tracks/covariance"

POINT_ARCHETYPE = "skyscan.Point"
LABEL_ARCHETYPE = "skyscan.ObjectLabel"
DETECTION_ARCHETYPE = "skyscan.Detection"
TRACK_ARCHETYPE = "skyscan.Track"

#: Track colours by status, RGB 0-255: coasting stands out from measured tracks.
STATUS_COLORS = {"tentative": (255, 210, 0), "confirmed": (0, 200, 255), "coasting": (255, 120, 0)}


def _dynamic_columns(archetype: str, components: dict[str, np.ndarray | list]) -> rr.ComponentColumnList:
    """``DynamicArchetype.columns`` of flat arrays, handed over as Arrow arrays: given NumPy arrays,
    rerun-sdk 0.41 first turns them into one Python list per element (~1 µs a point)."""
    return rr.DynamicArchetype.columns(archetype=archetype, components={
        k: pa.array(v) for k, v in components.items()})


def annotation_context() -> rr.AnnotationContext:
    """Class id -> name and colour, from :mod:`skyscan.taxonomy` (points and boxes use it)."""
    return rr.AnnotationContext([
        rr.AnnotationInfo(id=c.id, label=c.name,
                          color=tuple(int(round(255 * v)) for v in c.color[:3]) + (255,))
        for c in CLASSES
    ])


def time_columns(timestamps_ns: Sequence[int], frame_index: Sequence[int]) -> list[rr.TimeColumn]:
    """The sensor-time timeline (sweep start, ns since the Unix epoch) and the frame index."""
    ts = np.asarray(timestamps_ns, dtype=np.int64).astype("datetime64[ns]")
    return [rr.TimeColumn(TIMELINE, timestamp=ts),
            rr.TimeColumn(FRAME_TIMELINE, sequence=np.asarray(frame_index, dtype=np.int64))]


def pose_columns(frames: Sequence[Frame]) -> list:
    """``Transform3D`` world <- sensor, one row per frame."""
    poses = np.stack([np.asarray(f.sensor_pose, dtype=np.float64) for f in frames])
    quats = np.stack([quat_from_matrix(p[:3, :3]) for p in poses])  # x, y, z, w
    return list(rr.Transform3D.columns(translation=poses[:, :3, 3], quaternion=quats))


def point_columns(frames: Sequence[Frame], clusters: Sequence[np.ndarray] | None = None) -> list:
    """``Points3D`` (positions, class ids) and every field of :data:`POINT_FIELDS`, per frame.

    ``clusters`` (int32 (N,) per frame, a method's cluster id per point) adds the component
    ``skyscan.Point:cluster``.
    """
    lengths = np.array([len(f.points) for f in frames], dtype=np.int64)
    cat = {name: np.concatenate([getattr(f.points, name) for f in frames]) for name in POINT_FIELDS}
    fields = {name: cat[name] for name in POINT_FIELDS if name != "xyz"}
    if clusters is not None:
        fields["cluster"] = np.concatenate(clusters).astype(np.int32)
    points = rr.Points3D.columns(positions=cat["xyz"], class_ids=cat["class_id"].astype(np.uint16))
    extra = _dynamic_columns(POINT_ARCHETYPE, fields)
    return [*points.partition(lengths), *extra.partition(lengths)]


def label_columns(frames: Sequence[Frame]) -> list:
    """Ground-truth ``Boxes3D`` per frame: class colour, ``class #track`` label, and the label fields."""
    objs = [o for f in frames for o in f.objects]
    lengths = np.array([len(f.objects) for f in frames], dtype=np.int64)
    arr = (lambda key, width: np.array([getattr(o, key) for o in objs], dtype=np.float32)
           .reshape(-1, width))
    boxes = rr.Boxes3D.columns(
        centers=arr("center", 3), half_sizes=arr("size", 3) / 2, quaternions=arr("orientation", 4),
        class_ids=np.array([o.class_id for o in objs], dtype=np.uint16),
        labels=[f"{class_by_id(o.class_id).name} #{o.track_id}" for o in objs],
        show_labels=np.ones(len(objs), dtype=bool))
    fields = _dynamic_columns(LABEL_ARCHETYPE, {
        "track_id": np.array([o.track_id for o in objs], dtype=np.uint32),
        "num_points": np.array([o.num_points for o in objs], dtype=np.uint32),
        "visible": np.array([o.visible for o in objs], dtype=bool),
        "speed_mps": np.linalg.norm(arr("velocity", 3), axis=1),
    })
    return [*boxes.partition(lengths), *fields.partition(lengths)]


def detection_columns(detections: Sequence[Detections]) -> list:
    """A method's scored clusters as ``Boxes3D`` (sensor frame), labelled with their drone score."""
    lengths = np.array([len(d) for d in detections], dtype=np.int64)
    cat = {k: np.concatenate([getattr(d, k) for d in detections])
           for k in ("center", "extent", "num_points", "score")}
    score = cat["score"].astype(np.float32)
    red = np.clip(score, 0, 1)
    colors = np.stack([255 * red, 255 * (1 - red), np.full_like(red, 80)], axis=1).astype(np.uint8)
    boxes = rr.Boxes3D.columns(centers=cat["center"], half_sizes=cat["extent"] / 2, colors=colors,
                               labels=[f"{s:.2f}" for s in score])
    fields = _dynamic_columns(DETECTION_ARCHETYPE, {
        "score": score, "num_points": cat["num_points"].astype(np.int32)})
    return [*boxes.partition(lengths), *fields.partition(lengths)]


def covariance_ellipsoid(cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-axes (m, one sigma) and orientation (quaternion x, y, z, w) of a 3x3 position covariance."""
    values, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
    if np.linalg.det(vectors) < 0:  # eigh may return a reflection; a rotation is wanted
        vectors[:, 0] = -vectors[:, 0]
    return np.sqrt(np.clip(values, 0.0, None)), quat_from_matrix(vectors)


def track_columns(tracks: Sequence[Sequence[TrackState]], trail_frames: int,
                  history: dict[int, list[np.ndarray]]) -> dict[str, list]:
    """Tracks (world frame) per frame: positions with status, trails and covariance ellipsoids.

    Parameters
    ----------
    tracks : one tuple of :class:`TrackState` per frame
    trail_frames : int
        Positions kept per trail (the current one included).
    history : dict of track id to positions
        Trails carried over from the previous batch of frames; updated in place.

    Returns
    -------
    dict of entity path to its column list.
    """
    lengths = np.array([len(ts) for ts in tracks], dtype=np.int64)
    flat = [t for ts in tracks for t in ts]
    strips = []
    for ts in tracks:
        for t in ts:
            trail = history.setdefault(int(t.track_id), [])
            trail.append(np.asarray(t.position, dtype=np.float32))
            del trail[:-trail_frames]
            strips.append(np.stack(trail))
    pos = np.array([t.position for t in flat], dtype=np.float32).reshape(-1, 3)
    colors = np.array([STATUS_COLORS[t.status] for t in flat], dtype=np.uint8).reshape(-1, 3)
    labels = [f"#{t.track_id} {t.status}" for t in flat]
    axes, quats = zip(*(covariance_ellipsoid(np.asarray(t.covariance)[:3, :3]) for t in flat)) \
        if flat else ((), ())
    ell = rr.Ellipsoids3D.columns(centers=pos, half_sizes=np.array(axes, np.float32).reshape(-1, 3),
                                  quaternions=np.array(quats, np.float32).reshape(-1, 4), colors=colors)
    fields = _dynamic_columns(TRACK_ARCHETYPE, {
        "track_id": np.array([t.track_id for t in flat], dtype=np.uint32),
        "status": [t.status for t in flat],
        "score": np.array([t.score for t in flat], dtype=np.float32),
        "speed_mps": np.linalg.norm(np.array([t.velocity for t in flat], np.float32).reshape(-1, 3), axis=1),
    })
    return {
        TRACKS: [*rr.Points3D.columns(positions=pos, colors=colors, labels=labels,
                                      radii=np.full(len(flat), 0.15, np.float32)).partition(lengths),
                 *fields.partition(lengths)],
        TRAILS: [*rr.LineStrips3D.columns(strips=strips, colors=colors).partition(lengths)],
        COVARIANCE: [*ell.partition(lengths)],
    }
