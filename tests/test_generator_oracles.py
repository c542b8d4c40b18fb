"""The generator against oracles that do not share its code: each test here fails on a hand
mutation that the rest of the suite let through (listed in each docstring; see issue 6).

Oracles: object poses from the trajectories' closed forms and SciPy rotations, ray-plane and
ray-box intersections by hand, the detection and intensity formulas of ``NoiseConfig``'s docstring,
numpy's own ``SeedSequence.spawn``.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from skyscan.config import from_dict
from skyscan.format import Dataset
from skyscan.generators.dataset import TRACK_STRIDE
from skyscan.generators.config import GroupConfig, SceneConfig
from skyscan.generators.dataset import generate_dataset, splits
from skyscan.generators.dataset import test_pools as with_test_pools
from skyscan.generators.catalogue import object_meshes
from skyscan.generators.layout import place
from skyscan.generators.presets import resolve
from skyscan.generators.scenarios import build_objects
from skyscan.generators.sensors import sensor_model, sweep_rays
from skyscan.generators.sequence import generate_frames
from skyscan.generators.trajectories import linear, static

from scenes import group, mesh_object

HDL_RATE = 20833.0


def _world_vertices(obj, t: float) -> np.ndarray:
    """An object's vertices in the world at ``t``, from its trajectory's closed form and SciPy."""
    pos, yaw, _ = obj.trajectory.state([t])
    R = Rotation.from_euler("z", float(yaw[0])).as_matrix()
    return (obj.scale * obj.mesh.vertices) @ R.T + pos[0]


def _box_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Largest separation along x, y or z of the axis-aligned boxes of two point sets (< 0: overlap)."""
    lo_a, hi_a, lo_b, hi_b = a.min(0), a.max(0), b.min(0), b.max(0)
    return float(np.max(np.maximum(lo_b - hi_a, lo_a - hi_b)))


def _surface_distance(a, b, n: int = 3000, seed: int = 0) -> float:
    """Distance between points sampled on two meshes (world vertices, faces): never below the true
    mesh-to-mesh distance, and about 0 where the meshes overlap."""
    pa, _ = trimesh.sample.sample_surface(trimesh.Trimesh(*a, process=False), n, seed=seed)
    pb, _ = trimesh.sample.sample_surface(trimesh.Trimesh(*b, process=False), n, seed=seed)
    return float(cKDTree(pb).query(pa)[0].min())


@pytest.mark.parametrize("seed", range(6))
def test_placed_objects_keep_the_margin_by_their_own_vertices(seed):
    """Mutant killed: the layout's overlap check disabled. The field is crowded enough that random
    placement without the check overlaps in every seed; the oracle never calls boxes_overlap or
    world_bounds."""
    cfg = SceneConfig(field_size_m=18.0, sensor_clearance_m=1.0, trees=(2, 2), primitives=(6, 6),
                      drones=(3, 3), drone_altitude_m=(0.5, 3.0), tree_pool_size=4)
    rng = np.random.default_rng(seed)
    objs = place(rng, cfg, object_meshes(rng, cfg))
    verts = [(_world_vertices(o, 0.0), o.mesh.faces) for o in objs]
    for (va, fa), (vb, fb) in itertools.combinations(verts, 2):
        assert _box_gap(va, vb) >= cfg.margin_m - 1e-9
        assert _surface_distance((va, fa), (vb, fb), n=400) >= cfg.margin_m - 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_background_keeps_off_the_whole_path_of_the_movers(seed):
    """Mutant killed: the movers' swept bounds ignored (only their start pose is an obstacle). The
    oracle is each mover's vertices at every frame time, from its trajectory."""
    g = from_dict(GroupConfig, {"name": "x", "scenario": "linear", "frames": 30,
                                "scene": {"field_size_m": 30.0, "trees": [0, 0], "primitives": [16, 16],
                                          "drones": [2, 2], "primitive_size_m": [1.0, 2.0]},
                                "motion": {"speed_mps": [10.0, 12.0], "range_m": [4.0, 8.0]}})
    times = np.arange(31) * 0.1
    objs = build_objects(np.random.default_rng(seed), g, 3.0, times)
    movers = [o for o in objs if o.moving]
    still = [_world_vertices(o, 0.0) for o in objs if not o.moving]
    assert len(movers) == 2 and len(still) == 16
    for m in movers:
        for t in times:
            vm = _world_vertices(m, t)
            for vs in still:
                assert _box_gap(vm, vs) >= g.scene.margin_m - 1e-9, f"mover {m.track_id} at {t:.1f} s"


