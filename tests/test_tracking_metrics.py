"""Tracking metrics: MOTA, IDF1 and HOTA against TrackEval; continuity measures derived by hand."""

from __future__ import annotations

import numpy as np
import pytest
from trackeval.metrics import CLEAR, HOTA, Identity

from skyscan.metrics import mot
from skyscan.metrics.tracking import TrackingFrame, evaluate_sequence, summarize

DT_NS = 100_000_000


def _frame(t, gt, pred, hidden=()):
    """gt, pred: {id: (x, y, z)}; hidden: gt ids hidden in this frame."""
    g_ids = np.array(sorted(gt), np.int64)
    p_ids = np.array(sorted(pred), np.int64)
    return TrackingFrame(
        t, g_ids, np.array([gt[i] for i in g_ids], float).reshape(-1, 3),
        np.array([i in hidden for i in g_ids], bool), p_ids,
        np.array([pred[i] for i in p_ids], float).reshape(-1, 3))


def _trackeval(frames, threshold_m=1.0):
    """TrackEval's CLEAR, Identity and HOTA on the same similarities."""
    gts = sorted({int(g) for f in frames for g in f.gt_ids})
    prs = sorted({int(p) for f in frames for p in f.pred_ids})
    data = {
        "num_timesteps": len(frames), "num_gt_ids": len(gts), "num_tracker_ids": len(prs),
        "num_gt_dets": sum(len(f.gt_ids) for f in frames),
        "num_tracker_dets": sum(len(f.pred_ids) for f in frames),
        "gt_ids": [np.array([gts.index(int(g)) for g in f.gt_ids], int) for f in frames],
        "tracker_ids": [np.array([prs.index(int(p)) for p in f.pred_ids], int) for f in frames],
        "similarity_scores": [mot.similarity(f.gt_positions, f.pred_positions, threshold_m)
                              for f in frames],
    }
    quiet = {"PRINT_CONFIG": False}
    out = {}
    for metric in (CLEAR(quiet), Identity(quiet), HOTA(quiet)):
        out.update(metric.eval_sequence(data))
    return out


def _random_sequence(rng, n_frames=40, n_gt=3):
    """Drones on noisy lines; tracks that follow them with noise, swaps, drop-outs and clutter."""
    frames = []
    start = rng.uniform(-10, 10, (n_gt, 3))
    vel = rng.uniform(-1, 1, (n_gt, 3))
    owner = {g: g + 10 for g in range(n_gt)}
    next_id = 100
    for k in range(n_frames):
        gt = {g + 1: tuple(start[g] + vel[g] * k * 0.1) for g in range(n_gt)}
        pred = {}
        if rng.random() < 0.1:  # an id swap between two drones
            a, b = rng.choice(n_gt, 2, replace=False)
            owner[a], owner[b] = owner[b], owner[a]
        if rng.random() < 0.05:  # a track is replaced by a new id
            g = int(rng.integers(n_gt))
            owner[g] = next_id
            next_id += 1
        for g in range(n_gt):
            if rng.random() < 0.8:
                pred[owner[g]] = tuple(np.array(gt[g + 1]) + rng.normal(0, 0.5, 3))
        if rng.random() < 0.3:  # clutter
            pred[int(rng.integers(500, 505))] = tuple(rng.uniform(-10, 10, 3))
        if rng.random() < 0.5:  # a decoy close to a drone: the matching has to choose
            g = int(rng.integers(n_gt))
            pred[int(rng.integers(600, 603))] = tuple(np.array(gt[g + 1]) + rng.normal(0, 0.4, 3))
        hidden = {g + 1 for g in range(n_gt) if rng.random() < 0.2}
        frames.append(_frame(k * DT_NS, gt, pred, hidden))
    return frames


@pytest.mark.parametrize("seed", range(4))
def test_mota_idf1_hota_match_trackeval(seed):
    frames = _random_sequence(np.random.default_rng(seed))
    ours = summarize(evaluate_sequence(frames))
    ref = _trackeval(frames)
    assert ours["mota"] == pytest.approx(ref["MOTA"])
    assert ours["id_switches"] == ref["IDSW"]
    assert ours["idf1"] == pytest.approx(ref["IDF1"])
    assert ours["hota"] == pytest.approx(float(np.mean(ref["HOTA"])))
    for part in ("DetA", "AssA", "LocA"):
        assert ours[f"hota_{part.lower()[:3]}_a"] == pytest.approx(float(np.mean(ref[part])))
    # TrackEval's MOTP is a mean similarity; ours is the mean distance it stands for
    assert 1 - ours["motp_m"] / 2.0 == pytest.approx(ref["MOTP"])
    if all(len(f.pred_ids) for f in frames):
        # TrackEval skips a frame without tracks when it counts interruptions; we count it
        assert ours["fragmentations"] == ref["Frag"]


