"""Scenarios: which objects a sequence has and how its drones move."""

from __future__ import annotations

import numpy as np

from .config import GroupConfig, MotionConfig
from .confusers import confuser_objects
from .layout import object_meshes, place, random_drone, random_tree_mesh
from .scene import SceneObject
from .trajectories import Segment, Trajectory, linear, static


def _jitter(rng: np.random.Generator, m: MotionConfig, duration_s: float) -> tuple[Segment, ...]:
    """1-s segments of small random acceleration: nearly constant velocity."""
    n = int(np.ceil(duration_s)) + 1
    j = m.jitter_mps2
    return tuple(Segment(1.0, float(rng.normal(0, j)), float(rng.normal(0, j / 10)),
                         float(rng.normal(0, j / 3))) for _ in range(n))


def _maneuvers(rng: np.random.Generator, m: MotionConfig, duration_s: float, speed_mps: float,
               altitude_m: float, altitude_range: tuple[float, float]) -> tuple[Segment, ...]:
    """A random programme of straight legs, turns, speed changes and climbs.

    Speed changes keep the speed within half the lowest and 1.5 times the highest of
    ``speed_mps``; a climb accelerates for half its duration and decelerates for the other half,
    changing the altitude by ``a (d / 2) ** 2``, with its sign chosen to stay in ``altitude_range``.
    """
    segs, t, z, v = [], 0.0, altitude_m, speed_mps
    v_lo, v_hi = 0.5 * m.speed_mps[0], 1.5 * m.speed_mps[1]
    while t < duration_s + 1:
        kind = rng.choice(["straight", "turn", "speed", "climb"])
        d = float(rng.uniform(0.8, 2.0))
        if kind == "straight":
            segs.append(Segment(d))
        elif kind == "turn":
            rate = np.deg2rad(rng.uniform(*m.turn_rate_dps)) * rng.choice([-1, 1])
            segs.append(Segment(d, turn_rate_rps=float(rate)))
        elif kind == "speed":
            a = float(rng.uniform(1, 3) * rng.choice([-1, 1]))
            if not v_lo <= v + a * d <= v_hi:
                a = -a
            if v_lo <= v + a * d <= v_hi:
                segs.append(Segment(d, accel_mps2=a))
                v += a * d
            else:
                segs.append(Segment(d))
        else:
            a = float(rng.uniform(0.5, 1.5) * rng.choice([-1, 1]))
            dz = a * (d / 2) ** 2
            if not altitude_range[0] <= z + dz <= altitude_range[1]:
                a, dz = -a, -dz
            if altitude_range[0] <= z + dz <= altitude_range[1]:
                segs += [Segment(d / 2, climb_accel_mps2=a), Segment(d / 2, climb_accel_mps2=-a)]
                z += dz
            else:
                segs.append(Segment(d))
        t += d
    return tuple(segs)


def _tangential_start(rng, m: MotionConfig, altitude: float):
    r = float(rng.uniform(*m.range_m))
    az = float(rng.uniform(0, 2 * np.pi))
    heading = az + np.pi / 2 * rng.choice([-1, 1]) + rng.normal(0, 0.3)
    return (r * np.cos(az), r * np.sin(az), altitude), float(heading)


def scenario_objects(rng: np.random.Generator, group: GroupConfig, duration_s: float) -> list[SceneObject]:
    """The scenario's own objects (track ids from 1): its drones, and the tree of a canopy pass."""
    scene, m, mount_h = group.scene, group.motion, group.sensor.mount.height_m
    alt_range = m.altitude_m or scene.drone_altitude_m
    speed = lambda: float(rng.uniform(*m.speed_mps))  # noqa: E731
    s = group.scenario
    objs: list[SceneObject] = []
    if s == "static":
        return objs
    if s in ("linear", "maneuver"):
        n = int(rng.integers(scene.drones[0], scene.drones[1] + 1))
        for i in range(n):
            start, heading = _tangential_start(rng, m, float(rng.uniform(*alt_range)))
            v0 = speed()
            segs = (_jitter(rng, m, duration_s) if s == "linear"
                    else _maneuvers(rng, m, duration_s, v0, start[2], alt_range))
            d = random_drone(rng, scene)
            objs.append(SceneObject(i + 1, d.mesh, Trajectory(start, heading, v0, 0.0, segs), d.scale))
    elif s == "canopy_pass":
        tree = random_tree_mesh(rng, scene)
        lo, hi = tree.bounds
        height, radius = float(hi[2]), float(max(hi[0] - lo[0], hi[1] - lo[1]) / 2)
        r = float(rng.uniform(*m.range_m))
        az = np.deg2rad(group.sensor.mount.yaw_deg) + rng.normal(0, 0.1)  # in front of the mount
        u = np.array([np.cos(az), np.sin(az)])
        closest = u * (r + float(rng.uniform(*m.canopy_offset)) * radius)
        v = speed()
        heading = az + np.pi / 2 * rng.choice([-1, 1])
        direction = np.array([np.cos(heading), np.sin(heading)])
        alt = height * (1 - 0.55 / 2) if m.altitude_m is None else float(rng.uniform(*m.altitude_m))
        start = closest - direction * v * duration_s / 2
        d = random_drone(rng, scene)
        objs.append(SceneObject(1, d.mesh, linear((*start, alt), heading, v), d.scale))
        objs.append(SceneObject(2, tree, static((u[0] * r, u[1] * r, 0.0), rng.uniform(0, 2 * np.pi))))
    elif s == "crossing":
        n = int(rng.integers(m.drones[0], m.drones[1] + 1))
        r = float(rng.uniform(*m.range_m))
        az = float(rng.uniform(0, 2 * np.pi))
        cross = np.array([r * np.cos(az), r * np.sin(az)])
        base_alt = float(rng.uniform(*alt_range))
        base_heading = float(rng.uniform(0, 2 * np.pi))
        for i in range(n):
            heading = base_heading + i * np.pi / n + rng.normal(0, 0.1)
            v = speed()
            direction = np.array([np.cos(heading), np.sin(heading)])
            start = cross - direction * v * duration_s / 2
            d = random_drone(rng, scene)
            objs.append(SceneObject(i + 1, d.mesh, linear((*start, base_alt + m.crossing_altitude_gap_m * i), heading, v), d.scale))
    elif s == "range_sweep":
        r0 = float(m.range_m[0])
        az = float(rng.uniform(0, 2 * np.pi))
        alt = mount_h + float(rng.normal(0, 0.1)) if m.altitude_m is None else float(rng.uniform(*m.altitude_m))
        start = (r0 * np.cos(az), r0 * np.sin(az), alt)
        d = random_drone(rng, scene)
        objs.append(SceneObject(1, d.mesh, linear(start, az, speed()), d.scale))
    return objs


def build_objects(rng: np.random.Generator, group: GroupConfig, duration_s: float,
                  frame_times_s: np.ndarray) -> list[SceneObject]:
    """All objects of one sequence: the scenario's, the random background around them, then the
    confusers."""
    objs = scenario_objects(rng, group, duration_s)
    if group.background or group.scenario == "static":
        with_drones = group.scenario == "static"
        bg = object_meshes(rng, group.scene, drones=with_drones)
        objs += place(rng, group.scene, bg, fixed=objs, first_track_id=len(objs) + 1,
                      sweep_times=frame_times_s)
    if group.scene.confusers.any:  # birds, balloons and clutter (drawn only when asked for)
        first = max((o.track_id for o in objs), default=0) + 1
        objs += confuser_objects(rng, group.scene, objs, first, duration_s, frame_times_s)
    return objs

