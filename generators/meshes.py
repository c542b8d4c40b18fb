"""Procedural meshes: trees with gappy canopies, primitives, and multirotor drones (more airframes,
birds and clutter: ``airframes.py``, ``birds.py``, ``clutter.py``).

Every mesh is built in its own local frame from trimesh's primitives (unit shapes stored in
:mod:`.templates`, scaled and placed with NumPy, so that a scene's meshes cost well under a
millisecond each, and generating needs no trimesh). Ground objects have
their origin at the centre of their base (z = 0 on the ground); drones at the centre of the body.
Each face carries a surface reflectivity, drawn from its material's range.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from skyscan.taxonomy import class_by_name

from .templates import template, torus

if TYPE_CHECKING:
    import trimesh

#: Surface reflectivity ranges (Lambertian albedo at 905 nm) per material.
REFLECTIVITY: dict[str, tuple[float, float]] = {
    "drone": (0.05, 0.35),     # carbon fibre and dark plastic
    "drone_dark": (0.02, 0.05),  # matte black paint, bare carbon: dark targets at 905 nm
    "bark": (0.15, 0.30),
    "leaf": (0.35, 0.60),      # foliage is bright in the near infrared
    "primitive": (0.20, 0.90),
}


@dataclass(frozen=True, eq=False)
class ObjectMesh:
    """A triangle mesh in the object's local frame.

    Attributes
    ----------
    vertices : float64 (V, 3), m
    faces : int32 (F, 3)
    reflectivity : float32 (F,)
        Per-face albedo in [0, 1].
    class_id : int
    kind : str
        Finer description (``quadcopter``, ``torus``, ...).
    """

    vertices: np.ndarray
    faces: np.ndarray
    reflectivity: np.ndarray
    class_id: int
    kind: str

    def __post_init__(self) -> None:
        # bounds and radius are asked for often (layout, casting, labels): compute them once
        # over the coordinates as rows: numpy reduces a (V, 3) array along its long axis ~20x
        # slower than a (3, V) one, and a tree has ~10 000 vertices (the same values either way)
        x, y, z = v = np.ascontiguousarray(self.vertices.T)
        object.__setattr__(self, "bounds", np.stack([v.min(axis=1), v.max(axis=1)]))
        object.__setattr__(self, "radius", float(np.sqrt((x * x + y * y + z * z).max())))
        self.bounds.setflags(write=False)

    #: (2, 3) local axis-aligned bounds (set in ``__post_init__``).
    bounds: np.ndarray = field(init=False, repr=False)
    #: Radius of the bounding sphere about the local origin, m.
    radius: float = field(init=False, repr=False)

    def to_trimesh(self) -> trimesh.Trimesh:
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)


class _Builder:
    """Collects transformed parts into one mesh."""

    def __init__(self) -> None:
        self.v: list[np.ndarray] = []
        self.f: list[np.ndarray] = []
        self.r: list[np.ndarray] = []
        self.n = 0

    def add(self, vertices: np.ndarray, faces: np.ndarray, reflectivity: float | np.ndarray) -> None:
        self.v.append(vertices)
        self.f.append(faces + self.n)
        self.r.append(np.broadcast_to(np.asarray(reflectivity, np.float32), (len(faces),)))
        self.n += len(vertices)

    def part(self, shape: tuple[np.ndarray, np.ndarray], scale, rotation=None, translation=(0, 0, 0),
             reflectivity: float = 0.5) -> None:
        v, f = shape
        v = v * np.asarray(scale, float)
        if rotation is not None:
            v = v @ np.asarray(rotation).T
        self.add(v + np.asarray(translation, float), f, reflectivity)

    def build(self, class_name: str, kind: str) -> ObjectMesh:
        return ObjectMesh(np.concatenate(self.v), np.concatenate(self.f).astype(np.int32),
                          np.concatenate(self.r).astype(np.float32), class_by_name(class_name).id, kind)


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(*lo_hi))


def tree(rng: np.random.Generator, height_m: float, canopy_radius_m: float,
         leaf_density_per_m3: float, leaf_size_m: float = 0.15) -> ObjectMesh:
    """A tree: a tapered trunk and a leafy canopy of clustered leaves with gaps between clusters.

    The canopy is an ellipsoid over the top ~55 % of the height. Leaves (one triangle each, random
    orientation) gather in clusters, so that a beam sees through the gaps, most at the edge where
    clusters thin out.
    """
    b = _Builder()
    canopy_h = 0.55 * height_m
    canopy_base = height_m - canopy_h
    centre = np.array([0.0, 0.0, canopy_base + canopy_h / 2])
    radii = np.array([canopy_radius_m, canopy_radius_m * rng.uniform(0.8, 1.0), canopy_h / 2])
    trunk_r = float(np.clip(0.04 * height_m, 0.08, 0.35))
    b.part(template("cylinder", 10), (trunk_r, trunk_r, canopy_base + 0.6 * canopy_h),
           reflectivity=_uniform(rng, REFLECTIVITY["bark"]))
    for _ in range(int(rng.integers(3, 6))):  # main branches into the canopy
        a = rng.uniform(0, 2 * np.pi)
        tilt = rng.uniform(0.5, 1.0)
        length = 0.7 * canopy_radius_m
        rot = _rot_z(a) @ np.array([[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]])
        base = (0, 0, canopy_base + rng.uniform(0.1, 0.5) * canopy_h)
        b.part(template("cylinder", 6), (0.35 * trunk_r, 0.35 * trunk_r, length), rot, base,
               reflectivity=_uniform(rng, REFLECTIVITY["bark"]))
    volume = 4.0 / 3.0 * np.pi * radii.prod()
    n_leaves = int(leaf_density_per_m3 * volume)
    n_clusters = max(8, n_leaves // 40)
    # cluster centres uniform in the ellipsoid, leaves normal around them, kept inside it
    u = rng.normal(size=(n_clusters, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cc = u * rng.random((n_clusters, 1)) ** (1 / 3) * radii
    owner = rng.integers(0, n_clusters, n_leaves)
    pos = cc[owner] + rng.normal(0, 0.35, (n_leaves, 3))
    pos = pos[np.sum((pos / radii) ** 2, axis=1) <= 1.0] + centre
    n = len(pos)
    # an equilateral-ish leaf triangle around each position, randomly oriented
    e1 = rng.normal(size=(n, 3))
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(e1, rng.normal(size=(n, 3)))
    e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
    s = leaf_size_m * rng.uniform(0.7, 1.3, (n, 1))
    tri = np.stack([pos + s * e1, pos + s * (-0.5 * e1 + 0.866 * e2), pos + s * (-0.5 * e1 - 0.866 * e2)], 1)
    leaf_r = _uniform(rng, REFLECTIVITY["leaf"]) * rng.uniform(0.9, 1.1, n)
    b.add(tri.reshape(-1, 3), np.arange(3 * n, dtype=np.int32).reshape(-1, 3), leaf_r)
    return b.build("tree", "tree")


PRIMITIVE_KINDS = ("cube", "cylinder", "prism", "pyramid", "torus", "sphere")


def primitive(rng: np.random.Generator, kind: str, size_m: float) -> ObjectMesh:
    """A primitive standing on the ground, its largest extent about ``size_m``."""
    b = _Builder()
    r = _uniform(rng, REFLECTIVITY["primitive"])
    aspect = rng.uniform(0.5, 1.0, 3)
    if kind == "cube":
        ext = size_m * aspect
        b.part(template("box"), ext, translation=(0, 0, ext[2] / 2), reflectivity=r)
    elif kind in ("cylinder", "prism"):
        rad, h = size_m * aspect[0] / 2, size_m * aspect[1]
        b.part(template("cylinder", 24 if kind == "cylinder" else 3), (rad, rad, h), reflectivity=r)
    elif kind == "pyramid":
        rad, h = size_m * aspect[0] / np.sqrt(2), size_m * aspect[1]
        b.part(template("cone", 4), (rad, rad, h), rotation=_rot_z(np.pi / 4), reflectivity=r)
    elif kind == "sphere":
        rad = size_m / 2
        b.part(template("sphere"), (rad, rad, rad), translation=(0, 0, rad), reflectivity=r)
    elif kind == "torus":
        major = size_m / 2 * 0.7
        minor = major * rng.uniform(0.2, 0.45)
        v, faces = torus(major, minor)
        if rng.random() < 0.5:  # standing on its rim rather than lying flat
            v = v @ _rot_x(np.pi / 2).T
        b.add(v - [0, 0, v[:, 2].min()], faces, r)
    else:
        raise ValueError(f"unknown primitive kind {kind!r}; known: {', '.join(PRIMITIVE_KINDS)}")
    return b.build(kind, kind)


MULTIROTOR_KINDS = {4: "quadcopter", 6: "hexacopter", 8: "octocopter"}


def drone(rng: np.random.Generator, span_m: float, rotors: int = 4,
          reflectivity: tuple[float, float] | None = None) -> ObjectMesh:
    """A multirotor (4 = quadcopter, 6 = hexacopter, 8 = octocopter): body, arms, motors,
    two-blade propellers.

    ``span_m`` is the overall width, tip of one propeller to the tip of the opposite one;
    ``reflectivity`` the albedo range to draw from (default: the ``drone`` material).
    """
    b = _Builder()
    r = _uniform(rng, REFLECTIVITY["drone"] if reflectivity is None else reflectivity)
    prop_r = span_m * {4: 0.22, 6: 0.17, 8: 0.13}[rotors]
    arm_len = span_m / 2 - prop_r
    body = np.array([0.28, 0.22, 0.10]) * span_m
    b.part(template("box"), body, reflectivity=r)
    b.part(template("box"), body * [0.6, 0.6, 0.5], translation=(0, 0, -0.6 * body[2]), reflectivity=r)
    for k in range(rotors):
        a = (k + 0.5) * 2 * np.pi / rotors
        rot = _rot_z(a)
        tip = rot @ np.array([arm_len, 0, 0])
        b.part(template("box"), (arm_len, 0.05 * span_m, 0.03 * span_m), rot, rot @ [arm_len / 2, 0, 0],
               reflectivity=r)
        mr = 0.04 * span_m
        b.part(template("cylinder", 8), (mr, mr, 0.06 * span_m), translation=tip, reflectivity=r)
        blade = rng.uniform(0, np.pi)
        b.part(template("box"), (2 * prop_r, 0.12 * prop_r, 0.01 * span_m), _rot_z(blade),
               tip + [0, 0, 0.065 * span_m], reflectivity=r)
    return b.build("drone", MULTIROTOR_KINDS[rotors])
