"""Ray casting with Embree (embreex), every ray at its own firing time.

Each object is its own Embree scene in its local frame, built once per mesh and reused wherever the
mesh appears (trees come from a pool, so a dataset builds each tree's BVH once per process). A ray
is cast into an object's frame by the inverse of the object's pose at the ray's firing time, so a
moving drone is hit where it is at that instant, not where it was when the sweep began. Only the
rays that can reach an object are cast at it: for a still object, the rays that can meet both its
bounding sphere and its box (:meth:`.sweep.SweepGeometry.cones`), cast once per sequence; for a
moving one, a per-step bounding-sphere test. The ground, when present, is the plane z = 0,
intersected analytically. With a beam footprint (:mod:`.beam`) every ray is cast as a
fan of sub-rays, each keeping its own nearest hit; :mod:`.returns` merges them into echoes.
"""

from __future__ import annotations

import os
import weakref
from dataclasses import dataclass

import numpy as np
from embreex import rtcore, rtcore_scene
from embreex.mesh_construction import TriangleMesh

from skyscan.taxonomy import class_by_name

from . import embree_buffers
from .meshes import ObjectMesh
from .scene import SceneObject
from .sweep import SweepGeometry, rays_near_sphere, step_fans

GROUND_REFLECTIVITY = 0.2
GROUND_CLASS = class_by_name("ground").id


@dataclass(eq=False)
class Hits:
    """The nearest hit of every ray so far; ``t`` is inf where a ray hit nothing.

    Attributes
    ----------
    t : float32 (N,), m
    cos_incidence : float32 (N,)
    reflectivity : float32 (N,)
    track_id : uint32 (N,)
    class_id : uint8 (N,)
    """

    t: np.ndarray
    cos_incidence: np.ndarray
    reflectivity: np.ndarray
    track_id: np.ndarray
    class_id: np.ndarray

    @classmethod
    def empty(cls, n: int) -> "Hits":
        return cls(np.full(n, np.inf, np.float32), np.zeros(n, np.float32), np.zeros(n, np.float32),
                   np.zeros(n, np.uint32), np.zeros(n, np.uint8))

    def update(self, idx: np.ndarray, t: np.ndarray, cos: np.ndarray, refl: np.ndarray,
               track: int, cls: int) -> None:
        """Keep, for rays ``idx``, the new hit where it is nearer."""
        closer = t < self.t[idx]
        i = idx[closer]
        self.t[i], self.cos_incidence[i], self.reflectivity[i] = t[closer], cos[closer], refl[closer]
        self.track_id[i], self.class_id[i] = track, cls


_DEVICE: list = []  # this process's one Embree device (embreex makes one per scene otherwise)
_ORPHANS: list = []  # Embree objects inherited from a parent process, never touched again


def embree_device() -> rtcore.EmbreeDevice:
    if not _DEVICE:
        _DEVICE.append(rtcore.EmbreeDevice())
    return _DEVICE[0]


def _forget_embree_after_fork() -> None:
    # a forked worker must not use its parent's Embree device (its threads did not come along)
    # or the BVHs built on it; keep them referenced, so nothing is freed on the wrong device
    _ORPHANS.extend(_DEVICE)
    _ORPHANS.extend(_EMBREE.values())
    _DEVICE.clear()
    _EMBREE.clear()


