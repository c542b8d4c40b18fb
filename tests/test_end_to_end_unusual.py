"""Every command end to end on configs unlike the presets: a tilted VLP-16 with dual returns and a
beam footprint, and a rolled OS-128 at 5 Hz over scanned ground, each with confusers, single-frame
scenes and short flights of every scenario in one dataset.

The robustness sweep of issue 13's round 6 found four faults on such data that no preset showed:
the tracking protocol stopped at the first single-frame scene of a mixed dataset, a tracker that
started no track was reported as "not applicable" (trackers now declare ``tracker = True``),
and two bad-parameter paths. This keeps the
whole chain working there: generate, validate, run (a detector and a tracker), evaluate, the
tracking protocol, the Rerun view and the ROS 2 export.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from skyscan.bench.cli import main
from skyscan.format import Dataset

CONFIGS = {
    "vlp16-dual": {
        "sensor": {"model": "vlp16", "rotation_hz": 15.0,
                   "mount": {"height_m": 1.2, "roll_deg": -9.0, "pitch_deg": 14.0, "yaw_deg": 120.0},
                   "beam": {"divergence_mrad": 3.0, "subrays": 3, "returns": "dual"}},
        "scene": {"ground": False, "confusers": {"birds": [1, 3], "balloons": [0, 1]}},
    },
    "os128-ground": {
        "sensor": {"model": "os128", "rotation_hz": 5.0,
                   "mount": {"height_m": 4.5, "roll_deg": 6.0, "pitch_deg": -4.0, "yaw_deg": -80.0},
                   "noise": {"per_laser_bias_sigma_m": 0.01, "base_dropout": 0.05}},
        "scene": {"ground": True, "confusers": {"mounted": [0, 1], "branches": [0, 1]}},
    },
}


def _config(name: str, extra: dict) -> dict:
    scene = {"field_size_m": 30.0, "trees": [1, 2], "primitives": [0, 1], "drones": [2, 3], "tree_pool_size": 8,
             "drone_pool_size": 4, "tree_height_m": [4.0, 7.0], "canopy_radius_m": [1.5, 2.5],
             **extra["scene"]}
    groups = [{"name": "scene", "scenario": "static", "count": 12}]
    groups += [{"name": s.replace("_", "-"), "scenario": s, "count": 1, "frames": 4, "split": "test"}
               for s in ("linear", "canopy_pass", "crossing")]
    return {"name": name, "dataset_version": "1", "description": "unusual", "seed": 7,
            "train_fraction": 0.75, "sensor": extra["sensor"], "scene": scene, "groups": groups}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_every_command_on_an_unusual_config(tmp_path: Path, capsys, name):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(_config(name, CONFIGS[name]), sort_keys=False))
    data = tmp_path / "data"
    assert main(["generate", str(cfg), "--out", str(data), "--no-progress", "--workers", "1"]) == 0
    assert main(["validate", str(data)]) == 0
    ds = Dataset(data)
    flights = [s.id for s in ds.manifest.sequences if s.frames > 1]
    assert len(flights) == 3 and len(ds.sequence_ids) == 15

    for method, params in (("rbnn-features", []), ("rbnn-voxnet-kf", ["--param", 'detector={"epochs": 1, "min_steps": 0}'])):
        run = tmp_path / method
        assert main(["run", method, "--dataset", str(data), "--out", str(run), *params]) == 0
        assert main(["evaluate", str(run)]) == 0
        doc = json.loads((run / "metrics.json").read_text())
        assert doc["meta"]["inputs"]["frames"] == 3 + 3 * 4  # the test split: 3 scenes, 3 flights
        assert doc["segmentation"]["instances"]["value"] >= 1
        track = doc["tracking"]
        if method == "rbnn-features":  # a detector: no track, and the reason says so
            assert track["available"] is False and "reported no track" in track["reason"]
        else:  # a declared tracker: scored on the 3 flights, even if it started no track
            assert doc["meta"]["method"]["tracker"] is True
            assert track["sequences"]["value"] == 3

    report = tmp_path / "track.json"
    capsys.readouterr()
    assert main(["track", str(data), "--methods", "rbnn-voxnet-kf", "rbnn-voxnet-corr", "--detector",
                 str(tmp_path / "det.pt"), "--train", str(data), "--json", str(report)]) == 0
    res = json.loads(report.read_text())
    assert (res["sequences"], res["skipped_single_frame"]) == (3, 12)
    assert sorted(res["methods"]["rbnn-voxnet-kf"]["sequences"]) == sorted(f"data/{s}" for s in flights)
    assert "skipped 12 single-frame scenes" in capsys.readouterr().err

    assert main(["view", str(data), "--run", str(tmp_path / "rbnn-voxnet-kf"), "--save",
                 str(tmp_path / "v.rrd"), "--no-progress"]) == 0
    assert (tmp_path / "v.rrd").stat().st_size > 0
    assert main(["export", "ros2", str(data), "--out", str(tmp_path / "bags")]) == 0
    assert len(list((tmp_path / "bags").iterdir())) == 15
