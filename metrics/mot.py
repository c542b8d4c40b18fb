"""Multi-object tracking scores over 3-D centre distances: CLEAR MOT, identity (IDF1) and HOTA.

The definitions are those of TrackEval (Luiten et al.), which the tests use as the oracle, with the
similarity of a ground-truth object and a track taken from their centre distance ``d``::

    similarity = max(0, 1 - d / (2 * threshold_m))

so that TrackEval's default similarity threshold of 0.5 (CLEAR, identity) is a centre distance of
``threshold_m``, and HOTA's localisation thresholds ``alpha = 0.05 .. 0.95`` are distances of
``2 * threshold_m * (1 - alpha)``. Every function takes one sequence as per-frame id and position
arrays and returns counts, so that sequences combine by summing counts and recomputing ratios.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

#: HOTA's localisation thresholds (TrackEval's ``array_labels``).
HOTA_ALPHAS = np.arange(0.05, 0.99, 0.05)
EPS = np.finfo(float).eps


def similarity(gt_pos: np.ndarray, pred_pos: np.ndarray, threshold_m: float) -> np.ndarray:
    """(G, P) similarities in [0, 1] of ground-truth and predicted centres (G, 3), (P, 3), m."""
    if len(gt_pos) == 0 or len(pred_pos) == 0:
        return np.zeros((len(gt_pos), len(pred_pos)))
    d = np.linalg.norm(gt_pos[:, None, :] - pred_pos[None, :, :], axis=2)
    return np.maximum(0.0, 1.0 - d / (2.0 * threshold_m))


@dataclass(frozen=True)
class ClearMatches:
    """CLEAR MOT's per-frame matching of one sequence.

    ``pairs[t]`` is an int (K, 2) array of (ground-truth id, track id) matched in frame ``t`` and
    ``distance[t]`` their centre distances (K,), m. ``idsw`` counts the matches whose track id
    differs from the one that ground truth was last matched to (any number of frames earlier).
    """

    pairs: tuple[np.ndarray, ...]
    distance: tuple[np.ndarray, ...]
    idsw: int


def clear_matches(gt_ids: Sequence[np.ndarray], gt_pos: Sequence[np.ndarray],
                  pred_ids: Sequence[np.ndarray], pred_pos: Sequence[np.ndarray],
                  threshold_m: float) -> ClearMatches:
    """Match each frame, preferring to continue last frame's pairs, then closeness (TrackEval CLEAR)."""
    prev_frame: dict[int, int] = {}   # gt id -> track id matched in the previous frame
    last: dict[int, int] = {}         # gt id -> track id it was last matched to
    pairs, dists, idsw = [], [], 0
    for g_ids, g_pos, p_ids, p_pos in zip(gt_ids, gt_pos, pred_ids, pred_pos):
        sim = similarity(g_pos, p_pos, threshold_m)
        if sim.size == 0:
            pairs.append(np.zeros((0, 2), np.int64))
            dists.append(np.zeros(0))
            continue  # as TrackEval: an empty frame leaves last frame's pairs to be continued
        cont = np.array([[prev_frame.get(int(g)) == int(p) for p in p_ids] for g in g_ids])
        score = 1000.0 * cont + sim
        score[sim < 0.5 - EPS] = 0.0
        rows, cols = linear_sum_assignment(-score)
        keep = score[rows, cols] > EPS
        rows, cols = rows[keep], cols[keep]
        m = np.column_stack([g_ids[rows], p_ids[cols]]).astype(np.int64)
        for g, p in m:
            if int(g) in last and last[int(g)] != int(p):
                idsw += 1
            last[int(g)] = int(p)
        prev_frame = {int(g): int(p) for g, p in m}
        pairs.append(m)
        dists.append(2.0 * threshold_m * (1.0 - sim[rows, cols]))
    return ClearMatches(tuple(pairs), tuple(dists), idsw)


def identity_tp(gt_ids: Sequence[np.ndarray], gt_pos: Sequence[np.ndarray],
                pred_ids: Sequence[np.ndarray], pred_pos: Sequence[np.ndarray],
                threshold_m: float) -> int:
    """IDTP: frames matched within ``threshold_m`` under the best one-to-one map of ids (IDF1)."""
    gts = sorted({int(g) for ids in gt_ids for g in ids})
    prs = sorted({int(p) for ids in pred_ids for p in ids})
    if not gts or not prs:
        return 0
    gi, pi = {g: i for i, g in enumerate(gts)}, {p: i for i, p in enumerate(prs)}
    counts = np.zeros((len(gts), len(prs)))
    for g_ids, g_pos, p_ids, p_pos in zip(gt_ids, gt_pos, pred_ids, pred_pos):
        close = similarity(g_pos, p_pos, threshold_m) >= 0.5
        for r, c in zip(*np.nonzero(close)):
            counts[gi[int(g_ids[r])], pi[int(p_ids[c])]] += 1
    rows, cols = linear_sum_assignment(-counts)
    return int(counts[rows, cols].sum())


