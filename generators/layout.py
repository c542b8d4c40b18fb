"""Random scene layout: trees, primitives and drones over the field, none overlapping."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from skyscan.errors import LayoutError
from skyscan.taxonomy import DRONE_ID

from . import airframes, meshes
from .config import SceneConfig
from .meshes import ObjectMesh
from .scene import Body, SceneObject, boxes_overlap
from .trajectories import static


def random_tree_mesh(rng: np.random.Generator, cfg: SceneConfig) -> ObjectMesh:
    """A tree from the scene's pool (or a unique one if the pool is off)."""
    if cfg.tree_pool_size <= 0:
        return meshes.tree(rng, float(rng.uniform(*cfg.tree_height_m)),
                           float(rng.uniform(*cfg.canopy_radius_m)),
                           float(rng.uniform(*cfg.leaf_density_per_m3)), cfg.leaf_size_m)
    k = int(rng.integers(cfg.tree_pool_size))
    return _pool_tree(cfg.tree_height_m, cfg.canopy_radius_m, cfg.leaf_density_per_m3, cfg.leaf_size_m,
                      cfg.tree_pool_seed, k)


@lru_cache(maxsize=512)
def _pool_tree(height_m, canopy_radius_m, density, leaf_size_m: float, seed: int, k: int) -> ObjectMesh:
    rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
    return meshes.tree(rng, float(rng.uniform(*height_m)), float(rng.uniform(*canopy_radius_m)),
                       float(rng.uniform(*density)), leaf_size_m)


def random_drone(rng: np.random.Generator, cfg: SceneConfig) -> Body:
    """A drone of a span from ``drone_span_m``: a pool mesh scaled to it (or a unique mesh)."""
    span = float(rng.uniform(*cfg.drone_span_m))
    if cfg.drone_pool_size <= 0:
        rotors = 6 if rng.random() < cfg.hexacopter_fraction else 4
        return Body(meshes.drone(rng, span, rotors))
    k = int(rng.integers(cfg.drone_pool_size))
    if cfg.airframes:
        return Body(_pool_airframe(cfg.airframes, cfg.payload_fraction, cfg.landing_gear_fraction,
                                   cfg.drone_tilt_deg, cfg.drone_pool_seed, k), span)
    return Body(_pool_drone(cfg.hexacopter_fraction, cfg.drone_pool_seed, k), span)


@lru_cache(maxsize=512)
def _pool_airframe(kinds: tuple[str, ...], payload_fraction: float, gear_fraction: float,
                   tilt_deg: tuple[float, float], seed: int, k: int) -> ObjectMesh:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3, k]))
    kind = kinds[int(rng.integers(len(kinds)))]
    mesh = airframes.airframe(rng, kind, payload=bool(rng.random() < payload_fraction),
                              gear=bool(rng.random() < gear_fraction))
    return airframes.tilted(mesh, float(np.deg2rad(rng.uniform(*tilt_deg))), float(rng.uniform(0, 2 * np.pi)))


@lru_cache(maxsize=512)
def _pool_drone(hexacopter_fraction: float, seed: int, k: int) -> ObjectMesh:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1, k]))
    rotors = 6 if rng.random() < hexacopter_fraction else 4
    return meshes.drone(rng, 1.0, rotors)


def _count(rng: np.random.Generator, lo_hi: tuple[int, int]) -> int:
    return int(rng.integers(lo_hi[0], lo_hi[1] + 1))


def object_meshes(rng: np.random.Generator, cfg: SceneConfig, drones: bool = True) -> list[Body]:
    """The bodies of one random scene, largest first (trees, primitives, then drones)."""
    out = []
    for _ in range(_count(rng, cfg.trees)):
        out.append(Body(random_tree_mesh(rng, cfg)))
    for _ in range(_count(rng, cfg.primitives)):
        kind = cfg.primitive_kinds[int(rng.integers(len(cfg.primitive_kinds)))]
        out.append(Body(meshes.primitive(rng, kind, float(rng.uniform(*cfg.primitive_size_m)))))
    if drones:
        for _ in range(_count(rng, cfg.drones)):
            out.append(random_drone(rng, cfg))
    return out


def place(rng: np.random.Generator, cfg: SceneConfig, bodies: list[Body],
          fixed: list[SceneObject] = (), first_track_id: int = 1,
          sweep_times: np.ndarray | None = None) -> list[SceneObject]:
    """Place ``bodies`` uniformly over the field, none within ``margin_m`` of another.

    Ground objects stand on z = 0; drones hover at an altitude from ``drone_altitude_m``. Objects
    in ``fixed`` (for example a scenario's moving drones) are obstacles too, over their swept
    bounds at ``sweep_times``. Each object gets ``max_tries`` draws; if one cannot be placed, a
    :class:`LayoutError` says which and why.
    """
    half = cfg.field_size_m / 2
    times = np.array([0.0]) if sweep_times is None else np.asarray(sweep_times)
    taken = [o.world_bounds(times) for o in fixed]
    placed: list[SceneObject] = []
    for i, (mesh, scale) in enumerate(bodies):
        lo, hi = scale * mesh.bounds
        reach = float(np.hypot(np.abs([lo[0], hi[0]]).max(), np.abs([lo[1], hi[1]]).max()))
        if reach >= half:
            raise LayoutError(f"object {i + 1} ({mesh.kind}, {2 * reach:.1f} m wide) does not fit in a "
                              f"{cfg.field_size_m:g} m field")
        is_drone = mesh.class_id == DRONE_ID
        for _ in range(cfg.max_tries):
            xy = rng.uniform(-half + reach, half - reach, 2)
            if np.hypot(*xy) < cfg.sensor_clearance_m + reach:
                continue
            z = float(rng.uniform(*cfg.drone_altitude_m)) if is_drone else 0.0
            obj = SceneObject(first_track_id + i, mesh, static((xy[0], xy[1], z), rng.uniform(0, 2 * np.pi)),
                              scale)
            bounds = obj.world_bounds(0.0)
            if not any(boxes_overlap(bounds, b, cfg.margin_m) for b in taken):
                placed.append(obj)
                taken.append(bounds)
                break
        else:
            raise LayoutError(
                f"cannot place object {i + 1} of {len(bodies)} ({mesh.kind}, {2 * reach:.1f} m wide) "
                f"in a {cfg.field_size_m:g} m field after {cfg.max_tries} tries: {len(taken)} objects "
                f"already fill it; lower the object counts or enlarge scene.field_size_m")
    return placed
