"""A/B of the generator's Embree path: the code before issue 13 (unindexed buffers, two casts per
object) against the current one, interleaved scene by scene in one process, one BLAS thread.

    python -m skyscan.bench.ab_raycast [SCANS] [REPEAT]

Each side keeps its own mesh cache, so both reuse the tree and drone pools' BVHs as a real run
does. Prints the min / median / max of the per-scan time ratio old / new (> 1: new is faster).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _old_init(self, mesh):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    from ..generators.raycast import embree_device

    self.scene = rtcore_scene.EmbreeScene(embree_device())
    tri = mesh.vertices[mesh.faces]
    TriangleMesh(self.scene, np.ascontiguousarray(tri, np.float32))
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    self.normals = (n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)).astype(np.float32)
    self.reflectivity = mesh.reflectivity


def _old_cast(self, origins, directions, max_t):
    dists = np.full(len(directions), max_t, np.float32)
    face = self.scene.run(origins, directions, dists=dists)
    idx = np.flatnonzero(face >= 0)
    if not len(idx):
        return idx, np.zeros(0, np.float32), np.zeros(0, np.int32)
    t = self.scene.run(np.take(origins, idx, axis=0), np.take(directions, idx, axis=0), query="DISTANCE")
    return idx, np.asarray(t, np.float32), face[idx]


def main(scans: int = 60, repeat: int = 3) -> dict:
    from threadpoolctl import threadpool_limits

    from skyscan.config import dump_yaml
    from skyscan.frame import SequenceInfo
    from skyscan.version import FORMAT_VERSION

    from ..generators import raycast
    from ..generators.dataset import GENERATOR_NAME, SequenceJob, write_job
    from ..generators.presets import resolve

    cfg, _ = resolve("paper")
    group = cfg.groups[0]
    seeds = np.random.SeedSequence(cfg.seed).spawn(scans)
    tmp = Path(tempfile.mkdtemp())
    jobs = [SequenceJob(f"s{i}", group, s, tmp / f"s{i}.mcap",
                        SequenceInfo(f"s{i}", FORMAT_VERSION, "ab", GENERATOR_NAME, "paper", i, "-",
                                     group.sensor.model),
                        dump_yaml(cfg)) for i, s in enumerate(seeds)]
    new = (raycast.EmbreeMesh.__init__, raycast.EmbreeMesh.cast, type(raycast._EMBREE)())
    old = (_old_init, _old_cast, type(raycast._EMBREE)())
    sides = {"old": old, "new": new}
    times: dict[str, list[float]] = {"old": [], "new": []}

    def use(name):
        init, cast, cache = sides[name]
        raycast.EmbreeMesh.__init__, raycast.EmbreeMesh.cast = init, cast
        raycast._EMBREE = cache

    try:
        with threadpool_limits(1):
            for name in sides:  # warm both caches
                use(name)
                write_job(jobs[0])
            for r in range(repeat):
                for k, job in enumerate(jobs):
                    for name in (("old", "new") if (k + r) % 2 == 0 else ("new", "old")):
                        use(name)
                        t0 = time.perf_counter()
                        write_job(job)
                        times[name].append(time.perf_counter() - t0)
    finally:  # the module as it was, whatever happened
        use("new")
    ratio = np.array(times["old"]) / np.array(times["new"])
    out = {"scans": scans, "repeat": repeat, "ratio_old_over_new": (float(ratio.min()), float(np.median(ratio)),
                                                                  float(ratio.max())),
           "old_ms_median": 1e3 * float(np.median(times["old"])), "new_ms_median": 1e3 * float(np.median(times["new"])),
           "load_average": os.getloadavg()}
    print(out)
    return out


if __name__ == "__main__":
    main(*map(int, sys.argv[1:3]))