def test_sequences_combine_like_trackeval():
    rng = np.random.default_rng(9)
    seqs = [_random_sequence(rng, n_frames=20) for _ in range(3)]
    ours = summarize([evaluate_sequence(s) for s in seqs])
    refs = [_trackeval(s) for s in seqs]
    hota = HOTA({"PRINT_CONFIG": False}).combine_sequences(
        {i: {k: r[k] for k in r if k in HOTA({"PRINT_CONFIG": False}).fields} for i, r in enumerate(refs)})
    clear = CLEAR({"PRINT_CONFIG": False}).combine_sequences(
        {i: {k: r[k] for k in r if k in CLEAR({"PRINT_CONFIG": False}).fields} for i, r in enumerate(refs)})
    assert ours["hota"] == pytest.approx(float(np.mean(hota["HOTA"])))
    for part in ("DetA", "AssA", "LocA"):
        assert ours[f"hota_{part.lower()[:3]}_a"] == pytest.approx(float(np.mean(hota[part])))
    assert ours["mota"] == pytest.approx(clear["MOTA"])


def _line(k):
    return (float(k), 0.0, 5.0)


def test_a_track_that_drops_for_three_hidden_frames():
    frames = []
    for k in range(10):
        pred = {} if 4 <= k <= 6 else {7: (k + 0.3, 0.0, 5.0)}
        frames.append(_frame(k * DT_NS, {1: _line(k)}, pred, hidden={1} if 4 <= k <= 6 else ()))
    m = summarize(evaluate_sequence(frames))
    assert m["coverage"] == pytest.approx(0.7)
    assert m["longest_gap_s"] == pytest.approx(0.3)
    assert m["mean_tid_s"] == 0.0
    assert m["fragmentations"] == 1 and m["id_switches"] == 0
    assert m["occlusions"] == 1 and m["same_id_after_occlusion"] == 1.0
    assert m["rmse_m"] == pytest.approx(0.3)
    assert m["mota"] == pytest.approx(0.7)  # 7 TP, 3 FN, no FP


def test_a_track_stuck_in_the_canopy_loses_the_drone_and_a_new_id_takes_over():
    frames = []
    for k in range(10):
        if k < 4:
            pred = {3: _line(k)}
        elif k < 7:
            pred = {3: _line(3)}            # stuck where it last matched
        else:
            pred = {3: _line(3), 4: _line(k)}  # a new track picks the drone up
        frames.append(_frame(k * DT_NS, {1: _line(k)}, pred, hidden={1} if 4 <= k <= 5 else ()))
    m = summarize(evaluate_sequence(frames))
    # frames 0-3 matched to 3 (frame 4: the stuck track is 1 m off - still within the threshold)
    assert m["coverage"] == pytest.approx(0.8)
    assert m["longest_gap_s"] == pytest.approx(0.2)
    assert m["id_switches"] == 1
    assert m["occlusions"] == 1 and m["same_id_after_occlusion"] == 0.0


def test_clear_keeps_a_match_that_continues_over_a_closer_newcomer():
    frames = [_frame(0, {1: _line(0)}, {1: _line(0)}),
              _frame(DT_NS, {1: _line(1)}, {1: (1.8, 0.0, 5.0), 2: (1.1, 0.0, 5.0)})]
    m = summarize(evaluate_sequence(frames))
    assert m["id_switches"] == 0
    assert m["mota"] == pytest.approx((2 - 1 - 0) / 2)
    assert m["motp_m"] == pytest.approx(0.4)


def test_an_id_swap_at_a_crossing():
    frames = []
    for k in range(10):
        a, b = (float(k), 0.0, 5.0), (float(k), 4.0, 5.0)
        pred = {1: a, 2: b} if k < 5 else {1: b, 2: a}
        frames.append(_frame(k * DT_NS, {1: a, 2: b}, pred))
    m = summarize(evaluate_sequence(frames))
    assert m["id_switches"] == 2
    assert m["mota"] == pytest.approx((20 - 0 - 2) / 20)
    assert m["idf1"] == pytest.approx(2 * 10 / 40)
    assert m["coverage"] == pytest.approx(1.0) and m["longest_gap_s"] == 0.0


def test_a_late_start_is_timed_by_the_real_timestamps():
    times_ms = [0, 100, 250, 300, 400, 500]
    frames = [_frame(t * 1_000_000, {1: _line(k)}, {5: _line(k)} if k >= 3 else {})
              for k, t in enumerate(times_ms)]
    m = summarize(evaluate_sequence(frames))
    assert m["mean_tid_s"] == pytest.approx(0.3)
    # matched frames 3, 4, 5 last 0.1, 0.1 and the median interval (0.1) of 0.6 s in all
    assert m["coverage"] == pytest.approx(0.3 / 0.6)


