"""Ray casting with Embree (embreex), every ray at its own firing time.

Static objects are merged into one Embree scene in world coordinates. Each moving object has its
own scene in its local frame; a ray fired at time t is transformed into that frame by the object's
inverse pose at t, so that a drone is hit where it is at that instant, not where it was when the
sweep began. Casting is two-pass: a cheap first pass returns only the triangle hit, a second pass
computes distances for the rays that hit something (a LiDAR sweep of a scene without ground mostly
hits nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from skyscan.taxonomy import class_by_name

from .scene import SceneObject, yaw_matrices

GROUND_REFLECTIVITY = 0.2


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
               track: np.ndarray, cls: np.ndarray) -> None:
        """Keep, for rays ``idx``, the new hit where it is nearer."""
        closer = t < self.t[idx]
        i = idx[closer]
        self.t[i], self.cos_incidence[i], self.reflectivity[i] = t[closer], cos[closer], refl[closer]
        self.track_id[i], self.class_id[i] = track[closer], cls[closer]


class _Mesh:
    """One Embree scene over one triangle soup, with per-face attributes."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.scene = rtcore_scene.EmbreeScene()
        self.n_faces = len(faces)
        if self.n_faces:
            TriangleMesh(self.scene, np.ascontiguousarray(vertices, np.float32),
                         np.ascontiguousarray(faces, np.int32))
        tri = vertices[faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        self.normals = (n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)).astype(np.float32)

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_t: float):
        """(ray index, distance, face) of the rays that hit, nearer than ``max_t``."""
        if not self.n_faces or not len(directions):
            return np.zeros(0, np.int64), np.zeros(0, np.float32), np.zeros(0, np.int32)
        dists = np.full(len(directions), max_t, np.float32)
        face = self.scene.run(origins, directions, dists=dists)
        idx = np.flatnonzero(face >= 0)
        if not len(idx):
            return idx, np.zeros(0, np.float32), np.zeros(0, np.int32)
        t = self.scene.run(np.ascontiguousarray(origins[idx]), np.ascontiguousarray(directions[idx]),
                           query="DISTANCE")
        return idx, np.asarray(t, np.float32), face[idx]


class StaticCaster:
    """Every non-moving object (and the ground, if any) in one world-frame Embree scene."""

    def __init__(self, objects: list[SceneObject], ground_half_m: float | None = None):
        vs, fs, track, cls, refl, n = [], [], [], [], [], 0
        for o in objects:
            vs.append(o.world_vertices(0.0))
            fs.append(o.mesh.faces + n)
            n += len(o.mesh.vertices)
            k = len(o.mesh.faces)
            track.append(np.full(k, o.track_id, np.uint32))
            cls.append(np.full(k, o.class_id, np.uint8))
            refl.append(o.mesh.reflectivity)
        if ground_half_m is not None:
            g = ground_half_m
            vs.append(np.array([[-g, -g, 0], [g, -g, 0], [g, g, 0], [-g, g, 0]], float))
            fs.append(np.array([[0, 1, 2], [0, 2, 3]]) + n)
            track.append(np.zeros(2, np.uint32))
            cls.append(np.full(2, class_by_name("ground").id, np.uint8))
            refl.append(np.full(2, GROUND_REFLECTIVITY, np.float32))
        cat = lambda xs, dt, shape: np.concatenate(xs).astype(dt) if xs else np.zeros(shape, dt)  # noqa: E731
        self.mesh = _Mesh(cat(vs, np.float64, (0, 3)), cat(fs, np.int32, (0, 3)))
        self.track, self.cls = cat(track, np.uint32, 0), cat(cls, np.uint8, 0)
        self.refl = cat(refl, np.float32, 0)

    def cast(self, hits: Hits, origins: np.ndarray, directions: np.ndarray, max_t: float) -> None:
        idx, t, face = self.mesh.cast(origins, directions, max_t)
        cos = np.abs(np.einsum("ij,ij->i", self.mesh.normals[face], directions[idx]))
        hits.update(idx, t, cos, self.refl[face], self.track[face], self.cls[face])


class MovingCaster:
    """One moving object, cast in its own frame at each ray's firing time."""

    def __init__(self, obj: SceneObject):
        self.obj = obj
        self.mesh = _Mesh(obj.mesh.vertices, obj.mesh.faces)
        self.radius = obj.radius

    def cast(self, hits: Hits, origin: np.ndarray, directions: np.ndarray, step_times_s: np.ndarray,
             lasers: int, max_t: float) -> None:
        """``directions`` are world-frame, step-major (S*L, 3); ``step_times_s`` (S,) absolute."""
        R, pos = self.obj.pose(step_times_s)
        w = pos - origin  # (S, 3) sensor -> object centre at each step
        d = directions.reshape(len(step_times_s), lasers, 3)
        along = np.einsum("slj,sj->sl", d, w)
        perp2 = np.einsum("sj,sj->s", w, w)[:, None] - along**2
        cand = (along > -self.radius) & (perp2 < self.radius**2)
        s_idx, l_idx = np.nonzero(cand)
        if not len(s_idx):
            return
        Rt = np.transpose(R[s_idx], (0, 2, 1))  # local <- world, per candidate ray
        o_local = np.einsum("nij,nj->ni", Rt, origin - pos[s_idx]).astype(np.float32)
        d_local = np.einsum("nij,nj->ni", Rt, d[s_idx, l_idx]).astype(np.float32)
        sub, t, face = self.mesh.cast(o_local, d_local, max_t)
        if not len(sub):
            return
        idx = s_idx[sub] * lasers + l_idx[sub]
        cos = np.abs(np.einsum("ij,ij->i", self.mesh.normals[face], d_local[sub]))
        k = len(sub)
        hits.update(idx, t, cos, self.obj.mesh.reflectivity[face],
                    np.full(k, self.obj.track_id, np.uint32), np.full(k, self.obj.class_id, np.uint8))


__all__ = ["Hits", "MovingCaster", "StaticCaster", "yaw_matrices"]
