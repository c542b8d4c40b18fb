"""Per-firing time: moving drones are scanned where they are when each ray fires."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from skyscan.generators import meshes
from skyscan.generators.scene import SceneObject
from skyscan.generators.sequence import generate_frames
from skyscan.generators.trajectories import Segment, Trajectory, linear

from scenes import group, mesh_object

SENSOR_Z = 2.0


def _local_distance(obj: SceneObject, frame, mask) -> np.ndarray:
    """Distance of each point to the object's surface, at the pose of the point's firing time."""
    xyz = frame.points.xyz[mask].astype(np.float64) + [0, 0, SENSOR_Z]  # world (untilted mount)
    t = frame.points.t_offset_ns[mask] * 1e-9
    R, c = obj.pose(t)
    local = np.einsum("nji,nj->ni", R, xyz - c)  # R^T (p - c)
    _, dist, _ = trimesh.proximity.closest_point(obj.mesh.to_trimesh(), local)
    return dist


def test_fast_drone_is_scanned_at_each_points_firing_time():
    # 15 m/s, 10 m behind the sensor (azimuth 180 deg): the beam reaches it half a sweep in
    rng = np.random.default_rng(0)
    drone = SceneObject(1, meshes.drone(rng, 1.0), linear((-10.0, -0.3, SENSOR_Z), np.pi / 2, 15.0))
    (frame,) = generate_frames(group(mount={"height_m": SENSOR_Z}), np.random.SeedSequence(0),
                               objects=[drone])
    mask = frame.points.instance == 1
    assert mask.sum() > 15
    t = frame.points.t_offset_ns[mask] * 1e-9
    assert 0.04 < t.mean() < 0.06
    at_firing = _local_distance(drone, frame, mask)
    assert at_firing.max() < 1e-3
    # the same points against the sweep-start pose are off the drone's surface
    R0, c0 = drone.pose([0.0])
    xyz = frame.points.xyz[mask].astype(np.float64) + [0, 0, SENSOR_Z]
    _, d0, _ = trimesh.proximity.closest_point(drone.mesh.to_trimesh(), (xyz - c0[0]) @ R0[0])
    assert d0.mean() > 0.2
    # and their centroid has moved on by 15 m/s x the mean firing time (~0.75 m) along the path
    assert xyz[:, 1].mean() - c0[0, 1] == pytest.approx(15.0 * t.mean(), abs=0.25)


def test_sweep_wrap_shows_the_motion_of_one_sweep():
    # a drone straddling azimuth 0 is seen at the start and again at the end of the sweep:
    # 15 m/s x 0.1 s = 1.5 m apart
    rng = np.random.default_rng(1)
    drone = SceneObject(1, meshes.drone(rng, 1.2), linear((10.0, -0.75, SENSOR_Z), np.pi / 2, 15.0))
    (frame,) = generate_frames(group(mount={"height_m": SENSOR_Z}), np.random.SeedSequence(0),
                               objects=[drone])
    mask = frame.points.instance == 1
    t = frame.points.t_offset_ns[mask] * 1e-9
    xyz = frame.points.xyz[mask]
    early, late = t < 0.02, t > 0.08
    assert early.sum() > 5 and late.sum() > 5
    shift = xyz[late, 1].mean() - xyz[early, 1].mean()
    expected = 15.0 * (t[late].mean() - t[early].mean())
    assert shift == pytest.approx(expected, abs=0.15) and expected > 1.2
    assert _local_distance(drone, frame, mask).max() < 1e-3


def test_maneuvering_drone_points_lie_on_its_surface():
    rng = np.random.default_rng(2)
    traj = Trajectory((8.0, 4.0, SENSOR_Z), 1.0, 8.0, 0.5,
                      (Segment(0.05, accel_mps2=3.0, turn_rate_rps=2.0, climb_accel_mps2=-1.0),))
    drone = SceneObject(1, meshes.drone(rng, 0.8, rotors=6), traj)
    frames = list(generate_frames(group(frames=3, mount={"height_m": SENSOR_Z}), np.random.SeedSequence(0),
                                  objects=[drone]))
    for i, frame in enumerate(frames):
        mask = frame.points.instance == 1
        assert mask.any()
        xyz = frame.points.xyz[mask].astype(np.float64) + [0, 0, SENSOR_Z]
        t = i * 0.1 + frame.points.t_offset_ns[mask] * 1e-9
        R, c = drone.pose(t)
        local = np.einsum("nji,nj->ni", R, xyz - c)
        _, dist, _ = trimesh.proximity.closest_point(drone.mesh.to_trimesh(), local)
        assert dist.max() < 1e-3, i


def test_labels_follow_the_points():
    rng = np.random.default_rng(3)
    drone = SceneObject(1, meshes.drone(rng, 1.0), linear((12.0, 3.0, SENSOR_Z), -np.pi / 2, 10.0))
    box = mesh_object(trimesh.creation.box(extents=(1, 1, 1)), 2, "cube",
                      linear((-6.0, 6.0, SENSOR_Z), 0.0, 0.0))
    (frame,) = generate_frames(group(mount={"height_m": SENSOR_Z}), np.random.SeedSequence(0),
                               objects=[drone, box])
    by_id = {o.track_id: o for o in frame.objects}
    for tid in (1, 2):
        lab = by_id[tid]
        pts = frame.points.xyz[frame.points.instance == tid]
        assert lab.num_points == len(pts) > 0 and lab.visible
        assert lab.t_offset_ns == int(np.median(frame.points.t_offset_ns[frame.points.instance == tid]))
        # every point inside its box (in the box's own frame), within the motion during the scan
        R = Rotation.from_quat(lab.orientation).as_matrix()
        local = (pts - np.asarray(lab.center)) @ R
        assert np.all(np.abs(local) <= np.asarray(lab.size) / 2 + 0.03), tid
    np.testing.assert_allclose(by_id[1].velocity, (0.0, -10.0, 0.0), atol=1e-9)
    assert set(np.unique(frame.points.class_id)) == {1, 3}


def test_tilted_mount_points_and_labels_land_in_the_world():
    box = mesh_object(trimesh.creation.box(extents=(1.0, 2.0, 1.5)), 1, "cube",
                      linear((9.0, 1.0, 4.0), 0.4, 0.0))
    g = group(mount={"height_m": 1.5, "pitch_deg": 15.0, "roll_deg": 3.0, "yaw_deg": 10.0})
    (frame,) = generate_frames(g, np.random.SeedSequence(0), objects=[box])
    pose = frame.sensor_pose
    pts = frame.points.xyz.astype(np.float64)
    world = pts @ pose[:3, :3].T + pose[:3, 3]
    _, dist, _ = trimesh.proximity.closest_point(
        trimesh.Trimesh(box.world_vertices(0.0), box.mesh.faces, process=False), world)
    assert len(pts) > 100 and dist.max() < 1e-3
    lab = frame.objects[0]
    np.testing.assert_allclose(pose[:3, :3] @ np.asarray(lab.center) + pose[:3, 3], (9.0, 1.0, 4.0),
                               atol=1e-9)
    R_world = pose[:3, :3] @ Rotation.from_quat(lab.orientation).as_matrix()
    np.testing.assert_allclose(R_world, Rotation.from_euler("z", 0.4).as_matrix(), atol=1e-9)
