"""Beam divergence (sub-rays over the footprint), echoes, dual returns and dark drones."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from skyscan.generators.config import SceneConfig
from skyscan.generators.catalogue import random_drone
from skyscan.generators.meshes import REFLECTIVITY
from skyscan.generators.beam import footprint_pattern
from skyscan.generators.sweep import SweepGeometry
from skyscan.generators.returns import footprint_echoes
from skyscan.generators.sensors import sensor_model, sweep_rays
from skyscan.generators.sequence import generate_frames
from skyscan.generators.trajectories import linear, static

from scenes import group, mesh_object

SENSOR_Z = 2.0
INF = np.inf


def _echoes(t, s, dual):
    t, s = np.array([t], float), np.array([s], float)
    ids = np.arange(t.shape[1], dtype=np.uint32)[None, :] + 1
    return footprint_echoes(t, s, ids, ids.astype(np.uint8), 0.75, dual)


def test_echoes_merge_near_hits_by_energy_and_pick_strongest_and_last():
    # two hits 0.1 m apart merge (energy 0.5, range (0.2 * 10 + 0.3 * 10.1) / 0.5 = 10.06), one at 15 m
    e = _echoes([10.0, 15.0, 10.1, INF], [0.2, 0.4, 0.3, 0.0], dual=True)
    np.testing.assert_allclose(e.t, [10.06, 15.0])
    np.testing.assert_allclose(e.strength, [0.5, 0.4], rtol=1e-6)
    assert e.return_id.tolist() == [0, 1] and e.ray.tolist() == [0, 0]
    assert e.track_id.tolist() == [3, 2]  # the merged echo is labelled by its stronger hit
    single = _echoes([10.0, 15.0, 10.1, INF], [0.2, 0.4, 0.3, 0.0], dual=False)
    assert single.t.tolist() == pytest.approx([10.06]) and single.return_id.tolist() == [0]


def test_when_the_strongest_is_the_last_the_second_strongest_is_reported():
    # as Velodyne's dual mode: echoes at 10 (0.1), 12 (0.2), 15 m (0.6)
    e = _echoes([10.0, 12.0, 15.0], [0.1, 0.2, 0.6], dual=True)
    assert e.t.tolist() == pytest.approx([15.0, 12.0]) and e.return_id.tolist() == [0, 1]
    one = _echoes([10.0, INF, INF], [0.3, 0.0, 0.0], dual=True)  # a single echo: one return
    # three echoes, the strongest first: the second return is the last (15 m), not the middle one
    e = _echoes([12.0, 10.0, 15.0], [0.1, 0.6, 0.2], dual=True)
    assert e.t.tolist() == pytest.approx([10.0, 15.0]) and e.track_id.tolist() == [2, 3]
    assert one.t.tolist() == [10.0] and one.return_id.tolist() == [0]


def test_subrays_fill_the_footprint_with_gaussian_weights():
    div = 2e-3
    offset, phase, w = footprint_pattern(16, div)
    assert w.sum() == pytest.approx(1.0) and np.all(np.diff(w) < 0)  # outer sub-rays weigh less
    assert offset.max() < div / 2 and offset.max() > 0.9 * div / 2
    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    pose = np.eye(4)
    pose[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # pitched 90 degrees: the pattern is in the sensor frame
    sweep = SweepGeometry.from_pose(rays, pose, div, 16)
    sub = sweep.cast_directions.reshape(-1, 16, 3).astype(np.float64)
    axis = sweep.directions.astype(np.float64)[:, None, :]
    ang = np.arcsin(np.linalg.norm(np.cross(sub, axis), axis=2))  # small angles, to float32 precision
    assert ang.max() <= div / 2 + 2e-6 and ang[:, -1].min() > 0.8 * div / 2
    # the sub-rays surround the beam's axis: their mean direction is the axis
    mean = sub.mean(axis=1)
    assert np.arcsin(np.linalg.norm(np.cross(mean / np.linalg.norm(mean, axis=1, keepdims=True),
                                             axis[:, 0]), axis=1)).max() < 0.1 * div


def _plate_and_wall(wall_x: float | None):
    # a 1 cm wide, 2 m tall plate 20 m ahead, and a wall behind it (or only the sky)
    plate = mesh_object(trimesh.creation.box(extents=(0.01, 0.01, 2.0)), 1, "cube",
                        static((20.0, 0.0, SENSOR_Z)))
    if wall_x is None:
        return [plate]
    wall = mesh_object(trimesh.creation.box(extents=(0.01, 6.0, 6.0)), 2, "cube",
                       static((wall_x, 0.0, SENSOR_Z)), reflectivity=0.4)
    return [plate, wall]


def _frame(objs, model: str = "hdl64e", **beam):
    g = group(model=model, mount={"height_m": SENSOR_Z}, beam=beam)
    (frame,) = generate_frames(g, np.random.SeedSequence(0), objects=objs)
    return frame


def test_divergence_lets_a_thin_target_be_partly_hit():
    # HDL-64E columns are 3 mrad (6 cm at 20 m) apart: a bare ray finds a 1 cm plate in about one
    # laser in six; a 2 mrad footprint (4 cm) in about five in six, each with part of its energy
    objs = _plate_and_wall(None)
    bare = _frame(objs)
    wide = _frame(objs, divergence_mrad=2.0, subrays=16)
    rings_bare = set(bare.points.ring.tolist())
    rings_wide = set(wide.points.ring.tolist())
    assert len(rings_wide) >= 3 * max(len(rings_bare), 1) and len(rings_wide) >= 8
    r = np.linalg.norm(wide.points.xyz, axis=1)
    depth = wide.points.xyz[:, 0]
    assert np.all(np.abs(depth - 20.0) < 0.01)
    # partly hit: the plate's echoes are weaker than the full-footprint albedo 0.5 x attenuation
    full = 0.5 * np.exp(-2 * 0.002 * r)
    assert np.median(wide.points.intensity / full) < 0.6
    assert not wide.points.return_id.any()  # single-return mode
    # no footprint, no second return: dual mode without divergence is the bare ray
    assert bare.points.equals(_frame(objs, divergence_mrad=0.0, subrays=16, returns="dual").points)


def test_strongest_return_of_a_thin_target_before_a_wall_is_the_wall():
    # most of the footprint goes past a 1 cm plate to the wall: the strongest echo is the wall's
    p = _frame(_plate_and_wall(25.0), divergence_mrad=2.0, subrays=16).points
    assert (p.instance == 2).sum() > 100 and (p.instance == 1).sum() <= 2


def test_dual_returns_see_the_thin_target_in_front_of_the_wall():
    p = _frame(_plate_and_wall(25.0), divergence_mrad=2.0, subrays=16, returns="dual").points
    second = np.flatnonzero(p.return_id == 1)
    assert len(second) >= 8
    # a beam's two returns: consecutive points of one firing (same ring and time), strongest first
    first = second - 1
    assert np.all(p.ring[first] == p.ring[second]) and np.all(p.t_offset_ns[first] == p.t_offset_ns[second])
    assert np.all(p.return_id[first] == 0)
    # one return on the plate (20 m), the other on the wall (25 m); mostly the wall, which takes
    # most of the footprint, is the strongest and the plate the second (Velodyne's dual mode
    # reports the second strongest when the strongest is also the last)
    pair = np.sort(np.stack([p.instance[first], p.instance[second]]), axis=0)
    assert np.all(pair[0] == 1) and np.all(pair[1] == 2)
    np.testing.assert_allclose(p.xyz[first, 0], np.where(p.instance[first] == 2, 25.0, 20.0), atol=0.01)
    np.testing.assert_allclose(p.xyz[second, 0], np.where(p.instance[second] == 2, 25.0, 20.0), atol=0.01)
    assert (p.instance[first] == 2).mean() > 0.5
    strength = p.intensity * np.exp(2 * 0.002 * np.linalg.norm(p.xyz, axis=1))
    assert np.all(strength[first] > strength[second])


def test_an_edge_in_front_of_a_near_surface_gives_a_mixed_range():
    # the wall only 0.3 m behind the plate (under the 0.75 m echo separation): one echo, its range
    # between the two surfaces, weighted by the footprint's energy on each
    objs = _plate_and_wall(20.3)
    p = _frame(objs, divergence_mrad=2.0, subrays=16, returns="dual").points
    assert not p.return_id.any()
    el = np.arcsin(p.xyz[:, 2] / np.linalg.norm(p.xyz, axis=1))
    depth = np.linalg.norm(p.xyz, axis=1) * np.cos(el) * np.cos(np.arctan2(p.xyz[:, 1], p.xyz[:, 0]))
    near = np.abs(p.xyz[:, 1]) < 0.05  # beams whose footprints meet the plate
    mixed = near & (depth > 20.02) & (depth < 20.28)
    assert mixed.sum() >= 3


def test_full_footprint_on_a_wall_matches_a_single_ray():
    # intensity comes from the footprint's energy: all of it on one surface = the bare ray's value
    wall = mesh_object(trimesh.creation.box(extents=(0.01, 8.0, 8.0)), 1, "cube",
                       static((12.0, 0.0, SENSOR_Z)), reflectivity=0.6)
    bare, wide = _frame([wall]), _frame([wall], divergence_mrad=2.0, subrays=8)
    inner = lambda f: f.points.intensity[np.abs(f.points.xyz[:, 1]) < 3.0]  # noqa: E731
    assert inner(wide).mean() == pytest.approx(inner(bare).mean(), rel=0.01)
    assert len(inner(wide)) == pytest.approx(len(inner(bare)), rel=0.02)


def test_dark_drones_are_made_of_the_dark_material():
    rng = np.random.default_rng(0)
    cfg = SceneConfig(dark_drone_fraction=0.5)
    bodies = [random_drone(rng, cfg) for _ in range(200)]
    dark = [b for b in bodies if b.mesh.reflectivity.max() <= REFLECTIVITY["drone_dark"][1]]
    assert 70 <= len(dark) <= 130
    lo, hi = REFLECTIVITY["drone_dark"]
    assert all(lo <= b.mesh.reflectivity.min() for b in dark)
    assert not any(random_drone(rng, SceneConfig()).mesh.reflectivity.max() < lo for _ in range(50))


@pytest.mark.parametrize("moving", [False, True])
def test_a_target_off_the_beam_axis_but_inside_its_footprint_is_hit(moving):
    # a 1 cm cube 20 m away, 0.7 mrad above one beam's axis (a VLP-16's next lasers are 35 mrad away): a bare
    # ray misses it; a 2 mrad footprint (1 mrad radius) of 64 sub-rays reaches it
    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    lasers = rays.lasers
    laser = int(np.argmin(np.abs(rays.elevation_rad)))
    d = rays.directions[500 * lasers + laser].astype(np.float64)
    az, el = np.arctan2(d[1], d[0]), np.arcsin(d[2]) + 7e-4
    centre = 20.0 * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]) + [0, 0, SENSOR_Z]
    # moving at 1 mm/s: cast by the moving-object path, at each ray's firing time
    traj = linear(centre, 0.0, 1e-3) if moving else static(centre)
    cube = mesh_object(trimesh.creation.box(extents=(0.01, 0.01, 0.01)), 1, "cube", traj)
    assert len(_frame([cube], "vlp16").points) == 0
    p = _frame([cube], "vlp16", divergence_mrad=2.0, subrays=64).points
    assert len(p) >= 1 and set(p.instance.tolist()) == {1} and set(p.ring.tolist()) == {laser}
    assert np.all(p.t_offset_ns == rays.t_offset_ns[500 * lasers])


def test_a_bad_beam_config_is_one_error_naming_the_key(tmp_path):
    from skyscan.errors import ConfigError
    from skyscan.generators.presets import resolve

    path = tmp_path / "bad.yaml"
    path.write_text("preset: tiny\nsensor:\n  beam: {divergence_mrad: 2.0, subrays: 0}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: .*subrays must be in \[1, 256\], got 0"):
        resolve(path)


@pytest.mark.parametrize("subrays", [1, 2, 3])
def test_any_sub_ray_count_from_two_casts_a_footprint(subrays):
    """The config takes 1 to 256 sub-rays: 1 is the bare ray (the footprint needs two at least),
    and from 2 on every ray is cast as that many sub-rays within the divergence cone."""
    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    sweep = SweepGeometry.from_pose(rays, np.eye(4), 2e-3, subrays)
    n = len(sweep.directions)
    assert sweep.fan == subrays and sweep.cast_directions.shape == (n * subrays, 3)
    sub = sweep.cast_directions.reshape(n, subrays, 3).astype(np.float64)
    axis = sweep.directions.astype(np.float64)[:, None, :]
    ang = np.arcsin(np.clip(np.linalg.norm(np.cross(sub, axis), axis=2), 0, 1))
    if subrays == 1:
        np.testing.assert_array_equal(sweep.cast_directions, sweep.directions)
    else:
        assert ang.max() <= 1e-3 + 2e-6 and ang.max() > 0.5e-3  # spread over the 2 mrad cone
    np.testing.assert_array_equal(sweep.sub_indices(np.array([0, 5])),
                                  np.concatenate([np.arange(subrays), 5 * subrays + np.arange(subrays)]))
