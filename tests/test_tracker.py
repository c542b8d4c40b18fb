"""The tracker on hand-made scenes: a drone through a canopy of leaves, two drones crossing, the
bookkeeping rules (gated assignment, m-of-n birth, bounded coasting)."""

from __future__ import annotations

import numpy as np
import pytest

from skyscan.methods.association import Lifecycle, gated_assignment
from skyscan.methods.correlation import CorrelationFilter, Match
from skyscan.methods.imm import IMMFilter
from skyscan.methods.kalman import NCVFilter
from skyscan.methods.tracker import Detected, NoMotion, Tracker
from skyscan.methods.ukf import UKFCoordinatedTurn

from test_correlation import _leaves, _quad

DT_NS = 100_000_000


def _canopy_pass(seed=0, frames=40, speed=4.0, hidden=range(14, 24)):
    """A drone flying +x at ``speed`` through a ball of leaves that hides it in ``hidden`` frames.

    Returns per frame (points, Detected, true position).
    """
    rng = np.random.default_rng(seed)
    canopy = _leaves(rng, [7.0 + 4.0, 0.3, 5.0], radius=1.6, n=6000)
    out = []
    for k in range(frames):
        pos = np.array([4.0 + speed * k * 0.1, 0.0, 5.0])
        parts, centers, scores, members = [canopy], [canopy.mean(0)], [0.05], [canopy]
        if k not in hidden:
            d = _quad(rng, pos)
            parts.append(d)
            centers.append(d.mean(0))
            scores.append(0.9)
            members.append(d)
        out.append((np.concatenate(parts), Detected(np.array(centers), np.array(scores),
                                                    tuple(members)), pos))
    return out


def _run(tracker, scene):
    tracker.reset()
    return [tracker.step(k * DT_NS, pts, det) for k, (pts, det, _) in enumerate(scene)]


def _ids_on_drone(results, scene, within=1.0):
    """Per frame: the ids of confirmed or coasting tracks within ``within`` m of the drone."""
    return [{t.track_id for t in tracks if t.status != "tentative"
             and np.linalg.norm(t.position - pos) < within}
            for tracks, (_, _, pos) in zip(results, scene)]


def _tracker(motion, **kw):
    return Tracker(motion, CorrelationFilter(), Lifecycle(3, 5, max_coast_s=1.5), **kw)


def test_kalman_tracker_gets_through_the_canopy_with_one_id():
    scene = _canopy_pass()
    on = _ids_on_drone(_run(_tracker(NCVFilter(accel_psd=1.0)), scene), scene)
    after_birth = on[2:]
    assert all(len(s) == 1 for s in after_birth)          # followed in every frame, hidden or not
    assert len(set().union(*after_birth)) == 1            # by one id


def test_correlation_only_tracker_is_left_behind_in_the_canopy():
    scene = _canopy_pass()
    results = _run(_tracker(NoMotion()), scene)
    on = _ids_on_drone(results, scene)
    assert all(len(s) == 1 for s in on[2:14])             # it follows the visible drone
    assert sum(len(s) == 0 for s in on[14:24]) >= 7       # but not through the hidden frames
    before, after = set().union(*on[2:14]), set().union(*on[26:])
    assert after and not (before & after)                  # the drone is picked up again by a new id


@pytest.mark.parametrize("motion", [UKFCoordinatedTurn(), IMMFilter()], ids=["ukf", "imm"])
def test_maneuver_aware_trackers_also_get_through(motion):
    scene = _canopy_pass(seed=3)
    on = _ids_on_drone(_run(_tracker(motion), scene), scene)
    # their looser motion models drift in the hidden frames, but the same id picks the drone up
    assert all(len(s) == 1 for s in on[2:14] + on[26:]) and len(set().union(*on[2:])) == 1


def test_tracks_are_born_tentative_and_confirmed_after_m_of_n_hits():
    scene = _canopy_pass(frames=6, hidden=())
    results = _run(_tracker(NCVFilter()), scene)
    assert [t.status for t in results[0]] == ["tentative"]
    assert [t.status for t in results[1]] == ["tentative"]
    assert [t.status for t in results[2]] == ["confirmed"]  # 3 of 5
    for tracks in results:
        for t in tracks:
            assert t.covariance.shape == (6, 6) and np.all(np.linalg.eigvalsh(t.covariance) >= -1e-9)


