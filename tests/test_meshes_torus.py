"""The generator's torus is trimesh's torus, vertex for vertex and bit for bit."""

from __future__ import annotations

import numpy as np
import trimesh

from skyscan.generators.meshes import _torus


def test_the_torus_is_trimeshs_over_the_radii_the_generator_draws():
    rng = np.random.default_rng(0)
    for _ in range(60):
        major = float(rng.uniform(0.05, 3.0))
        minor = major * float(rng.uniform(0.2, 0.45))  # as meshes.primitive draws them
        want = trimesh.creation.torus(major_radius=major, minor_radius=minor, major_sections=24,
                                      minor_sections=12)
        v, f = _torus(major, minor)
        assert v.tobytes() == np.asarray(want.vertices, float).tobytes()
        np.testing.assert_array_equal(f, want.faces)


def test_other_section_counts_too():
    v, f = _torus(1.3, 0.4, 16, 8)
    want = trimesh.creation.torus(major_radius=1.3, minor_radius=0.4, major_sections=16, minor_sections=8)
    assert v.tobytes() == np.asarray(want.vertices, float).tobytes()
    np.testing.assert_array_equal(f, want.faces)
