"""The ray caster's shortcuts give exactly what casting every ray would."""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from skyscan.generators import raycast
from skyscan.generators.presets import resolve
from skyscan.generators.scene import SceneObject
from skyscan.generators.sequence import generate_frames
from skyscan.generators.layout import random_drone
from skyscan.generators.scene import box_corners
from skyscan.generators.sensors import sensor_model, sweep_rays
from skyscan.generators.trajectories import static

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