def _plane_object(track_id: int, x_m: float, half_m: float, sensor_z: float, cls: str = "cube",
                  reflectivity: float = 0.5):
    m = trimesh.creation.box(extents=(0.01, 2 * half_m, 2 * half_m))
    return mesh_object(m, track_id, cls, static((x_m + 0.005, 0, sensor_z)), reflectivity)


@pytest.mark.parametrize("order", ["near first", "far first"])
def test_a_nearer_object_hides_a_farther_one(order):
    """Mutant killed: occlusion removed (every hit overwrites the one before, whatever its range).
    A 2 m plate at 10 m stands in front of a 20 m wall at 20 m; the oracle is the ray-plane
    intersection by hand."""
    near, far = _plane_object(1, 10.0, 1.0, 2.0), _plane_object(2, 20.0, 10.0, 2.0, "cylinder")
    objs = [near, far] if order == "near first" else [far, near]
    (frame,) = generate_frames(group(mount={"height_m": 2.0}), np.random.SeedSequence(0), objects=objs)
    p = frame.points
    xyz = p.xyz.astype(np.float64)
    d = xyz / np.linalg.norm(xyz, axis=1, keepdims=True)
    on_plate = d[:, 0] > 0
    hit = 10.0 * d[on_plate] / d[on_plate, :1]  # where each ray crosses x = 10 m
    inside = np.zeros(len(d), bool)
    inside[on_plate] = np.all(np.abs(hit[:, 1:]) < 1.0 - 1e-3, axis=1)
    grazing = np.zeros(len(d), bool)
    grazing[on_plate] = np.all(np.abs(hit[:, 1:]) < 1.0 + 1e-3, axis=1) & ~inside[on_plate]
    assert inside.sum() > 500
    assert np.all(p.instance[inside] == 1)
    np.testing.assert_allclose(np.linalg.norm(xyz[inside], axis=1), 10.0 / d[inside, 0], atol=1e-4)
    assert np.all(p.instance[~inside & ~grazing] == 2)  # the wall is seen only around the plate
    assert (p.instance == 2).sum() > 5 * inside.sum()


