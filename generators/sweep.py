"""The rays of one sweep placed in the world, and which of them can reach an object.

:class:`SweepGeometry` holds a sweep's world-frame rays (and, with a beam footprint, their
sub-rays); :meth:`SweepGeometry.cones` finds, from the sweep's regular azimuth/laser grid and
without touching other rays, the rays that can meet a still object: those within the cone of its
bounding sphere and within the elevation band and azimuth wedge of its box. :func:`step_fans` gives
each firing step's fan of rays, for moving objects' per-step test.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from .beam import subray_directions
from .sensors import SweepRays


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


@dataclass(frozen=True)
class LaserBand:
    """Each column of a sweep's (step, laser) grid by its elevation in the sensor frame, where a
    spinning sensor's lasers keep their elevation: the columns sorted by the middle of their
    elevation range over the sweep, and the largest half-width of a range (a sub-ray's wobbles)."""

    order: np.ndarray  # (L,) column indices, by elevation
    centre: np.ndarray  # (L,) rad, sorted
    half: float  # rad


_BANDS: "weakref.WeakKeyDictionary[SweepGeometry, LaserBand]" = weakref.WeakKeyDictionary()


def laser_band(sweep: SweepGeometry) -> LaserBand:
    """The sweep's :class:`LaserBand`, cached per sweep."""
    band = _BANDS.get(sweep)
    if band is None:
        d = sweep.cast_directions.reshape(sweep.rays.steps, sweep.rays.lasers * sweep.fan, 3) @ sweep.rotation
        elev = np.arcsin(np.clip(d[..., 2] / np.linalg.norm(d, axis=-1), -1.0, 1.0))  # (S, L)
        lo, hi = elev.min(axis=0), elev.max(axis=0)
        order = np.argsort((lo + hi) / 2, kind="stable")
        band = _BANDS[sweep] = LaserBand(order, ((lo + hi) / 2)[order], float(np.max(hi - lo) / 2))
    return band


#: Angle (rad) added to each side of a band: far more than the rounding of any elevation in it.
BAND_PAD_RAD = 1e-6


def rays_near_sphere(sweep: SweepGeometry, w: np.ndarray, dist: np.ndarray,
                     radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(k, l): rows of ``w`` and laser columns of the rays that may pass within ``radius`` of a
    sphere whose centre is ``w`` (K, 3) from the sensor, at ``dist`` (K,), at each of K firing
    steps, step by step and each step's columns in increasing order (as ``np.nonzero`` walks the
    (step, column) grid).

    A ray within ``radius`` of a centre more than 1.5 radii away points within asin(radius /
    dist) of it, so its elevation lies that close to the centre's: only the columns of that
    elevation band are kept (all of them at a step whose centre is nearer).
    """
    band = laser_band(sweep)
    L = len(band.order)
    elev = np.arcsin(np.clip((w @ sweep.rotation)[:, 2] / np.maximum(dist, 1e-9), -1.0, 1.0))
    alpha = np.arcsin(np.minimum(radius / np.maximum(dist, 1e-9), 1.0)) + band.half + BAND_PAD_RAD
    near = dist <= 1.5 * radius
    lo = np.searchsorted(band.centre, np.where(near, -np.inf, elev - alpha), side="left")
    hi = np.searchsorted(band.centre, np.where(near, np.inf, elev + alpha), side="right")
    counts = hi - lo
    k = np.repeat(np.arange(len(w)), counts)
    start = np.repeat(lo - (np.cumsum(counts) - counts), counts)
    col = band.order[start + np.arange(len(k))]
    o = np.argsort(k * L + col, kind="stable")
    return k[o], col[o]
