"""Ground removal: a hand-built tilted plane with objects on it, and a generated frame with ground."""

from __future__ import annotations

import dataclasses

import numpy as np

from skyscan.methods.ground import fit_ground_plane, ground_mask, up_in_sensor
from skyscan.taxonomy import class_by_name


def _pitch_pose(deg: float, height: float) -> np.ndarray:
    """World <- sensor for a sensor pitched up by ``deg`` about its y axis, ``height`` m high."""
    a = np.radians(deg)
    pose = np.eye(4)
    pose[:3, :3] = [[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]]
    pose[2, 3] = height
    return pose


def test_up_in_sensor_of_a_pitched_mount():
    up = up_in_sensor(_pitch_pose(30.0, 2.0))
    # world z seen from a sensor pitched up by 30 deg: tilted back towards -x... by hand
    np.testing.assert_allclose(up, [np.sin(np.radians(30)), 0, np.cos(np.radians(30))], atol=1e-12)


def test_tilted_mount_plane_and_mask_by_hand():
    rng = np.random.default_rng(0)
    pose = _pitch_pose(20.0, 3.0)
    ground_w = np.column_stack([rng.uniform(-30, 30, 4000), rng.uniform(-30, 30, 4000),
                                rng.normal(0, 0.02, 4000)])
    box_w = rng.uniform([5, 5, 0.5], [7, 7, 3.0], (1500, 3))  # a cube standing 0.5 m off the ground
    drone_w = rng.uniform([-4, 2, 1.0], [-3.5, 2.5, 1.2], (50, 3))
    world = np.concatenate([ground_w, box_w, drone_w])
    rot, t = pose[:3, :3], pose[:3, 3]
    sensor = (world - t) @ rot  # sensor <- world
    plane = fit_ground_plane(sensor, up_in_sensor(pose), seed=1)
    # the plane world z = 0 is, in the sensor frame, up . x + 3 = 0
    np.testing.assert_allclose(plane.normal, up_in_sensor(pose), atol=2e-3)
    assert abs(plane.offset - 3.0) < 0.01
    mask = ground_mask(sensor, pose, seed=1)
    np.testing.assert_array_equal(mask, np.arange(len(world)) < 4000)


def test_no_plane_in_a_groundless_cloud_and_tiny_inputs():
    rng = np.random.default_rng(2)
    assert not ground_mask(np.zeros((2, 3)), np.eye(4)).any()
    assert ground_mask(np.zeros((0, 3)), np.eye(4)).shape == (0,)
    vertical_wall = np.column_stack([np.full(500, 8.0), rng.uniform(-5, 5, 500), rng.uniform(-2, 4, 500)])
    assert fit_ground_plane(vertical_wall, np.array([0, 0, 1.0])) is None  # steeper than 10 deg


def test_generated_ground_frame_precision_and_recall():
    from skyscan.generators.presets import resolve
    from skyscan.generators.sequence import generate_frames

    group = resolve("paper")[0].groups[0]
    group = dataclasses.replace(group, scene=dataclasses.replace(group.scene, ground=True))
    frame = next(generate_frames(group, np.random.SeedSequence(11)))
    truth = frame.points.class_id == class_by_name("ground").id
    mask = ground_mask(frame.points.xyz, frame.sensor_pose)
    tp = int((mask & truth).sum())
    assert tp / truth.sum() > 0.995  # recall
    assert tp / mask.sum() > 0.99  # precision: object feet within 0.15 m of the ground are the loss
