"""Random scene layout: the catalogue's bodies (:mod:`.catalogue`) placed over the field, none
overlapping, at every instant of the sequence."""

from __future__ import annotations

import numpy as np

from skyscan.errors import LayoutError
from skyscan.taxonomy import DRONE_ID

from .config import SceneConfig
from .scene import Body, SceneObject, box_corners, placed_bounds, yaw_matrices
from .trajectories import static

#: Spacing (s) of the instants at which moving objects are checked against each other; the check
#: covers the union of the boxes at consecutive instants, so it holds between them too.
CHECK_STEP_S = 0.002


def check_times(duration_s: float, step_s: float = CHECK_STEP_S) -> np.ndarray:
    """Instants 0 .. ``duration_s`` (included) at most ``step_s`` apart."""
    n = max(int(np.ceil(duration_s / step_s)), 1)
    return np.linspace(0.0, duration_s, n + 1)


def boxes_over_time(obj: SceneObject, times: np.ndarray) -> np.ndarray:
    """(T, 2, 3) world bounds of ``obj`` over each interval between consecutive ``times``.

    Each row is the union of the boxes at two consecutive instants (a static object: one row).
    Over an interval of a few milliseconds an object moves by far less than a millimetre off the
    line between its two end poses, so a margin kept between these rows is kept at every instant,
    the firing times of every sweep included.
    """
    if not obj.moving:
        return obj.world_bounds(0.0)[None]
    lo, hi = obj.scale * obj.mesh.bounds
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    pos, yaw, _ = obj.trajectory.state(times)
    c, s = np.cos(yaw), np.sin(yaw)
    mid = pos + np.stack([c * centre[0] - s * centre[1], s * centre[0] + c * centre[1],
                          np.full_like(c, centre[2])], axis=1)
    ext = np.stack([np.abs(c) * half[0] + np.abs(s) * half[1], np.abs(s) * half[0] + np.abs(c) * half[1],
                    np.full_like(c, half[2])], axis=1)
    b = np.stack([mid - ext, mid + ext], axis=1)
    if len(b) == 1:
        return b
    return np.stack([np.minimum(b[:-1, 0], b[1:, 0]), np.maximum(b[:-1, 1], b[1:, 1])], axis=1)


def static_bounds(corners: np.ndarray, position: tuple[float, float, float], yaw: float) -> np.ndarray:
    """(2, 3) world bounds of a still object's box ``corners`` (8, 3, local, scaled) placed at
    ``position`` turned by ``yaw``: :meth:`SceneObject.world_bounds` without making the object."""
    return placed_bounds(corners, yaw_matrices(np.array([yaw])), np.asarray(position, float)[None])


def keeps_clear(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Whether boxes ``a`` and ``b`` ((T, 2, 3) or (1, 2, 3), row by row) are at least ``margin``
    apart along some axis in every row (see :func:`boxes_overlap`)."""
    gap = np.maximum(b[:, 0] - a[:, 1], a[:, 0] - b[:, 1])  # (T, 3): > 0 = separated on that axis
    return bool(np.all(gap.max(axis=1) >= margin))


def place(rng: np.random.Generator, cfg: SceneConfig, bodies: list[Body],
          fixed: list[SceneObject] = (), first_track_id: int = 1,
          sweep_times: np.ndarray | None = None) -> list[SceneObject]:
    """Place ``bodies`` uniformly over the field, none within ``margin_m`` of another.

    Ground objects stand on z = 0; drones hover at an altitude from ``drone_altitude_m``. Objects
    in ``fixed`` (for example a scenario's moving drones) are obstacles too, at every instant of
    ``sweep_times`` (the sequence's start and end: checked every :data:`CHECK_STEP_S` between
    them). Each object gets ``max_tries`` draws; if one cannot be placed, a :class:`LayoutError`
    says which and why.
    """
    half = cfg.field_size_m / 2
    times = check_times(float(np.max(sweep_times)) if sweep_times is not None else 0.0)
    taken = [boxes_over_time(o, times) for o in fixed]
    placed: list[SceneObject] = []
    for i, (mesh, scale) in enumerate(bodies):
        lo, hi = scale * mesh.bounds
        reach = float(np.hypot(np.abs([lo[0], hi[0]]).max(), np.abs([lo[1], hi[1]]).max()))
        if reach >= half:
            raise LayoutError(f"object {i + 1} ({mesh.kind}, {2 * reach:.1f} m wide) does not fit in a "
                              f"{cfg.field_size_m:g} m field")
        is_drone = mesh.class_id == DRONE_ID
        corners = box_corners(scale * mesh.bounds)
        near_sensor = 0  # draws refused by the clearance rule (the rest overlapped something)
        for _ in range(cfg.max_tries):
            xy = rng.uniform(-half + reach, half - reach, 2)
            if np.hypot(*xy) < cfg.sensor_clearance_m + reach:
                near_sensor += 1
                continue
            z = float(rng.uniform(*cfg.drone_altitude_m)) if is_drone else 0.0
            yaw = float(rng.uniform(0, 2 * np.pi))
            bounds = static_bounds(corners, (float(xy[0]), float(xy[1]), z), yaw)[None]
            if all(keeps_clear(bounds, b, cfg.margin_m) for b in taken):
                placed.append(SceneObject(first_track_id + i, mesh, static((xy[0], xy[1], z), yaw), scale))
                taken.append(bounds)
                break
        else:
            what = (f"cannot place object {i + 1} of {len(bodies)} ({mesh.kind}, {2 * reach:.1f} m wide) "
                    f"in a {cfg.field_size_m:g} m field after {cfg.max_tries} tries")
            if near_sensor == cfg.max_tries:
                raise LayoutError(
                    f"{what}: every draw came within scene.sensor_clearance_m ({cfg.sensor_clearance_m:g} m)"
                    f" of the sensor, counting the object's own reach ({reach:.1f} m); lower "
                    "sensor_clearance_m or enlarge field_size_m")
            raise LayoutError(
                f"{what}: {cfg.max_tries - near_sensor} draws came within scene.margin_m "
                f"({cfg.margin_m:g} m) of the {len(taken)} objects already there, {near_sensor} within "
                f"sensor_clearance_m of the sensor; lower the object counts or enlarge field_size_m")
    return placed
