"""The ray caster's shortcuts give exactly what casting every ray would."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from skyscan.generators import raycast
from skyscan.generators.presets import resolve
from skyscan.generators.scene import SceneObject
from skyscan.generators.sequence import generate_frames
from skyscan.generators.catalogue import random_drone
from skyscan.generators.scene import box_corners
from skyscan.generators.sensors import sensor_model, sweep_rays
from skyscan.generators.trajectories import static
from skyscan.taxonomy import class_by_name

from scenes import group


def _all_rays(self, centres, radii, boxes=None):
    return [np.arange(self.rays.steps * self.rays.lasers) for _ in radii]


def _frames(group_cfg, seed):
    return list(generate_frames(group_cfg, np.random.SeedSequence(seed)))


def test_cone_selection_equals_casting_every_ray(monkeypatch):
    cfg, _ = resolve("paper")
    g = cfg.groups[0]
    tilted, _ = resolve("canopy-pass")  # a tilted mount, and a moving drone in a tree
    cases = [(g, s) for s in range(4)] + [(dataclasses.replace(tilted.groups[0], frames=3), 0)]
    fast = [_frames(gc, s) for gc, s in cases]
    monkeypatch.setattr(raycast.SweepGeometry, "cones", _all_rays)
    slow = [_frames(gc, s) for gc, s in cases]
    n_points = 0
    for a, b in zip(fast, slow, strict=True):
        for fa, fb in zip(a, b, strict=True):
            assert fa.points.equals(fb.points) and fa.objects == fb.objects
            n_points += len(fa.points)
    assert n_points > 5000


def test_scaled_instances_are_hit_on_their_scaled_surface():
    cfg, _ = resolve("paper")
    scene = cfg.groups[0].scene
    body = random_drone(np.random.default_rng(4), scene)
    assert body.scale != 1.0
    drone = SceneObject(1, body.mesh, static((6.0, 1.0, 2.0), 0.7), body.scale)
    (frame,) = generate_frames(group(mount={"height_m": 2.0}), np.random.SeedSequence(0), objects=[drone])
    pts = frame.points.xyz[frame.points.instance == 1].astype(np.float64) + [0, 0, 2.0]
    assert len(pts) > 50
    R, c = drone.pose([0.0])
    local = (pts - c[0]) @ R[0] / body.scale
    _, dist, _ = trimesh.proximity.closest_point(body.mesh.to_trimesh(), local)
    assert dist.max() * body.scale < 1e-3
    lab = frame.objects[0]
    np.testing.assert_allclose(lab.size, body.scale * (body.mesh.bounds[1] - body.mesh.bounds[0]))


def _slab_hits(origin, dirs, lo, hi, R, c):
    """Which rays (world directions) meet the box [lo, hi] placed by rotation R and centre c: the
    slab test in the box's frame (the oracle, independent of the cone's angle bounds)."""
    o = (origin - c) @ R
    d = dirs.astype(np.float64) @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.flatnonzero((far >= np.maximum(near, 0.0)))


def test_the_box_bound_keeps_every_ray_that_meets_the_box():
    # boxes all around a tilted or upright sensor: beside it, above and below it, over its axis,
    # at the edge of its field of view, and with a beam footprint (sub-rays); every ray the slab
    # test says meets a box must be among the rays the cone + box bound selects
    rng = np.random.default_rng(11)
    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    checked = 0
    for pitch, roll, fan in [(0.0, 0.0, 1), (25.0, 0.0, 1), (-10.0, 15.0, 1), (5.0, 0.0, 4)]:
        pose = np.eye(4)
        from scipy.spatial.transform import Rotation
        pose[:3, :3] = Rotation.from_euler("ZYX", [30.0, -pitch, roll], degrees=True).as_matrix()
        pose[:3, 3] = (0.5, -0.3, 2.0)
        sweep = raycast.SweepGeometry.from_pose(rays, pose, 30e-3 if fan > 1 else 0.0, fan)
        for k in range(120 if fan > 1 else 40):
            half = rng.uniform(0.05, 3.0, 3)
            lo, hi = -half, half
            if k % 4 == 0:  # over the sensor's vertical axis
                c = pose[:3, 3] + [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-6, 6)]
            else:
                c = pose[:3, 3] + rng.uniform(-25, 25, 3) * [1, 1, 0.3]
            yaw = rng.uniform(-np.pi, np.pi)
            R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
            corners = box_corners(np.stack([lo, hi])) @ R.T + c
            radius = float(np.linalg.norm(half)) + rng.uniform(0, 2)  # a sphere that holds the box
            meets = _slab_hits(sweep.origin, sweep.cast_directions, lo, hi, R, c)
            chosen = sweep.sub_indices(sweep.cone(c, radius, corners))
            assert np.isin(meets, chosen).all(), (pitch, roll, fan, k)
            checked += len(meets)
    assert checked > 5000


def _grid_near(sweep, steps, w, radius):
    """(k, l) of every (step, column) ray passing within ``radius`` of the centre ``w`` (K, 3) at
    each of ``steps``, tested over the whole grid: the oracle of the elevation band."""
    L = sweep.rays.lasers * sweep.fan
    d = sweep.cast_directions.reshape(sweep.rays.steps, L, 3)[steps].astype(np.float64)
    along = np.einsum("slj,sj->sl", d, w)
    perp2 = (w**2).sum(axis=1)[:, None] - along**2
    return np.nonzero((along > -radius) & (perp2 < radius**2))


def test_the_elevation_band_keeps_every_ray_that_passes_near_a_moving_centre():
    # spheres all around upright, pitched and rolled sensors, with sub-rays, far and very near
    # (the sensor inside or beside the sphere): the band's rays, tested exactly, are the grid's
    from scipy.spatial.transform import Rotation

    from skyscan.generators.sweep import rays_near_sphere

    rng = np.random.default_rng(5)
    kept = 0
    for model, pitch, roll, fan in [("vlp16", 0.0, 0.0, 1), ("hdl64e", 20.0, 0.0, 1),
                                    ("os128", -10.0, 15.0, 1), ("vlp16", 5.0, -5.0, 4)]:
        rays = sweep_rays(sensor_model(model), 10.0)
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_euler("ZYX", [30.0, -pitch, roll], degrees=True).as_matrix()
        pose[:3, 3] = (0.5, -0.3, 2.0)
        sweep = raycast.SweepGeometry.from_pose(rays, pose, 30e-3 if fan > 1 else 0.0, fan)
        for k in range(40):
            radius = float(rng.uniform(0.2, 3.0))
            scale = [0.8 * radius, 1.2 * radius, 2.0 * radius, 8.0, 40.0][k % 5]  # inside .. far
            steps = np.sort(rng.choice(rays.steps, 60, replace=False))
            w = rng.normal(size=(60, 3)) * [1, 1, 0.5]
            w *= (scale * rng.uniform(0.9, 1.1, 60) / np.linalg.norm(w, axis=1))[:, None]
            dist = np.sqrt((w**2).sum(axis=1))
            k_band, col = rays_near_sphere(sweep, w, dist, radius)
            d = sweep.cast_directions.reshape(rays.steps, -1, 3)[steps[k_band], col].astype(np.float64)
            along = (d * w[k_band]).sum(axis=1)
            near = (along > -radius) & ((w[k_band]**2).sum(axis=1) - along**2 < radius**2)
            want = _grid_near(sweep, steps, w, radius)
            np.testing.assert_array_equal(k_band[near], want[0])
            np.testing.assert_array_equal(col[near], want[1])
            kept += len(want[0])
            if scale == 40.0:  # far away, the band is a small part of the grid
                assert len(k_band) < 0.5 * len(steps) * rays.lasers * fan
    assert kept > 5000


def test_moving_objects_cast_as_if_every_ray_of_their_steps_were_tested(monkeypatch):
    # birds, balloons and drones of the hard presets, the band replaced by every column
    cases = []
    for preset in ("hard", "hard-tracking"):
        cfg, _ = resolve(preset)
        cases += [(dataclasses.replace(cfg.groups[0], frames=2), s) for s in range(2)]
    fast = [_frames(gc, s) for gc, s in cases]

    def every_column(sweep, w, dist, radius):
        L = sweep.rays.lasers * sweep.fan
        return np.repeat(np.arange(len(w)), L), np.tile(np.arange(L), len(w))

    monkeypatch.setattr(raycast, "rays_near_sphere", every_column)
    slow = [_frames(gc, s) for gc, s in cases]
    moving_points = 0
    for a, b in zip(fast, slow, strict=True):
        for fa, fb in zip(a, b, strict=True):
            assert fa.points.equals(fb.points) and fa.objects == fb.objects
            moving = [class_by_name(n).id for n in ("drone", "bird", "balloon")]
            moving_points += int(np.isin(fa.points.class_id, moving).sum())
    assert moving_points > 100


def test_face_normals_are_numpys_unit_cross_products():
    """The incidence angle (and with it the detection probability and intensity) comes from each
    face's normal: e1 x e2, unit length, for a tree's leaves and a drone's parts alike."""
    from skyscan.generators.meshes import drone, tree

    rng = np.random.default_rng(5)
    for mesh in (tree(rng, 6.0, 2.0, 40.0), drone(rng, 0.6)):
        got = raycast.EmbreeMesh(mesh).normals
        tri = mesh.vertices[mesh.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        want = n / np.linalg.norm(n, axis=1, keepdims=True)
        assert got.dtype == np.float32 and got.shape == (len(mesh.faces), 3)
        np.testing.assert_allclose(got, want, atol=2e-6)


def test_the_ground_is_hit_where_each_downward_ray_meets_z_0():
    """The analytic ground, checked ray by ray for a low, tilted mount whose nearest ground
    returns are within a metre: t = h / -dz for every ray that points down and meets the
    ground before max_t, incidence cosine -dz; nothing for the others."""
    from skyscan.generators.sensors import sensor_model, sweep_rays
    from skyscan.rotations import matrix_from_rotvec

    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    pose = np.eye(4)
    pose[:3, :3] = matrix_from_rotvec([0.0, np.radians(40.0), 0.0])  # nose down 40 degrees (about y)
    pose[2, 3] = 0.4
    sweep = raycast.SweepGeometry.from_pose(rays, pose)
    hits = raycast.Hits.empty(len(sweep.cast_directions))
    raycast.cast_ground(hits, sweep, 30.0)
    d = sweep.cast_directions.astype(np.float64)
    want_t = np.where(d[:, 2] < 0, 0.4 / np.maximum(-d[:, 2], 1e-300), np.inf)
    want_t[want_t >= 30.0] = np.inf
    assert (want_t < 1.0).any() and np.isinf(want_t).any()  # near hits and misses both present
    np.testing.assert_array_equal(np.isfinite(hits.t), np.isfinite(want_t))
    hit = np.isfinite(want_t)
    np.testing.assert_allclose(hits.t[hit], want_t[hit], rtol=1e-6)
    np.testing.assert_allclose(hits.cos_incidence[hit], -d[hit, 2], rtol=1e-6)
    assert (hits.class_id[hit] == raycast.GROUND_CLASS).all() and (hits.track_id == 0).all()
    assert (hits.reflectivity[hit] == np.float32(0.2)).all()  # the ground's, as config.py documents


@pytest.mark.parametrize("moving", [False, True], ids=["static", "moving"])
def test_the_incidence_cosine_of_a_scaled_object_is_the_world_angle(moving):
    """A cube drawn at half size and scaled 2x, standing or flying slowly, 8 m ahead and turned
    0.4 rad: each hit's cosine of incidence is |n . d| with n the hit face's world normal (scaling
    a mesh does not tilt its faces) and d the ray, whichever path casts it."""
    from skyscan.generators.scene import SceneObject
    from skyscan.generators.sensors import sensor_model, sweep_rays
    from skyscan.generators.trajectories import Segment, Trajectory
    from skyscan.rotations import matrix_from_rotvec

    from scenes import mesh_object

    box = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    yaw = 0.4
    traj = Trajectory((8.0, 0.0, 0.0), yaw, 0.01 if moving else 0.0, 0.0, (Segment(10.0),) if moving else ())
    obj = dataclasses.replace(mesh_object(box, 1, "cube", traj), scale=2.0)
    assert obj.moving == moving
    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    sweep = raycast.SweepGeometry.from_pose(rays, np.eye(4))
    hits = raycast.Hits.empty(len(sweep.cast_directions))
    if moving:
        step_t = rays.t_offset_ns[:: rays.lasers] * 1e-9
        raycast.cast_moving(hits, obj, sweep, step_t, 30.0)
    else:
        raycast.cast_statics([obj], sweep, 30.0)[0].apply(hits)
    hit = np.flatnonzero(np.isfinite(hits.t))
    assert len(hit) > 20
    d = sweep.cast_directions[hit].astype(np.float64)
    p = d * hits.t[hit, None]  # the hit points, sensor at the origin
    local = (p - [8.0, 0.0, 0.0]) @ matrix_from_rotvec([0.0, 0.0, yaw])  # box frame (about 1 m wide)
    axis = np.argmax(np.abs(local), axis=1)  # the face a point lies on: its largest coordinate
    normal_local = np.zeros_like(local)
    normal_local[np.arange(len(hit)), axis] = 1.0
    normal_world = normal_local @ matrix_from_rotvec([0.0, 0.0, yaw]).T
    want = np.abs(np.einsum("ij,ij->i", normal_world, d))
    np.testing.assert_allclose(hits.cos_incidence[hit], want, atol=2e-3)


def test_a_tie_keeps_the_hit_cast_first():
    """Two surfaces at the same distance on a ray: the one cast first keeps it (nearer only
    replaces), so the order objects are cast in decides ties, the same on every run."""
    hits = raycast.Hits.empty(3)
    f32 = lambda *v: np.array(v, np.float32)  # noqa: E731
    hits.update(np.array([0, 1]), f32(5.0, 5.0), f32(0.5, 0.5), f32(0.3, 0.3), 1, 2)
    hits.update(np.array([0, 1, 2]), f32(5.0, 4.0, 7.0), f32(1.0, 0.8, 0.6), f32(0.9, 0.8, 0.7), 7, 3)
    assert hits.t.tolist() == [5.0, 4.0, 7.0]
    assert hits.track_id.tolist() == [1, 7, 7] and hits.class_id.tolist() == [2, 3, 3]
    np.testing.assert_array_equal(hits.cos_incidence, f32(0.5, 0.8, 0.6))
    np.testing.assert_array_equal(hits.reflectivity, f32(0.3, 0.8, 0.7))


@pytest.mark.parametrize("moving", [False, True], ids=["static", "moving"])
def test_an_object_around_the_sensor_is_hit_by_every_ray(moving):
    """A 6 m cube centred 1 m ahead of the sensor, which sits inside it (a hide, a canopy overhead,
    a bird's wing at the window): every ray leaves through a wall, at t = min over the axes of the
    wall it points at over its direction component, by both casting paths."""
    from skyscan.generators.trajectories import Segment, Trajectory

    from scenes import mesh_object

    box = trimesh.creation.box(extents=(6.0, 6.0, 6.0))
    traj = Trajectory((1.0, 0.0, 0.0), 0.0, 0.001 if moving else 0.0, 0.0, (Segment(10.0),) if moving else ())
    obj = mesh_object(box, 1, "cube", traj)
    assert obj.moving == moving
    rays = sweep_rays(sensor_model("vlp16"), 10.0)
    sweep = raycast.SweepGeometry.from_pose(rays, np.eye(4))
    hits = raycast.Hits.empty(len(sweep.cast_directions))
    if moving:
        raycast.cast_moving(hits, obj, sweep, rays.t_offset_ns[:: rays.lasers] * 1e-9, 30.0)
    else:
        raycast.cast_statics([obj], sweep, 30.0)[0].apply(hits)
    d = sweep.cast_directions.astype(np.float64)
    lo, hi = np.array([-2.0, -3.0, -3.0]), np.array([4.0, 3.0, 3.0])
    with np.errstate(divide="ignore"):
        wall = np.where(d > 0, hi / d, np.where(d < 0, lo / d, np.inf))
    want = wall.min(axis=1)  # (the cube moves 0.1 mm in a sweep)
    assert np.isfinite(hits.t).all() and (hits.track_id == 1).all()
    np.testing.assert_allclose(hits.t, want, atol=2e-4 if moving else 1e-5)