@dataclass(frozen=True)
class HotaCounts:
    """HOTA's sums for one sequence, one entry per alpha of :data:`HOTA_ALPHAS`.

    ``ass_sum`` is AssA times TP (so that sequences combine by summing); ``loc_sum`` the summed
    similarity of the matches.
    """

    tp: np.ndarray
    fn: np.ndarray
    fp: np.ndarray
    ass_sum: np.ndarray
    loc_sum: np.ndarray

    @staticmethod
    def combine(parts: Sequence["HotaCounts"]) -> "HotaCounts":
        return HotaCounts(*(np.sum([getattr(p, f) for p in parts], axis=0)
                            for f in ("tp", "fn", "fp", "ass_sum", "loc_sum")))

    def _det_a(self) -> np.ndarray:
        return self.tp / np.maximum(1, self.tp + self.fn + self.fp)

    def _ass_a(self) -> np.ndarray:
        return self.ass_sum / np.maximum(1, self.tp)

    def hota(self) -> float:
        """HOTA averaged over the alphas: sqrt(DetA · AssA) per alpha, then the mean."""
        return float(np.mean(np.sqrt(self._det_a() * self._ass_a())))

    def det_a(self) -> float:
        """Detection accuracy TP / (TP + FN + FP), mean over the alphas."""
        return float(np.mean(self._det_a()))

    def ass_a(self) -> float:
        """Association accuracy of the matches, mean over the alphas."""
        return float(np.mean(self._ass_a()))

    def loc_a(self) -> float:
        """Localisation accuracy, the mean similarity of the matches, mean over the alphas (as
        TrackEval: 1e-10 / 1e-10 = 1 where an alpha has no match)."""
        return float(np.mean(np.maximum(1e-10, self.loc_sum) / np.maximum(1e-10, self.tp)))


def hota_counts(gt_ids: Sequence[np.ndarray], gt_pos: Sequence[np.ndarray],
                pred_ids: Sequence[np.ndarray], pred_pos: Sequence[np.ndarray],
                threshold_m: float) -> HotaCounts:
    """HOTA's counts: matching by global alignment score times similarity, per frame."""
    n_a = len(HOTA_ALPHAS)
    gts = sorted({int(g) for ids in gt_ids for g in ids})
    prs = sorted({int(p) for ids in pred_ids for p in ids})
    gi, pi = {g: i for i, g in enumerate(gts)}, {p: i for i, p in enumerate(prs)}
    rows_of = [np.array([gi[int(g)] for g in ids], int) for ids in gt_ids]
    cols_of = [np.array([pi[int(p)] for p in ids], int) for ids in pred_ids]
    sims = [similarity(g, p, threshold_m) for g, p in zip(gt_pos, pred_pos)]
    n_gt, n_pr = sum(len(r) for r in rows_of), sum(len(c) for c in cols_of)
    if n_gt == 0 or n_pr == 0:
        z = np.zeros(n_a)
        return HotaCounts(z, np.full(n_a, float(n_gt)), np.full(n_a, float(n_pr)), z, z)

    # the global alignment of every (gt id, track id) pair, from soft per-frame overlaps
    potential = np.zeros((len(gts), len(prs)))
    gt_count, pr_count = np.zeros((len(gts), 1)), np.zeros((1, len(prs)))
    for r, c, sim in zip(rows_of, cols_of, sims):
        denom = sim.sum(0)[None, :] + sim.sum(1)[:, None] - sim
        soft = np.divide(sim, denom, out=np.zeros_like(sim), where=denom > EPS)
        potential[np.ix_(r, c)] += soft
        gt_count[r] += 1
        pr_count[0, c] += 1
    alignment = potential / (gt_count + pr_count - potential)

    tp, fn, fp, loc = (np.zeros(n_a) for _ in range(4))
    matches = np.zeros((n_a, len(gts), len(prs)))
    for r, c, sim in zip(rows_of, cols_of, sims):
        if sim.size == 0:
            fn += len(r)
            fp += len(c)
            continue
        mr, mc = linear_sum_assignment(-(alignment[np.ix_(r, c)] * sim))
        for a, alpha in enumerate(HOTA_ALPHAS):
            ok = sim[mr, mc] >= alpha - EPS
            k = int(ok.sum())
            tp[a] += k
            fn[a] += len(r) - k
            fp[a] += len(c) - k
            loc[a] += sim[mr[ok], mc[ok]].sum()
            matches[a, r[mr[ok]], c[mc[ok]]] += 1
    ass = matches / np.maximum(1, gt_count[None] + pr_count[None] - matches)
    ass_sum = (matches * ass).sum(axis=(1, 2))
    return HotaCounts(tp, fn, fp, ass_sum, loc)
