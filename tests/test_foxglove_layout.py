"""The Foxglove layout in the repository names only topics, fields and frames that skyscan writes."""

from __future__ import annotations

import json
import re
from pathlib import Path

from skyscan.format.topics import POINT_LAYOUT, POINTS_TOPIC, REQUIRED_TOPICS, SENSOR_FRAME, WORLD_FRAME
from skyscan.taxonomy import CLASSES

LAYOUT = Path(__file__).resolve().parents[1] / "foxglove" / "skyscan-layout.json"
#: A run's topics (DESIGN.md, "Method outputs"): they overlay the dataset in the same layout.
PREDICTION_TOPICS = {"/pred/detections", "/pred/tracks", "/pred/tracks/boxes"}


def _panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def test_layout_tree_and_panels_agree():
    doc = json.loads(LAYOUT.read_text())
    assert sorted(_panels(doc["layout"])) == sorted(doc["configById"])


def test_3d_panel_shows_our_topics_coloured_by_class_in_our_frames():
    doc = json.loads(LAYOUT.read_text())
    (three_d,) = [v for k, v in doc["configById"].items() if k.startswith("3D!")]
    known = set(REQUIRED_TOPICS) | PREDICTION_TOPICS
    assert set(three_d["topics"]) <= known
    assert {POINTS_TOPIC, "/labels/boxes", "/pred/tracks/boxes"} <= set(three_d["topics"])
    points = three_d["topics"][POINTS_TOPIC]
    assert points["colorField"] == "class_id" and points["colorField"] in {n for n, *_ in POINT_LAYOUT}
    # the colour map spans exactly the class ids, so each class keeps one hue across frames
    assert (points["minValue"], points["maxValue"]) == (min(c.id for c in CLASSES), max(c.id for c in CLASSES))
    assert three_d["followTf"] == WORLD_FRAME
    assert set(three_d["transforms"]) == {f"frame:{WORLD_FRAME}", f"frame:{SENSOR_FRAME}"}


def test_message_panels_read_our_topics():
    doc = json.loads(LAYOUT.read_text())
    known = set(REQUIRED_TOPICS) | PREDICTION_TOPICS
    paths = [v["topicPath"] for k, v in doc["configById"].items() if k.startswith("RawMessages!")]
    paths += [p["value"] for k, v in doc["configById"].items() if k.startswith("Plot!") for p in v["paths"]]
    for path in paths:
        topic = re.match(r"(/[\w/]+?)(\.|$)", path).group(1)
        assert topic in known, path