def test_a_drone_never_tracked_has_its_whole_time_as_gap_and_tid():
    frames = [_frame(k * DT_NS, {1: _line(k)}, {2: (50.0, 0, 0)}) for k in range(5)]
    m = summarize(evaluate_sequence(frames))
    assert m["coverage"] == 0.0
    assert m["longest_gap_s"] == pytest.approx(0.5) and m["mean_tid_s"] == pytest.approx(0.5)
    assert np.isnan(m["rmse_m"]) and m["mota"] == pytest.approx(-1.0)
    assert m["fragmentations"] == 0 and m["occlusions"] == 0  # nothing to fragment, nothing kept



def test_an_occlusion_entered_untracked_is_not_counted():
    """Tracked at frames 0-1, lost while still visible at frame 2, hidden at frame 3, tracked
    again after: there was no id to keep going into the occlusion."""
    frames = [_frame(k * DT_NS, {1: _line(k)}, {} if k in (2, 3) else {5: _line(k)},
                     hidden={1} if k == 3 else ()) for k in range(6)]
    m = summarize(evaluate_sequence(frames))
    assert m["fragmentations"] == 1
    assert m["occlusions"] == 0 and np.isnan(m["same_id_after_occlusion"])
    # nor one that lasts to the end of the sequence: there is no after to judge
    frames = [_frame(k * DT_NS, {1: _line(k)}, {} if k >= 3 else {5: _line(k)},
                     hidden={1} if k >= 3 else ()) for k in range(5)]
    assert summarize(evaluate_sequence(frames))["occlusions"] == 0


def test_same_id_after_an_occlusion_compares_with_the_id_just_before_it():
    """The drone is handed from track 8 to track 9 at frame 3, hidden at frames 4-5, and track 9
    has it again after: the id it went in with is kept (an occlusion kept), though not 8's."""
    frames = []
    for k in range(8):
        pred = {} if k in (4, 5) else {8 if k < 3 else 9: (k + 0.2, 0.0, 5.0)}
        frames.append(_frame(k * DT_NS, {1: _line(k)}, pred, hidden={1} if k in (4, 5) else ()))
    m = summarize(evaluate_sequence(frames))
    assert m["id_switches"] == 1 and m["fragmentations"] == 1
    assert m["occlusions"] == 1 and m["same_id_after_occlusion"] == 1.0


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="unique"):
        TrackingFrame(0, np.array([1, 1]), np.zeros((2, 3)), np.zeros(2, bool),
                      np.zeros(0, np.int64), np.zeros((0, 3)))
    frames = [_frame(0, {1: _line(0)}, {}), _frame(0, {1: _line(1)}, {})]
    with pytest.raises(ValueError, match="increase"):
        evaluate_sequence(frames)


def _agrees_with_trackeval(frames, threshold_m=1.0):
    ours = summarize(evaluate_sequence(frames, threshold_m))
    ref = _trackeval(frames, threshold_m)
    assert ours["mota"] == pytest.approx(ref["MOTA"]) and ours["idf1"] == pytest.approx(ref["IDF1"])
    for ref_name, name in (("HOTA", "hota"), ("DetA", "hota_det_a"), ("AssA", "hota_ass_a"), ("LocA", "hota_loc_a")):
        assert ours[name] == pytest.approx(float(np.mean(ref[ref_name]))), name
    return ours


def test_matches_exactly_at_the_threshold_count_as_trackeval_counts_them():
    """A track exactly 1 m off (similarity 0.5: CLEAR's and IDF1's threshold, and HOTA's alpha
    0.5) is a match, as in TrackEval; 1.5 m off is a miss and a false track."""
    offsets = [1.0, 0.5, 1.0, 0.0, 1.5, 1.0]
    frames = [_frame(k * DT_NS, {1: _line(k)}, {4: (k + off, 0.0, 5.0)}) for k, off in enumerate(offsets)]
    ours = _agrees_with_trackeval(frames)
    assert ours["mota"] == pytest.approx((5 - 1) / 6) and ours["idf1"] == pytest.approx(2 * 5 / 12)
    assert ours["motp_m"] == pytest.approx((1.0 + 0.5 + 1.0 + 0.0 + 1.0) / 5)


def test_a_wider_threshold_scales_the_similarity():
    """similarity = max(0, 1 - d / (2 threshold)): at a 2 m threshold a track 1.5 m off is a match
    (similarity 0.625) and its distance is reported as it is."""
    sim = mot.similarity(np.zeros((1, 3)), np.array([[1.5, 0.0, 0.0], [3.0, 0.0, 0.0], [5.0, 0.0, 0.0]]), 2.0)
    np.testing.assert_allclose(sim, [[0.625, 0.25, 0.0]])
    frames = [_frame(k * DT_NS, {1: _line(k)}, {4: (k + 1.5, 0.0, 5.0)}) for k in range(4)]
    wide = _agrees_with_trackeval(frames, threshold_m=2.0)
    assert wide["mota"] == 1.0 and wide["motp_m"] == pytest.approx(1.5) and wide["idf1"] == 1.0
    assert summarize(evaluate_sequence(frames))["mota"] == -1.0  # at 1 m: 4 misses, 4 false tracks


