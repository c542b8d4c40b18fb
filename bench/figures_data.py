"""Figures that need only the generator: what a sensor sees of a drone, by range and by mount tilt.

Each ``*_data`` function computes a figure's numbers (seeded, so the same call gives the same
numbers) and each ``plot_*`` draws them on a matplotlib figure; :mod:`.figures` saves the PNGs.
"""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
from matplotlib.figure import Figure

from ..generators.config import SensorName
from ..generators.presets import resolve
from ..generators.sequence import generate_frames
from .sensor_table import RANGES_M, SPANS_M, drone_points_by_range

SENSORS: tuple[str, ...] = typing.get_args(SensorName)
#: Mount pitches of the tilt figure, degrees (forward axis up).
TILTS_DEG = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
#: Returns a drone needs to count as scanned (RBNN's minimum cluster size).
MIN_POINTS = 5


def range_data(trials: int = 20, on_step=None) -> dict[str, dict]:
    """Per sensor: (span, range) -> (mean drone points, share with >= 5), drone level with the sensor."""
    out = {}
    for sensor in SENSORS:
        out[sensor] = drone_points_by_range(sensor, trials)
        if on_step:
            on_step()
    return out


def plot_range(data: dict[str, dict]) -> Figure:
    fig = Figure(figsize=(9, 3.4), layout="constrained")
    axes = fig.subplots(1, len(SPANS_M), sharey=True)
    for ax, span in zip(axes, SPANS_M):
        for sensor, table in data.items():
            mean = [max(table[(span, r)][0], 0.05) for r in RANGES_M]  # log axis: 0 drawn at 0.05
            ax.plot(RANGES_M, mean, marker="o", ms=3, label=sensor)
        ax.axhline(MIN_POINTS, color="grey", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_title(f"drone span {span} m")
        ax.set_xlabel("range (m)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("drone returns per sweep (mean)")
    axes[-1].legend(title="sensor", fontsize=8)
    fig.suptitle("Drone returns against range: a drone level with the sensor 3 m up, random azimuth and "
                 "yaw\n(dashed: 5 points, RBNN's minimum; no returns drawn at 0.05)", fontsize=10)
    return fig


def tilt_data(scenes: int = 60, preset: str = "paper", on_step=None) -> dict[float, dict[str, float]]:
    """Per mount pitch: the share of drones with >= 5 returns and with any, over the preset's scenes.

    The preset's first group (``paper``: single-frame scenes, HDL-64E 3 m above the objects'
    ground, drones up to 12.5 m) is scanned at each pitch; the same ``scenes`` layouts (seeds
    spawned from the preset's seed) at every pitch, so the curves differ by the tilt alone.
    """
    cfg, _ = resolve(preset)
    group = cfg.groups[0]
    seeds = np.random.SeedSequence(cfg.seed).spawn(scenes)
    out = {}
    for pitch in TILTS_DEG:
        mount = dataclasses.replace(group.sensor.mount, pitch_deg=pitch)
        g = dataclasses.replace(group, sensor=dataclasses.replace(group.sensor, mount=mount))
        points = np.array([o.num_points for s in seeds for f in generate_frames(g, s)
                           for o in f.objects if o.class_id == 1])
        out[pitch] = {"drones": int(len(points)), "scanned": float(np.mean(points >= MIN_POINTS)),
                      "any": float(np.mean(points > 0))}
        if on_step:
            on_step()
    return out


def plot_tilt(data: dict[float, dict[str, float]], preset: str = "paper") -> Figure:
    fig = Figure(figsize=(5.5, 3.6), layout="constrained")
    ax = fig.subplots()
    pitches = list(data)
    ax.plot(pitches, [100 * data[p]["scanned"] for p in pitches], marker="o", label=f">= {MIN_POINTS} points")
    ax.plot(pitches, [100 * data[p]["any"] for p in pitches], marker="s", ls="--", label="any point")
    ax.set_xlabel("mount pitch (degrees up)")
    ax.set_ylabel("drones seen (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend()
    n = data[pitches[0]]["drones"]
    ax.set_title(f"Drone visibility against mount tilt ({preset} scenes, {n} drones)", fontsize=10)
    return fig
