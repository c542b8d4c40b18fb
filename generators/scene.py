"""Scene objects: a mesh, a track id and a trajectory, with their pose at any instant."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .meshes import ObjectMesh
from .trajectories import Trajectory


def yaw_matrices(yaw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about +z."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One labelled object of a scene.

    The pose at time t (s, from the sequence start) maps local mesh coordinates to the world:
    ``x_world = Rz(yaw(t)) @ x_local + position(t)``.
    """

    track_id: int
    mesh: ObjectMesh
    trajectory: Trajectory
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def class_id(self) -> int:
        return self.mesh.class_id

    @property
    def moving(self) -> bool:
        return not self.trajectory.is_static

    def pose(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (N, 3, 3) and translations (N, 3) at times t."""
        pos, yaw, _ = self.trajectory.state(t)
        return yaw_matrices(yaw), pos

    def world_vertices(self, t: float = 0.0) -> np.ndarray:
        R, c = self.pose([t])
        return self.mesh.vertices @ R[0].T + c[0]

    def world_bounds(self, t: float | np.ndarray = 0.0) -> np.ndarray:
        """(2, 3) world axis-aligned bounds over the instants ``t`` (the swept bounds if several)."""
        corners = _corners(self.mesh.bounds)
        R, c = self.pose(np.atleast_1d(t))
        pts = np.einsum("nij,kj->nki", R, corners) + c[:, None, :]
        pts = pts.reshape(-1, 3)
        return np.stack([pts.min(axis=0), pts.max(axis=0)])

    @property
    def radius(self) -> float:
        """Radius of the bounding sphere about the local origin."""
        if "radius" not in self._cache:
            self._cache["radius"] = float(np.linalg.norm(self.mesh.vertices, axis=1).max())
        return self._cache["radius"]

    def box(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World oriented box at time t: centre (3,), size (3,), quaternion xyzw (4,), velocity (3,)."""
        lo, hi = self.mesh.bounds
        pos, yaw, vel = self.trajectory.state([t])
        R = yaw_matrices(yaw)[0]
        centre = R @ ((lo + hi) / 2) + pos[0]
        return centre, hi - lo, Rotation.from_matrix(R).as_quat(), vel[0]


def _corners(bounds: np.ndarray) -> np.ndarray:
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def boxes_overlap(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Whether two (2, 3) axis-aligned boxes come closer than ``margin`` on every axis."""
    return bool(np.all(a[0] - margin < b[1]) and np.all(b[0] - margin < a[1]))
