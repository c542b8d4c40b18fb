"""Flapping birds: every point lies on the bird's surface where its wings were when the ray fired."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from skyscan.generators import birds
from skyscan.generators.birds import WingBeat
from skyscan.generators.scene import SceneObject
from skyscan.generators.sequence import generate_frames
from skyscan.generators.trajectories import linear
from skyscan.taxonomy import class_by_name

from scenes import group

SENSOR_Z = 2.0
SPAN = 1.5
SPEED = 2.0
BEAT = dict(frequency_hz=4.0, amplitude_rad=np.deg2rad(50), phase_rad=0.3, dihedral_rad=np.deg2rad(5))


def _bird(x: float, y: float, heading: float) -> list[SceneObject]:
    """A 1.5 m bird flying at 2 m/s, its wings beating at 4 Hz, level with the sensor."""
    body, left, right = birds.bird_parts(0, 3)
    traj = linear((x, y, SENSOR_Z), heading, SPEED)
    shoulder_z = float(body.bounds[1, 2]) * 0.3
    wings = tuple(SceneObject(7, mesh, traj, SPAN, labelled=False,
                              joint=WingBeat(side, (0.0, side * 0.03, shoulder_z), **BEAT))
                  for side, mesh in ((1, left), (-1, right)))
    return [SceneObject(7, body, traj, SPAN, parts=wings), *wings]


def _expected_local(part: SceneObject, xyz_world: np.ndarray, t: np.ndarray, start, heading) -> np.ndarray:
    """Points in the part's mesh frame, from the pose written out by hand (not the code's)."""
    pos = np.asarray(start) + SPEED * t[:, None] * [np.cos(heading), np.sin(heading), 0.0]
    body = Rotation.from_euler("z", heading).inv().apply(xyz_world - pos) / SPAN
    if part.joint is None:
        return body
    side = part.joint.side
    elev = BEAT["dihedral_rad"] + BEAT["amplitude_rad"] * np.sin(2 * np.pi * 4.0 * t + 0.3)
    rel = body - np.asarray(part.joint.shoulder)
    # the wing is rolled by side * elevation about the body's x axis; undo it point by point
    return Rotation.from_rotvec(np.outer(side * elev, [1.0, 0, 0])).inv().apply(rel)


def _distances(objs: list[SceneObject], xyz: np.ndarray, t: np.ndarray, start, heading) -> np.ndarray:
    """(N,) each point's distance (m) to the nearest part of the bird at its own instant."""
    d = []
    for part in objs:
        local = _expected_local(part, xyz, t, start, heading)
        _, dist, _ = trimesh.proximity.closest_point(part.mesh.to_trimesh(), local)
        d.append(dist * SPAN)
    return np.min(d, axis=0)


def test_flapping_bird_points_lie_on_its_surface_at_each_firing_time():
    # straddling azimuth 0, the bird is scanned at the start and again at the end of each sweep,
    # a 0.1 s (0.4 beat) apart: two wing positions in one frame, three frames
    start, heading = (6.0, -0.3, SENSOR_Z), np.pi / 2
    objs = _bird(*start[:2], heading)
    frames = list(generate_frames(group(frames=3, mount={"height_m": SENSOR_Z}), np.random.SeedSequence(0),
                                  objects=objs))
    seen_wings = 0
    for i, frame in enumerate(frames):
        mask = frame.points.instance == 7
        assert mask.sum() > 30
        assert set(frame.points.class_id[mask]) == {class_by_name("bird").id}
        xyz = frame.points.xyz[mask].astype(np.float64) + [0, 0, SENSOR_Z]
        t = i * 0.1 + frame.points.t_offset_ns[mask] * 1e-9
        assert t.min() < i * 0.1 + 0.02 and t.max() > i * 0.1 + 0.08
        at_firing = _distances(objs, xyz, t, start, heading)
        assert at_firing.max() < 1e-3
        # the same points with the wings a quarter beat off are not all on the bird
        off = _distances(objs, xyz, t + 0.0625, start, heading)
        assert off.max() > 0.05
        body_only = _distances(objs[:1], xyz, t, start, heading)
        seen_wings += int((body_only > 1e-3).sum())
    assert seen_wings > 20  # the wings were hit, not only the body


def test_the_bird_has_one_label_whose_box_holds_all_its_points():
    objs = _bird(6.0, 2.0, 0.4)
    (frame,) = generate_frames(group(mount={"height_m": SENSOR_Z}), np.random.SeedSequence(0), objects=objs)
    (label,) = frame.objects
    mask = frame.points.instance == 7
    assert label.track_id == 7 and label.class_id == class_by_name("bird").id
    assert label.num_points == mask.sum() > 10
    # every point inside the oriented box (sensor frame = world - mount height here)
    q = label.orientation
    R = Rotation.from_quat(q).as_matrix()
    local = (frame.points.xyz[mask] - np.asarray(label.center)) @ R
    assert np.all(np.abs(local) <= np.asarray(label.size) / 2 + 0.03)
    # the box spans the wings: about the span across, much less than it from nose to tail
    assert 0.8 * SPAN < label.size[1] <= SPAN and label.size[0] < 0.6 * SPAN


