"""The paper's figures that need the methods: a segmented scene (Fig. 1) and a drone's voxel
descriptor with and without the range-dependent smoothing (Fig. 2).

Scenes come from a preset's own seeds (the ``paper`` preset: HDL-64E 3 m above the objects'
ground). Both figures go through the paper detector's own stages (``rbnn-voxnet``:
:meth:`segment`, :meth:`clusters`, :meth:`describe`) with its default parameters, chosen by the
methods, never here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import matplotlib
import matplotlib.ticker
import numpy as np
from matplotlib.figure import Figure

from skyscan.frame import Frame
from skyscan.taxonomy import DRONE_ID
from ..generators.presets import resolve
from ..generators.sequence import generate_frames
from ..methods.pipelines import RbnnVoxNet

#: Fig. 1's 3D view stretches height, since a paper scene is 50 m wide and a few metres high.
Z_STRETCH = 3.0
#: The far range of Fig. 2's third panel, m: the blur the descriptor would get there.
FAR_M = 60.0
#: A drone needs this many returns to be drawn: enough to show its shape.
MIN_DRONE_POINTS = 40


@dataclass(frozen=True)
class DroneScene:
    """A scanned scene and one well-scanned drone in it (``track_id``), world frame."""

    frame: Frame
    xyz_world: np.ndarray
    track_id: int


def find_drone_scene(preset: str = "paper", tries: int = 200, min_objects: int = 4) -> DroneScene:
    """The first scene of the preset's seed sequence with a drone of at least :data:`MIN_DRONE_POINTS`
    returns and at least ``min_objects`` scanned objects."""
    cfg, _ = resolve(preset)
    group = cfg.groups[0]
    for seed in np.random.SeedSequence(cfg.seed).spawn(tries):
        frame = next(generate_frames(group, seed))
        drones = [o for o in frame.objects if o.class_id == DRONE_ID and o.num_points >= MIN_DRONE_POINTS]
        scanned = sum(o.num_points >= RbnnVoxNet().min_size for o in frame.objects)
        if drones and scanned >= min_objects:
            pose = np.asarray(frame.sensor_pose)
            xyz = frame.points.xyz.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
            return DroneScene(frame, xyz, drones[0].track_id)
    raise RuntimeError(f"no drone with {MIN_DRONE_POINTS} points in {tries} scenes of {preset!r}")


def _metric_axes(ax, xyz: np.ndarray, z_stretch: float, zoom: float = 1.0) -> None:
    """Axis limits at the data; x and y to scale, z stretched by ``z_stretch``; the box drawn at
    ``zoom`` of its axes (below 1 keeps a wide scene's tick labels inside them)."""
    lo, hi = xyz.min(axis=0) - 0.5, xyz.max(axis=0) + 0.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], z_stretch * (hi[2] - lo[2])), zoom=zoom)
    ax.zaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))


