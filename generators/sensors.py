"""Spinning LiDAR models: laser geometry, firing times, and the rays of one sweep.

A sweep of a sensor with L lasers is S firing steps; at step k (time ``k / firing_rate_hz``) every
laser fires once. The head spins clockwise seen from above, as Velodyne's do, so the azimuth of
laser l at step k is ``azimuth_start - k * azimuth_step + azimuth_offset[l]`` (mathematical
convention: counter-clockwise from +x), with ``azimuth_step = 2 pi rotation_hz / firing_rate_hz``
and ``S = floor(firing_rate_hz / rotation_hz)``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import get_args

import numpy as np

from skyscan.errors import ConfigError

from .config import SensorName


@dataclass(frozen=True)
class SensorModel:
    """The fixed geometry and timing of one sensor type.

    Attributes
    ----------
    name : str
    elevations_deg : tuple of float, degrees
        One per laser, in laser-id order (the ``ring`` of a point).
    azimuth_offsets_deg : tuple of float, degrees
        Per-laser rotational correction, added to the head's azimuth.
    firing_rate_hz : float
        Firings per second of each laser.
    min_range_m, max_range_m : float
        Returns outside [min, max] are never reported.
    """

    name: str
    elevations_deg: tuple[float, ...]
    azimuth_offsets_deg: tuple[float, ...]
    firing_rate_hz: float
    min_range_m: float
    max_range_m: float

    @property
    def lasers(self) -> int:
        return len(self.elevations_deg)

    def steps_per_sweep(self, rotation_hz: float) -> int:
        return int(np.floor(self.firing_rate_hz / rotation_hz + 1e-9))

    def azimuth_step_rad(self, rotation_hz: float) -> float:
        return 2.0 * np.pi * rotation_hz / self.firing_rate_hz


def _read_calibration(name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    text = resources.files("skyscan.generators").joinpath("data", name).read_text()
    rows = [r for r in csv.reader(line for line in text.splitlines() if not line.startswith("#"))]
    header, body = rows[0], rows[1:]
    col = {h: i for i, h in enumerate(header)}
    body.sort(key=lambda r: int(r[col["laser_id"]]))
    return (tuple(float(r[col["elevation_deg"]]) for r in body),
            tuple(float(r[col["azimuth_offset_deg"]]) for r in body))


def _uniform(n: int, lo: float, hi: float) -> tuple[float, ...]:
    return tuple(float(v) for v in np.linspace(lo, hi, n))


@lru_cache(maxsize=None)
def sensor_model(name: str) -> SensorModel:
    """The named sensor preset.

    ``hdl64e``
        Velodyne HDL-64E S2 from a real unit's calibration (64 lasers, +2.0 to -24.7 degrees),
        20 833 firings/s per laser, 0.9-120 m.
    ``vlp16``
        Velodyne VLP-16: 16 lasers at -15 to +15 degrees, 2 degrees apart, 18 000 firings/s, 1-100 m.
    ``os128``
        A generic 128-beam spinning sensor, uniform -22.5 to +22.5 degrees, 2048 columns at 10 Hz,
        0.8-120 m.
    ``dome64``
        A wide dome sensor for drones above the mount: 64 beams uniform -7 to +52 degrees, 1024
        columns at 10 Hz, 0.5-100 m.
    """
    if name == "hdl64e":
        el, az = _read_calibration("hdl64e_s2_calibration.csv")
        return SensorModel("hdl64e", el, az, 20833.0, 0.9, 120.0)
    if name == "vlp16":
        return SensorModel("vlp16", _uniform(16, -15, 15), (0.0,) * 16, 18000.0, 1.0, 100.0)
    if name == "os128":
        return SensorModel("os128", _uniform(128, -22.5, 22.5), (0.0,) * 128, 20480.0, 0.8, 120.0)
    if name == "dome64":
        return SensorModel("dome64", _uniform(64, -7, 52), (0.0,) * 64, 10240.0, 0.5, 100.0)
    raise ConfigError(f"unknown sensor model {name!r}; known: {', '.join(SENSOR_MODELS)}")


SENSOR_MODELS: tuple[str, ...] = get_args(SensorName)


@dataclass(frozen=True, eq=False)
class SweepRays:
    """The rays of one sweep, in the sensor frame, flattened step-major (index = k * L + l).

    Attributes
    ----------
    directions : float32 (S*L, 3)
        Unit vectors.
    ring : uint16 (S*L,)
        Laser index of each ray.
    t_offset_ns : uint32 (S*L,)
        Firing time after the sweep start.
    steps, lasers : int
    azimuth_start_rad, azimuth_step_rad : float
        The head's azimuth at step k is ``azimuth_start_rad - k * azimuth_step_rad``.
    elevation_rad, azimuth_offset_rad : float64 (L,)
        Per-laser elevation and azimuth offset.
    """

    directions: np.ndarray
    ring: np.ndarray
    t_offset_ns: np.ndarray
    steps: int
    lasers: int
    azimuth_start_rad: float
    azimuth_step_rad: float
    elevation_rad: np.ndarray
    azimuth_offset_rad: np.ndarray


@lru_cache(maxsize=16)
def sweep_rays(model: SensorModel, rotation_hz: float, azimuth_start_deg: float = 0.0) -> SweepRays:
    """All rays of one sweep (cached: they are the same for every sweep of a sensor)."""
    if rotation_hz <= 0:
        raise ConfigError(f"sensor rotation_hz must be > 0, got {rotation_hz}")
    steps = model.steps_per_sweep(rotation_hz)
    lasers = model.lasers
    k = np.arange(steps, dtype=np.float64)
    head = np.deg2rad(azimuth_start_deg) - k * model.azimuth_step_rad(rotation_hz)
    az = head[:, None] + np.deg2rad(np.asarray(model.azimuth_offsets_deg))[None, :]
    el = np.broadcast_to(np.deg2rad(np.asarray(model.elevations_deg))[None, :], az.shape)
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    t = np.round(k * 1e9 / model.firing_rate_hz).astype(np.uint32)
    rays = SweepRays(
        directions=np.ascontiguousarray(d.reshape(-1, 3), dtype=np.float32),
        ring=np.tile(np.arange(lasers, dtype=np.uint16), steps),
        t_offset_ns=np.repeat(t, lasers),
        steps=steps,
        lasers=lasers,
        azimuth_start_rad=float(np.deg2rad(azimuth_start_deg)),
        azimuth_step_rad=model.azimuth_step_rad(rotation_hz),
        elevation_rad=np.deg2rad(np.asarray(model.elevations_deg, float)),
        azimuth_offset_rad=np.deg2rad(np.asarray(model.azimuth_offsets_deg, float)),
    )
    for a in (rays.directions, rays.ring, rays.t_offset_ns, rays.elevation_rad, rays.azimuth_offset_rad):
        a.setflags(write=False)
    return rays
