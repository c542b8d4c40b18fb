"""Generate one sequence: build its objects, then scan them sweep by sweep.

The steps of :func:`generate_frames`, per sweep:

1. cast the rays (or, with a beam footprint, their sub-rays) that can reach each static object
   in the object's frame (once per sequence: the rays and the object are the same every sweep),
   and the ground;
2. cast each moving object at the rays' own firing times, in its frame at that instant;
3. turn the nearest hits into returns (with a footprint: merge each beam's sub-ray hits into
   echoes, keep the strongest, and the last in dual-return mode): range noise, dropout, range
   limits, intensity;
4. label each object: its points, and its box at the median firing time of those points.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from functools import lru_cache

import numpy as np

from skyscan.frame import Frame, ObjectLabel, Points
from skyscan.rotations import quat_from_matrix, quat_mul, yaw_quat

from .config import GroupConfig, MountConfig
from .raycast import Hits, cast_ground, cast_moving, cast_statics
from .returns import Echoes, footprint_echoes, returns
from .scenarios import build_objects
from .scene import SceneObject
from .sensors import SensorModel, sensor_model, sweep_rays
from .sweep import SweepGeometry

#: Timestamp of a dataset's first sweep (2023-11-14T22:13:20Z), so that viewers show a date.
EPOCH_NS = 1_700_000_000_000_000_000


def mount_pose(group: GroupConfig) -> np.ndarray:
    """4x4 world <- sensor transform of the group's mount."""
    return _mount_pose(group.sensor.mount).copy()


@lru_cache(maxsize=64)
def _mount_pose(m: MountConfig) -> np.ndarray:
    pose = np.eye(4)
    if m.yaw_deg or m.pitch_deg or m.roll_deg:  # (an upright mount is the identity, exactly)
        # scipy.spatial costs ~0.3 s to import: only where a mount is turned
        from scipy.spatial.transform import Rotation

        # pitch > 0 lifts the forward axis: a rotation of -pitch about +y
        pose[:3, :3] = Rotation.from_euler("ZYX", [m.yaw_deg, -m.pitch_deg, m.roll_deg],
                                           degrees=True).as_matrix()
    pose[:3, 3] = (0.0, 0.0, m.height_m)
    return pose


def range_limits(group: GroupConfig, model: SensorModel) -> tuple[float, float]:
    s = group.sensor
    return (model.min_range_m if s.min_range_m is None else s.min_range_m,
            model.max_range_m if s.max_range_m is None else s.max_range_m)


def frame_period_ns(group: GroupConfig) -> int:
    return int(round(1e9 / group.sensor.rotation_hz))


def label_objects(objects: list[SceneObject], points: Points, t0_s: float, sweep_ns: int,
                  pose: np.ndarray) -> tuple[ObjectLabel, ...]:
    """One label per object, in the sensor frame, at the median firing time of its points."""
    R_s, origin = pose[:3, :3], pose[:3, 3]
    qx, qy, qz, qw = quat_from_matrix(R_s)
    q_inv = np.array([-qx, -qy, -qz, qw])
    labels = []
    order = np.argsort(points.instance, kind="stable")
    inst_sorted = points.instance[order]
    for o in objects:
        if not o.labelled:  # a moving part (a wing): its points count for its body's label
            continue
        lo, hi = np.searchsorted(inst_sorted, [o.track_id, o.track_id + 1])
        n = int(hi - lo)
        t_ns = _median_ns(points.t_offset_ns[order[lo:hi]]) if n else sweep_ns // 2
        centre, size, yaw, vel = o.box(t0_s + t_ns * 1e-9)
        q = quat_mul(q_inv, yaw_quat(yaw))
        labels.append(ObjectLabel(
            track_id=o.track_id, class_id=o.class_id,
            center=tuple(float(v) for v in R_s.T @ (centre - origin)),
            size=tuple(float(v) for v in size), orientation=tuple(float(v) for v in q),
            velocity=tuple(float(v) for v in R_s.T @ vel), t_offset_ns=t_ns, num_points=n,
            visible=n > 0))
    return tuple(labels)


