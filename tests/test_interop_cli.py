"""The interop subcommands from the command line: exit codes and one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import skyscan
from skyscan.bench.cli import main

from conftest import make_frames


def test_export_then_import_ros2_from_the_cli(dataset: Path, tmp_path: Path, capsys):
    assert main(["export", "ros2", str(dataset), "--out", str(tmp_path / "bags")]) == 0
    assert sorted(p.name for p in (tmp_path / "bags").iterdir()) == ["seq000", "seq001"]
    assert main(["import", "ros2", str(tmp_path / "bags" / "seq001"), "--topic", "/lidar/points",
                 "--out", str(tmp_path / "back")]) == 0
    assert "1 unlabelled sequence(s), 3 frames, 1500 points" in capsys.readouterr().err
    back = skyscan.open(tmp_path / "back")
    np.testing.assert_array_equal(back["seq001"][2].points.xyz, make_frames(seed=1)[2].points.xyz)
    assert main(["validate", str(tmp_path / "back"), "--checksums"]) == 0
    # a second export into the same folder refuses, in one line
    assert main(["export", "ros2", str(dataset), "--out", str(tmp_path / "bags")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"skyscan export: error: {tmp_path / 'bags' / 'seq000'}: exists; export into an empty folder"]


def test_foreign_files_are_one_line(tmp_path: Path, capsys):
    junk = tmp_path / "junk.pcap"
    junk.write_bytes(b"hello")
    assert main(["import", "velodyne", str(junk), "--model", "vlp16", "--out", str(tmp_path / "v")]) == 1
    assert main(["import", "ros2", str(tmp_path), "--topic", "/p", "--out", str(tmp_path / "r")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "not a libpcap capture" in err[0] and "not a rosbag2 folder" in err[1]


def test_a_bad_calibration_is_one_line_and_writes_nothing(tmp_path: Path, capsys):
    """velodyne_decoder's RuntimeError (yaml-cpp's parse errors, a missing key, a missing file)
    was a traceback."""
    from skyscan.bench.interop import velodyne

    pcap = tmp_path / "c.pcap"  # a libpcap file: the calibration is read before any packet
    velodyne.write_pcap(pcap, iter(()))
    cases = {"flow.yaml": ("lasers: [\n", "not a velodyne_pointcloud calibration (yaml-cpp: error at line 2"),
             "keys.yaml": ("lasers:\n  - {laser_id: 0}\n",
                           "not a velodyne_pointcloud calibration (invalid node; first invalid key: \"num_lasers\")"),
             "gone.yaml": (None, "no such file")}
    for name, (text, fragment) in cases.items():
        if text is not None:
            (tmp_path / name).write_text(text)
        out = tmp_path / f"out-{name}"
        assert main(["import", "velodyne", str(pcap), "--model", "vlp16", "--calibration",
                     str(tmp_path / name), "--out", str(out)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(
            f"skyscan import: error: --calibration {tmp_path / name}: {fragment}"), err
        assert not out.exists()