class EmbreeMesh:
    """One Embree scene over one object's triangles (local frame), with unit face normals."""

    def __init__(self, mesh: ObjectMesh):
        device = embree_device()
        self.scene = rtcore_scene.EmbreeScene(device)
        v, f = mesh.vertices, mesh.faces
        # the same float32 triangles in the same order every way (so the same BVH and hits): by
        # Embree's own calls where embree_buffers can make them, else by whichever of embreex's
        # copying loops costs less: it reads every element through Python, so the indexed buffers
        # (3 V + 6 F reads) cost about half the flat ones (9 F) where vertices are shared, and
        # more where they are not (a tree's leaves: V = 3 F)
        if len(f) and embree_buffers.available(device):
            embree_buffers.add_triangles(self.scene, v, f)  # one NumPy copy a buffer, to float32
        else:
            v32 = np.ascontiguousarray(v, np.float32)
            if len(v) > 2 * len(f):
                TriangleMesh(self.scene, v32[f])
            else:
                TriangleMesh(self.scene, v32, np.ascontiguousarray(f, np.int32))
        # e1 x e2 and its length written out per coordinate (np.cross's and np.linalg.norm's own
        # arithmetic, without their overhead and their slow reductions along a short axis)
        x, y, z = np.ascontiguousarray(v.T)
        i, j, k = np.ascontiguousarray(f.T)
        ax, ay, az = x[i], y[i], z[i]
        e1x, e1y, e1z = x[j] - ax, y[j] - ay, z[j] - az
        e2x, e2y, e2z = x[k] - ax, y[k] - ay, z[k] - az
        nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
        length = np.maximum(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-12)
        self.normals = np.stack([nx / length, ny / length, nz / length], axis=1).astype(np.float32)
        self.reflectivity = mesh.reflectivity

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_t: float):
        """(ray index, distance, face) of the rays that hit, nearer than ``max_t``.

        One pass returning the triangle and the distance together.
        """
        dists = np.full(len(directions), max_t, np.float32)
        out = self.scene.run(origins, directions, dists=dists, output=1)
        face = out["primID"]
        idx = np.flatnonzero(face >= 0)
        return idx, np.asarray(out["tfar"][idx], np.float32), face[idx]


_EMBREE: "weakref.WeakKeyDictionary[ObjectMesh, EmbreeMesh]" = weakref.WeakKeyDictionary()
os.register_at_fork(after_in_child=_forget_embree_after_fork)


def embree_mesh(mesh: ObjectMesh) -> EmbreeMesh:
    """The Embree scene of ``mesh``, built on first use and kept while the mesh lives."""
    em = _EMBREE.get(mesh)
    if em is None:
        em = _EMBREE[mesh] = EmbreeMesh(mesh)
    return em




@dataclass(frozen=True, eq=False)
class StaticHits:
    """The hits of one non-moving object: the same in every sweep of a sequence, so cast once.

    Attributes
    ----------
    ray : int64 (H,)
        Indices into the sweep's cast directions.
    t, cos_incidence, reflectivity : float32 (H,)
    track_id, class_id : int
    """

    ray: np.ndarray
    t: np.ndarray
    cos_incidence: np.ndarray
    reflectivity: np.ndarray
    track_id: int
    class_id: int

    def apply(self, hits: Hits) -> None:
        """Keep these hits where they are nearer than what ``hits`` has."""
        if len(self.ray):
            hits.update(self.ray, self.t, self.cos_incidence, self.reflectivity, self.track_id, self.class_id)


def cast_statics(objects: list[SceneObject], sweep: SweepGeometry, max_t: float) -> list[StaticHits]:
    """Cast the rays that can reach each non-moving object into its local frame (one
    :class:`StaticHits` per object, in order)."""
    if not objects:
        return []
    poses = [o.pose([0.0]) for o in objects]
    centres = np.array([c[0] for _, c in poses])
    boxes = np.stack([o.world_corners() for o in objects])
    cones = sweep.cones(centres, np.array([o.radius for o in objects]), boxes)
    out = []
    for obj, (R, c), idx in zip(objects, poses, cones):
        R, c = R[0], c[0]
        idx = sweep.sub_indices(idx)
        if not len(idx):
            out.append(StaticHits(idx, np.zeros(0, np.float32), np.zeros(0, np.float32),
                                  np.zeros(0, np.float32), obj.track_id, obj.class_id))
            continue
        # into the local frame: x_local = R^T (x - c) / scale; the ray parameter t is unchanged
        inv = 1.0 / obj.scale
        d_local = np.take(sweep.cast_directions, idx, axis=0) @ (inv * R).astype(np.float32)  # rows: R^T d / s
        o_local = np.empty_like(d_local)
        o_local[:] = (inv * R.T @ (sweep.origin - c)).astype(np.float32)
        em = embree_mesh(obj.mesh)
        sub, t, face = em.cast(o_local, d_local, max_t)
        cos = obj.scale * np.abs(np.einsum("ij,ij->i", em.normals[face], d_local[sub]))
        out.append(StaticHits(idx[sub], t, cos, em.reflectivity[face], obj.track_id, obj.class_id))
    return out