def test_a_coasting_track_is_dropped_after_max_coast_s():
    scene = _canopy_pass(frames=40, hidden=range(10, 40))
    tr = Tracker(NCVFilter(), CorrelationFilter(), Lifecycle(3, 5, max_coast_s=0.5))
    results = _run(tr, scene)
    # last measured in frame 9; coasting in frames 10..14 (0.5 s), gone from frame 15
    assert [t.status for t in results[14]] == ["coasting"]
    assert results[15] == ()


def test_low_scores_start_no_tracks():
    scene = _canopy_pass(frames=8, hidden=range(8))  # only the leaves, score 0.05
    assert all(r == () for r in _run(_tracker(NCVFilter()), scene))


def test_two_crossing_drones_keep_their_ids():
    rng = np.random.default_rng(5)
    frames = []
    for k in range(30):
        a = np.array([-6.0 + 0.4 * k, 0.0, 5.0])
        b = np.array([0.0, -6.0 + 0.4 * k, 6.2])
        qa, qb = _quad(rng, a), _quad(rng, b)
        det = Detected(np.array([qa.mean(0), qb.mean(0)]), np.array([0.9, 0.9]), (qa, qb))
        frames.append((np.concatenate([qa, qb]), det, (a, b)))
    tr = _tracker(NCVFilter(accel_psd=1.0))
    tr.reset()
    ids_a, ids_b = set(), set()
    for k, (pts, det, (a, b)) in enumerate(frames):
        tracks = [t for t in tr.step(k * DT_NS, pts, det) if t.status != "tentative"]
        ids_a |= {t.track_id for t in tracks if np.linalg.norm(t.position - a) < 0.6}
        ids_b |= {t.track_id for t in tracks if np.linalg.norm(t.position - b) < 0.6}
    assert len(ids_a) == 1 and len(ids_b) == 1 and ids_a != ids_b


def test_gated_assignment_by_hand():
    cost = np.array([[1.0, 2.0, np.inf],
                     [0.5, 9.0, 3.0]])
    pairs, rows, cols = gated_assignment(cost, gate=5.0)
    assert sorted(pairs) == [(0, 1), (1, 0)] and rows == [] and cols == [2]
    # the cheapest pair (1, 0) blocks row 0's only allowed pair when the gate is tight
    pairs, rows, cols = gated_assignment(np.array([[1.0, 9.0], [0.5, 9.0]]), gate=5.0)
    assert pairs == [(1, 0)] and rows == [0] and cols == [1]
    # more pairs beat a cheaper single pair
    pairs, _, _ = gated_assignment(np.array([[1.0, 4.0], [0.1, np.inf]]), gate=5.0)
    assert sorted(pairs) == [(0, 1), (1, 0)]
    assert gated_assignment(np.zeros((0, 3)), 1.0) == ([], [], [0, 1, 2])
    assert gated_assignment(np.array([[5.0]]), gate=5.0)[0] == [(0, 0)]  # the gate itself is allowed
    # the cheapest allowed pair (1, 0) would cost row 0 its only allowed pair: two matches beat one
    pairs, rows, cols = gated_assignment(np.array([[10.0, np.inf], [1.0, 10.0]]), gate=20.0)
    assert sorted(pairs) == [(0, 0), (1, 1)] and rows == [] and cols == []


def test_lifecycle_rules_by_hand():
    lc = Lifecycle(confirm_hits=2, confirm_window=3, max_coast_s=1.0)
    assert lc.confirms([True, False, True]) and not lc.confirms([True, False])
    assert lc.drops_tentative([False, False]) and not lc.drops_tentative([True, False])
    assert lc.drops_coasting(1.01) and not lc.drops_coasting(1.0)
    # past its window a track counts only the hits inside it: 1 of 2 there, however many come later
    assert lc.drops_tentative([True, False, False]) and lc.drops_tentative([True, False, False, True, True])
    assert not lc.confirms([True, False, False, True, True])
    assert not lc.drops_tentative([True, False, True, False])
    with pytest.raises(ValueError, match="confirm_hits"):
        Lifecycle(confirm_hits=4, confirm_window=3)
    assert Lifecycle(max_coast_s=0.0).drops_coasting(0.1)  # no coasting at all is a valid choice
    assert Lifecycle(3, 3).confirms([True] * 3) and Lifecycle(1, 1).confirms([True])  # m = n, and 1 of 1
    with pytest.raises(ValueError, match="confirm_hits"):
        Lifecycle(confirm_hits=0, confirm_window=3)
    with pytest.raises(ValueError, match="max_coast_s must be >= 0"):
        Lifecycle(max_coast_s=-0.1)


