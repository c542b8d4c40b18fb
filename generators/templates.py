"""The unit shapes meshes are built from: trimesh's primitives, stored so that generating needs no trimesh.

Every builder scales and places a few unit shapes (a cube, cylinders and cones of a few section
counts, an icosphere) and tori. They come from ``trimesh.creation``; importing trimesh costs about
0.5 s (scipy.spatial and more), which every generating process would pay before its first scene.
So the shapes the generator uses are stored in ``data/templates.npz``, exactly as trimesh makes
them (``tests/test_templates.py`` compares them, bit for bit, with trimesh's output, and says to
rerun ``python -m skyscan.generators.templates`` if trimesh ever makes them otherwise); any other
shape is made by trimesh when first asked for. A torus's vertices are computed as trimesh
computes them (a circle revolved about +z), its faces, which do not depend on the radii, stored.
"""

from __future__ import annotations

import io
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

#: The shapes stored: (name, sections), and the tori's (major sections, minor sections).
STORED = (("box", 0), ("sphere", 0), ("cone", 4), ("cone", 8), *(("cylinder", n) for n in (3, 5, 6, 8, 10, 12, 24)))
STORED_TORI = ((24, 12),)
_STORE = "templates.npz"


def _key(name: str, sections: int) -> str:
    return f"{name}{sections}"


@lru_cache(maxsize=1)
def _stored() -> dict[str, np.ndarray]:
    data = resources.files("skyscan.generators").joinpath("data", _STORE).read_bytes()
    with np.load(io.BytesIO(data)) as z:
        return {k: z[k] for k in z.files}


@lru_cache(maxsize=None)
def template(name: str, sections: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 and faces (F, 3) int32 of a unit shape, read-only: ``box`` (unit
    cube centred at the origin), ``cylinder`` (radius 1, height 1, base at z = 0), ``cone`` (base
    radius 1 at z = 0, apex at z = 1), ``sphere`` (icosphere of radius 1, 2 subdivisions)."""
    store = _stored()
    k = _key(name, sections)
    if k + "_v" in store:
        v, f = store[k + "_v"], store[k + "_f"]
    else:
        v, f = trimesh_template(name, sections)
    v, f = np.array(v, float), np.array(f, np.int32)
    v.setflags(write=False)
    f.setflags(write=False)
    return v, f


def trimesh_template(name: str, sections: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`template` made by trimesh (the reference the stored shapes are checked against)."""
    import trimesh.creation

    if name == "box":
        m = trimesh.creation.box(extents=(1, 1, 1))
    elif name == "cylinder":
        m = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=sections)
        m.apply_translation((0, 0, 0.5))
    elif name == "cone":
        m = trimesh.creation.cone(radius=1.0, height=1.0, sections=sections)
    elif name == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    else:
        raise ValueError(f"unknown template {name!r}; known: box, cylinder, cone, sphere")
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int32)


def torus(major: float, minor: float, major_sections: int = 24, minor_sections: int = 12):
    """The vertices (V, 3) and faces (F, 3) of ``trimesh.creation.torus`` (about +z, centred at the
    origin), bit for bit, without building a Trimesh (~1 ms a torus): a circle of radius ``minor``
    at ``major`` from the axis, revolved in ``major_sections`` steps; the vertices ring by ring,
    each with its circle's ``minor_sections`` points."""
    phi = np.linspace(0, 2 * np.pi, minor_sections + 1)
    circle = np.column_stack((minor * np.cos(phi), minor * np.sin(phi))) + [major, 0]
    theta = np.linspace(0, 2 * np.pi, major_sections + 1)
    c, s = np.cos(theta)[:major_sections, None], np.sin(theta)[:major_sections, None]
    r, h = circle[:minor_sections, 0], circle[:minor_sections, 1]
    v = np.column_stack(((c * r).ravel(), (s * r).ravel(), np.tile(h, major_sections)))
    return v, torus_faces(major_sections, minor_sections)


@lru_cache(maxsize=None)
def torus_faces(major_sections: int, minor_sections: int) -> np.ndarray:
    """The faces of a torus of these section counts (the same for every pair of radii)."""
    store = _stored()
    k = f"torus{major_sections}x{minor_sections}_f"
    f = store[k] if k in store else trimesh_torus_faces(major_sections, minor_sections)
    f = np.array(f, np.int32)
    f.setflags(write=False)
    return f


def trimesh_torus_faces(major_sections: int, minor_sections: int) -> np.ndarray:
    import trimesh.creation

    m = trimesh.creation.torus(major_radius=1.0, minor_radius=0.3, major_sections=major_sections,
                               minor_sections=minor_sections)
    return np.asarray(m.faces, np.int32)


def write_store(path: Path) -> None:
    """Make the stored shapes with trimesh and write them to ``path`` (an .npz)."""
    arrays = {}
    for name, sections in STORED:
        v, f = trimesh_template(name, sections)
        arrays[_key(name, sections) + "_v"], arrays[_key(name, sections) + "_f"] = v, f
    for ms, ns in STORED_TORI:
        arrays[f"torus{ms}x{ns}_f"] = trimesh_torus_faces(ms, ns)
    np.savez_compressed(path, **arrays)


if __name__ == "__main__":  # python -m skyscan.generators.templates: rewrite the stored shapes
    out = Path(__file__).with_name("data") / _STORE
    write_store(out)
    print(f"wrote {out}")
