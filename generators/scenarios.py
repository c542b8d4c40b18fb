"""Scenarios: which objects a sequence has and how its drones move.

The drones of a scenario keep ``scene.margin_m`` from each other and ``scene.sensor_clearance_m``
from the sensor at every instant (checked every few milliseconds over the whole sequence), and
``linear`` and ``maneuver`` flights stay inside the field and their altitude band
(:mod:`.motion`). The one designed exception is ``canopy_pass``, whose drone flies through the
edge of its tree's canopy (the paper's occlusion case).
"""

from __future__ import annotations

import numpy as np

from skyscan.errors import LayoutError

from .catalogue import object_meshes, random_drone, random_tree_mesh
from .config import GroupConfig, MotionConfig
from .confusers import confuser_objects
from .layout import boxes_over_time, check_times, keeps_clear, place
from .motion import FlightBox, fly, maneuver_command, ou_command
from .scene import Body, SceneObject
from .trajectories import linear, static

#: Step of the simulated flights, s.
FLIGHT_STEP_S = 0.2
#: Lowest clearance of a flying drone's box above the ground, m.
GROUND_CLEARANCE_M = 0.2


def _tangential_start(rng, m: MotionConfig, altitude: float):
    r = float(rng.uniform(*m.range_m))
    az = float(rng.uniform(0, 2 * np.pi))
    heading = az + np.pi / 2 * rng.choice([-1, 1]) + rng.normal(0, 0.3)
    return (r * np.cos(az), r * np.sin(az), altitude), float(heading)


def flight_box(group: GroupConfig, body: Body, alt_range: tuple[float, float]) -> FlightBox:
    """Where a drone's centre may fly: the field less its reach, its altitude band above the ground."""
    half, m = group.scene.field_size_m / 2, group.motion
    reach = body.scale * body.mesh.radius
    z_lo = max(float(alt_range[0]), -body.scale * float(body.mesh.bounds[0, 2]) + GROUND_CLEARANCE_M)
    z_hi = float(alt_range[1])
    if reach >= half or z_hi < z_lo:
        raise LayoutError(f"group {group.name!r}: a {2 * reach:.1f} m drone cannot fly in a "
                          f"{group.scene.field_size_m:g} m field between {z_lo:.2f} and {z_hi:.2f} m")
    b = m.brake_accel_mps2
    return FlightBox(np.array([-half + reach, -half + reach, z_lo]), np.array([half - reach, half - reach, z_hi]),
                     np.array([b, b, b / 2]))


def _clear(obj: SceneObject, others: list[SceneObject], group: GroupConfig, times: np.ndarray) -> bool:
    """Whether ``obj`` keeps the margin from ``others`` and the sensor clearance at every instant."""
    sc = group.scene
    pos = obj.trajectory.position(times)
    sensor = np.array([0.0, 0.0, group.sensor.mount.height_m])
    if np.min(np.linalg.norm(pos - sensor, axis=1)) < sc.sensor_clearance_m + obj.radius:
        return False
    mine = boxes_over_time(obj, times)
    return all(keeps_clear(mine, boxes_over_time(o, times), sc.margin_m) for o in others)


def _flight(rng: np.random.Generator, group: GroupConfig, track_id: int, alt_range, duration_s: float,
            others: list[SceneObject]) -> SceneObject:
    """One ``linear`` or ``maneuver`` drone, clear of ``others``; redrawn until it is."""
    m, dt = group.motion, FLIGHT_STEP_S
    times = check_times(duration_s)
    accel = np.array([m.max_accel_mps2, m.max_accel_mps2, m.max_accel_mps2 / 2])
    for _ in range(group.scene.max_tries):
        body = random_drone(rng, group.scene)
        box = flight_box(group, body, alt_range)
        start, heading = _tangential_start(rng, m, float(rng.uniform(box.lo[2], box.hi[2])))
        v0 = float(rng.uniform(*m.speed_mps))
        vel = np.array([v0 * np.cos(heading), v0 * np.sin(heading), 0.0])
        if not box.safe(np.array(start), vel, dt).all():
            continue
        if group.scenario == "linear":
            cmd = ou_command(rng, vel, m.ou_theta_per_s,
                             np.array([m.ou_sigma_mps, m.ou_sigma_mps, m.ou_sigma_climb_mps]), dt, box,
                             start[2], m.altitude_reversion_per_s, m.turn_accel_mps2)
        else:
            cmd = maneuver_command(rng, v0, heading, (0.5 * m.speed_mps[0], 1.5 * m.speed_mps[1]),
                                   tuple(np.deg2rad(m.turn_rate_dps)), m.climb_mps, box, dt)
        obj = SceneObject(track_id, body.mesh, fly(np.array(start), vel, duration_s, box, cmd, accel, dt),
                          body.scale)
        if _clear(obj, others, group, times):
            return obj
    raise LayoutError(f"group {group.name!r}: cannot fly drone {track_id} clear of the other "
                      f"{len(others)} and the sensor in {group.scene.max_tries} tries; fly fewer drones "
                      f"or enlarge scene.field_size_m")


def _crossing(rng: np.random.Generator, group: GroupConfig, alt_range, duration_s: float) -> list[SceneObject]:
    """Drones on straight paths through one point, ``crossing_altitude_gap_m`` apart in altitude,
    each inside the field for the whole sequence and clear of the others; redrawn until they are."""
    m = group.motion
    times = check_times(duration_s)
    for _ in range(group.scene.max_tries):
        n = int(rng.integers(m.drones[0], m.drones[1] + 1))
        r = float(rng.uniform(*m.range_m))
        az = float(rng.uniform(0, 2 * np.pi))
        cross = np.array([r * np.cos(az), r * np.sin(az)])
        base_alt = float(rng.uniform(*alt_range))
        base_heading = float(rng.uniform(0, 2 * np.pi))
        objs: list[SceneObject] = []
        for i in range(n):
            heading = base_heading + i * np.pi / n + rng.normal(0, 0.1)
            v = float(rng.uniform(*m.speed_mps))
            direction = np.array([np.cos(heading), np.sin(heading)])
            start = cross - direction * v * duration_s / 2
            d = random_drone(rng, group.scene)
            obj = SceneObject(i + 1, d.mesh, linear((*start, base_alt + m.crossing_altitude_gap_m * i),
                                                    heading, v), d.scale)
            box = flight_box(group, d, (alt_range[0], alt_range[1] + m.crossing_altitude_gap_m * (n - 1)))
            ends = obj.trajectory.position([0.0, duration_s])
            if not (np.all(ends >= box.lo) and np.all(ends <= box.hi) and _clear(obj, objs, group, times)):
                break
            objs.append(obj)
        else:
            return objs
    raise LayoutError(f"group {group.name!r}: cannot lay out {m.drones} crossing drones inside the "
                      f"field and clear of each other in {group.scene.max_tries} tries; lower "
                      f"motion.speed_mps or motion.range_m, or enlarge scene.field_size_m")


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
            objs.append(_flight(rng, group, i + 1, alt_range, duration_s, objs))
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
        objs += _crossing(rng, group, alt_range, duration_s)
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