def test_frames_out_of_order_are_refused():
    scene = _canopy_pass(frames=2)
    tr = _tracker(NCVFilter())
    tr.step(DT_NS, scene[0][0], scene[0][1])
    with pytest.raises(ValueError, match="time order"):
        tr.step(DT_NS, scene[1][0], scene[1][1])


def test_a_lookalike_outside_the_gate_is_not_taken():
    # drone A flies +x and vanishes at frame 10; an identical drone B appears 1 m beside where A
    # would be: inside the search region, outside the gate of A's track
    rng = np.random.default_rng(7)
    tr = _tracker(NCVFilter(accel_psd=1.0))
    tr.reset()
    for k in range(12):
        a = np.array([4.0 + 0.4 * k, 0.0, 5.0])
        q = _quad(rng, a if k < 10 else a + [0.0, 1.0, 0.0])
        score = 0.9 if k < 10 else 0.1  # B is no detection either, only a correlation lookalike
        tracks = tr.step(k * DT_NS, q, Detected(q.mean(0)[None], np.array([score]), (q,)))
        if k >= 10:  # (as it coasts its gate widens, and two frames later it would take B)
            assert [t.status for t in tracks] == ["coasting"]
            assert abs(tracks[0].position[1]) < 0.3


def _one_drone(rng, pos, offsets):
    """World points of one drone at ``pos`` and a detection at its centroid plus each offset."""
    d = _quad(rng, pos)
    c = d.mean(0)
    return d, Detected(np.array([c + o for o in offsets]), np.full(len(offsets), 0.9),
                       tuple(d for _ in offsets))


@pytest.mark.parametrize("sigma", [0.15, 0.3])
def test_a_new_track_starts_at_its_detection_with_the_measurement_noise(sigma):
    """Birth: the position measured, with covariance sigma^2 per axis; velocity 0 with the
    filter's initial speed spread (NCV: 5 m/s per axis)."""
    pts, det = _one_drone(np.random.default_rng(1), [8.0, 0.0, 5.0], [np.zeros(3)])
    tr = Tracker(NCVFilter(init_speed_sigma=5.0), CorrelationFilter(), Lifecycle(3, 5),
                 measurement_sigma_m=sigma)
    (t,) = tr.step(0, pts, det)
    assert t.status == "tentative" and t.track_id == 1 and t.score == pytest.approx(0.9)
    np.testing.assert_array_equal(t.position, det.centers[0])
    np.testing.assert_array_equal(t.velocity, np.zeros(3))
    np.testing.assert_allclose(t.covariance, np.diag([sigma ** 2] * 3 + [25.0] * 3), rtol=1e-12)


def test_the_no_motion_model_reports_its_fixed_spreads():
    """The correlation-only ablation: position spread position_sigma_m, velocity 0 with spread
    velocity_sigma, whatever the measurement noise; predicting leaves the state as it is."""
    nm = NoMotion(position_sigma_m=0.2, velocity_sigma=3.0)
    s = nm.initiate(np.array([1.0, 2.0, 3.0]), np.eye(3) * 0.01)
    np.testing.assert_allclose(s.P, np.diag([0.04] * 3 + [9.0] * 3), rtol=1e-12)
    np.testing.assert_array_equal(s.x, [1, 2, 3, 0, 0, 0])
    assert nm.predict(s, 0.5) is s
    moved, _ = nm.update(s, np.array([1.5, 2.0, 3.0]), np.eye(3) * 0.01)
    np.testing.assert_array_equal(moved.x, [1.5, 2, 3, 0, 0, 0])  # it jumps to the match


def test_two_confirmed_tracks_on_one_drone_become_the_older_one():
    """Two detections 0.3 m apart on one drone (a split cluster) start two tracks; both confirm at
    frame 2 (3 of 5), closer than merge_m (0.6 m): the younger is dropped, the older id stays."""
    rng = np.random.default_rng(2)
    tr = _tracker(NCVFilter())
    out = []
    for k in range(4):
        pts, det = _one_drone(rng, [8.0, 0.0, 5.0], [np.zeros(3), np.array([0.3, 0.0, 0.0])])
        out.append(tr.step(k * DT_NS, pts, det))
    assert [(t.track_id, t.status) for t in out[1]] == [(1, "tentative"), (2, "tentative")]
    assert [(t.track_id, t.status) for t in out[2]] == [(1, "confirmed")]
    assert [t.track_id for t in out[3] if t.status != "tentative"] == [1]


