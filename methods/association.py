"""Data association and track bookkeeping: gated assignment, m-of-n birth, bounded coasting, ids.

- :func:`gated_assignment` pairs tracks with measurements one to one at least total cost
  (``scipy.optimize.linear_sum_assignment``), never pairing across the gate: a pair whose cost is
  above ``gate`` (or infinite) is not allowed, and the solver first maximises the number of allowed
  pairs, then minimises their cost.
- :class:`Lifecycle` holds the rules: a track is born **tentative** from a detection and is
  **confirmed** once it has been measured in ``confirm_hits`` of its first ``confirm_window`` frames
  (else it is dropped); a confirmed track without a measurement **coasts** on its motion model and is
  dropped after ``max_coast_s`` seconds without one.
- :class:`IdSource` hands out track ids 1, 2, 3, ...; an id is never reused within a sequence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


def gated_assignment(cost: np.ndarray, gate: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Pair rows (tracks) with columns (measurements) at least cost within the gate.

    Parameters
    ----------
    cost : float (T, M)
        Cost of each pair; ``inf`` or above ``gate`` forbids the pair.
    gate : float
        The largest allowed cost.

    Returns
    -------
    pairs : list of (row, column)
    unmatched_rows, unmatched_columns : list of int
    """
    cost = np.asarray(cost, float)
    n_r, n_c = cost.shape
    allowed = np.isfinite(cost) & (cost <= gate)
    if not allowed.any():
        return [], list(range(n_r)), list(range(n_c))
    # a forbidden pair costs more than all allowed pairs together: never traded for an allowed one
    forbidden = 1.0 + np.abs(cost[allowed]).sum() * 2
    rows, cols = linear_sum_assignment(np.where(allowed, cost, forbidden))
    pairs = [(int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c]]
    used_r, used_c = {r for r, _ in pairs}, {c for _, c in pairs}
    return pairs, [r for r in range(n_r) if r not in used_r], [c for c in range(n_c) if c not in used_c]


@dataclass(frozen=True)
class Lifecycle:
    """Birth and death of tracks.

    Parameters
    ----------
    confirm_hits : int
        m: measurements a tentative track needs ...
    confirm_window : int
        n: ... within its first n frames.
    max_coast_s : float, s
        How long a confirmed track may go without a measurement.
    """

    confirm_hits: int = 3
    confirm_window: int = 5
    max_coast_s: float = 2.0

    def __post_init__(self) -> None:
        if not 1 <= self.confirm_hits <= self.confirm_window:
            raise ValueError(f"need 1 <= confirm_hits <= confirm_window, got "
                             f"{self.confirm_hits} of {self.confirm_window}")
        if self.max_coast_s < 0:
            raise ValueError(f"max_coast_s must be >= 0, got {self.max_coast_s}")

    def confirms(self, hits: list[bool]) -> bool:
        """Whether a tentative track with this hit history (oldest first, since birth) is confirmed."""
        return sum(hits[:self.confirm_window]) >= self.confirm_hits

    def drops_tentative(self, hits: list[bool]) -> bool:
        """Whether a tentative track can no longer reach ``confirm_hits`` in its window."""
        left = self.confirm_window - len(hits)
        return sum(hits[:self.confirm_window]) + max(0, left) < self.confirm_hits

    def drops_coasting(self, since_update_s: float) -> bool:
        return since_update_s > self.max_coast_s + 1e-9


class IdSource:
    """Track ids 1, 2, 3, ... for one sequence."""

    def __init__(self) -> None:
        self._next = 1

    def __call__(self) -> int:
        i, self._next = self._next, self._next + 1
        return i
