"""Analytic trajectories: piecewise segments of constant acceleration, turn rate and climb.

Within a segment the horizontal speed is ``s(t) = s0 + a t``, the heading ``psi(t) = psi0 + w t`` and
the vertical speed ``vz(t) = vz0 + az t``. The position has a closed form, so a ray fired at any
instant sees the object exactly where it is then, and tests can compare points with the pose at
their own firing time. The object's yaw is its heading (a multirotor faces where it flies).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Segment:
    """One piece of a trajectory.

    Attributes
    ----------
    duration_s : float
    accel_mps2 : float
        Rate of change of horizontal speed.
    turn_rate_rps : float
        Rate of change of heading, rad/s (positive = counter-clockwise seen from above).
    climb_accel_mps2 : float
        Vertical acceleration.
    """

    duration_s: float
    accel_mps2: float = 0.0
    turn_rate_rps: float = 0.0
    climb_accel_mps2: float = 0.0


def _horizontal(s0, a, psi0, w, t):
    """Displacement in x, y after time t (arrays) at speed s0 + a t and heading psi0 + w t."""
    t = np.asarray(t, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    straight = np.abs(w) < 1e-9
    ws = np.where(straight, 1.0, w)
    # closed form of the integral of (s0 + a t) exp(i (psi0 + w t)) dt
    psi = psi0 + w * t
    s = s0 + a * t
    fx = s * np.sin(psi) / ws + a * np.cos(psi) / ws**2 - (s0 * np.sin(psi0) / ws + a * np.cos(psi0) / ws**2)
    fy = -s * np.cos(psi) / ws + a * np.sin(psi) / ws**2 - (-s0 * np.cos(psi0) / ws + a * np.sin(psi0) / ws**2)
    d = s0 * t + 0.5 * a * t * t
    dx = np.where(straight, d * np.cos(psi0), fx)
    dy = np.where(straight, d * np.sin(psi0), fy)
    return dx, dy


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A start state and segments; after the last segment, motion continues at constant velocity.

    Parameters
    ----------
    start : (3,) m, world
    heading_rad : float
        Initial heading (and yaw).
    speed_mps : float
        Initial horizontal speed.
    climb_mps : float
        Initial vertical speed.
    segments : tuple of Segment
    """

    start: tuple[float, float, float]
    heading_rad: float = 0.0
    speed_mps: float = 0.0
    climb_mps: float = 0.0
    segments: tuple[Segment, ...] = ()

    def __post_init__(self) -> None:
        # the state at the start of every segment, so that any time evaluates in O(1)
        t0, p, psi, s, vz = 0.0, np.array(self.start, float), self.heading_rad, self.speed_mps, self.climb_mps
        starts, states = [], []
        for seg in self.segments + (Segment(np.inf),):
            starts.append(t0)
            states.append((p.copy(), psi, s, vz, seg))
            if np.isinf(seg.duration_s):
                break
            T = seg.duration_s
            dx, dy = _horizontal(s, seg.accel_mps2, psi, seg.turn_rate_rps, T)
            p = p + [float(dx), float(dy), vz * T + 0.5 * seg.climb_accel_mps2 * T * T]
            psi, s, vz = psi + seg.turn_rate_rps * T, s + seg.accel_mps2 * T, vz + seg.climb_accel_mps2 * T
            t0 += T
        object.__setattr__(self, "_starts", np.array(starts))
        object.__setattr__(self, "_states", states)
        object.__setattr__(self, "_memo", None)

    @property
    def is_static(self) -> bool:
        return self.speed_mps == 0 and self.climb_mps == 0 and all(
            s.accel_mps2 == 0 and s.climb_accel_mps2 == 0 and s.turn_rate_rps == 0
            for s in self.segments)

    def _eval(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if not self.segments and self.speed_mps == 0 and self.climb_mps == 0:  # at rest
            n = t.size
            return (np.broadcast_to(np.asarray(self.start, float), (n, 3)).copy(),
                    np.full(n, float(self.heading_rad)), np.zeros((n, 3)))
        idx = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self._starts) - 1)
        pos = np.empty((t.size, 3))
        psi_t = np.empty(t.size)
        vel = np.empty((t.size, 3))
        one = idx.min() == idx.max()  # all in one segment (a sweep mostly is): no masks needed
        for i in (idx[:1] if one else np.unique(idx)):
            m = slice(None) if one else idx == i
            p0, psi0, s0, vz0, seg = self._states[i]
            # before t = 0 (there is no segment yet) extrapolate the initial velocity backwards
            a, w, az = (0.0, 0.0, 0.0) if np.isinf(seg.duration_s) else (
                seg.accel_mps2, seg.turn_rate_rps, seg.climb_accel_mps2)
            tau = t[m] - self._starts[i]
            if i == 0:
                a, w, az = np.where(tau < 0, 0.0, a), np.where(tau < 0, 0.0, w), np.where(tau < 0, 0.0, az)
            dx, dy = _horizontal(s0, a, psi0, w, tau)
            pos[m, 0] = p0[0] + dx
            pos[m, 1] = p0[1] + dy
            pos[m, 2] = p0[2] + vz0 * tau + 0.5 * az * tau * tau
            psi_t[m] = psi0 + w * tau
            s = s0 + a * tau
            vel[m, 0] = s * np.cos(psi_t[m])
            vel[m, 1] = s * np.sin(psi_t[m])
            vel[m, 2] = vz0 + az * tau
        return pos, psi_t, vel

    def position(self, t) -> np.ndarray:
        """(N, 3) world position at times t (s)."""
        return self._eval(t)[0]

    def heading(self, t) -> np.ndarray:
        """(N,) heading (= yaw) in rad at times t."""
        return self._eval(t)[1]

    def velocity(self, t) -> np.ndarray:
        """(N, 3) world velocity in m/s at times t."""
        return self._eval(t)[2]

    def state(self, t):
        """(position (N, 3), yaw (N,), velocity (N, 3)) at times t.

        For a read-only array ``t`` (a sweep's firing times, asked for by every part of a bird) the
        last result is kept and handed out again, read-only, while ``t`` is the same array.
        """
        if isinstance(t, np.ndarray) and not t.flags.writeable:
            memo = self._memo
            if memo is not None and memo[0] is t:
                return memo[1]
            out = self._eval(t)
            for a in out:
                a.setflags(write=False)
            object.__setattr__(self, "_memo", (t, out))
            return out
        return self._eval(t)


