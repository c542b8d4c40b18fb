"""``skyscan figures``: the README's figures, regenerated from our own data as PNG files.

Every figure is computed from scratch (generated scenes, seeded by their preset) by one call, so
``skyscan figures --only NAME`` reproduces exactly the file the README shows. A figure whose method
has not landed in this version of skyscan is not drawn: the command names what it needs and exits 1.
The figures that need data files or a trained detector make them once in ``--work`` (default
``data/figures``) and reuse them.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from skyscan.errors import NotAvailableError, SkyscanError
from skyscan.format.atomic import commit, temp_path

from .progress import progress

#: PNG resolution: small files for the repository, still legible.
DPI = 90


@dataclass(frozen=True)
class FigureSpec:
    """One figure: its file name, what it shows, the modules it needs, and how to draw it."""

    name: str
    caption: str
    needs: tuple[str, ...]
    draw: Callable[[Path], Figure]


def _range(work: Path) -> Figure:
    from .figures_data import plot_range, range_data

    return plot_range(range_data())


def _tilt(work: Path) -> Figure:
    from .figures_data import plot_tilt, tilt_data

    return plot_tilt(tilt_data(scenes=150))


def _segmented(work: Path) -> Figure:
    from .figures_methods import find_drone_scene, plot_segmented_scene

    return plot_segmented_scene(find_drone_scene())


def _descriptor(work: Path) -> Figure:
    from .figures_methods import find_drone_scene, plot_voxel_descriptor

    return plot_voxel_descriptor(find_drone_scene())


def _canopy(work: Path) -> Figure:
    from .figures_tracking import plot_canopy_tracks, track_canopy_pass

    return plot_canopy_tracks(track_canopy_pass(work))


def _roc(work: Path) -> Figure:
    from .figures_detection import plot_roc, roc_data

    return plot_roc(roc_data(work))


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig1-segmented-scene", "a paper scene segmented by RBNN (paper Fig. 1)",
               ("skyscan.methods.rbnn",), _segmented),
    FigureSpec("fig2-voxel-descriptor", "a drone's voxel descriptor with and without the "
               "range-dependent smoothing (paper Fig. 2)", ("skyscan.methods.voxels",), _descriptor),
    FigureSpec("fig4-canopy-tracks", "a canopy pass tracked by the Kalman tracker and by the "
               "correlation filter alone (paper Fig. 4)",
               ("skyscan.methods.track_pipelines", "skyscan.metrics.tracking"), _canopy),
    FigureSpec("roc", "ROC of the paper's detector and the features baseline on held-out scenes",
               ("skyscan.metrics.detection", "skyscan.methods.pipelines"), _roc),
    FigureSpec("drone-points-vs-range", "drone returns against range, per sensor model", (), _range),
    FigureSpec("drone-visibility-vs-tilt", "share of drones seen against the mount's tilt", (), _tilt),
)


class FigureError(SkyscanError):
    """An unknown figure name, or an output folder that cannot be written."""


def missing_needs(spec: FigureSpec) -> list[str]:
    """The modules a figure needs that this installation lacks."""
    out = []
    for module in spec.needs:
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            out.append(module)
    return out


def save_png(fig: Figure, path: Path) -> None:
    """Write ``fig`` to ``path`` as PNG under a temporary name, renamed when complete."""
    tmp = temp_path(path)
    try:
        fig.savefig(tmp, dpi=DPI, format="png", metadata={"Software": None})
        commit(tmp, path, sync=False)
    finally:
        tmp.unlink(missing_ok=True)


def select(names: list[str] | None) -> list[FigureSpec]:
    if not names:
        return list(FIGURES)
    by_name = {f.name: f for f in FIGURES}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise FigureError(f"unknown figure(s) {', '.join(unknown)}; figures: {', '.join(by_name)}")
    return [by_name[n] for n in names]


def run_figures(args: argparse.Namespace) -> int:
    specs = select(args.only)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    unavailable = [(s, missing_needs(s)) for s in specs if missing_needs(s)]
    bar = progress(len(specs), "figures", enabled=False if args.no_progress else None, unit="figure")
    try:
        for spec in specs:
            if missing_needs(spec):
                bar.update()
                continue
            t0 = time.perf_counter()
            save_png(spec.draw(Path(args.work)), out / f"{spec.name}.png")
            bar.write(f"wrote {out / spec.name}.png ({time.perf_counter() - t0:.1f} s): {spec.caption}",
                      file=sys.stderr)
            bar.update()
    finally:
        bar.close()
    if unavailable:
        lines = [f"{s.name} needs {', '.join(m)}, which has not landed in this version of skyscan"
                 for s, m in unavailable]
        raise NotAvailableError("not drawn: " + "; ".join(lines))
    return 0
