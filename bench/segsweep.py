"""``skyscan protocol segmentation``: RBNN radius and minimum size against the segmentation metrics.

On every frame of a dataset (ground removed first where the dataset has ground, with its precision
and recall against ground-labelled points), for each (radius, min size): matched, under-, over-
segmented and missed instances and panoptic quality, overall, per class and per range bin.
Instances with fewer than 5 points are left out of the scores (no cluster of the paper's minimum
size can hold them), so that the minimum sizes compare on the same instances.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from skyscan.format import Dataset
from skyscan.format.atomic import write_text
from skyscan.taxonomy import CLASSES, class_by_name

from ..methods.ground import ground_mask
from ..methods.rbnn import rbnn
from ..metrics.segmentation import InstanceOutcomes, ground_scores, match_instances, summarise
from .protocol import has_ground, meta

RADII = (0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 4.0)
MIN_SIZES = (3, 5)
SCORED_MIN_POINTS = 5


def run_sweep(dataset: Path, out: Path, radii=RADII, min_sizes=MIN_SIZES, log=print) -> dict:
    ds = Dataset(dataset)
    ground = has_ground(ds)
    names = {c.id: c.name for c in CLASSES}
    gid = class_by_name("ground").id
    frames = []
    gmask, gtruth = [], []
    for sid in ds.sequence_ids:
        for f in ds.frames(sid):
            keep = np.ones(len(f.points), bool)
            if ground:
                g = ground_mask(f.points.xyz, f.sensor_pose)
                gmask.append(g)
                gtruth.append(f.points.class_id == gid)
                keep = ~g
            frames.append((f.points.xyz[keep], f.points.instance[keep], f.points.class_id[keep]))
    res = {"meta": meta(dataset, ds, "segmentation", {"radii": list(radii), "min_sizes": list(min_sizes),
                                                      "scored_min_points": SCORED_MIN_POINTS,
                                                      "ground_removed": ground}),
           "ground": ground_scores(np.concatenate(gmask), np.concatenate(gtruth)) if ground else None,
           "runs": []}
    for r in radii:
        for ms in min_sizes:
            t0 = time.perf_counter()
            o = InstanceOutcomes.concat([match_instances(rbnn(x, r, ms), i, c, x) for x, i, c in frames])
            s = summarise(o, names, min_points=SCORED_MIN_POINTS)
            s.update(radius=r, min_size=ms, seconds=time.perf_counter() - t0)
            res["runs"].append(s)
            d, a = s["per_class"].get("drone", {}), s["all"]
            log(f"r={r} min={ms}: PQ {_f(a['pq'])}, under {_f(a['under_rate'])}, over "
                f"{_f(a['over_rate'])}, false clusters {a['false_clusters']}; drones "
                f"matched {d.get('matched', 0)}/{d.get('instances', 0)} under {d.get('under', 0)} "
                f"over {d.get('over', 0)}")
    res["meta"]["load_average_end"] = list(os.getloadavg())
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_text(Path(out), json.dumps(res, indent=2) + "\n")
    return res


def _f(value) -> str:
    """A rate for the log: three decimals, or n/a where nothing was there to score (None)."""
    return "n/a" if value is None else f"{value:.3f}"