def static(position, yaw_rad: float = 0.0) -> Trajectory:
    """An object that does not move."""
    return Trajectory(start=tuple(map(float, position)), heading_rad=float(yaw_rad))


def linear(start, heading_rad: float, speed_mps: float, climb_mps: float = 0.0) -> Trajectory:
    """Constant velocity."""
    return Trajectory(start=tuple(map(float, start)), heading_rad=float(heading_rad),
                      speed_mps=float(speed_mps), climb_mps=float(climb_mps))


#: Below this horizontal speed (m/s) a piecewise-acceleration flight keeps its last heading as yaw.
HOVER_SPEED_MPS = 0.2


@dataclass(frozen=True, eq=False)
class PiecewiseAccel:
    """Steps of constant world-frame acceleration (what :mod:`.motion` simulates).

    The last step lasts for ever (give it zero acceleration for constant velocity after the
    flight); before the first, the first step extends backwards. The yaw is the heading of the
    horizontal velocity (a multirotor faces where it flies); while it hovers (below
    :data:`HOVER_SPEED_MPS`) the yaw stays as it was.

    Parameters
    ----------
    times : (K,) s
        Start of each step, increasing, ``times[0] = 0``.
    positions, velocities, accelerations : (K, 3) m, m/s, m/s^2
        State at the start of each step, and the step's acceleration.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    def __post_init__(self) -> None:
        yaw = np.arctan2(self.velocities[:, 1], self.velocities[:, 0])
        moving = np.hypot(self.velocities[:, 0], self.velocities[:, 1]) >= HOVER_SPEED_MPS
        last = np.maximum.accumulate(np.where(moving, np.arange(len(yaw)), 0))
        held = np.where(moving[last], yaw[last], 0.0)
        object.__setattr__(self, "_yaw", held)
        for a in (self.times, self.positions, self.velocities, self.accelerations):
            a.setflags(write=False)

    is_static = False

    @property
    def heading_rad(self) -> float:
        return float(self._yaw[0])

    def state(self, t):
        """(position (N, 3), yaw (N,), velocity (N, 3)) at times t (s)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1)
        tau = (t - self.times[i])[:, None]
        a = self.accelerations[i]
        pos = self.positions[i] + self.velocities[i] * tau + 0.5 * a * tau**2
        vel = self.velocities[i] + a * tau
        return pos, self._heading(vel, i), vel

    def _heading(self, vel: np.ndarray, i: np.ndarray) -> np.ndarray:
        moving = np.hypot(vel[:, 0], vel[:, 1]) >= HOVER_SPEED_MPS
        return np.where(moving, np.arctan2(vel[:, 1], vel[:, 0]), self._yaw[i])

    def position(self, t) -> np.ndarray:
        return self.state(t)[0]

    def heading(self, t) -> np.ndarray:
        return self.state(t)[1]

    def velocity(self, t) -> np.ndarray:
        return self.state(t)[2]