def _ray_box(o: np.ndarray, d: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Entry distance of rays (N, 3) into the box |x| <= half (inf where they miss): slabs."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((t_near <= t_far) & (t_far > 0), np.maximum(t_near, 0.0), np.inf)


@pytest.mark.parametrize("start, heading", [
    ((8.0, -3.0, 2.0), np.pi / 2 + 0.3),  # crossing in front, 8 m out
    ((-0.5, 0.4, 2.1), 0.0),  # passing 0.25 m beside the sensor, inside its bounding sphere
])
def test_a_moving_object_is_hit_by_exactly_the_rays_that_reach_it(start, heading):
    """Mutants killed: moving-object culling made tighter than the object's bounding sphere (a
    smaller sphere, or no rays whose closest approach is behind the centre). The oracle casts every
    ray of the sweep, at its own firing time, at the box by hand."""
    half = np.array([1.6, 0.15, 0.15])  # a long thin box: most of it far from its centre
    mover = mesh_object(trimesh.creation.box(extents=2 * half), 1, "drone", linear(start, heading, 15.0))
    (frame,) = generate_frames(group(mount={"height_m": 2.0}), np.random.SeedSequence(0), objects=[mover])
    rays = sweep_rays(sensor_model("hdl64e"), 10.0)
    k = np.arange(rays.steps * rays.lasers) // rays.lasers
    pos, yaw, _ = mover.trajectory.state(k / HDL_RATE)
    Rt = Rotation.from_euler("z", yaw[:, None]).inv().as_matrix()  # local <- world, per ray
    o_local = np.einsum("nij,nj->ni", Rt, np.array([0.0, 0.0, 2.0]) - pos)
    d_local = np.einsum("nij,nj->ni", Rt, rays.directions.astype(np.float64))
    t = _ray_box(o_local, d_local, half)
    # rays grazing an edge may go either way in float32: leave those out of the comparison
    t_in, t_out = _ray_box(o_local, d_local, half - 1e-3), _ray_box(o_local, d_local, half + 1e-3)
    sure_hit = np.isfinite(t_in) & (t_out > 0.9 + 1e-3)  # the HDL-64E reports nothing nearer 0.9 m
    sure_miss = ~np.isfinite(t_out) | (t_in < 0.9 - 1e-3)
    got = np.zeros(len(t), bool)
    steps = np.round(frame.points.t_offset_ns.astype(np.float64) * HDL_RATE / 1e9).astype(np.int64)
    got[steps * rays.lasers + frame.points.ring] = True
    assert sure_hit.sum() > 200
    assert np.all(got[sure_hit]) and not np.any(got[sure_miss])
    idx = steps * rays.lasers + frame.points.ring
    np.testing.assert_allclose(np.linalg.norm(frame.points.xyz, axis=1), t[idx], atol=2e-3)


def _wall_group(**noise) -> GroupConfig:
    return group(mount={"height_m": 2.0}, noise=noise)


def test_dropout_follows_the_documented_detection_probability():
    """Mutant killed: dropout never applied. A dark (10 %) wall at 50 m: the oracle is the
    docstring's p = 1 / (1 + (q0 / q) ** 4), q = rho cos(theta) / r^2, q0 = 0.1 / 50^2."""
    wall = _plane_object(1, 50.0, 12.0, 2.0, reflectivity=0.1)
    (all_hits,) = generate_frames(_wall_group(), np.random.SeedSequence(4), objects=[wall])
    (kept,) = generate_frames(_wall_group(dropout=True), np.random.SeedSequence(4), objects=[wall])
    xyz = all_hits.points.xyz.astype(np.float64)
    r = np.linalg.norm(xyz, axis=1)
    q = 0.1 * np.abs(xyz[:, 0] / r) / r**2
    p = 1.0 / (1.0 + ((0.1 / 50.0**2) / q) ** 4)
    expected, sd = p.sum(), np.sqrt((p * (1 - p)).sum())
    assert len(r) > 2000 and 0.2 < p.mean() < 0.6
    assert abs(len(kept.points) - expected) < 5 * sd, (len(kept.points), expected, sd)


@pytest.mark.parametrize("x_m", [10.0, 40.0])
def test_intensity_is_apparent_reflectivity_with_two_way_attenuation(x_m):
    """Mutant killed: the intensity's attenuation changed. Oracle: rho cos(theta) exp(-2 a r)."""
    wall = _plane_object(1, x_m, 10.0, 2.0, reflectivity=0.5)
    (frame,) = generate_frames(_wall_group(), np.random.SeedSequence(0), objects=[wall])
    xyz = frame.points.xyz.astype(np.float64)
    r = np.linalg.norm(xyz, axis=1)
    want = 0.5 * np.abs(xyz[:, 0] / r) * np.exp(-2 * 0.002 * r)
    assert len(r) > 1000
    np.testing.assert_allclose(frame.points.intensity, want, rtol=2e-5)


@pytest.fixture(scope="module")
def pooled(tmp_path_factory) -> tuple[Path, object]:
    cfg_path = tmp_path_factory.mktemp("pools") / "pools.yaml"
    cfg_path.write_text("preset: tiny\ntrain_fraction: 0.5\nsensor: {model: vlp16, mount: {height_m: 2.0}}\n"
                        "scene: {trees: [2, 2], primitives: [0, 0], drones: [0, 0], field_size_m: 24.0,"
                        " tree_pool_size: 3}\n"
                        "groups:\n  - {name: scene, scenario: static, count: 4}\n")
    cfg, preset = resolve(cfg_path)
    out = cfg_path.parent / "ds"
    generate_dataset(cfg, out, preset=preset, workers=1)
    return out, cfg


def test_test_sequences_are_drawn_from_their_own_pools_in_the_files(pooled):
    """Mutant killed: disjoint train/test pools switched off inside generate_dataset. Every file
    must hold what its sequence's spawned seed gives with the pools of its split."""
    out, cfg = pooled
    ds = Dataset(out)
    test = set(splits(cfg)["test"])
    assert len(test) == 2
    seeds = np.random.SeedSequence(cfg.seed).spawn(4)
    g = cfg.groups[0]
    for i, sid in enumerate(ds.sequence_ids):
        # sequence i numbers its tracks from i * TRACK_STRIDE, so that ids are unique in the dataset
        (want,) = generate_frames(with_test_pools(g) if sid in test else g, seeds[i],
                                  track_offset=i * TRACK_STRIDE)
        (other,) = generate_frames(g if sid in test else with_test_pools(g), seeds[i],
                                   track_offset=i * TRACK_STRIDE)
        (got,) = ds.frames(sid)
        assert got.points.equals(want.points), sid
        assert not got.points.equals(other.points), sid  # the pools do make a difference


def test_each_file_records_its_own_spawned_seed(pooled):
    """Mutant killed: the recorded per-sequence seed zeroed (or the root seed recorded)."""
    out, cfg = pooled
    ds = Dataset(out)
    want = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(cfg.seed).spawn(4)]
    got = []
    for sid in ds.sequence_ids:
        with ds.open(sid) as r:
            got.append(r.info.seed)
    assert got == want and len(set(got)) == 4
