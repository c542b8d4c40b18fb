"""Meshes filled through Embree's C API (``embree_buffers``) against embreex's own ``TriangleMesh``.

embreex is the oracle: the same triangles must give the same hit of every ray (distance, face,
barycentrics, geometric normal), and where the fast path cannot be trusted it must not be used.
"""

from __future__ import annotations

import numpy as np
import pytest
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from skyscan.generators import embree_buffers, meshes, raycast
from skyscan.generators.raycast import EmbreeMesh, embree_device


@pytest.fixture
def fresh_check(monkeypatch):
    """The layout check run again in this test (and its answer forgotten after it)."""
    monkeypatch.setattr(embree_buffers, "_CHECKED", [])


def _rays(rng, n, mesh):
    """Rays from ~25 m away, aimed at points scattered over the mesh's size."""
    target, size = mesh.bounds.mean(axis=0), mesh.radius
    origins = (target + rng.normal(0, 1.0, (n, 3)) + [-25.0, 3.0, 1.0]).astype(np.float32)
    aim = target + rng.normal(0, 0.5 * size, (n, 3)) - origins
    return origins, (aim / np.linalg.norm(aim, axis=1, keepdims=True)).astype(np.float32)


def _hits(scene, origins, directions):
    return scene.run(origins, directions, dists=np.full(len(origins), 100, np.float32), output=1)


@pytest.mark.parametrize("make", [
    lambda rng: meshes.tree(rng, 9.0, 3.0, 60.0),          # leaves: no shared vertices
    lambda rng: meshes.primitive(rng, "torus", 2.0),       # shared vertices
    lambda rng: meshes.drone(rng, 0.8, 6),
], ids=["tree", "torus", "hexacopter"])
def test_the_same_hits_as_embreex_own_copy(make):
    rng = np.random.default_rng(7)
    mesh = make(rng)
    device = embree_device()
    assert embree_buffers.available(device)  # else this test would compare embreex with itself
    v32 = np.ascontiguousarray(mesh.vertices, np.float32)
    ours, theirs = rtcore_scene.EmbreeScene(device), rtcore_scene.EmbreeScene(device)
    embree_buffers.add_triangles(ours, v32, mesh.faces)
    TriangleMesh(theirs, v32, np.ascontiguousarray(mesh.faces, np.int32))
    origins, directions = _rays(rng, 20_000, mesh)
    a, b = _hits(ours, origins, directions), _hits(theirs, origins, directions)
    assert (b["primID"] >= 0).sum() > 1000  # the rays do meet the mesh
    for key in ("primID", "geomID", "tfar", "u", "v", "Ng"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_embree_mesh_casts_the_same_either_way(monkeypatch):
    rng = np.random.default_rng(3)
    mesh = meshes.tree(rng, 8.0, 2.5, 50.0)
    origins, directions = _rays(rng, 5_000, mesh)
    calls = []
    real = raycast.TriangleMesh
    monkeypatch.setattr(raycast, "TriangleMesh", lambda *a: calls.append(1) or real(*a))
    fast = EmbreeMesh(mesh).cast(origins, directions, 100.0)
    assert calls == []  # made by Embree's calls, not embreex's loops
    monkeypatch.setattr(embree_buffers, "enabled", False)
    slow = EmbreeMesh(mesh).cast(origins, directions, 100.0)
    assert calls == [1]  # switched off, embreex made the mesh
    assert len(fast[0]) > 100
    for x, y in zip(fast, slow):
        np.testing.assert_array_equal(x, y)


def test_the_layout_check_passes_here(fresh_check):
    assert embree_buffers.available(embree_device())
    assert embree_buffers._CHECKED == [True]


@pytest.mark.parametrize("shift", [-8, 8], ids=["the type pointer", "the public int"])
def test_a_scene_pointer_read_from_the_wrong_place_is_refused(fresh_check, monkeypatch, shift):
    # a pointer's width off either way, the public int is not where the check looks for it
    monkeypatch.setattr(embree_buffers, "_HEAD", object.__basicsize__ + shift)
    assert not embree_buffers.available(embree_device())


def test_a_scene_of_another_device_is_refused(fresh_check, monkeypatch):
    # Embree itself names the scene's device: a scene made on another device fails the check
    other = raycast.rtcore.EmbreeDevice()
    real = rtcore_scene.EmbreeScene
    monkeypatch.setattr(embree_buffers.rtcore_scene, "EmbreeScene", lambda device: real(other))
    assert not embree_buffers.available(embree_device())


def test_without_embree_loaded_under_a_known_name_the_fast_path_is_off(fresh_check, monkeypatch):
    monkeypatch.setattr(embree_buffers, "_loaded_embree", lambda: None)
    embree_buffers._library.cache_clear()
    try:
        assert not embree_buffers.available(embree_device())
    finally:
        embree_buffers._library.cache_clear()


@pytest.mark.parametrize("bad", [[[0, 1, 3]], [[0, -1, 2]]], ids=["past the end", "negative"])
def test_a_face_index_outside_the_vertices_is_an_error(bad):
    scene = rtcore_scene.EmbreeScene(embree_device())
    v = np.eye(3, dtype=np.float32)
    with pytest.raises(ValueError, match=r"\[0, 3\)"):
        embree_buffers.add_triangles(scene, v, np.array(bad, np.int32))


def test_the_ab_benchmark_runs_over_both_pools():
    from skyscan.bench import ab_embree_buffers
    from skyscan.generators.catalogue import _pool_tree
    from skyscan.generators.config import TEST_POOL_SEED_OFFSET
    from skyscan.generators.presets import resolve

    out = ab_embree_buffers.main("tiny", 1)
    sc = resolve("tiny")[0].groups[0].scene
    args = (sc.tree_height_m, sc.canopy_radius_m, sc.leaf_density_per_m3, sc.leaf_size_m)
    faces = sum(len(_pool_tree(*args, seed, k).faces) for seed in (sc.tree_pool_seed, sc.tree_pool_seed + TEST_POOL_SEED_OFFSET)
                for k in range(sc.tree_pool_size))
    assert out["meshes"] == 2 * sc.tree_pool_size and out["triangles"] == faces
    assert out["embreex_s"]["min"] > 0 and out["embree_buffers_s"]["min"] > 0 and out["bvh_build_s"] > 0


def test_the_ab_benchmarks_bad_input_is_one_line(tmp_path, capsys):
    import dataclasses

    from skyscan.bench import ab_embree_buffers
    from skyscan.config import dump_yaml
    from skyscan.generators.presets import resolve

    cfg, _ = resolve("tiny")
    g = cfg.groups[0]
    no_pool = dataclasses.replace(cfg, groups=(dataclasses.replace(g, scene=dataclasses.replace(g.scene, tree_pool_size=0)),
                                               *cfg.groups[1:]))
    path = tmp_path / "no-pool.yaml"
    path.write_text(dump_yaml(no_pool))
    for argv, fragment in ((["nope"], "unknown preset 'nope'"), (["tiny", "0"], "repeat must be >= 1, got 0"),
                           ([str(path), "1"], "draws no trees from a pool")):
        assert ab_embree_buffers._cli(argv) == 1
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1 and err.startswith("ab_embree_buffers: error: ") and fragment in err, err
