"""A/B of filling a mesh's Embree buffers: embreex's ``TriangleMesh`` against
``generators.embree_buffers``, interleaved mesh by mesh in one process, one BLAS thread.

    python -m skyscan.bench.ab_embree_buffers [PRESET] [REPEAT]

The meshes are the preset's pool trees, train and test pools (``paper``: 2 × 64, what every
generating worker builds). Each side gets a fresh Embree scene per mesh; the order of the two
sides alternates mesh by mesh. embreex's side uses the cheaper of its two loops, as
``EmbreeMesh`` does without the fast path. Prints both sides' total per repetition and the
min / median / max of the per-mesh time ratio embreex / embree_buffers (> 1: faster), and the
BVH build of the same meshes (the first cast after the copy) for scale.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def main(preset: str = "paper", repeat: int = 3) -> dict:
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh
    from threadpoolctl import threadpool_limits

    from skyscan.errors import ConfigError, NotAvailableError

    from ..generators import embree_buffers
    from ..generators.catalogue import _pool_tree
    from ..generators.config import TEST_POOL_SEED_OFFSET
    from ..generators.presets import resolve
    from ..generators.raycast import embree_device
    from .perf import spread

    cfg, _ = resolve(preset)
    sc = cfg.groups[0].scene
    args = (sc.tree_height_m, sc.canopy_radius_m, sc.leaf_density_per_m3, sc.leaf_size_m)
    trees = [_pool_tree(*args, seed, k) for seed in (sc.tree_pool_seed, sc.tree_pool_seed + TEST_POOL_SEED_OFFSET)
             for k in range(sc.tree_pool_size)]
    if not trees:
        raise ConfigError(f"{preset}: its first group draws no trees from a pool (tree_pool_size 0)")
    device = embree_device()
    if not embree_buffers.available(device):
        raise NotAvailableError("embree_buffers is not available with this embreex: nothing to compare")
    one = np.zeros((1, 3), np.float32), np.array([[1.0, 0.0, 0.0]], np.float32)

    def embreex_copy(scene, v32, f):
        if len(v32) > 2 * len(f):
            TriangleMesh(scene, v32[f])
        else:
            TriangleMesh(scene, v32, np.ascontiguousarray(f, np.int32))

    sides = {"embreex": embreex_copy, "embree_buffers": embree_buffers.add_triangles}
    ratios, totals, bvh = [], {k: [] for k in sides}, []
    with threadpool_limits(1):
        for r in range(repeat):
            total = dict.fromkeys(sides, 0.0)
            for k, mesh in enumerate(trees):
                v32 = np.ascontiguousarray(mesh.vertices, np.float32)
                took = {}
                for name in (("embreex", "embree_buffers") if (k + r) % 2 == 0 else ("embree_buffers", "embreex")):
                    scene = rtcore_scene.EmbreeScene(device)
                    t0 = time.perf_counter()
                    sides[name](scene, v32, mesh.faces)
                    took[name] = time.perf_counter() - t0
                    if name == "embree_buffers" and r == 0:
                        t0 = time.perf_counter()
                        scene.run(*one, dists=np.full(1, 1.0, np.float32), output=1)  # commits: the BVH
                        bvh.append(time.perf_counter() - t0)
                    del scene
                ratios.append(took["embreex"] / took["embree_buffers"])
                for name in sides:
                    total[name] += took[name]
            for name in sides:
                totals[name].append(total[name])
    return {"preset": preset, "meshes": len(trees), "triangles": int(sum(len(m.faces) for m in trees)),
            "repeat": repeat, "embreex_s": spread(totals["embreex"]),
            "embree_buffers_s": spread(totals["embree_buffers"]), "ratio": spread(ratios),
            "bvh_build_s": float(np.sum(bvh))}


def _cli(argv: list[str]) -> int:
    import argparse

    from skyscan.errors import SkyscanError

    p = argparse.ArgumentParser(prog="python -m skyscan.bench.ab_embree_buffers",
                                description="embreex's TriangleMesh against embree_buffers on a preset's pool trees")
    p.add_argument("preset", nargs="?", default="paper")
    p.add_argument("repeat", nargs="?", type=int, default=3)
    args = p.parse_args(argv)
    try:
        if args.repeat < 1:
            raise SkyscanError(f"repeat must be >= 1, got {args.repeat}")
        out = main(args.preset, args.repeat)
    except SkyscanError as e:
        print(f"ab_embree_buffers: error: {e}", file=sys.stderr)
        return 1
    fmt = lambda d: " / ".join(f"{d[k]:.4g}" for k in ("min", "median", "max"))  # noqa: E731
    print(f"{out['preset']}: {out['meshes']} pool trees, {out['triangles']} triangles, {out['repeat']} repetitions")
    print(f"  embreex TriangleMesh  {fmt(out['embreex_s'])} s in all (min / median / max over repetitions)")
    print(f"  embree_buffers        {fmt(out['embree_buffers_s'])} s in all")
    print(f"  ratio per mesh        {fmt(out['ratio'])} (embreex / embree_buffers)")
    print(f"  their BVH builds      {out['bvh_build_s']:.3f} s (once, for scale)")
    return 0


if __name__ == "__main__":
    sys.exit(_cli(sys.argv[1:]))
