"""The interacting multiple model (IMM) filter: constant velocity and constant acceleration.

A drone that cruises is best followed by a quiet constant-velocity (CV) model; one that turns,
brakes or climbs by a constant-acceleration (CA) model with more process noise. The IMM (Blom and
Bar-Shalom 1988) runs both Kalman filters side by side, mixes their estimates each step through a
Markov chain of mode switches, and weighs them by how well each predicted the measurement.

Both models share the state ``x = (p, v, a)`` (9,) in the world frame (m, m/s, m/s²), so that they
can be mixed; in the CV model the acceleration is held at zero. Per axis:

    CV: F = [[1, dt, 0], [0, 1, 0], [0, 0, 0]],  Q = q_a [[dt³/3, dt²/2, 0], [dt²/2, dt, 0], [0, 0, 0]]
    CA: F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]],
        Q = q_j [[dt⁵/20, dt⁴/8, dt³/6], [dt⁴/8, dt³/3, dt²/2], [dt³/6, dt²/2, dt]]

with ``q_a`` the white-acceleration and ``q_j`` the white-jerk spectral densities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kalman import Gaussian, Innovation, axis_blocks, innovation, predict, update


def cv_matrices(dt: float, accel_psd: float) -> tuple[np.ndarray, np.ndarray]:
    """F and Q (9, 9) of the constant-velocity model in the (p, v, a) state."""
    F = axis_blocks(np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]))
    q = np.array([[dt ** 3 / 3, dt ** 2 / 2, 0.0], [dt ** 2 / 2, dt, 0.0], [0.0, 0.0, 0.0]])
    return F, axis_blocks(accel_psd * q)


def ca_matrices(dt: float, jerk_psd: float) -> tuple[np.ndarray, np.ndarray]:
    """F and Q (9, 9) of the constant-acceleration model (white jerk)."""
    F = axis_blocks(np.array([[1.0, dt, dt ** 2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]))
    q = np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6],
                  [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                  [dt ** 3 / 6, dt ** 2 / 2, dt]])
    return F, axis_blocks(jerk_psd * q)


@dataclass(frozen=True, eq=False)
class IMMState:
    """The IMM's estimate: one Gaussian per model, the mode probabilities ``mu`` (r,), and their
    moment-matched combination ``x`` (9,), ``P`` (9, 9)."""

    modes: tuple[Gaussian, ...]
    mu: np.ndarray
    x: np.ndarray
    P: np.ndarray


def combine(modes: tuple[Gaussian, ...], mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Moment-matched mixture of Gaussians with weights ``mu``: mean (n,) and covariance (n, n)."""
    x = sum(w * g.x for w, g in zip(mu, modes))
    P = sum(w * (g.P + np.outer(g.x - x, g.x - x)) for w, g in zip(mu, modes))
    return x, P


def mix(state: IMMState, M: np.ndarray) -> tuple[tuple[Gaussian, ...], np.ndarray]:
    """The IMM interaction step: each model's mixed initial condition, and the predicted ``mu``.

    ``M[i, j]`` is the probability of switching from model i to model j in one step.
    """
    cbar = state.mu @ M
    omega = M * state.mu[:, None] / cbar[None, :]  # omega[i, j] = P(was i | now j)
    mixed = tuple(Gaussian(*combine(state.modes, omega[:, j])) for j in range(len(state.modes)))
    return mixed, cbar


@dataclass(frozen=True)
class IMMFilter:
    """IMM of a constant-velocity and a constant-acceleration Kalman filter.

    Parameters
    ----------
    accel_psd : float, m²/s³
        White acceleration noise of the CV model.
    jerk_psd : float, m²/s⁵
        White jerk noise of the CA model.
    switch_prob : float
        Probability per step of leaving either model (the Markov chain is symmetric).
    init_speed_sigma : float, m/s
    init_accel_sigma : float, m/s²
        Uncertainty of a new track's velocity and acceleration (both start at 0).
    init_ca_prob : float
        Probability of the CA model for a new track.
    """

    accel_psd: float = 1.0
    jerk_psd: float = 20.0
    switch_prob: float = 0.05
    init_speed_sigma: float = 5.0
    init_accel_sigma: float = 3.0
    init_ca_prob: float = 0.2

    @property
    def transition(self) -> np.ndarray:
        p = self.switch_prob
        return np.array([[1 - p, p], [p, 1 - p]])

    def _models(self, dt: float) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        return cv_matrices(dt, self.accel_psd), ca_matrices(dt, self.jerk_psd)

    def initiate(self, z: np.ndarray, R: np.ndarray) -> IMMState:
        P = np.zeros((9, 9))
        P[:3, :3] = R
        P[3:6, 3:6] = np.eye(3) * self.init_speed_sigma ** 2
        P[6:, 6:] = np.eye(3) * self.init_accel_sigma ** 2
        x = np.concatenate([np.asarray(z, float), np.zeros(6)])
        P_cv = P.copy()
        P_cv[6:, 6:] = 0.0  # the CV model holds no acceleration
        modes = (Gaussian(x, P_cv), Gaussian(x.copy(), P))
        mu = np.array([1 - self.init_ca_prob, self.init_ca_prob])
        return IMMState(modes, mu, *combine(modes, mu))

    def predict(self, state: IMMState, dt: float) -> IMMState:
        """Mix, then predict each model; the mode probabilities become the predicted ones."""
        mixed, cbar = mix(state, self.transition)
        modes = tuple(predict(g, F, Q) for g, (F, Q) in zip(mixed, self._models(dt)))
        return IMMState(modes, cbar, *combine(modes, cbar))

    def update(self, state: IMMState, z: np.ndarray, R: np.ndarray) -> tuple[IMMState, Innovation]:
        """Update each model; weigh the models by their measurement likelihoods."""
        results = [update(g, z, R) for g in state.modes]
        loglik = np.array([inn.loglik for _, inn in results])
        w = state.mu * np.exp(loglik - loglik.max())
        mu = w / w.sum()
        modes = tuple(g for g, _ in results)
        combined = IMMState(modes, mu, *combine(modes, mu))
        # the innovation of the mixture as a whole, for gating and scoring
        return combined, innovation(Gaussian(state.x, state.P), z, R)

    def innovation(self, state: IMMState, z: np.ndarray, R: np.ndarray) -> Innovation:
        return innovation(Gaussian(state.x, state.P), z, R)

    def kinematics(self, state: IMMState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return state.x[:3].copy(), state.x[3:6].copy(), state.P[:6, :6].copy()
