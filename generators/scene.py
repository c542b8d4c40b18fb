"""Scene objects: a mesh, a track id and a trajectory, with their pose at any instant."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple, Protocol

import numpy as np

from .meshes import ObjectMesh
from .trajectories import Trajectory


class Body(NamedTuple):
    """A mesh and the uniform scale it is placed at."""

    mesh: ObjectMesh
    scale: float = 1.0


#: (read-only yaw array, its yaw_matrices) last asked for: the flight both wings of a bird turn by
_LAST_YAW: tuple = (None, None)


def _shared_yaw_matrices(yaw: np.ndarray) -> np.ndarray:
    """:func:`yaw_matrices` of ``yaw``, computed once for a read-only array asked for again (a
    bird's memoised flight, which both its wings turn by), and read-only then."""
    global _LAST_YAW
    last, R = _LAST_YAW
    if last is yaw and not yaw.flags.writeable:
        return R
    R = yaw_matrices(yaw)
    if not yaw.flags.writeable:
        R.setflags(write=False)
        _LAST_YAW = (yaw, R)
    return R


def yaw_matrices(yaw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about +z."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


class Joint(Protocol):
    """The pose of a moving part (a bird's wing) in its body's frame, as a function of time."""

    def local_pose(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (N, 3, 3) and translations (N, 3), body units, at times t (s): a part point
        ``x`` is at ``R @ x + c`` in the body's (unscaled) frame."""

    def local_offsets(self, t: np.ndarray) -> np.ndarray:
        """The translations (N, 3) of :meth:`local_pose` alone (a caller that needs the
        rotations at only a few of the instants asks for these at all of them)."""


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One labelled object of a scene.

    The pose at time t (s, from the sequence start) maps local mesh coordinates to the world:
    ``x_world = Rz(yaw(t)) @ (scale * x_local) + position(t)``. A uniform ``scale`` lets one mesh
    (and its ray-casting structure) serve objects of many sizes.

    An articulated object (a bird: body and two wings) is several scene objects with one
    ``track_id``: the body, and each part with a ``joint`` that moves it in the body's frame,
    ``x_world = Rz(yaw(t)) @ (scale * (R_j(t) @ x_local + c_j(t))) + position(t)``, and
    ``labelled=False``, so that the track has one label: the body's, which holds the moving
    ``parts`` so that its box encloses them where they are at the label's instant.
    """

    track_id: int
    mesh: ObjectMesh
    trajectory: Trajectory
    scale: float = 1.0
    joint: Joint | None = None
    labelled: bool = True
    parts: tuple[SceneObject, ...] = ()

    # derived values are cached_property: computed on first use into the instance's __dict__ (which
    # a frozen dataclass still has), and not fields, so dataclasses.replace starts without them

    @property
    def class_id(self) -> int:
        return self.mesh.class_id

    @cached_property
    def moving(self) -> bool:
        return not self.trajectory.is_static or self.joint is not None

    @cached_property
    def _still_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The one rotation (3, 3) and translation (3,) of an object that does not move."""
        pos, yaw, _ = self.trajectory.state([0.0])
        R, c = yaw_matrices(yaw)[0], pos[0]
        R.setflags(write=False)
        c.setflags(write=False)
        return R, c

    def pose(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (N, 3, 3) and translations (N, 3) at times t."""
        if self.joint is not None:
            pos, yaw, _ = self.trajectory.state(t)
            Rz = yaw_matrices(yaw)
            Rj, cj = self.joint.local_pose(np.atleast_1d(np.asarray(t, float)))
            return Rz @ Rj, pos + self.scale * np.einsum("nij,nj->ni", Rz, cj)
        if not self.moving:
            R, c = self._still_pose
            n = np.size(t)
            if n == 1:
                return R[None], c[None]
            return np.broadcast_to(R, (n, 3, 3)), np.broadcast_to(c, (n, 3))
        pos, yaw, _ = self.trajectory.state(t)
        return yaw_matrices(yaw), pos

    def pose_at_steps(self, t: np.ndarray) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
        """The translations (N, 3) at times ``t``, and a function giving the rotations at the rows
        ``k`` of ``t`` only: ``pose(t)`` for a caller that needs every position (to cull) but the
        rotations of a few instants (those whose rays can hit); the same numbers as ``pose(t)``."""
        if self.joint is None:
            if not self.moving:
                R, c = self.pose(t)
                return c, lambda k: R[k]
            pos, yaw, _ = self.trajectory.state(t)
            return pos, lambda k: yaw_matrices(yaw[k])
        pos, yaw, _ = self.trajectory.state(t)
        Rz = _shared_yaw_matrices(yaw)
        times = np.atleast_1d(np.asarray(t, float))
        cj = self.joint.local_offsets(times)
        return (pos + self.scale * np.einsum("nij,nj->ni", Rz, cj),
                lambda k: Rz[k] @ self.joint.local_pose(times[k])[0])

    def world_vertices(self, t: float = 0.0) -> np.ndarray:
        R, c = self.pose([t])
        return (self.scale * self.mesh.vertices) @ R[0].T + c[0]

    def world_bounds(self, t: float | np.ndarray = 0.0) -> np.ndarray:
        """(2, 3) world axis-aligned bounds over the instants ``t`` (the swept bounds if several)."""
        R, c = self.pose(np.atleast_1d(t))
        return placed_bounds(box_corners(self.scale * self.mesh.bounds), R, c)

    def world_corners(self, t: float = 0.0) -> np.ndarray:
        """(8, 3) world corners at time t of the box that holds the mesh (its local bounds)."""
        R, c = self.pose([t])
        return box_corners(self.scale * self.mesh.bounds) @ R[0].T + c[0]

    @property
    def radius(self) -> float:
        """Radius of the bounding sphere about the local origin."""
        return self.scale * self.mesh.radius

    def local_bounds(self, t: float) -> np.ndarray:
        """(2, 3) bounds in the local (unscaled) frame of the mesh and its ``parts`` at time t."""
        if not self.parts:
            return self.mesh.bounds
        pts = [box_corners(self.mesh.bounds)]
        for p in self.parts:
            Rj, cj = p.joint.local_pose(np.array([float(t)]))
            pts.append(box_corners(p.mesh.bounds) @ Rj[0].T + cj[0])
        pts = np.concatenate(pts)
        return np.stack([pts.min(axis=0), pts.max(axis=0)])

    def box(self, t: float) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """World oriented box at time t: centre (3,), size (3,), yaw (rad), velocity (3,)."""
        lo, hi = self.scale * self.local_bounds(t)
        if self.moving:
            pos, yaw, vel = self.trajectory.state([t])
            R, c, yaw, vel = yaw_matrices(yaw)[0], pos[0], float(yaw[0]), vel[0]
        else:
            R, c = self.pose([0.0])
            R, c, yaw, vel = R[0], c[0], self.trajectory.heading_rad, np.zeros(3)
        return R @ ((lo + hi) / 2) + c, hi - lo, yaw, vel


#: Row (0 = low, 1 = high) of each corner's x, y, z in a (2, 3) bounds array, x slowest.
_CORNER_ROWS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def box_corners(bounds: np.ndarray) -> np.ndarray:
    """(8, 3) corners of (2, 3) bounds, x slowest, z fastest; (..., 8, 3) of (..., 2, 3)."""
    return np.asarray(bounds, float)[..., _CORNER_ROWS, (0, 1, 2)]


def placed_bounds(corners: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(2, 3) world axis-aligned bounds of local box ``corners`` (8, 3) placed by each of the
    rotations R (N, 3, 3) and translations c (N, 3)."""
    pts = np.einsum("nij,kj->nki", R, corners) + c[:, None, :]
    pts = pts.reshape(-1, 3)
    return np.stack([pts.min(axis=0), pts.max(axis=0)])


def boxes_overlap(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Whether two (2, 3) axis-aligned boxes come closer than ``margin`` on every axis."""
    return bool(np.all(a[0] - margin < b[1]) and np.all(b[0] - margin < a[1]))
