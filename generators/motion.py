"""Bounded flight: drone trajectories that stay inside a box (the field and an altitude band).

A flight is simulated in steps of ``dt``; in each step every axis has a constant acceleration, so
the result is a :class:`~.trajectories.PiecewiseAccel` with an exact closed form. What the drone
wants to do comes from a *command* (an Ornstein-Uhlenbeck perturbation of a mean velocity for
nearly-constant-velocity flight, or a programme of turns, speed changes and climbs); a per-axis
*barrier* then overrides the command wherever following it could take the drone's centre out of
its box.

The barrier's guarantee: call a state (p, v) of one axis safe when p lies in [lo, hi] and so does
its stopping point with half a step of delay, ``p + v dt / 2 + v |v| / (2 B)`` (B: the braking
acceleration). Braking, ``a = -sign(v) min(B, |v| / dt)``, maps a safe state to a safe state and
moves monotonically within the step, so a flight that starts safe and takes only steps that end
safe (and do not turn round outside the box) never leaves the box, at any instant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .trajectories import PiecewiseAccel


@dataclass(frozen=True)
class FlightBox:
    """Where a drone's centre may be, and how hard it can brake.

    Attributes
    ----------
    lo, hi : (3,) m, world
        Bounds of the centre (the field and altitude band, already shrunk by the drone's reach).
    brake_mps2 : (3,) m/s^2
        Braking acceleration per axis used by the barrier.
    """

    lo: np.ndarray
    hi: np.ndarray
    brake_mps2: np.ndarray

    def stop_point(self, p: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """Where each axis comes to rest braking at ``brake_mps2`` after half a step of delay."""
        return p + v * dt / 2 + v * np.abs(v) / (2 * self.brake_mps2)

    def safe(self, p: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """Per axis (3,): whether (p, v) is safe (see the module docstring)."""
        s = self.stop_point(p, v, dt)
        return (p >= self.lo) & (p <= self.hi) & (s >= self.lo) & (s <= self.hi)


#: Blends of the commanded acceleration into braking that a step tries, most of the command first.
_FRACTIONS = np.array([1.0, 0.7, 0.5, 0.35, 0.25, 0.15, 0.1, 0.05, 0.0])

#: A command: (time s, position (3,), velocity (3,)) -> the velocity (3,) wanted one step later.
Command = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def fly(start: np.ndarray, velocity: np.ndarray, duration_s: float, box: FlightBox, command: Command,
        max_accel_mps2: np.ndarray, dt: float = 0.2) -> PiecewiseAccel:
    """Simulate a flight of ``duration_s`` (plus one step) from a safe start state.

    Parameters
    ----------
    start, velocity : (3,) m, m/s
        Initial state; must be safe in ``box`` (:class:`ValueError` otherwise).
    command : Command
        Called once per step.
    max_accel_mps2 : (3,)
        Per-axis limit on the commanded acceleration.
    dt : float, s
        Step length.
    """
    p, v = np.array(start, float), np.array(velocity, float)
    if not box.safe(p, v, dt).all():
        raise ValueError(f"flight starts outside its box or too fast to stop in it: p={p}, v={v}")
    n = int(np.ceil(duration_s / dt)) + 1
    P, V, A = np.empty((n + 1, 3)), np.empty((n + 1, 3)), np.zeros((n + 1, 3))
    for k in range(n):
        want = command(k * dt, p, v)
        a_want = np.clip((want - v) / dt, -max_accel_mps2, max_accel_mps2)
        brake = -np.sign(v) * np.minimum(box.brake_mps2, np.abs(v) / dt)
        # per axis, the largest blend of the command into braking that ends the step safe
        a = _FRACTIONS[:, None] * a_want + (1 - _FRACTIONS[:, None]) * brake  # (F, 3)
        p1, v1 = p + v * dt + 0.5 * a * dt * dt, v + a * dt
        ok = box.safe(p1, v1, dt)
        # a step that reverses an axis has its extreme inside the step: that must stay in the box too
        turns = (v * v1 < 0) & (a != 0)
        ext = p - v * v / (2 * np.where(a != 0, a, 1.0))
        ok &= ~turns | ((ext >= box.lo) & (ext <= box.hi))
        ok[-1] = True  # braking (the module docstring's guarantee)
        a = a[np.argmax(ok, axis=0), np.arange(3)]
        P[k], V[k], A[k] = p, v, a
        p, v = p + v * dt + 0.5 * a * dt * dt, v + a * dt
    P[n], V[n] = p, v  # then constant velocity (only reached past the flight's duration)
    return PiecewiseAccel(np.arange(n + 1) * dt, P, V, A)


def ou_command(rng: np.random.Generator, mean_velocity: np.ndarray, theta_per_s: float,
               sigma_mps: np.ndarray, dt: float, box: FlightBox, home_z_m: float,
               altitude_reversion_per_s: float, turn_mps2: float) -> Command:
    """Nearly constant velocity: ``v - mean`` is an Ornstein-Uhlenbeck process.

    Each step draws the exact OU transition, ``u' = u exp(-theta dt) + sigma sqrt(1 - exp(-2 theta
    dt)) xi`` (``sigma``: the stationary standard deviation per axis, m/s). The vertical mean is
    ``-altitude_reversion (z - home_z)``, so altitude returns to where it started. Where the drone,
    braking at ``turn_mps2``, could no longer stop inside the field along an axis, the mean's
    component on that axis flips inwards (the drone turns back at the edge) and the drone turns at
    ``turn_mps2`` until it flies the new way.
    """
    mean = np.array(mean_velocity, float)
    decay = np.exp(-theta_per_s * dt)
    kick = np.asarray(sigma_mps, float) * np.sqrt(1 - decay**2)
    soft = FlightBox(box.lo, box.hi, np.full(3, turn_mps2))

    def command(t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        stop = soft.stop_point(p, v, dt)
        for i in (0, 1):
            if stop[i] > box.hi[i] and mean[i] > 0 or stop[i] < box.lo[i] and mean[i] < 0:
                mean[i] = -mean[i]
        m = mean.copy()
        m[2] = -altitude_reversion_per_s * (p[2] - home_z_m)
        want = m + (v - m) * decay + kick * rng.standard_normal(3)
        # turning back at an edge: head for the new mean at the turn acceleration, no faster
        turning = (v[:2] * mean[:2] < 0)
        step = np.clip(mean[:2] - v[:2], -turn_mps2 * dt, turn_mps2 * dt)
        want[:2] = np.where(turning, v[:2] + step, want[:2])
        return want

    return command


def maneuver_command(rng: np.random.Generator, speed_mps: float, heading_rad: float,
                     speed_range: tuple[float, float], turn_rate_rps: tuple[float, float],
                     climb_mps: tuple[float, float], box: FlightBox, dt: float,
                     look_ahead_s: float = 2.0) -> Command:
    """A random programme of straight legs, turns, speed changes and climbs (0.8-2 s each).

    The commanded horizontal velocity turns at a rate from ``turn_rate_rps``, changes speed
    within ``speed_range`` at 1-3 m/s^2, or climbs / descends at a rate from ``climb_mps`` (the
    sign chosen towards the middle of the band when near its edge). Where the drone would leave the
    field within ``look_ahead_s``, the programme turns it towards the field's centre at the fastest
    turn rate until it heads inwards.
    """
    state = {"until": 0.0, "kind": "straight", "rate": 0.0, "accel": 0.0, "climb": 0.0,
             "speed": float(speed_mps), "heading": float(heading_rad)}
    centre = (box.lo + box.hi) / 2

    def new_leg(t: float, p: np.ndarray) -> None:
        state["kind"] = str(rng.choice(["straight", "turn", "speed", "climb"]))
        state["until"] = t + float(rng.uniform(0.8, 2.0))
        state["rate"] = float(rng.uniform(*turn_rate_rps) * rng.choice([-1, 1]))
        state["accel"] = float(rng.uniform(1, 3) * rng.choice([-1, 1]))
        up = p[2] < centre[2] if abs(p[2] - centre[2]) > 0.25 * (box.hi[2] - box.lo[2]) else rng.random() < 0.5
        state["climb"] = float(rng.uniform(*climb_mps)) * (1 if up else -1)

    def command(t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        if t >= state["until"]:
            new_leg(t, p)
        kind = state["kind"]
        ahead = p[:2] + v[:2] * look_ahead_s
        inward = centre[:2] - p[:2]
        h = np.array([np.cos(state["heading"]), np.sin(state["heading"])])
        if np.any(ahead < box.lo[:2]) or np.any(ahead > box.hi[:2]):
            if h @ inward < 0.5 * np.linalg.norm(inward):  # not yet heading within 60 deg of the centre
                cross = h[0] * inward[1] - h[1] * inward[0]
                state["heading"] += np.sign(cross or 1.0) * max(turn_rate_rps) * dt
                kind = "avoid"
        if kind == "turn":
            state["heading"] += state["rate"] * dt
        elif kind == "speed":
            state["speed"] = float(np.clip(state["speed"] + state["accel"] * dt, *speed_range))
        vz = state["climb"] if kind == "climb" else 0.0
        s, psi = state["speed"], state["heading"]
        return np.array([s * np.cos(psi), s * np.sin(psi), vz])

    return command