def cast_static(hits: Hits, obj: SceneObject, sweep: SweepGeometry, max_t: float) -> None:
    """Cast the rays that can reach a non-moving object into its local frame."""
    cast_statics([obj], sweep, max_t)[0].apply(hits)


def cast_moving(hits: Hits, obj: SceneObject, sweep: SweepGeometry, step_times_s: np.ndarray,
                max_t: float) -> None:
    """Cast a moving object at each ray's firing time (``step_times_s``: (S,) absolute, s).

    The object's pose comes from ``obj.pose_at_steps(t)`` alone (``obj.pose(t)``'s numbers), so
    any motion (a trajectory, moving parts) is cast the same way.
    """
    L = sweep.rays.lasers * sweep.fan  # what is cast per firing step
    pos, rotations = obj.pose_at_steps(step_times_s)  # a rotation only where a ray may hit
    w = pos - sweep.origin  # (S, 3) sensor -> object centre at each step
    r = obj.radius
    # a step's rays can meet the sphere only if its fan of lasers comes within the sphere's
    # angular radius of the centre (angle to the fan's mean <= fan half-angle + asin(r / dist))
    mean, fan = step_fans(sweep)
    w2 = np.einsum("sj,sj->s", w, w)
    dist = np.sqrt(w2)
    reach = fan + np.arcsin(np.clip(r / np.maximum(dist, 1e-9), 0.0, 1.0))
    steps = np.flatnonzero((dist <= r) | (np.einsum("sj,sj->s", mean, w) >= dist * np.cos(np.minimum(reach, np.pi))))
    if not len(steps):
        return
    d = sweep.cast_directions.reshape(len(step_times_s), L, 3)  # sub-rays are tested one by one
    ws = w[steps]
    k, col = rays_near_sphere(sweep, ws, dist[steps], r)  # the rays of its elevation band
    along = np.einsum("nj,nj->n", d[steps[k], col], ws[k])
    perp2 = w2[steps][k] - along**2
    near = (along > -r) & (perp2 < r * r)
    c_idx, l_idx = k[near], col[near]
    if not len(c_idx):
        return
    s_idx = steps[c_idx]
    hit_steps, back = np.unique(s_idx, return_inverse=True)
    Rt = np.transpose(rotations(hit_steps)[back], (0, 2, 1)) / obj.scale  # local <- world, per candidate ray
    o_local = np.einsum("nij,nj->ni", Rt, sweep.origin - pos[s_idx]).astype(np.float32)
    d_local = np.einsum("nij,nj->ni", Rt, d[s_idx, l_idx]).astype(np.float32)
    em = embree_mesh(obj.mesh)
    sub, t, face = em.cast(o_local, d_local, max_t)
    if len(sub):
        cos = obj.scale * np.abs(np.einsum("ij,ij->i", em.normals[face], d_local[sub]))
        hits.update(s_idx[sub] * L + l_idx[sub], t, cos, em.reflectivity[face], obj.track_id,
                    obj.class_id)


def cast_ground(hits: Hits, sweep: SweepGeometry, max_t: float) -> None:
    """The ground plane z = 0, analytically."""
    dz = sweep.cast_directions[:, 2].astype(np.float64)
    idx = np.flatnonzero(dz < -1e-9)
    t = (-sweep.origin[2] / dz[idx]).astype(np.float32)
    ok = (t > 0) & (t < max_t)
    idx, t = idx[ok], t[ok]
    hits.update(idx, t, -dz[idx].astype(np.float32), np.full(len(idx), GROUND_REFLECTIVITY, np.float32),
                0, GROUND_CLASS)
