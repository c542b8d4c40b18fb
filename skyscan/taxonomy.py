"""The class taxonomy: one table, shared by generators, methods, metrics and the file format.

``class_id`` 0 is reserved for points that belong to no object. The binary task of the paper is
drone versus everything else (:func:`is_drone`). Rows are only ever added at the end, so that a
stored ``class_id`` keeps its meaning; the rows from ``bird`` on are the *confusers*: things in the
sky or at drone heights that are about the size of a drone (:data:`CONFUSER_NAMES`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObjectClass:
    """One row of the taxonomy.

    Attributes
    ----------
    id : int
        The ``class_id`` stored per point (uint8) and per object label.
    name : str
        Lower-case name used in configs, labels and reports.
    color : tuple of float
        RGBA in [0, 1], used for the boxes in Foxglove and Rerun.
    """

    id: int
    name: str
    color: tuple[float, float, float, float]


CLASSES: tuple[ObjectClass, ...] = (
    ObjectClass(0, "none", (0.5, 0.5, 0.5, 0.3)),
    ObjectClass(1, "drone", (1.0, 0.15, 0.1, 0.6)),
    ObjectClass(2, "tree", (0.1, 0.7, 0.2, 0.3)),
    ObjectClass(3, "cube", (0.2, 0.4, 1.0, 0.3)),
    ObjectClass(4, "cylinder", (0.0, 0.7, 0.9, 0.3)),
    ObjectClass(5, "prism", (0.6, 0.3, 0.9, 0.3)),
    ObjectClass(6, "pyramid", (0.9, 0.6, 0.1, 0.3)),
    ObjectClass(7, "torus", (0.9, 0.2, 0.7, 0.3)),
    ObjectClass(8, "sphere", (0.6, 0.6, 0.2, 0.3)),
    ObjectClass(9, "ground", (0.4, 0.3, 0.2, 0.2)),
    # confusers (issue 14): drone-sized things at drone heights
    ObjectClass(10, "bird", (1.0, 0.85, 0.0, 0.6)),
    ObjectClass(11, "balloon", (1.0, 0.5, 0.8, 0.5)),
    ObjectClass(12, "pole_top", (0.55, 0.55, 0.85, 0.5)),
    ObjectClass(13, "sign", (1.0, 1.0, 1.0, 0.5)),
    ObjectClass(14, "lamp_head", (0.95, 0.95, 0.6, 0.5)),
    ObjectClass(15, "branch", (0.45, 0.6, 0.1, 0.5)),
    # the shaft a pole top, sign or lamp head is mounted on: clutter, but not drone-sized
    ObjectClass(16, "pole", (0.35, 0.35, 0.4, 0.3)),
)

#: The confuser classes: drone-sized objects that a detector must tell from drones.
CONFUSER_NAMES: tuple[str, ...] = ("bird", "balloon", "pole_top", "sign", "lamp_head", "branch")

_BY_NAME = {c.name: c for c in CLASSES}
_BY_ID = {c.id: c for c in CLASSES}

DRONE_ID = _BY_NAME["drone"].id
NONE_ID = _BY_NAME["none"].id
_CONFUSER_IDS = frozenset(_BY_NAME[n].id for n in CONFUSER_NAMES)


def is_confuser(class_id: int) -> bool:
    """Whether ``class_id`` is one of :data:`CONFUSER_NAMES`."""
    return int(class_id) in _CONFUSER_IDS


def class_by_name(name: str) -> ObjectClass:
    """Return the class called ``name``; :class:`KeyError` names the valid ones."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown class {name!r}; known: {', '.join(_BY_NAME)}") from None


def class_by_id(class_id: int) -> ObjectClass:
    """Return the class whose id is ``class_id``."""
    try:
        return _BY_ID[int(class_id)]
    except KeyError:
        raise KeyError(f"unknown class id {class_id}; known: {sorted(_BY_ID)}") from None


def is_drone(class_id: np.ndarray | int) -> np.ndarray | bool:
    """The paper's binary label: True where ``class_id`` is the drone class."""
    return np.asarray(class_id) == DRONE_ID
