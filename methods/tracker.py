"""The tracker: a motion model with the correlation filter as its observation model (paper, sec. 5).

One step per frame, online::

    predict every track to the frame's time (its motion model)
    confirmed tracks: search for their template around where they are expected (correlation)
    assign the accepted matches to tracks (gated, least cost)       -> update, or coast
    coasting and tentative tracks: assign the frame's drone detections (gated) -> update
    unexplained drone detections start tentative tracks
    confirm, drop and merge tracks by the lifecycle rules

The motion model is a filter with ``initiate / predict / update / innovation / kinematics``
(:class:`~.kalman.NCVFilter`, :class:`~.ukf.UKFCoordinatedTurn`, :class:`~.imm.IMMFilter`), or
:class:`NoMotion` for the paper's correlation-only ablation: a track that stays where it was last
matched, so that the search is around its last position.

Everything is in the world frame: points, detection centres, templates, states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from skyscan.results import TrackState

from .association import IdSource, Lifecycle, gated_assignment
from .correlation import CorrelationFilter, Match
from .kalman import Gaussian, Innovation, innovation

#: 99 % gate of the squared Mahalanobis distance of a 3-D position (chi-square, 3 degrees of freedom).
CHI2_3_99 = 11.345


@dataclass(frozen=True)
class NoMotion:
    """The correlation-only ablation's "motion model": the drone stays where it was last matched.

    Its position uncertainty is ``position_sigma_m`` per axis, chosen so that its gate is about the
    correlation search region; it has no velocity (reported as 0 with a large variance).
    """

    position_sigma_m: float = 0.35
    velocity_sigma: float = 10.0

    def initiate(self, z: np.ndarray, R: np.ndarray) -> Gaussian:
        P = np.zeros((6, 6))
        P[:3, :3] = np.eye(3) * self.position_sigma_m ** 2
        P[3:, 3:] = np.eye(3) * self.velocity_sigma ** 2
        return Gaussian(np.concatenate([np.asarray(z, float), np.zeros(3)]), P)

    def predict(self, state: Gaussian, dt: float) -> Gaussian:
        return state

    def update(self, state: Gaussian, z: np.ndarray, R: np.ndarray) -> tuple[Gaussian, Innovation]:
        return self.initiate(z, R), innovation(state, z, R)

    def innovation(self, state: Gaussian, z: np.ndarray, R: np.ndarray) -> Innovation:
        return innovation(state, z, R)

    def kinematics(self, state: Gaussian) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return state.x[:3].copy(), state.x[3:6].copy(), state.P[:6, :6].copy()


@dataclass(eq=False)
class _Track:
    """A track's working state inside the tracker (mutable, private)."""

    track_id: int
    state: Any
    template: np.ndarray
    hits: list[bool]
    last_update_ns: int
    confirmed: bool = False
    measured: bool = True
    score: float = 0.0


@dataclass(frozen=True)
class Detected:
    """The frame's drone detections for the tracker, world frame.

    ``centers`` float (M, 3) m, ``scores`` float (M,) drone scores, ``points`` a list of M arrays
    (K_i, 3) m: each detection's points (its template at birth).
    """

    centers: np.ndarray
    scores: np.ndarray
    points: tuple[np.ndarray, ...]


