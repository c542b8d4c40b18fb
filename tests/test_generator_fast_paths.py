"""The generator's shortcuts (all instants at once, a pose kept for a bird's parts, the cheaper of
embreex's copying loops) give the numbers that the plain way gives, checked against formulas
written out here."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.generators import birds, raycast
from skyscan.generators.birds import WingBeat
from skyscan.generators.confusers import _clear, bounds_at
from skyscan.generators.meshes import ObjectMesh
from skyscan.generators.scene import SceneObject, yaw_matrices
from skyscan.generators.trajectories import Segment, Trajectory, linear, static

BEAT = dict(frequency_hz=4.0, amplitude_rad=np.deg2rad(50), phase_rad=0.3, dihedral_rad=np.deg2rad(5))


def _bird(heading: float = 0.7) -> list[SceneObject]:
    body, left, right = birds.bird_parts(0, 3)
    traj = Trajectory((4.0, -2.0, 3.0), heading, 6.0, 0.5, (Segment(0.05, 1.0, 0.8), Segment(1.0, -2.0, -0.3)))
    wings = tuple(SceneObject(7, mesh, traj, 1.5, labelled=False,
                              joint=WingBeat(side, (0.0, side * 0.03, 0.05), **BEAT))
                  for side, mesh in ((1, left), (-1, right)))
    return [SceneObject(7, body, traj, 1.5, parts=wings), *wings]


def _bounds_one_instant(obj: SceneObject, t: float) -> np.ndarray:
    """(2, 3) world bounds at one instant, the way they are defined: the object's local box (with its
    parts where they are at ``t``), scaled, turned by the yaw and moved to the position."""
    lo, hi = obj.scale * obj.local_bounds(t)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    pos, yaw, _ = obj.trajectory.state([t])
    pts = corners @ yaw_matrices(yaw)[0].T + pos[0]
    return np.stack([pts.min(axis=0), pts.max(axis=0)])


def test_bounds_at_every_instant_are_those_of_each_instant_alone():
    body = _bird()[0]
    times = np.linspace(0.0, 0.1, 51)  # across the first segment's end (0.05 s)
    got = bounds_at(body, times)
    assert got.shape == (51, 2, 3)
    for k, t in enumerate(times):
        np.testing.assert_array_equal(got[k], _bounds_one_instant(body, float(t)))
    # the wings beat: the box changes from instant to instant
    assert np.ptp(got[:, 1, 2] - got[:, 0, 2]) > 0.05
    tree = SceneObject(3, _box_mesh(2.0), static((1.0, 2.0, 0.0), 0.5))
    np.testing.assert_array_equal(bounds_at(tree, times), _bounds_one_instant(tree, 0.0)[None])


def _box_mesh(size: float) -> ObjectMesh:
    v = np.array([[x, y, z] for x in (-size / 2, size / 2) for y in (-size / 2, size / 2) for z in (0.0, size)])
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.int32)
    return ObjectMesh(v, f, np.full(12, 0.5, np.float32), 1, "cube")


def _box(lo, hi) -> np.ndarray:
    return np.array([lo, hi], float)


def test_clear_keeps_the_margin_on_every_axis_at_every_instant():
    still = _box((0, 0, 0), (1, 1, 1))[None]  # (1, 2, 3): a static object
    # 0.6 m apart along x: clear with a margin of 0.5, not with 0.7 (overlap on y and z)
    near = _box((1.6, 0, 0), (2.6, 1, 1))[None]
    assert _clear([near], [still], 0.5)
    assert not _clear([near], [still], 0.7)
    # far apart on y only: clear whatever x and z do
    assert _clear([_box((0, 3, 0), (1, 4, 1))[None]], [still], 0.7)
    # a moving box that passes through the static one at one instant of three
    moving = np.stack([_box((5, 0, 0), (6, 1, 1)), _box((0.2, 0.2, 0.2), (0.8, 0.8, 0.8)),
                       _box((-6, 0, 0), (-5, 1, 1))])
    assert not _clear([moving], [still], 0.1)
    assert not _clear([still], [moving], 0.1)  # either way round
    # two movers that swap places: they meet only if they are at the same place at the same instant
    a = np.stack([_box((0, 0, 0), (1, 1, 1)), _box((4, 0, 0), (5, 1, 1))])
    b = np.stack([_box((4, 0, 0), (5, 1, 1)), _box((0, 0, 0), (1, 1, 1))])
    assert _clear([a], [b], 0.5)
    assert not _clear([a], [b[::-1]], 0.5)
    assert _clear([a], [], 0.5)
    # any of several candidates or obstacles is enough to refuse
    assert not _clear([_box((10, 10, 10), (11, 11, 11))[None], near], [b, still], 0.7)


def test_a_read_only_time_array_is_evaluated_once_and_never_stale():
    tr = linear((1.0, 2.0, 3.0), np.pi / 2, 4.0, 0.5)  # north at 4 m/s, climbing 0.5 m/s
    t1 = np.array([0.0, 0.5, 1.0])
    t1.setflags(write=False)
    pos, yaw, vel = tr.state(t1)
    np.testing.assert_allclose(pos, [[1, 2, 3], [1, 4, 3.25], [1, 6, 3.5]], atol=1e-12)
    assert tr.state(t1)[0] is pos  # the same array again, not recomputed
    with pytest.raises(ValueError):
        pos[0, 0] = 9.0  # handed out twice, so it is read-only
    t2 = np.array([2.0])
    t2.setflags(write=False)
    np.testing.assert_allclose(tr.state(t2)[0], [[1, 10, 4]], atol=1e-12)  # a new array: new values
    t3 = np.array([1.0])
    first = tr.state(t3)[0].copy()
    t3[0] = 2.0  # a writable array may change, so it is never kept
    np.testing.assert_allclose(first, [[1, 6, 3.5]], atol=1e-12)
    np.testing.assert_allclose(tr.state(t3)[0], [[1, 10, 4]], atol=1e-12)


def test_times_within_one_segment_are_evaluated_as_among_others():
    # straight, accelerating at 2 m/s^2 from 3 m/s for 1 s, then constant speed
    tr = Trajectory((0.0, 0.0, 1.0), 0.0, 3.0, 0.0, (Segment(1.0, 2.0),))
    inside = np.array([0.2, 0.4, 0.8])
    by_hand = 3.0 * inside + 0.5 * 2.0 * inside**2
    np.testing.assert_allclose(tr.position(inside)[:, 0], by_hand, atol=1e-12)
    mixed = np.array([-0.5, 0.2, 0.4, 0.8, 1.5])  # before, in and after the segment
    np.testing.assert_array_equal(tr.position(mixed)[1:4], tr.position(inside))
    np.testing.assert_allclose(tr.position(mixed)[[0, 4], 0], [-1.5, 4.0 + 5.0 * 0.5], atol=1e-12)


def test_pose_at_steps_is_the_pose_where_it_is_asked_for():
    t = np.linspace(0.0, 0.1, 200)
    for obj in _bird():
        R, c = obj.pose(t)
        centres, rotations = obj.pose_at_steps(t)
        np.testing.assert_array_equal(centres, c)
        k = np.array([0, 7, 7, 150, 199])
        np.testing.assert_array_equal(rotations(k), R[k])


def _cast(mesh: ObjectMesh, origins, directions):
    em = raycast.EmbreeMesh(mesh)
    return em.cast(np.asarray(origins, np.float32), np.asarray(directions, np.float32), 100.0)


@pytest.mark.parametrize("shared", [False, True])
def test_both_of_embreexs_copying_loops_give_the_triangles_hit(shared):
    # two triangles of the unit square in the plane z = 2, as one shared-vertex quad (indexed
    # copy) or as two triangles of their own (V = 3 F: the flat copy)
    quad = np.array([[0, 0, 2], [1, 0, 2], [1, 1, 2], [0, 1, 2]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    if shared:
        mesh = ObjectMesh(quad, faces, np.array([0.2, 0.7], np.float32), 1, "quad")
    else:
        # each triangle's own three vertices, the second triangle's stored first
        mesh = ObjectMesh(quad[faces[::-1].ravel()], np.array([[3, 4, 5], [0, 1, 2]], np.int32),
                          np.array([0.2, 0.7], np.float32), 1, "leaves")
    assert (len(mesh.vertices) > 2 * len(mesh.faces)) is not shared
    origins = [[0.8, 0.2, 0], [0.2, 0.8, 0], [0.5, 0.5, 5], [3, 3, 0]]
    directions = [[0, 0, 1], [0, 0, 1], [0, 0, -1], [0, 0, 1]]
    idx, t, face = _cast(mesh, origins, directions)
    np.testing.assert_array_equal(idx, [0, 1, 2])  # the last ray passes beside the square
    np.testing.assert_allclose(t, [2.0, 2.0, 3.0], atol=1e-6)
    # below the diagonal x = y lies the first triangle, above it the second
    assert face[0] == 0 and face[1] == 1


def test_rotation_vectors_give_scipys_matrices_bit_for_bit():
    # tilted airframes are turned without importing scipy.spatial: the same numbers, not just close
    from scipy.spatial.transform import Rotation

    from skyscan.rotations import matrix_from_rotvec

    rng = np.random.default_rng(3)
    vectors = np.concatenate([rng.normal(size=(3000, 3)),  # any axis, up to a few rad
                              rng.normal(size=(500, 3)) * 1e-4,  # the small-angle series
                              [[0.0, 0.0, 0.0], [1e-3, 0, 0], [0, 0, np.pi], [0, -2 * np.pi, 0]]])
    for v in vectors:
        np.testing.assert_array_equal(matrix_from_rotvec(v), Rotation.from_rotvec(v).as_matrix())
    np.testing.assert_allclose(matrix_from_rotvec([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_a_meshs_bounds_and_radius_are_its_vertices_extremes():
    rng = np.random.default_rng(8)
    v = rng.normal(size=(5000, 3)) * [3.0, 0.5, 2.0] + [1.0, -2.0, 4.0]
    mesh = ObjectMesh(v, np.arange(4998, dtype=np.int32).reshape(-1, 3), np.ones(1666, np.float32), 1, "x")
    np.testing.assert_array_equal(mesh.bounds, [v.min(axis=0), v.max(axis=0)])
    assert mesh.radius == float(np.sqrt((v**2).sum(axis=1)).max())
    assert not mesh.bounds.flags.writeable


def test_a_wings_offsets_are_its_poses_translations_and_shared_turns_never_stale():
    from skyscan.generators.scene import _shared_yaw_matrices

    wing = _bird()[1]
    t = np.linspace(0.0, 0.3, 40)
    shoulder = np.tile([0.0, 0.03, 0.05], (40, 1))  # as _bird places it: it does not move
    np.testing.assert_array_equal(wing.joint.local_offsets(t), shoulder)
    np.testing.assert_array_equal(wing.joint.local_pose(t)[1], shoulder)
    yaw1 = np.array([0.0, np.pi / 2])
    yaw1.setflags(write=False)
    R1 = _shared_yaw_matrices(yaw1)
    assert _shared_yaw_matrices(yaw1) is R1 and not R1.flags.writeable
    np.testing.assert_allclose(R1[1] @ [1, 0, 0], [0, 1, 0], atol=1e-15)  # a quarter turn
    yaw2 = np.array([np.pi, 0.0])
    yaw2.setflags(write=False)
    np.testing.assert_allclose(_shared_yaw_matrices(yaw2)[0] @ [1, 0, 0], [-1, 0, 0], atol=1e-15)
    yaw3 = np.array([0.0])  # writable: never kept, so a change is seen
    _shared_yaw_matrices(yaw3)
    yaw3[0] = np.pi / 2
    np.testing.assert_allclose(_shared_yaw_matrices(yaw3)[0] @ [1, 0, 0], [0, 1, 0], atol=1e-15)
