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
from skyscan.generators.trajectories import static

from scenes import group


def _all_rays(self, centre, radius):
    return np.arange(self.rays.steps * self.rays.lasers)


def _frames(group_cfg, seed):
    return list(generate_frames(group_cfg, np.random.SeedSequence(seed)))


def test_cone_selection_equals_casting_every_ray(monkeypatch):
    cfg, _ = resolve("paper")
    g = cfg.groups[0]
    tilted, _ = resolve("canopy-pass")  # a tilted mount, and a moving drone in a tree
    cases = [(g, s) for s in range(4)] + [(dataclasses.replace(tilted.groups[0], frames=3), 0)]
    fast = [_frames(gc, s) for gc, s in cases]
    monkeypatch.setattr(raycast.SweepGeometry, "cone", _all_rays)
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
