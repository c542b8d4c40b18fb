"""The correlation filter: FFT correlation against SciPy's direct one, hand-made drones and leaves."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import correlate

from skyscan.methods import correlation as corr


def _quad(rng, center, span=0.8, n=300):
    """Points on a quadcopter's two crossed arms and four rotor rings, world frame."""
    c = np.asarray(center, float)
    t = rng.uniform(-span / 2, span / 2, n // 4)
    arms = np.concatenate([np.column_stack([t, t, np.zeros_like(t)]),
                           np.column_stack([t, -t, np.zeros_like(t)])]) / np.sqrt(2)
    a = rng.uniform(0, 2 * np.pi, n // 2)
    hubs = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * span / (2 * np.sqrt(2))
    h = hubs[rng.integers(0, 4, n // 2)]
    rings = np.column_stack([h[:, 0] + 0.12 * np.cos(a), h[:, 1] + 0.12 * np.sin(a),
                             np.full(n // 2, 0.05)])
    return c + np.concatenate([arms, rings]) + rng.normal(0, 0.01, (n, 3))


def _leaves(rng, center, radius=0.6, n=1500):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.asarray(center, float) + d * radius * rng.uniform(0, 1, (n, 1)) ** (1 / 3)


def test_fft_correlation_equals_direct_correlation():
    rng = np.random.default_rng(0)
    s, t = rng.random((23, 19, 17)), rng.random((7, 8, 5))
    assert np.allclose(corr.cross_correlate(s, t), correlate(s, t, mode="valid", method="direct"))
    assert np.allclose(corr.window_sums(s, t.shape),
                       correlate(s, np.ones(t.shape), mode="valid", method="direct"))


def test_bhattacharyya_by_hand():
    p = np.zeros((2, 2, 2))
    q = np.zeros((2, 2, 2))
    p[0, 0, 0] = p[1, 1, 1] = 3.0  # two equal cells
    q[0, 0, 0] = 5.0               # one of them
    assert corr.bhattacharyya(p, p) == pytest.approx(1.0)
    assert corr.bhattacharyya(p, q) == pytest.approx(np.sqrt(0.5))
    assert corr.bhattacharyya(q, 1.0 - (q > 0)) == 0.0
    assert corr.bhattacharyya(p, np.zeros_like(p)) == 0.0
    assert corr.bhattacharyya(np.zeros_like(p), p) == 0.0  # an empty template or window alike


def test_normalised_correlation_is_one_where_the_template_lies_and_less_elsewhere():
    """Cosine similarity: exactly 1 at the shift where the search holds the template (scaled: the
    scale does not matter), lower at every other shift, 0 over empty windows."""
    rng = np.random.default_rng(6)
    template = rng.random((4, 5, 3))
    search = np.zeros((12, 12, 12))
    search[5:9, 2:7, 6:9] = 3.0 * template
    resp = corr.normalised_correlation(search, template)
    assert resp.shape == (9, 8, 10)
    assert resp[5, 2, 6] == pytest.approx(1.0, abs=1e-9)
    others = np.delete(resp.ravel(), np.ravel_multi_index((5, 2, 6), resp.shape))
    assert others.max() < 0.999 and resp.min() >= 0.0
    assert resp[0, 7, 0] == 0.0  # a window that meets none of it


def test_subvoxel_refinement_is_the_parabolas_vertex_inside_the_response():
    """Along each axis, the vertex of the parabola through the peak and its two neighbours; on the
    response's edge, or where the neighbours do not curve down (flat), the whole voxel stays."""
    x = np.arange(5.0)
    r = np.zeros((5, 5, 5))
    for i in range(5):
        for j in range(5):
            for k in range(5):
                r[i, j, k] = 10.0 - (x[i] - 2.3) ** 2 - (x[j] - 1.8) ** 2 - (x[k] - 2.0) ** 2
    np.testing.assert_allclose(corr.subvoxel(r, (2, 2, 2)), [2.3, 1.8, 2.0], atol=1e-12)
    np.testing.assert_allclose(corr.subvoxel(r, (0, 4, 2)), [0.0, 4.0, 2.0], atol=1e-12)  # edges
    edge = np.zeros((5, 3, 3))
    edge[:, 1, 1] = [5.0, 3.0, 0.0, 0.0, 1.0]  # no neighbour below index 0 (the last one is not it)
    assert corr.subvoxel(edge, (0, 1, 1))[0] == 0.0
    flat = np.ones((3, 3, 3))
    np.testing.assert_array_equal(corr.subvoxel(flat, (1, 1, 1)), [1.0, 1.0, 1.0])
    # a vertex beyond half a voxel (a peak that is not the top) is held at half a voxel
    steep = np.zeros((3, 3, 3))
    steep[:, 1, 1] = [0.0, 1.0, 1.9]
    assert corr.subvoxel(steep, (1, 1, 1))[0] == pytest.approx(1.5)


def test_rasterise_puts_points_in_the_right_voxels():
    g = corr.rasterise(np.array([[0.05, 0.05, 0.05], [0.05, 0.05, 0.06], [0.35, 0.15, 0.05],
                                 [9.0, 9.0, 9.0]]), np.array([0.2, 0.2, 0.2]), (4, 4, 4), 0.1, 0.0)
    assert g.values[0, 0, 0] == 1 and g.values[3, 1, 0] == 1 and g.values.sum() == 2  # occupancy


def test_search_finds_a_shifted_drone_beside_leaves():
    rng = np.random.default_rng(1)
    cf = corr.CorrelationFilter()
    start = np.array([10.0, 2.0, 5.0])
    template = cf.template(_quad(rng, start), start)
    shift = np.array([0.43, -0.27, 0.18])
    scene = np.concatenate([_quad(rng, start + shift), _leaves(rng, start + [0.0, 1.4, 0.3])])
    best = cf.search(template, scene, start)[0]
    assert np.linalg.norm(best.position - (start + shift)) < 0.05
    assert best.similarity > 0.8 and cf.accepts(best)


def test_leaves_alone_are_no_measurement():
    rng = np.random.default_rng(2)
    cf = corr.CorrelationFilter()
    start = np.array([10.0, 2.0, 5.0])
    template = cf.template(_quad(rng, start), start)
    matches = cf.search(template, _leaves(rng, start + [0.2, 0.1, 0.0], radius=1.5, n=4000), start)
    assert matches and max(m.similarity for m in matches) < cf.threshold
    assert cf.search(template, np.zeros((0, 3)), start) == []


def _corner(index: tuple[int, int, int], value: float) -> np.ndarray:
    """A 2 x 2 x 2 grid holding ``value`` at ``index`` alone."""
    g = np.zeros((2, 2, 2))
    g[index] = value
    return g


def test_template_learns_only_from_confident_matches():
    cf = corr.CorrelationFilter(update_threshold=0.7, update_rate=0.25)
    t, w = _corner((0, 0, 0), 1.0), _corner((1, 1, 1), 4.0)
    weak = corr.Match(np.zeros(3), 0.69, 0.9, w)
    strong = corr.Match(np.zeros(3), 0.71, 0.9, w)
    assert cf.updated(t, weak) is t
    new = cf.updated(t, strong)
    assert new[0, 0, 0] == pytest.approx(0.75) and new[1, 1, 1] == pytest.approx(0.25)


def test_a_match_exactly_at_the_update_threshold_teaches_the_template():
    """'Similarity from which the template learns': the threshold itself is confident."""
    cf = corr.CorrelationFilter(update_threshold=0.75, update_rate=0.5)
    t, w = _corner((0, 0, 0), 1.0), _corner((1, 1, 1), 2.0)
    new = cf.updated(t, corr.Match(np.zeros(3), 0.75, 0.9, w))
    assert new[0, 0, 0] == pytest.approx(0.5) and new[1, 1, 1] == pytest.approx(0.5)
    assert cf.updated(t, corr.Match(np.zeros(3), 0.9, 0.9, np.zeros((2, 2, 2)))) is t  # an empty window
    assert cf.accepts(corr.Match(np.zeros(3), cf.threshold, 0.9, w))  # the threshold itself is a measurement


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_peaks_suppress_a_cube_of_min_separation_about_each_peak(axis):
    """Along each axis, a lower peak within ``min_separation`` voxels of a higher one is not a peak
    of its own (on either side); one just beyond is; the response's own maximum comes first."""
    r = np.zeros((20, 20, 20))

    def at(offset):
        i = [10, 10, 10]
        i[axis] += offset
        return tuple(i)

    r[at(0)] = 1.0
    r[at(3)] = 0.9   # within 3: suppressed
    r[at(-3)] = 0.85  # within 3, on the low side: suppressed
    r[at(4)] = 0.8   # just beyond: a peak
    r[at(-7)] = 0.7  # far: a peak
    assert corr.peaks(r, 5, 3) == [at(0), at(4), at(-7)]
    assert corr.peaks(r, 2, 3) == [at(0), at(4)]  # k bounds the count
    assert corr.peaks(np.zeros((4, 4, 4)), 3, 1) == []  # nothing above 0: no peak


def test_subvoxel_peak_locates_a_drone_to_a_third_of_a_voxel():
    errors = []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        cf = corr.CorrelationFilter(voxel_m=0.1)
        start = np.array([10.0, 2.0, 5.0])
        template = cf.template(_quad(rng, start), start)
        shift = rng.uniform(-1, 1, 3)
        best = cf.search(template, _quad(rng, start + shift), start)[0]
        errors.append(np.linalg.norm(best.position - start - shift))
    assert max(errors) < 0.035  # on whole voxels alone it is up to ~0.08 m here
