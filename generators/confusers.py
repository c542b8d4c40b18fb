"""Putting confusers into a scene: birds and balloons in the air, fixtures on poles, branches in trees.

Confusers are placed after the scene's other objects, uniformly over the field and outside the
sensor's clearance like them, none within ``margin_m`` of another object at any frame time (the
world bounds of every object are compared instant by instant, so that a bird may fly over a
primitive but never through a tree). A flapping bird meanders: straight legs with small turns,
turning back towards the sensor when it would stray beyond ``keep_within_m``; a gliding bird circles,
as a soaring bird does; a balloon drifts in a straight line.
"""

from __future__ import annotations

import numpy as np

from skyscan.errors import LayoutError
from skyscan.taxonomy import class_by_name

from . import birds, clutter
from .config import ConfuserConfig, SceneConfig
from .scene import SceneObject, box_corners, yaw_matrices
from .trajectories import Segment, Trajectory, linear, static

_TREE_ID = class_by_name("tree").id


def _count(rng: np.random.Generator, lo_hi: tuple[int, int]) -> int:
    return int(rng.integers(lo_hi[0], lo_hi[1] + 1))


def bounds_at(obj: SceneObject, times: np.ndarray) -> np.ndarray:
    """(T, 2, 3) world axis-aligned bounds of ``obj`` with its parts at each of ``times`` (s);
    (1, 2, 3) for an object that does not move.

    All instants at once: the pose and the parts' joints are evaluated over ``times`` in one call
    each (the same element-wise arithmetic as one instant at a time, so the same bounds), and the
    box corners are placed by one stacked product of the per-instant matrices."""
    times = np.atleast_1d(np.asarray(times, float)) if obj.moving else np.zeros(1)
    lo_hi = obj.scale * _local_bounds(obj, times)  # (T, 2, 3)
    corners = box_corners(lo_hi)  # (T, 8, 3)
    pos, yaw, _ = obj.trajectory.state(times)
    pts = np.matmul(corners, np.transpose(yaw_matrices(yaw), (0, 2, 1))) + pos[:, None, :]
    return np.stack([pts.min(axis=1), pts.max(axis=1)], axis=1)


def _local_bounds(obj: SceneObject, times: np.ndarray) -> np.ndarray:
    """(T, 2, 3) :meth:`SceneObject.local_bounds` at each of ``times``."""
    if not obj.parts:
        return np.broadcast_to(obj.mesh.bounds, (len(times), 2, 3))
    pts = [np.broadcast_to(box_corners(obj.mesh.bounds), (len(times), 8, 3))]
    for p in obj.parts:
        Rj, cj = p.joint.local_pose(times)
        pts.append(np.matmul(box_corners(p.mesh.bounds), np.transpose(Rj, (0, 2, 1))) + cj[:, None, :])
    pts = np.concatenate(pts, axis=1)
    return np.stack([pts.min(axis=1), pts.max(axis=1)], axis=1)


def _clear(mine: list[np.ndarray], taken: list[np.ndarray], margin: float) -> bool:
    """Whether the bounds ``mine`` (of a candidate's labelled objects) keep ``margin`` from every
    bound in ``taken`` at every instant (each (T, 2, 3), or (1, 2, 3) for a static object):
    :func:`.scene.boxes_overlap` for every pair and instant at once."""
    if not taken:
        return True
    still = [b[0] for b in taken if len(b) == 1]
    moving = [b for b in taken if len(b) > 1]
    groups = ([np.stack(still)[:, None]] if still else []) + ([np.stack(moving)] if moving else [])
    for a in mine:  # (T, 2, 3) or (1, 2, 3), against (K, T or 1, 2, 3): broadcast over instants
        for b in groups:
            if (np.all(a[:, 0] - margin < b[:, :, 1], axis=-1) & np.all(b[:, :, 0] - margin < a[:, 1], axis=-1)).any():
                return False
    return True


def _meander(rng: np.random.Generator, start, heading: float, speed: float, duration_s: float,
             keep_within_m: float) -> Trajectory:
    """Legs of 0.5-2 s with small random turns; a leg that would stray beyond ``keep_within_m``
    (horizontally, from the sensor) turns back towards it at 60-120 deg/s."""
    segs: list[Segment] = []
    t = 0.0
    while t < duration_s + 1.0:
        pos, psi, _ = Trajectory(start, heading, speed, 0.0, tuple(segs)).state([t])
        xy, psi = pos[0, :2], float(psi[0])
        d = float(rng.uniform(0.5, 2.0))
        ahead = xy + speed * d * np.array([np.cos(psi), np.sin(psi)])
        if np.hypot(*ahead) > keep_within_m:
            toward = np.arctan2(-xy[1], -xy[0])
            side = np.sign(np.sin(toward - psi)) or 1.0
            w = side * np.deg2rad(rng.uniform(60, 120))
        else:
            w = np.deg2rad(rng.normal(0, 15))
        segs.append(Segment(d, turn_rate_rps=float(w)))
        t += d
    return Trajectory(start, heading, speed, 0.0, tuple(segs))


