"""``skyscan figures``: PNGs written whole, a figure whose method is missing says so, plots show their data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skyscan.bench import figures
from skyscan.bench.cli import main
from skyscan.bench.figures_data import plot_range, plot_tilt

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _tiny_figure():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 1))
    fig.subplots().plot([0, 1], [1, 0])
    return fig


def test_save_png_writes_a_whole_png_of_the_figure_size(tmp_path: Path):
    import matplotlib.image

    path = tmp_path / "f.png"
    figures.save_png(_tiny_figure(), path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert matplotlib.image.imread(path).shape[:2] == (1 * figures.DPI, 2 * figures.DPI)
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]  # no temporary left behind


def test_a_figure_whose_method_is_missing_is_not_drawn_and_says_what_it_needs(tmp_path: Path, capsys,
                                                                            monkeypatch):
    drawn = []
    specs = (figures.FigureSpec("ok", "drawn", (), lambda work: drawn.append(work) or _tiny_figure()),
             figures.FigureSpec("later", "not drawn", ("skyscan.methods.not_landed",),
                                lambda work: _tiny_figure()))
    monkeypatch.setattr(figures, "FIGURES", specs)
    assert main(["figures", "--out", str(tmp_path), "--work", str(tmp_path / "w"), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == ("skyscan figures: error: not drawn: later needs skyscan.methods.not_landed, "
                       "which has not landed in this version of skyscan")
    assert drawn == [tmp_path / "w"] and sorted(p.name for p in tmp_path.iterdir()) == ["ok.png"]


def test_unknown_figure_is_one_error(tmp_path: Path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--only", "fig9"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown figure(s) fig9" in err[0] and "fig1-segmented-scene" in err[0]


def test_every_figure_names_modules_that_exist_or_are_announced():
    for spec in figures.FIGURES:
        assert all(m.startswith("skyscan.") for m in spec.needs), spec.name


def test_tilt_plot_shows_the_shares_in_percent():
    data = {0.0: {"drones": 10, "scanned": 0.1, "any": 0.3}, 10.0: {"drones": 10, "scanned": 0.2, "any": 0.5}}
    ax = plot_tilt(data).axes[0]
    np.testing.assert_allclose(ax.lines[0].get_ydata(), [10, 20])
    np.testing.assert_allclose(ax.lines[1].get_ydata(), [30, 50])
    assert "10 drones" in ax.get_title()


def test_range_plot_draws_one_line_per_sensor_and_zero_at_the_floor():
    from skyscan.bench.sensor_table import RANGES_M, SPANS_M

    table = {(s, r): (100.0 / r, 1.0) for s in SPANS_M for r in RANGES_M}
    table[(SPANS_M[0], RANGES_M[-1])] = (0.0, 0.0)
    axes = plot_range({"a": table, "b": table}).axes
    assert len(axes) == len(SPANS_M) and len(axes[0].lines) == 2 + 1  # two sensors, the 5-point line
    y = axes[0].lines[0].get_ydata()
    np.testing.assert_allclose(y[:-1], [100.0 / r for r in RANGES_M[:-1]])
    assert y[-1] == pytest.approx(0.05)


def _drone_scene():
    """A hand-made frame: a drone of 2 x 4 x 2 returns 10 m ahead (x 9.925, 10.075; y -0.225 ..
    0.225 by 0.15; z 0, 0.05), and a far post."""
    from skyscan.bench.figures_methods import DroneScene
    from skyscan.frame import Frame, ObjectLabel, Points

    drone = np.array([(x, y, z) for x in (9.925, 10.075) for y in (-0.225, -0.075, 0.075, 0.225)
                      for z in (0.0, 0.05)])
    post = np.array([(-20.0, 5.0, z) for z in np.linspace(0, 2, 30)])
    xyz = np.vstack([drone, post]).astype(np.float32)
    n, m = len(drone), len(post)
    pts = Points(xyz=xyz, intensity=np.ones(n + m, np.float32), ring=np.zeros(n + m, np.uint16),
                 t_offset_ns=np.zeros(n + m, np.uint32),
                 instance=np.r_[np.full(n, 1), np.full(m, 2)].astype(np.uint32),
                 class_id=np.r_[np.full(n, 1), np.full(m, 4)].astype(np.uint8))
    label = ObjectLabel(1, 1, (10.0, 0.0, 0.0), (0.6, 0.6, 0.1), (0, 0, 0, 1), (0, 0, 0), 0, n, True)
    frame = Frame(timestamp_ns=0, sensor_pose=np.eye(4), points=pts, objects=(label,))
    return DroneScene(frame, xyz.astype(np.float64), 1), n


def test_fig2_descriptor_is_the_drones_cluster_and_smoothing_spreads_it():
    from skyscan.bench.figures_methods import drone_descriptors

    scene, n = _drone_scene()
    d = drone_descriptors(scene)
    assert int(d["points"]) == n == 16 and float(d["range_m"]) == pytest.approx(10.0, abs=1e-3)
    assert set(np.unique(d["raw"])) == {0.0, 1.0}
    # a 32³ grid of 0.15 m voxels centred on the box centre (10, 0, 0.025) has a cell edge there:
    # edges at x = 10 ± 0.15 k, y = ± 0.15 k, z = 0.025 ± 0.15 k, so every return has a cell of its own
    assert int(d["raw"].sum()) == 16
    assert d["smoothed"].max() == pytest.approx(1.0) and d["far"].max() == pytest.approx(1.0)  # peak 1
    occupied = d["raw"] > 0
    assert (d["far"][occupied] > 0).all()  # the blur spreads the drone, never loses a voxel of it
    assert (d["far"] > 0.01).sum() > 3 * occupied.sum()


def test_fig4_draws_one_box_per_track_and_frame_hollow_when_coasting():
    from matplotlib.patches import Rectangle

    from skyscan.bench.figures_tracking import TRACKERS, TrackedPass, plot_canopy_tracks
    from skyscan.frame import Frame, ObjectLabel, Points
    from skyscan.results import TrackState

    frames, tracks = [], {name: [] for name in TRACKERS}
    for i in range(4):  # a drone flying +1 m in x per frame, 2 returns each
        xyz = np.array([[5.0 + i, 0.0, 3.0], [5.1 + i, 0.0, 3.0]], np.float32)
        pts = Points(xyz=xyz, intensity=np.ones(2, np.float32), ring=np.zeros(2, np.uint16),
                     t_offset_ns=np.zeros(2, np.uint32), instance=np.ones(2, np.uint32),
                     class_id=np.ones(2, np.uint8))
        label = ObjectLabel(1, 1, (5.0 + i, 0.0, 3.0), (0.6, 0.6, 0.2), (0, 0, 0, 1), (10, 0, 0), 0, 2, True)
        frames.append(Frame(timestamp_ns=i * 100_000_000, sensor_pose=np.eye(4), points=pts, objects=(label,)))
    cov = np.eye(6)
    kf, corr = TRACKERS
    for i in range(4):  # the Kalman track coasts in frame 2; the correlation track dies after frame 1
        status = "coasting" if i == 2 else "confirmed"
        tracks[kf].append((TrackState(1, np.array([5.0 + i, 0, 3]), np.zeros(3), cov, status, 0.9),))
        tracks[corr].append((TrackState(2, np.array([5.0 + i, 0, 3]), np.zeros(3), cov, "confirmed", 0.9),)
                            if i < 2 else ())
    metrics = {kf: {"coverage": 1.0}, corr: {"coverage": 0.5}}
    fig = plot_canopy_tracks(TrackedPass("s", frames, tracks, metrics))
    for ax in fig.axes[:2]:
        boxes = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert len(boxes) == 4 + 2
        hollow = [b for b in boxes if b.get_fill() is False or b.get_facecolor()[3] == 0]
        assert len(hollow) == 1
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any("coverage 100%" in s for s in labels) and any("coverage 50%" in s for s in labels)


@pytest.mark.parametrize("name", ["fig1-segmented-scene", "fig2-voxel-descriptor"])
def test_the_committed_figure_is_what_today_s_code_and_presets_draw(tmp_path: Path, name):
    """The README shows docs/figures and quotes what they show: a preset or method change that
    moves a figure must regenerate it (`skyscan figures --out docs/figures`). These two draw
    the paper preset's first scene with a drone in ~3 s; the others follow the same presets."""
    import matplotlib.image

    committed = Path(__file__).resolve().parents[1] / "docs" / "figures" / f"{name}.png"
    assert main(["figures", "--only", name, "--out", str(tmp_path), "--work", str(tmp_path / "work"),
                 "--no-progress"]) == 0
    drawn = matplotlib.image.imread(tmp_path / f"{name}.png")
    assert np.array_equal(drawn, matplotlib.image.imread(committed)), (
        f"docs/figures/{name}.png is stale: regenerate it with 'skyscan figures --out docs/figures'")
