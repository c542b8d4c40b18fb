"""The stored unit shapes are trimesh's, bit for bit (the oracle), and so are the tori."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from skyscan.generators import templates
from skyscan.generators.templates import STORED, STORED_TORI, template, torus, trimesh_template

_STALE = "trimesh makes this shape otherwise now: run python -m skyscan.generators.templates"


@pytest.mark.parametrize("name,sections", STORED)
def test_every_stored_shape_is_trimeshs(name, sections):
    v, f = template(name, sections)
    want_v, want_f = trimesh_template(name, sections)
    assert v.tobytes() == np.asarray(want_v, float).tobytes(), _STALE
    assert np.array_equal(f, want_f), _STALE
    assert not v.flags.writeable and not f.flags.writeable


def test_a_shape_not_stored_comes_from_trimesh():
    assert ("cylinder", 7) not in STORED
    v, f = template("cylinder", 7)
    want = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=7)
    want.apply_translation((0, 0, 0.5))
    assert v.tobytes() == np.asarray(want.vertices, float).tobytes()
    assert np.array_equal(f, want.faces)
    with pytest.raises(ValueError, match="unknown template"):
        template("dodecahedron")


def test_the_store_holds_what_it_lists():
    store = templates._stored()
    assert {k for k in store} == {f"{n}{s}_{x}" for n, s in STORED for x in "vf"} | {
        f"torus{a}x{b}_f" for a, b in STORED_TORI}


def test_the_torus_is_trimeshs_over_the_radii_the_generator_draws():
    rng = np.random.default_rng(0)
    for _ in range(60):
        major = float(rng.uniform(0.05, 3.0))
        minor = major * float(rng.uniform(0.2, 0.45))  # as meshes.primitive draws them
        want = trimesh.creation.torus(major_radius=major, minor_radius=minor, major_sections=24,
                                      minor_sections=12)
        v, f = torus(major, minor)
        assert v.tobytes() == np.asarray(want.vertices, float).tobytes()
        np.testing.assert_array_equal(f, want.faces)
    v, f = torus(1.3, 0.4, 16, 8)  # a torus of section counts not stored: faces from trimesh
    want = trimesh.creation.torus(major_radius=1.3, minor_radius=0.4, major_sections=16, minor_sections=8)
    assert v.tobytes() == np.asarray(want.vertices, float).tobytes()
    np.testing.assert_array_equal(f, want.faces)