@pytest.mark.parametrize("motion", [NCVFilter(), NoMotion()], ids=["kalman", "correlation-only"])
def test_the_correlation_filter_alone_keeps_a_track_measured_on_the_drone(motion):
    """The paper's observation model: once a track is confirmed, the voxel correlation of its
    template measures it in every frame, detector or not. Here the detector scores the drone 0.9
    for 4 frames, then 0.1 (below the threshold: as a misclassified drone) while its points stay
    in view: the track stays measured ("confirmed", not coasting) on the drone, scored by the
    match's similarity."""
    rng = np.random.default_rng(4)
    tr = _tracker(motion)
    for k in range(16):
        pos = np.array([4.0 + 0.4 * k, 0.0, 5.0])  # 4 m/s at 10 Hz
        d = _quad(rng, pos)
        det = Detected(d.mean(0)[None], np.array([0.9 if k < 4 else 0.1]), (d,))
        tracks = tr.step(k * DT_NS, d, det)
        if k >= 5:
            (t,) = tracks
            assert t.status == "confirmed" and t.track_id == 1, k
            assert np.linalg.norm(t.position - pos) < 0.3, k
            assert tr.correlation.threshold <= t.score <= 1.0, k


class _ScriptedSearch(CorrelationFilter):
    """The real filter but for its search: each template finds the given (position, similarity)
    pairs wherever it looks, so that a test sets what the assignment weighs."""

    def __init__(self, found: dict, **kw):
        super().__init__(**kw)
        self.found = found

    def search(self, template, points, centre):
        return [Match(np.asarray(p, float), s, s, np.zeros_like(template))
                for p, s in self.found[int(template.flat[0])]]


def test_a_match_s_similarity_weighs_against_its_distance_in_the_assignment():
    """Two confirmed tracks, A at x = 0 and B at x = 1 m, and two measurements, z1 at 0.8 m and z2
    at 0.1 m (0.7 m apart: not merged). With sigma 0.5 m a new track's innovation covariance is
    2 sigma^2 I = 0.5 I, so d2 = 2 |dx|^2: A-z1 1.28, A-z2 0.02, B-z1 0.08, B-z2 1.62. By distance
    alone A takes z2 and B z1 (0.10 against 2.90). A's template looks like z1 (similarity 0.95)
    and not z2 (0.6), B's the other way round; with weight 10 the costs are 1.28 + 0.5 + 1.62 + 0.5
    = 3.90 for A-z1, B-z2 against 0.02 + 4 + 0.08 + 4 = 8.10: the shapes win."""
    from skyscan.methods.tracker import _Track

    z1, z2 = (0.8, 0.0, 5.0), (0.1, 0.0, 5.0)
    found = {1: [(z1, 0.95), (z2, 0.6)], 2: [(z1, 0.6), (z2, 0.95)]}

    def assigned(weight, found=found):
        tr = Tracker(NCVFilter(), _ScriptedSearch(found, threshold=0.5), Lifecycle(3, 5),
                     measurement_sigma_m=0.5, similarity_weight=weight)
        tracks = []
        for k, x in ((1, 0.0), (2, 1.0)):
            template = np.full(tr.correlation.template_shape, float(k), np.float32)
            tracks.append(_Track(k, tr.motion.initiate(np.array([x, 0.0, 5.0]), tr._R), template,
                                 [True] * 3, 0, confirmed=True, measured=False))
        tr._correlate(tracks, np.zeros((1, 3)))
        assert [t.track_id for t in tracks if not t.measured] == [k for k in (1, 2) if not found[k]]
        # each track's score is the similarity of the match it took; the update halves the way to
        # it (prior and measurement covariances are both R: the gain is 1/2)
        return {t.track_id: (t.score, round(float(t.state.x[0]), 9)) for t in tracks}

    assert assigned(10.0) == {1: (0.95, 0.4), 2: (0.95, 0.55)}  # A to z1, B to z2
    assert assigned(0.0) == {1: (0.6, 0.05), 2: (0.6, 0.9)}  # distance alone: A to z2, B to z1
    # a weaker match of A 5 cm from z1 comes first: it is the same measurement (within merge_m),
    # and A's better match to it is the one weighed and taken
    twice = {**found, 1: [((0.75, 0.0, 5.0), 0.7)] + found[1]}
    assert assigned(10.0, twice) == {1: (0.95, 0.4), 2: (0.95, 0.55)}
    # within the distance gate (d2 = 2 * 2.1^2 = 8.82 <= 11.34) a weak match still counts, though
    # its cost, 8.82 + 10 * 0.4 = 12.82, is past the gate of distance alone
    far = {1: [((2.1, 0.0, 5.0), 0.6)], 2: []}
    assert assigned(10.0, far) == {1: (0.6, 1.05), 2: (0.0, 1.0)}
