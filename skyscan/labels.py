"""Object labels as pandas tables: ``ds.labels()`` and ``ds.summary()``.

Only the ``/labels/objects`` topic is read (no points are decoded).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .taxonomy import CLASSES

if TYPE_CHECKING:
    from .api import Dataset

#: Columns of :func:`labels_table`: name -> (dtype, unit, meaning).
LABEL_COLUMNS: dict[str, tuple[str, str, str]] = {
    "sequence": ("category", "-", "sequence id"),
    "split": ("category", "-", "split the sequence belongs to ('' when none)"),
    "frame": ("int64", "-", "frame index in its sequence"),
    "timestamp_ns": ("int64", "ns", "sweep start"),
    "track_id": ("int64", "-", "object id, unique in the dataset; equals the points' instance"),
    "class_id": ("int64", "-", "row of skyscan.taxonomy"),
    "class": ("category", "-", "class name"),
    "cx": ("float64", "m", "box centre x, sensor frame"),
    "cy": ("float64", "m", "box centre y, sensor frame"),
    "cz": ("float64", "m", "box centre z, sensor frame"),
    "sx": ("float64", "m", "box extent along its own x"),
    "sy": ("float64", "m", "box extent along its own y"),
    "sz": ("float64", "m", "box extent along its own z"),
    "yaw": ("float64", "rad", "heading of the box's x axis about the sensor z axis, (-pi, pi]"),
    "vx": ("float64", "m/s", "centre velocity x, sensor frame"),
    "vy": ("float64", "m/s", "centre velocity y, sensor frame"),
    "vz": ("float64", "m/s", "centre velocity z, sensor frame"),
    "t_offset_ns": ("int64", "ns", "instant within the sweep the box refers to"),
    "points": ("int64", "-", "returns on the object in this frame"),
    "visible": ("bool", "-", "points > 0"),
    "range": ("float64", "m", "distance of the box centre from the sensor"),
}

_NAMES = [c.name for c in CLASSES]


def yaw_from_quat(q: np.ndarray) -> np.ndarray:
    """Heading about z of each unit quaternion (x, y, z, w): float64 (M, 4) -> (M,), rad."""
    x, y, z, w = q.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def labels_table(ds: "Dataset") -> pd.DataFrame:
    """One row per object and frame of ``ds``, columns as in :data:`LABEL_COLUMNS`.

    An unlabelled dataset (an imported recording) gives an empty table with those columns.
    """
    split_of = {sid: name for name, ids in ds.splits.items() for sid in ids}
    rows: dict[str, list] = {k: [] for k in ("sequence", "frame", "timestamp_ns")}
    objects = []
    for seq in ds:
        for i, (t, labels) in enumerate(seq.objects()):
            rows["sequence"] += [seq.id] * len(labels)
            rows["frame"] += [i] * len(labels)
            rows["timestamp_ns"] += [t] * len(labels)
            objects += labels
    n = len(objects)
    vec = {k: np.array([getattr(o, k) for o in objects], dtype=np.float64).reshape(n, width)
           for k, width in (("center", 3), ("size", 3), ("orientation", 4), ("velocity", 3))}
    class_id = np.array([o.class_id for o in objects], dtype=np.int64)
    cols = {
        "sequence": rows["sequence"],
        "split": [split_of.get(s, "") for s in rows["sequence"]],
        "frame": rows["frame"], "timestamp_ns": rows["timestamp_ns"],
        "track_id": [o.track_id for o in objects], "class_id": class_id,
        "class": pd.Categorical.from_codes(class_id, _NAMES),
        "cx": vec["center"][:, 0], "cy": vec["center"][:, 1], "cz": vec["center"][:, 2],
        "sx": vec["size"][:, 0], "sy": vec["size"][:, 1], "sz": vec["size"][:, 2],
        "yaw": yaw_from_quat(vec["orientation"]),
        "vx": vec["velocity"][:, 0], "vy": vec["velocity"][:, 1], "vz": vec["velocity"][:, 2],
        "t_offset_ns": [o.t_offset_ns for o in objects],
        "points": [o.num_points for o in objects], "visible": [o.visible for o in objects],
        "range": np.linalg.norm(vec["center"], axis=1),
    }
    df = pd.DataFrame(cols)
    return df.astype({k: d for k, (d, _, _) in LABEL_COLUMNS.items() if k != "class"})


def summary_table(labels: pd.DataFrame, min_points: int = 5) -> pd.DataFrame:
    """Per class, from a :func:`labels_table`: counts over object-frames and objects.

    Returns
    -------
    DataFrame indexed by class name, most labels first, columns
        ``tracks`` (distinct objects), ``labels`` (object-frames), ``visible`` (object-frames with a
        point), ``scanned`` (object-frames with at least ``min_points`` points: enough for a
        cluster), ``points`` (returns on those objects).
    """
    cols = ["tracks", "labels", "visible", "scanned", "points"]
    if labels.empty:
        return pd.DataFrame({c: pd.Series(dtype="int64") for c in cols}).rename_axis("class")
    g = labels.assign(scanned=labels["points"] >= min_points,
                      track=list(zip(labels["sequence"], labels["track_id"])))
    g = g.groupby("class", observed=True)
    out = pd.DataFrame({
        "tracks": g["track"].nunique(), "labels": g.size(), "visible": g["visible"].sum(),
        "scanned": g["scanned"].sum(), "points": g["points"].sum(),
    }).astype("int64")
    out.index = out.index.astype(str)
    return out.sort_values("labels", ascending=False, kind="stable").rename_axis("class")