def _median_ns(t: np.ndarray) -> int:
    """``int(np.median(t))`` of integer times, without np.median's overhead: the points come in
    firing order, so ``t`` is usually sorted already (checked; sorted here if not)."""
    if len(t) > 1 and not (t[1:] >= t[:-1]).all():
        t = np.sort(t)
    m = len(t) // 2
    if len(t) % 2:
        return int(t[m])
    return int((float(t[m - 1]) + float(t[m])) / 2)


def generate_frames(group: GroupConfig, seed: np.random.SeedSequence,
                    objects: list[SceneObject] | None = None, start_ns: int = EPOCH_NS,
                    track_offset: int = 0) -> Iterator[Frame]:
    """The frames of one sequence of ``group``, reproducible from ``seed``.

    ``objects`` replaces the scenario's random objects (tests build scenes by hand). The first sweep
    starts at ``start_ns``; ``track_offset`` is added to every track id (a dataset gives each
    sequence its own start and its own ids, so that sequences opened together do not overlay).
    """
    rng = np.random.default_rng(seed)
    sensor = group.sensor
    model = sensor_model(sensor.model)
    rays = sweep_rays(model, sensor.rotation_hz)
    period_ns = frame_period_ns(group)
    period_s = period_ns * 1e-9
    frame_t = np.arange(group.frames + 1) * period_s
    if objects is None:
        objects = build_objects(rng, group, group.frames * period_s, frame_t)
    if track_offset:
        objects = [dataclasses.replace(o, track_id=o.track_id + track_offset)
                   for o in objects]
    min_r, max_r = range_limits(group, model)
    pose = mount_pose(group)
    beam = sensor.beam
    sweep = SweepGeometry.cached(rays, pose, beam.divergence_mrad * 1e-3, beam.subrays)
    still = [o for o in objects if not o.moving]
    movers = [o for o in objects if o.moving]
    bias = rng.normal(0.0, sensor.noise.per_laser_bias_sigma_m, rays.lasers)
    step_offsets_s = rays.t_offset_ns[:: rays.lasers] * 1e-9
    cast_limit = max_r + 5 * sensor.noise.range_sigma_m + 1.0
    static_hits = cast_statics(still, sweep, cast_limit)  # the same rays and objects every sweep
    for i in range(group.frames):
        t0 = i * period_s
        hits = Hits.empty(len(sweep.cast_directions))
        if group.scene.ground:
            cast_ground(hits, sweep, cast_limit)
        for h in static_hits:
            h.apply(hits)
        step_t = t0 + step_offsets_s
        step_t.setflags(write=False)  # one array for every mover: a bird's parts share its pose
        for o in movers:
            cast_moving(hits, o, sweep, step_t, cast_limit)
        if sweep.fan == 1:
            ray = np.flatnonzero(np.isfinite(hits.t))
            t, strength = hits.t[ray], hits.reflectivity[ray] * hits.cos_incidence[ray]
            track, cls, ret = hits.track_id[ray], hits.class_id[ray], np.zeros(len(ray), np.uint8)
        else:
            e = _echoes(hits, sweep, beam.echo_separation_m, beam.returns == "dual")
            ray, t, strength, track, cls, ret = e.ray, e.t, e.strength, e.track_id, e.class_id, e.return_id
        keep, r, intensity = returns(t, strength, np.ones(len(t), np.float32), rays.ring[ray], bias,
                                     sensor.noise, min_r, max_r, rng)
        sel = ray[keep]
        points = Points(xyz=(rays.directions[sel] * r[:, None]).astype(np.float32),
                        intensity=intensity, ring=rays.ring[sel], t_offset_ns=rays.t_offset_ns[sel],
                        instance=track[keep], class_id=cls[keep], return_id=ret[keep])
        yield Frame(timestamp_ns=start_ns + i * period_ns, sensor_pose=pose, points=points,
                    objects=label_objects(objects, points, t0, period_ns, pose))


def _echoes(hits: Hits, sweep: SweepGeometry, separation_m: float, dual: bool) -> Echoes:
    """The echoes of every beam's footprint (``sweep.fan`` sub-rays each)."""
    k = sweep.fan
    weights = np.tile(sweep.weights.astype(np.float32), len(hits.t) // k)
    strength = hits.reflectivity * hits.cos_incidence * weights
    return footprint_echoes(hits.t.reshape(-1, k), strength.reshape(-1, k), hits.track_id.reshape(-1, k),
                            hits.class_id.reshape(-1, k), separation_m, dual)
