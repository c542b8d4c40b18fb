"""Ray casting with Embree (embreex), every ray at its own firing time.

Each object is its own Embree scene in its local frame, built once per mesh and reused wherever the
mesh appears (trees come from a pool, so a dataset builds each tree's BVH once per process). A ray
is cast into an object's frame by the inverse of the object's pose at the ray's firing time, so a
moving drone is hit where it is at that instant, not where it was when the sweep began. Only the
rays that can reach an object are cast at it: for a static object, the exact cone of rays that meets
its bounding sphere, found from the sweep's regular azimuth/laser grid without touching other rays;
for a moving one, a per-step bounding-sphere test. The ground, when present, is the plane z = 0,
intersected analytically. With a beam footprint (:mod:`.beam`) every ray is cast as a
fan of sub-rays, each keeping its own nearest hit; :mod:`.returns` merges them into echoes.
"""

from __future__ import annotations

import os
import weakref
from dataclasses import dataclass, field

import numpy as np
from embreex import rtcore, rtcore_scene
from embreex.mesh_construction import TriangleMesh

from skyscan.taxonomy import class_by_name

from .beam import subray_directions
from .meshes import ObjectMesh
from .scene import SceneObject
from .sensors import SweepRays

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
        self.scene = rtcore_scene.EmbreeScene(embree_device())
        # the indexed buffers: the same float32 triangles in the same order (so the same BVH and
        # hits), about half embreex's per-triangle copying cost of the unindexed path
        TriangleMesh(self.scene, np.ascontiguousarray(mesh.vertices, np.float32),
                     np.ascontiguousarray(mesh.faces, np.int32))
        v, f = mesh.vertices, mesh.faces
        a = v[f[:, 0]]
        e1, e2 = v[f[:, 1]] - a, v[f[:, 2]] - a
        n = np.empty_like(e1)  # e1 x e2, written out (np.cross's own arithmetic, without its overhead)
        n[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
        n[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
        n[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        self.normals = (n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)).astype(np.float32)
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
class SweepGeometry:
    """The rays of one sweep placed in the world by the sensor mount.

    With a beam footprint every ray is cast as ``fan`` sub-rays; ``cast_directions`` holds them
    ray-major (sub-ray k of ray i at ``i * fan + k``), and ``fan = 1`` casts the rays themselves.

    Attributes
    ----------
    rays : SweepRays
        Sensor-frame rays and their grid.
    rotation : (3, 3)
        World <- sensor rotation of the mount.
    origin : (3,) m
        Sensor position in the world.
    directions : float32 (N, 3)
        World-frame ray directions.
    cast_directions : float32 (N * fan, 3)
        World-frame directions of what is cast.
    fan : int
        Sub-rays per ray.
    weights : (fan,)
        Each sub-ray's share of its beam's energy.
    spread_rad : float
        Largest angle of a sub-ray off its ray.
    """

    rays: SweepRays
    rotation: np.ndarray
    origin: np.ndarray
    directions: np.ndarray
    cast_directions: np.ndarray
    fan: int = 1
    weights: np.ndarray = field(default_factory=lambda: np.ones(1))
    spread_rad: float = 0.0

    @classmethod
    def cached(cls, rays: SweepRays, pose: np.ndarray, divergence_rad: float = 0.0,
               subrays: int = 1) -> "SweepGeometry":
        """:meth:`from_pose`, remembered for the last few (rays, pose, beam) of this process."""
        key = (id(rays), np.asarray(pose, float).tobytes(), float(divergence_rad), int(subrays))
        sweep = _SWEEPS.get(key)
        if sweep is None or sweep.rays is not rays:
            if len(_SWEEPS) >= 8:
                _SWEEPS.pop(next(iter(_SWEEPS)))
            sweep = _SWEEPS[key] = cls.from_pose(rays, pose, divergence_rad, subrays)
        return sweep

    @classmethod
    def from_pose(cls, rays: SweepRays, pose: np.ndarray, divergence_rad: float = 0.0,
                  subrays: int = 1) -> "SweepGeometry":
        R = pose[:3, :3]
        d = rays.directions.astype(np.float64)
        dirs = np.ascontiguousarray((d @ R.T).astype(np.float32))
        if divergence_rad <= 0 or subrays <= 1:
            return cls(rays, R, pose[:3, 3].astype(np.float64), dirs, dirs)
        sub, weight, spread = subray_directions(d, subrays, divergence_rad)
        cast = np.ascontiguousarray((sub @ R.T).astype(np.float32))
        return cls(rays, R, pose[:3, 3].astype(np.float64), dirs, cast, int(subrays), weight, spread)

    def sub_indices(self, idx: np.ndarray) -> np.ndarray:
        """Indices into ``cast_directions`` of the sub-rays of rays ``idx``."""
        if self.fan == 1:
            return idx
        return (idx[:, None] * self.fan + np.arange(self.fan)[None, :]).ravel()

    def cone(self, centre: np.ndarray, radius: float, box: np.ndarray | None = None) -> np.ndarray:
        """Indices of the rays whose direction (or any of its sub-rays') lies within the cone that
        meets the sphere (``centre`` in the world, ``radius``), each once; found per laser from the
        azimuth grid. ``box`` (8, 3) narrows them as in :meth:`cones`."""
        boxes = None if box is None else np.asarray(box, float)[None]
        return self.cones(np.asarray(centre, float)[None], np.array([float(radius)]), boxes)[0]

    def cones(self, centres: np.ndarray, radii: np.ndarray, boxes: np.ndarray | None = None) -> list[np.ndarray]:
        """:meth:`cone` of several objects at once: centres (n, 3) and radii (n,) of spheres that
        hold them, world frame; one index array per object.

        ``boxes`` (n, 8, 3), world corners of boxes that hold the objects, narrow each set to the
        rays that can also meet the box: in the sensor frame a box lies within a band of heights and
        a vertical cylinder about its centre, so within an elevation band and an azimuth wedge. A
        ground object's sphere is centred on its base, so its box is much the tighter bound.
        """
        rays = self.rays
        el = rays.elevation_rad
        c = (np.asarray(centres, float) - self.origin) @ self.rotation  # sensor frame
        radii = np.asarray(radii, float)
        dist = np.sqrt(np.einsum("nj,nj->n", c, c))
        inside = dist <= radii * 1.001  # the sensor is inside the sphere: every direction meets it
        safe = np.where(inside, 1.0, dist)
        beta = np.arcsin(np.clip(radii / safe, 0.0, 1.0)) + self.spread_rad
        theta = np.arcsin(np.clip(c[:, 2] / safe, -1.0, 1.0))
        in_cone = np.abs(el[None, :] - theta[:, None]) <= beta[:, None]
        # angle between a ray (e, a) and the axis (theta, phi) is <= beta iff
        # cos(a - phi) >= (cos beta - sin e sin theta) / (cos e cos theta)
        denom = np.maximum(np.cos(el)[None, :] * np.cos(theta)[:, None], 1e-12)
        cos_dphi = (np.cos(beta)[:, None] - np.sin(el)[None, :] * np.sin(theta)[:, None]) / denom
        dphi = np.arccos(np.clip(cos_dphi, -1.0, 1.0))
        phi = np.broadcast_to(np.arctan2(c[:, 1], c[:, 0])[:, None], dphi.shape)
        in_cone[inside], dphi[inside] = True, np.pi
        if boxes is not None:
            band, wedge, box_phi = self._box_bounds(np.asarray(boxes, float))
            in_cone &= band
            # the narrower of the two azimuth ranges, each about its own centre
            narrower = wedge < dphi
            phi = np.where(narrower, box_phi[:, None], phi)
            dphi = np.where(narrower, wedge, dphi)
        obj, lasers = np.nonzero(in_cone)  # object-major, lasers ascending
        phi, dphi = phi[obj, lasers], dphi[obj, lasers]
        step = rays.azimuth_step_rad
        # the head azimuth a_k = start - k * step; laser l points at a_k + offset_l
        centre_k = np.mod(rays.azimuth_start_rad + rays.azimuth_offset_rad[lasers] - phi, 2 * np.pi) / step
        half = dphi / step + 1.0
        turn = 2 * np.pi / step
        S, L = rays.steps, rays.lasers
        full = half >= turn / 2
        # per laser, up to three step ranges (the cone, and its images one turn either side)
        kc = centre_k[~full, None] + np.array([-turn, 0.0, turn])[None, :]
        hw = half[~full, None]
        start = np.clip(np.ceil(kc - hw), 0, S).astype(np.int64).ravel()
        stop = np.clip(np.floor(kc + hw) + 1, 0, S).astype(np.int64).ravel()
        n = np.maximum(stop - start, 0)
        ks = np.repeat(start - np.cumsum(n) + n, n) + np.arange(n.sum())
        part = ks * L + np.repeat(np.repeat(lasers[~full], 3), n)
        part_at = np.searchsorted(np.repeat(np.repeat(obj[~full], 3), n), np.arange(len(radii) + 1))
        full_lasers, full_obj = lasers[full], obj[full]
        full_at = np.searchsorted(full_obj, np.arange(len(radii) + 1))
        out = []
        for i in range(len(radii)):
            idx = part[part_at[i]:part_at[i + 1]]
            if full_at[i + 1] > full_at[i]:
                every = np.arange(S)[:, None] * L + full_lasers[full_at[i]:full_at[i + 1]][None, :]
                idx = np.concatenate([idx, every.ravel()])
            out.append(idx)
        return out

    def _box_bounds(self, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For boxes (n, 8 world corners): which lasers' elevations (n, L) bool can meet each, the
        half-width (n, L) rad of the azimuth wedge it spans at each laser (pi: all of it), and the
        wedge's centre azimuth (n,) rad; sub-ray spread and float32 rounding included."""
        c = (boxes - self.origin) @ self.rotation  # sensor frame
        lo, hi = c.min(axis=1), c.max(axis=1)
        mid = 0.5 * (lo[:, :2] + hi[:, :2])
        r_xy = np.sqrt(((c[:, :, :2] - mid[:, None, :]) ** 2).sum(axis=2).max(axis=1))
        rho = np.hypot(mid[:, 0], mid[:, 1])
        near, far = np.maximum(rho - r_xy, 0.0), rho + r_xy
        # elevation atan2(z, horizontal distance) over z in [lo, hi] and distance in [near, far]
        top = np.arctan2(hi[:, 2], np.where(hi[:, 2] > 0, near, far))
        bottom = np.arctan2(lo[:, 2], np.where(lo[:, 2] < 0, near, far))
        el = self.rays.elevation_rad
        slack = self.spread_rad + 1e-5
        band = (el[None, :] >= bottom[:, None] - slack) & (el[None, :] <= top[:, None] + slack)
        over = rho <= r_xy * 1.001  # the box spans the sensor's vertical axis: every azimuth
        # a sub-ray off its ray by the spread turns by up to spread / cos(elevation) in azimuth
        widen = self.spread_rad / np.maximum(np.cos(np.abs(el) + self.spread_rad), 1e-3)
        wedge = np.arcsin(np.clip(r_xy / np.where(over, 1.0, rho), 0.0, 1.0))[:, None] + widen[None, :] + 1e-5
        wedge[over] = np.pi
        return band, wedge, np.arctan2(mid[:, 1], mid[:, 0])


_SWEEPS: dict = {}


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

    The object's pose comes from ``obj.pose(t)`` alone, so any motion (a trajectory, moving
    parts) is cast the same way.
    """
    L = sweep.rays.lasers * sweep.fan  # what is cast per firing step
    R, pos = obj.pose(step_times_s)
    w = pos - sweep.origin  # (S, 3) sensor -> object centre at each step
    r = obj.radius
    # a step's rays can meet the sphere only if its fan of lasers comes within the sphere's
    # angular radius of the centre (angle to the fan's mean <= fan half-angle + asin(r / dist))
    mean, fan = step_fans(sweep)
    dist = np.sqrt(np.einsum("sj,sj->s", w, w))
    reach = fan + np.arcsin(np.clip(r / np.maximum(dist, 1e-9), 0.0, 1.0))
    steps = np.flatnonzero((dist <= r) | (np.einsum("sj,sj->s", mean, w) >= dist * np.cos(np.minimum(reach, np.pi))))
    if not len(steps):
        return
    d = sweep.cast_directions.reshape(len(step_times_s), L, 3)[steps]  # every sub-ray is tested
    ws = w[steps]
    along = np.einsum("slj,sj->sl", d, ws)
    perp2 = np.einsum("sj,sj->s", ws, ws)[:, None] - along**2
    c_idx, l_idx = np.nonzero((along > -r) & (perp2 < r * r))
    if not len(c_idx):
        return
    s_idx = steps[c_idx]
    Rt = np.transpose(R[s_idx], (0, 2, 1)) / obj.scale  # local <- world, per candidate ray
    o_local = np.einsum("nij,nj->ni", Rt, sweep.origin - pos[s_idx]).astype(np.float32)
    d_local = np.einsum("nij,nj->ni", Rt, d[c_idx, l_idx]).astype(np.float32)
    em = embree_mesh(obj.mesh)
    sub, t, face = em.cast(o_local, d_local, max_t)
    if len(sub):
        cos = obj.scale * np.abs(np.einsum("ij,ij->i", em.normals[face], d_local[sub]))
        hits.update(s_idx[sub] * L + l_idx[sub], t, cos, em.reflectivity[face], obj.track_id,
                    obj.class_id)


_FANS: "weakref.WeakKeyDictionary[SweepGeometry, tuple[np.ndarray, np.ndarray]]" = weakref.WeakKeyDictionary()


def step_fans(sweep: SweepGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Per firing step: the unit mean direction (S, 3) of its rays (sub-rays included) and the
    largest angle (S,) rad of any of them from it (with a small allowance for float32 directions);
    cached per sweep."""
    fans = _FANS.get(sweep)
    if fans is None:
        d = sweep.cast_directions.reshape(sweep.rays.steps, sweep.rays.lasers * sweep.fan, 3)
        d = d.astype(np.float64)
        mean = d.sum(axis=1)
        mean /= np.maximum(np.linalg.norm(mean, axis=1, keepdims=True), 1e-12)
        cos = np.clip(np.einsum("slj,sj->sl", d, mean), -1.0, 1.0)
        fans = _FANS[sweep] = (mean, np.arccos(cos.min(axis=1)) + 1e-4)
    return fans


def cast_ground(hits: Hits, sweep: SweepGeometry, max_t: float) -> None:
    """The ground plane z = 0, analytically."""
    dz = sweep.cast_directions[:, 2].astype(np.float64)
    idx = np.flatnonzero(dz < -1e-9)
    t = (-sweep.origin[2] / dz[idx]).astype(np.float32)
    ok = (t > 0) & (t < max_t)
    idx, t = idx[ok], t[ok]
    hits.update(idx, t, -dz[idx].astype(np.float32), np.full(len(idx), GROUND_REFLECTIVITY, np.float32),
                0, GROUND_CLASS)
