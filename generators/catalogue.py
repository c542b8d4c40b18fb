"""The random object catalogue: a scene's trees, primitives and drones, drawn from seeded pools.

Trees and drones come from pools (``tree_pool_size``, ``drone_pool_size`` meshes, each from its own
seed), so that a dataset builds each pool mesh, and its BVH, once per process; primitives are made
per scene. Where the bodies go is :mod:`.layout`'s job.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import airframes, meshes
from .config import SceneConfig
from .meshes import ObjectMesh
from .scene import Body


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
    """A drone of a span from ``drone_span_m``: a pool mesh scaled to it (or a unique mesh), of the
    dark material with probability ``dark_drone_fraction``."""
    span = float(rng.uniform(*cfg.drone_span_m))
    dark = cfg.dark_drone_fraction > 0 and rng.random() < cfg.dark_drone_fraction
    if cfg.drone_pool_size <= 0:
        rotors = 6 if rng.random() < cfg.hexacopter_fraction else 4
        mesh = meshes.drone(rng, span, rotors)
        return Body(darkened(mesh, rng) if dark else mesh)
    k = int(rng.integers(cfg.drone_pool_size))
    if cfg.airframes:
        args = (cfg.airframes, cfg.payload_fraction, cfg.landing_gear_fraction, cfg.drone_tilt_deg,
                cfg.drone_pool_seed, k)
        return Body(_pool_dark_airframe(*args) if dark else _pool_airframe(*args), span)
    if dark:
        return Body(_pool_dark_drone(cfg.hexacopter_fraction, cfg.drone_pool_seed, k), span)
    return Body(_pool_drone(cfg.hexacopter_fraction, cfg.drone_pool_seed, k), span)


def darkened(mesh: ObjectMesh, rng: np.random.Generator) -> ObjectMesh:
    """The same airframe in the dark drone material (one albedo for the whole airframe)."""
    refl = np.full(len(mesh.faces), rng.uniform(*meshes.REFLECTIVITY["drone_dark"]), np.float32)
    return ObjectMesh(mesh.vertices, mesh.faces, refl, mesh.class_id, mesh.kind)


@lru_cache(maxsize=512)
def _pool_dark_drone(hexacopter_fraction: float, seed: int, k: int) -> ObjectMesh:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 2, k]))
    return darkened(_pool_drone(hexacopter_fraction, seed, k), rng)


@lru_cache(maxsize=512)
def _pool_airframe(kinds: tuple[str, ...], payload_fraction: float, gear_fraction: float,
                   tilt_deg: tuple[float, float], seed: int, k: int) -> ObjectMesh:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3, k]))
    kind = kinds[int(rng.integers(len(kinds)))]
    mesh = airframes.airframe(rng, kind, payload=bool(rng.random() < payload_fraction),
                              gear=bool(rng.random() < gear_fraction))
    return airframes.tilted(mesh, float(np.deg2rad(rng.uniform(*tilt_deg))), float(rng.uniform(0, 2 * np.pi)))


@lru_cache(maxsize=512)
def _pool_dark_airframe(kinds: tuple[str, ...], payload_fraction: float, gear_fraction: float,
                        tilt_deg: tuple[float, float], seed: int, k: int) -> ObjectMesh:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 4, k]))
    return darkened(_pool_airframe(kinds, payload_fraction, gear_fraction, tilt_deg, seed, k), rng)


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