def test_one_detection_in_all_and_no_tracks_at_all_agree_with_trackeval():
    one = [_frame(0, {1: _line(0)}, {4: _line(0)}), _frame(DT_NS, {}, {})]
    assert _agrees_with_trackeval(one)["hota"] == pytest.approx(1.0)
    none = [_frame(k * DT_NS, {1: _line(k)}, {}) for k in range(3)]
    m = _agrees_with_trackeval(none)
    assert m["idf1"] == 0.0 and m["hota"] == 0.0 and m["mota"] == 0.0


def test_frames_with_only_tracks_or_only_drones_agree_with_trackeval():
    """Frames where the drone is gone but a track is reported (false positives only), and frames
    where a drone is there and no track (misses only): no match is possible in either."""
    frames = []
    for k in range(8):
        gt = {} if k in (2, 3) else {1: _line(k)}
        pred = {} if k in (5, 6) else {4: (k + 0.3, 0.0, 5.0)}
        frames.append(_frame(k * DT_NS, gt, pred))
    m = _agrees_with_trackeval(frames)
    assert m["mota"] == pytest.approx((4 - 2) / 6)  # 4 TP, 2 FP (frames 2-3), 2 FN (frames 5-6)


def _dropping(hidden_frames=range(4, 7)):
    """A drone tracked by id 7, lost while hidden (``hidden_frames``), found again by id 7."""
    return [_frame(k * DT_NS, {1: _line(k)}, {} if k in hidden_frames else {7: (k + 0.3, 0.0, 5.0)},
                   hidden={1} if k in hidden_frames else ()) for k in range(10)]


def _stuck():
    """The canopy case: id 3 stays where it lost the drone, id 4 finds it again."""
    frames = []
    for k in range(10):
        pred = {3: _line(k)} if k < 4 else {3: _line(3)} if k < 7 else {3: _line(3), 4: _line(k)}
        frames.append(_frame(k * DT_NS, {1: _line(k)}, pred, hidden={1} if 4 <= k <= 5 else ()))
    return frames


def test_sequences_sum_their_counts_before_the_ratios():
    """Summarising several sequences adds their counts first (an empty sum changes nothing), then
    divides: coverage (0.7 + 0.8 + 0) s of 1 + 1 + 0.5 s; one of two occlusions kept (the untracked
    drone has none); the longest gaps 0.3, 0.2 and 0.5 s."""
    a, b = evaluate_sequence(_dropping()), evaluate_sequence(_stuck())
    never = evaluate_sequence([_frame(k * DT_NS, {1: _line(k)}, {2: (50.0, 0, 0)}) for k in range(5)])
    alone = summarize(a)
    assert summarize([a]) == pytest.approx(alone, nan_ok=True)
    m = summarize([a, b, never])
    assert m["coverage"] == pytest.approx(1.5 / 2.5)
    assert m["occlusions"] == 2 and m["same_id_after_occlusion"] == pytest.approx(0.5)
    assert m["longest_gap_s"] == pytest.approx(0.5) and m["mean_longest_gap_s"] == pytest.approx(1.0 / 3)
    assert m["mean_tid_s"] == pytest.approx(0.5 / 3)
    assert m["fragmentations"] == 2 and m["id_switches"] == 1


def test_an_occlusion_from_the_second_frame_is_counted():
    m = summarize(evaluate_sequence(_dropping(hidden_frames=(1, 2))))
    assert m["occlusions"] == 1 and m["same_id_after_occlusion"] == 1.0 and m["fragmentations"] == 1
    # two occlusions one visible frame apart are two
    m = summarize(evaluate_sequence(_dropping(hidden_frames=(2, 3, 5))))
    assert m["occlusions"] == 2 and m["same_id_after_occlusion"] == 1.0 and m["fragmentations"] == 2


def test_frames_and_thresholds_out_of_shape_are_refused():
    with pytest.raises(ValueError, match="gt_positions must be"):
        TrackingFrame(0, np.array([1]), np.zeros((1, 2)), np.zeros(1, bool), np.zeros(0, np.int64), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="pred_positions must be"):
        TrackingFrame(0, np.array([1]), np.zeros((1, 3)), np.zeros(1, bool), np.array([2]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="threshold_m must be > 0, got 0"):
        evaluate_sequence(_dropping(), threshold_m=0)