def _bird(rng: np.random.Generator, c: ConfuserConfig, xy, track_id: int, duration_s: float) -> list[SceneObject]:
    span = float(rng.uniform(*c.bird_span_m))
    start = (float(xy[0]), float(xy[1]), float(rng.uniform(*c.bird_altitude_m)))
    heading = float(rng.uniform(0, 2 * np.pi))
    speed = float(rng.uniform(*c.bird_speed_mps))
    gliding = bool(rng.random() < c.gliding_fraction)
    bank = 0.0
    if gliding:  # soaring: a circle of 8-25 m radius, banked into the turn
        w = speed / float(rng.uniform(8.0, 25.0)) * rng.choice([-1.0, 1.0])
        traj = Trajectory(start, heading, speed, 0.0, (Segment(duration_s + 1.0, turn_rate_rps=float(w)),))
        bank = -np.sign(w) * float(np.deg2rad(rng.uniform(*c.bank_deg)))  # a left turn (w > 0) banks left
    else:
        traj = _meander(rng, start, heading, speed, duration_s, c.keep_within_m)
    return birds.bird(track_id, traj, span, rng, gliding=gliding, pool_seed=c.pool_seed, pool_size=c.pool_size,
                      bank_rad=bank)


def _balloon(rng: np.random.Generator, c: ConfuserConfig, xy, track_id: int, duration_s: float) -> list[SceneObject]:
    mesh = clutter.balloon(rng, float(rng.uniform(*c.balloon_diameter_m)))
    z = float(rng.uniform(*c.balloon_altitude_m))
    v = float(rng.uniform(*c.balloon_drift_mps))
    heading = float(rng.uniform(0, 2 * np.pi))
    # centred on the drawn point over the sequence, so that it drifts through rather than away
    back = -v * duration_s / 2 * np.array([np.cos(heading), np.sin(heading)])
    return [SceneObject(track_id, mesh, linear((xy[0] + back[0], xy[1] + back[1], z), heading, v))]


def _mounted(rng: np.random.Generator, c: ConfuserConfig, xy, track_id: int, _: float) -> list[SceneObject]:
    kind = c.mounted_kinds[int(rng.integers(len(c.mounted_kinds)))]
    fixture = clutter.MOUNTED[kind](rng, float(rng.uniform(*c.mounted_size_m)))
    h = float(rng.uniform(*c.mounted_height_m))
    yaw = float(rng.uniform(0, 2 * np.pi))
    return [SceneObject(track_id, fixture, static((xy[0], xy[1], h), yaw)),
            SceneObject(track_id + 1, clutter.pole(rng, h - 0.01), static((xy[0], xy[1], 0.0), yaw))]


def _branch(rng: np.random.Generator, c: ConfuserConfig, host: SceneObject, track_id: int) -> list[SceneObject]:
    """A branch just outside ``host``'s canopy, in its upper two thirds."""
    length = float(rng.uniform(*c.branch_length_m))
    (lo, hi), = bounds_at(host, np.zeros(1))
    centre = (lo + hi) / 2
    half = float(max(hi[0] - lo[0], hi[1] - lo[1]) / 2)
    a = float(rng.uniform(0, 2 * np.pi))
    r = half + 0.3 + length / 2
    z = float(rng.uniform(lo[2] + 0.33 * (hi[2] - lo[2]), hi[2]))
    pos = (centre[0] + r * np.cos(a), centre[1] + r * np.sin(a), z)
    return [SceneObject(track_id, clutter.branch(rng, length), static(pos))]


def confuser_objects(rng: np.random.Generator, cfg: SceneConfig, existing: list[SceneObject],
                     first_track_id: int, duration_s: float, times: np.ndarray) -> list[SceneObject]:
    """The scene's confusers (``cfg.confusers``), placed among ``existing`` objects.

    Parameters
    ----------
    existing : the scene's objects so far (obstacles).
    first_track_id : the track id of the first confuser; the rest follow (a bird's three parts
        share one, a mounted fixture and its pole take two).
    duration_s : length of the sequence, s.
    times : (T,) the instants (s) at which no two objects may come within ``margin_m``.
    """
    c = cfg.confusers
    if not c.any:
        return []
    half = cfg.field_size_m / 2
    placed = [(o, bounds_at(o, times)) for o in existing if o.labelled]
    trees = [o for o in existing if o.class_id == _TREE_ID]
    plan = ([_bird] * _count(rng, c.birds) + [_balloon] * _count(rng, c.balloons)
            + [_mounted] * _count(rng, c.mounted) + [_branch] * (_count(rng, c.branches) if trees else 0))
    out: list[SceneObject] = []
    track = first_track_id
    for make in plan:
        for _ in range(cfg.max_tries):
            if make is _branch:  # it hangs at its tree's canopy: an obstacle to all but that tree
                host = trees[int(rng.integers(len(trees)))]
                objs = _branch(rng, c, host, track)
                if np.hypot(*objs[0].trajectory.start[:2]) < cfg.sensor_clearance_m:
                    continue
                obstacles = [b for o, b in placed if o is not host]
            else:
                xy = rng.uniform(-half + 2.0, half - 2.0, 2)
                if np.hypot(*xy) < cfg.sensor_clearance_m + 2.0:
                    continue
                objs = make(rng, c, xy, track, duration_s)
                obstacles = [b for _, b in placed]
            mine = [(o, bounds_at(o, times)) for o in objs if o.labelled]
            if _clear([b for _, b in mine], obstacles, cfg.margin_m):
                out += objs
                placed += mine
                track = max(o.track_id for o in objs) + 1
                break
        else:
            raise LayoutError(f"cannot place a {make.__name__.lstrip('_')} confuser in a "
                              f"{cfg.field_size_m:g} m field after {cfg.max_tries} tries among "
                              f"{len(placed)} objects; lower scene.confusers counts or enlarge "
                              "scene.field_size_m")
    return out