class Tracker:
    """Multi-drone tracker; see the module docstring.

    Parameters
    ----------
    motion : filter
        The motion model (see the module docstring).
    correlation : CorrelationFilter
    lifecycle : Lifecycle
    detection_threshold : float
        Drone score from which a detection may start or feed a track.
    measurement_sigma_m : float, m
        Standard deviation per axis of a measured position.
    similarity_weight : float
        Cost of a correlation match per unit of (1 - similarity), beside its squared Mahalanobis
        distance.
    merge_m : float, m
        Matches of several tracks closer than this are one measurement; confirmed tracks closer than
        this are merged into the older one; detections this close to a measured track are explained.
    """

    def __init__(self, motion: Any, correlation: CorrelationFilter, lifecycle: Lifecycle,
                 detection_threshold: float = 0.5, measurement_sigma_m: float = 0.15,
                 similarity_weight: float = 10.0, merge_m: float = 0.6):
        self.motion = motion
        self.correlation = correlation
        self.lifecycle = lifecycle
        self.detection_threshold = detection_threshold
        self.measurement_sigma_m = measurement_sigma_m
        self.similarity_weight = similarity_weight
        self.merge_m = merge_m
        self.reset()

    def reset(self) -> None:
        self._tracks: list[_Track] = []
        self._ids = IdSource()
        self._last_ns: int | None = None

    @property
    def _R(self) -> np.ndarray:
        return np.eye(3) * self.measurement_sigma_m ** 2

    def _position(self, t: _Track) -> np.ndarray:
        return self.motion.kinematics(t.state)[0]

    def step(self, timestamp_ns: int, points: np.ndarray, detected: Detected) -> tuple[TrackState, ...]:
        """Advance to one frame: world points (N, 3) and its drone detections; the tracks after it."""
        if self._last_ns is not None and timestamp_ns <= self._last_ns:
            raise ValueError(f"frames must come in time order: {timestamp_ns} ns after {self._last_ns} ns")
        dt = 0.0 if self._last_ns is None else (timestamp_ns - self._last_ns) / 1e9
        self._last_ns = timestamp_ns
        for t in self._tracks:
            t.state = self.motion.predict(t.state, dt) if dt > 0 else t.state
            t.measured = False
        confirmed = [t for t in self._tracks if t.confirmed]
        self._correlate(confirmed, points)
        self._detections(timestamp_ns, detected)
        for t in self._tracks:
            if t.measured:
                t.last_update_ns = timestamp_ns
        self._prune(timestamp_ns)
        return tuple(self._report(t) for t in self._tracks)

    def _correlate(self, tracks: list[_Track], points: np.ndarray) -> None:
        """Correlation matches of confirmed tracks, merged into measurements, assigned, applied."""
        found: list[list[Match]] = []
        for t in tracks:
            centre = self._position(t)
            near = points[np.all(np.abs(points - centre) < self._search_half(), axis=1)]
            found.append([m for m in self.correlation.search(t.template, near, centre)
                          if self.correlation.accepts(m)])
        measurements: list[np.ndarray] = []
        own: dict[tuple[int, int], Match] = {}
        for i, ms in enumerate(found):
            for m in ms:
                j = next((j for j, z in enumerate(measurements)
                          if np.linalg.norm(z - m.position) < self.merge_m), None)
                if j is None:
                    measurements.append(m.position)
                    j = len(measurements) - 1
                if (i, j) not in own or own[(i, j)].similarity < m.similarity:
                    own[(i, j)] = m
        cost = np.full((len(tracks), len(measurements)), np.inf)
        for (i, j), m in own.items():
            d2 = self.motion.innovation(tracks[i].state, m.position, self._R).d2
            if d2 <= CHI2_3_99:
                cost[i, j] = d2 + self.similarity_weight * (1.0 - m.similarity)
        pairs, _, _ = gated_assignment(cost, CHI2_3_99 + self.similarity_weight)
        for i, j in pairs:
            t, m = tracks[i], own[(i, j)]
            t.state, _ = self.motion.update(t.state, m.position, self._R)
            t.template = self.correlation.updated(t.template, m)
            t.measured, t.score = True, m.similarity

    def _search_half(self) -> float:
        return self.correlation.search_shape[0] * self.correlation.voxel_m / 2

    def _detections(self, timestamp_ns: int, detected: Detected) -> None:
        """Drone detections: explained by measured tracks, fed to coasting and tentative tracks
        (gated assignment), or the start of new tentative tracks."""
        keep = np.flatnonzero(detected.scores >= self.detection_threshold)
        measured = [self._position(t) for t in self._tracks if t.measured]
        keep = [k for k in keep if all(np.linalg.norm(detected.centers[k] - p) >= self.merge_m
                                       for p in measured)]
        waiting = [t for t in self._tracks if not t.measured]
        cost = np.full((len(waiting), len(keep)), np.inf)
        for i, t in enumerate(waiting):
            for j, k in enumerate(keep):
                cost[i, j] = self.motion.innovation(t.state, detected.centers[k], self._R).d2
        pairs, _, free = gated_assignment(cost, CHI2_3_99)
        for i, j in pairs:
            t, k = waiting[i], keep[j]
            t.state, _ = self.motion.update(t.state, detected.centers[k], self._R)
            t.template = self.correlation.template(detected.points[k], self._position(t))
            t.measured, t.score = True, float(detected.scores[k])
        for j in free:
            k = keep[j]
            c = detected.centers[k]
            self._tracks.append(_Track(
                self._ids(), self.motion.initiate(c, self._R),
                self.correlation.template(detected.points[k], c), [], timestamp_ns,
                score=float(detected.scores[k])))
            self._tracks[-1].measured = True

    def _prune(self, timestamp_ns: int) -> None:
        """Record hits; confirm, drop and merge tracks."""
        alive = []
        for t in self._tracks:
            if not t.confirmed:
                t.hits.append(t.measured)
                if self.lifecycle.confirms(t.hits):
                    t.confirmed = True
                elif self.lifecycle.drops_tentative(t.hits):
                    continue
            elif self.lifecycle.drops_coasting((timestamp_ns - t.last_update_ns) / 1e9):
                continue
            alive.append(t)
        # two confirmed tracks on one drone: the older id stays
        alive.sort(key=lambda t: t.track_id)
        kept: list[_Track] = []
        for t in alive:
            if t.confirmed and any(k.confirmed and np.linalg.norm(self._position(k) - self._position(t))
                                   < self.merge_m for k in kept):
                continue
            kept.append(t)
        self._tracks = kept

    def _report(self, t: _Track) -> TrackState:
        pos, vel, cov = self.motion.kinematics(t.state)
        status = "tentative" if not t.confirmed else "confirmed" if t.measured else "coasting"
        return TrackState(t.track_id, pos, vel, cov, status, float(t.score))
