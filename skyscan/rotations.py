"""Rotations as unit quaternions (x, y, z, w) and 3x3 matrices, without per-call overhead.

SciPy's ``Rotation`` is the reference (the tests compare with it); these scalar helpers exist
because the format and the generators convert one rotation at a time, many times a second.
"""

from __future__ import annotations

import math

import numpy as np


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w >= 0, of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def _rotation_rows(q) -> list[list[float]]:
    """The rows of the 3x3 rotation matrix of a quaternion (x, y, z, w), as Python floats."""
    x, y, z, w = map(float, q)
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    return [
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ]


def matrix_from_quat(q) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (x, y, z, w); it need not be normalised."""
    return np.array(_rotation_rows(q))


def matrix_from_rotvec(v) -> np.ndarray:
    """3x3 rotation matrix of the rotation vector ``v`` (axis times angle, rad): SciPy's
    ``Rotation.from_rotvec(v).as_matrix()`` with its arithmetic, bit for bit (the tests compare),
    without importing ``scipy.spatial`` (~0.4 s a process)."""
    x, y, z = map(float, v)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= 1e-3:  # sin(a / 2) / a by its Taylor series, as SciPy does near 0
        a2 = angle * angle
        scale = 0.5 - a2 / 48 + a2 * a2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    x, y, z, w = scale * x, scale * y, scale * z, math.cos(angle / 2)
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])


def pose_from_quat(q, t) -> np.ndarray:
    """4x4 homogeneous transform (float64) rotating by quaternion ``q`` (x, y, z, w; it need not
    be normalised), then translating by ``t`` (3,): :func:`matrix_from_quat` and ``t`` in one
    array."""
    r0, r1, r2 = _rotation_rows(q)
    tx, ty, tz = map(float, t)
    return np.array([[*r0, tx], [*r1, ty], [*r2, tz], [0.0, 0.0, 0.0, 1.0]])


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a * b of quaternions (x, y, z, w): rotate by b, then by a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def yaw_quat(yaw_rad: float) -> np.ndarray:
    """Quaternion of a rotation by ``yaw_rad`` about +z."""
    return np.array([0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2)])
