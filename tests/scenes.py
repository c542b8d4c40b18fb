"""Hand-built scenes for the generator tests."""

from __future__ import annotations

import numpy as np
import trimesh

from skyscan.config import from_dict
from skyscan.generators.config import GroupConfig
from skyscan.generators.meshes import ObjectMesh
from skyscan.generators.scene import SceneObject
from skyscan.generators.trajectories import Trajectory, static
from skyscan.taxonomy import class_by_name


def group(frames: int = 1, **sensor) -> GroupConfig:
    """A group with a noiseless, dropout-free sensor unless ``sensor`` says otherwise."""
    noise = {"range_sigma_m": 0.0, "dropout": False, "intensity_sigma": 0.0}
    noise.update(sensor.pop("noise", {}))
    return from_dict(GroupConfig, {"name": "t", "frames": frames, "background": False,
                                   "sensor": {**sensor, "noise": noise}})


def mesh_object(mesh: trimesh.Trimesh, track_id: int, cls: str, trajectory: Trajectory,
                reflectivity: float = 0.5) -> SceneObject:
    m = ObjectMesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32),
                   np.full(len(mesh.faces), reflectivity, np.float32), class_by_name(cls).id, cls)
    return SceneObject(track_id, m, trajectory)


def surrounding_cylinder(radius: float, height_m: float, sensor_z: float) -> SceneObject:
    """An open cylinder wall around the sensor, centred on it."""
    m = trimesh.creation.cylinder(radius=radius, height=height_m, sections=720)
    m = trimesh.Trimesh(m.vertices, m.faces[np.abs(m.face_normals[:, 2]) < 1e-6], process=False)
    return mesh_object(m, 1, "cylinder", static((0, 0, sensor_z)))


def wall(x_m: float, sensor_z: float, size_m: float = 20.0) -> SceneObject:
    """A flat wall facing the sensor at x = x_m."""
    m = trimesh.creation.box(extents=(0.01, size_m, size_m))
    return mesh_object(m, 1, "cube", static((x_m + 0.005, 0, sensor_z)))