def plot_segmented_scene(scene: DroneScene) -> Figure:
    """Fig. 1: every RBNN cluster in its own colour, the drone's cluster grey (as in the paper)."""
    xyz = scene.xyz_world
    det = RbnnVoxNet()
    labels = det.segment(scene.frame)
    drone_pts = scene.frame.points.instance == scene.track_id
    is_drone = np.isin(labels, np.unique(labels[drone_pts & (labels >= 0)]))
    cmap = matplotlib.colormaps["tab10"]
    colors = np.array([cmap(int(c) % 10) for c in np.maximum(labels, 0)])
    colors[labels < 0] = (0, 0, 0, 0.25)
    colors[is_drone] = (0.4, 0.4, 0.4, 1.0)
    size = np.where(is_drone, 9.0, 3.0)
    fig = Figure(figsize=(10, 4.8), layout="constrained")
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(xyz[:, 0], xyz[:, 1], xyz[:, 2], c=colors, s=size, depthshade=False, linewidths=0)
    _metric_axes(ax, xyz, Z_STRETCH, zoom=0.8)
    ax.set_title(f"z stretched {Z_STRETCH:g}x", fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    top = fig.add_subplot(1, 2, 2)
    top.scatter(xyz[:, 0], xyz[:, 1], c=colors, s=size, linewidths=0)
    centre = xyz[drone_pts].mean(axis=0)
    top.annotate("drone", centre[:2], xytext=(15, 15), textcoords="offset points",
                 arrowprops={"arrowstyle": "->"}, fontsize=9)
    top.plot(0, 0, marker="^", color="k", ms=6)
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("from above (triangle: the sensor)", fontsize=9)
    top.grid(alpha=0.3)
    fig.suptitle(f"Fig. 1: a paper scene segmented by RBNN (r = {det.radius} m, at least "
                 f"{det.min_size} points): {int(labels.max()) + 1} clusters; the grey one is the drone",
                 fontsize=10)
    return fig


def drone_descriptors(scene: DroneScene, far_m: float = FAR_M) -> dict[str, np.ndarray]:
    """The drone's cluster as ``rbnn-voxnet`` describes it: unsmoothed, smoothed for its range,
    and smoothed as if ``far_m`` away (its default parameters; "unsmoothed" sets both σ terms to 0).

    Returns
    -------
    dict with ``raw``, ``smoothed``, ``far`` (float32 (N, N, N) each), ``range_m`` and ``points``.
    """
    det = RbnnVoxNet()
    labels = det.segment(scene.frame)
    on_drone = labels[(scene.frame.points.instance == scene.track_id) & (labels >= 0)]
    k = int(np.bincount(on_drone).argmax())  # the cluster holding most of the drone's returns
    batch = det.clusters(scene.frame, labels)
    keep = batch.owner == k
    one = replace(batch, points=batch.points[keep], owner=np.zeros(int(keep.sum()), np.int64),
                  center=batch.center[k:k + 1], extent=batch.extent[k:k + 1],
                  num_points=batch.num_points[k:k + 1], range=batch.range[k:k + 1],
                  rotation=batch.rotation[k:k + 1])
    far = replace(one, range=np.full(1, far_m, one.range.dtype))
    flat = RbnnVoxNet(sigma0_m=0.0, sigma_per_m=0.0)
    return {"raw": flat.describe(one)[0], "smoothed": det.describe(one)[0], "far": det.describe(far)[0],
            "range_m": np.float64(one.range[0]), "points": np.int64(one.num_points[0])}


def plot_voxel_descriptor(scene: DroneScene) -> Figure:
    """Fig. 2: the drone's occupancy grid, smoothed with σ(its range), and with σ(:data:`FAR_M`),
    as maximum projections from above (x-y) and from the side (x-z), on one colour scale."""
    d = drone_descriptors(scene)
    cfg = RbnnVoxNet().voxel_config
    occupied = np.argwhere(d["far"] > 0.02 * d["far"].max())
    lo = np.maximum(occupied.min(axis=0) - 1, 0)
    hi = np.minimum(occupied.max(axis=0) + 2, cfg.size)
    sigma = lambda r: (cfg.sigma0_m + cfg.sigma_per_m * r) / cfg.voxel_m  # noqa: E731, in voxels
    rng_m = float(d["range_m"])
    n = int(d["points"])
    fig = Figure(figsize=(10, 5.6), layout="constrained")
    axes = fig.subplots(2, 3)
    panels = (("raw", f"occupancy, no smoothing ({int((d['raw'] > 0).sum())} voxels)"),
              ("smoothed", f"smoothed for its range: σ = {sigma(rng_m):.2f} voxels"),
              ("far", f"as if {FAR_M:.0f} m away: σ = {sigma(FAR_M):.2f} voxels"))
    for k, (key, title) in enumerate(panels):
        g = d[key][lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
        for row, (axis, ylabel) in enumerate(((2, "y (voxel)"), (1, "z (voxel)"))):
            im = axes[row, k].imshow(g.max(axis=axis).T, origin="lower", cmap="viridis", vmin=0, vmax=1,
                                     interpolation="nearest")
            axes[row, k].set_xlabel("x (voxel)")
            axes[row, k].set_ylabel(ylabel)
        axes[0, k].set_title(title, fontsize=9)
    fig.colorbar(im, ax=axes, shrink=0.8, label="grid value (maximum along the view; each grid's peak is 1)")
    fig.suptitle(f"Fig. 2: rbnn-voxnet's descriptor of a drone ({n} points, {rng_m:.1f} m away; "
                 f"{cfg.size}³ × {cfg.voxel_m} m voxels, σ(r) = {cfg.sigma0_m} m + {cfg.sigma_per_m}·r)\n"
                 "top: seen from above; bottom: from the side", fontsize=9)
    return fig