def test_wingbeat_by_hand():
    beat = WingBeat(1, (0, 0, 0), frequency_hz=2.0, amplitude_rad=0.5, phase_rad=0.0, dihedral_rad=0.1)
    assert beat.elevation(np.array([0.0, 0.125, 0.375]))  == pytest.approx([0.1, 0.6, -0.4])
    # flap-gliding: 2 beats (1 s), then 0.5 s on still wings at the dihedral, then again
    fg = WingBeat(1, (0, 0, 0), 2.0, 0.5, 0.0, 0.1, flaps=2, glide_s=0.5)
    assert fg.elevation(np.array([0.125, 1.2, 1.625])) == pytest.approx([0.6, 0.1, 0.6])
    # the left wing (+y) tip rises with the elevation, the right (-y) one too
    R, _ = beat.local_pose(np.array([0.125]))
    assert (R[0] @ [0, 1.0, 0])[2] == pytest.approx(np.sin(0.6))
    R, _ = WingBeat(-1, (0, 0, 0), 2.0, 0.5, 0.0, 0.1).local_pose(np.array([0.125]))
    assert (R[0] @ [0, -1.0, 0])[2] == pytest.approx(np.sin(0.6))


def test_a_banked_glider_raises_one_wing_and_lowers_the_other():
    bank = WingBeat(1, (0, 0, 0), 2.0, 0.0, 0.0, 0.1, bank_rad=0.3)
    assert bank.elevation(np.array([0.0, 0.7])) == pytest.approx([0.4, 0.4])
    assert WingBeat(-1, (0, 0, 0), 2.0, 0.0, 0.0, 0.1, bank_rad=0.3).elevation(np.array([0.0])) == pytest.approx([-0.2])


def test_wingbeat_slows_with_size():
    assert birds.wingbeat_hz(0.7) == pytest.approx(4.5)
    assert birds.wingbeat_hz(0.3) > 8 > birds.wingbeat_hz(1.6) * 3


class _Still:
    """A joint that holds a part where its body is: the part is cast as a mover, but never moves."""

    def local_pose(self, t):
        n = len(np.atleast_1d(t))
        return np.broadcast_to(np.eye(3), (n, 3, 3)).copy(), self.local_offsets(t)

    def local_offsets(self, t):
        return np.zeros((len(np.atleast_1d(t)), 3))


def test_movers_are_culled_per_step_without_losing_a_ray():
    # the same mesh at the same pose, cast once as a static object (the exact cone of rays) and
    # once as a mover (the per-step fan test): the same hits, near, far, high, low and across the
    # sweep's start, for an upright and a tilted sensor
    from skyscan.generators import airframes, raycast
    from skyscan.generators.sensors import sensor_model, sweep_rays
    from skyscan.generators.sequence import mount_pose
    from skyscan.generators.trajectories import static

    mesh = airframes.airframe(np.random.default_rng(0), "octocopter", payload=True, gear=True)
    for sensor, mount in (("hdl64e", {"height_m": SENSOR_Z}), ("dome64", {"height_m": 1.0, "pitch_deg": 20.0})):
        g = group(model=sensor, mount=mount)
        rays = sweep_rays(sensor_model(sensor), 10.0)
        sweep = raycast.SweepGeometry.from_pose(rays, mount_pose(g))
        steps = rays.t_offset_ns[:: rays.lasers] * 1e-9
        seen = 0
        for x, y, z, scale in ((3.0, 0.0, SENSOR_Z, 1.5), (25.0, -0.2, SENSOR_Z - 1, 2.0), (8.0, 4.0, 9.0, 1.0), (-3.0, -0.5, SENSOR_Z, 1.0),
                               (1.5, 1.0, SENSOR_Z, 1.0), (6.0, -3.0, -1.0, 2.0)):
            still = SceneObject(1, mesh, static((x, y, z), 0.7), scale)
            mover = SceneObject(1, mesh, static((x, y, z), 0.7), scale, joint=_Still())
            assert mover.moving and not still.moving
            a, b = raycast.Hits.empty(len(sweep.directions)), raycast.Hits.empty(len(sweep.directions))
            raycast.cast_static(a, still, sweep, 130.0)
            raycast.cast_moving(b, mover, sweep, steps, 130.0)
            seen += int(np.isfinite(a.t).sum() > 0)
            np.testing.assert_array_equal(np.isfinite(a.t), np.isfinite(b.t))
            np.testing.assert_allclose(a.t[np.isfinite(a.t)], b.t[np.isfinite(b.t)], atol=1e-4)
        assert seen >= 4  # those in this sensor's view
