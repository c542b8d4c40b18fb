"""The linear Kalman filter and the nearly-constant-velocity (NCV) motion model: the paper's tracker.

State ``x = (px, py, pz, vx, vy, vz)`` in the world frame (m, m/s); the measurement is a position
``z = (px, py, pz)`` (m). The NCV model drives each axis with white acceleration noise of power
spectral density ``accel_psd`` (m²/s³), the discretised continuous white-noise acceleration model
(Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 6.2.2):

    F = [[1, dt], [0, 1]],   Q = accel_psd * [[dt³/3, dt²/2], [dt²/2, dt]]   (per axis)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LOG_2PI = float(np.log(2 * np.pi))


@dataclass(frozen=True, eq=False)
class Gaussian:
    """A state estimate: mean ``x`` (n,) and covariance ``P`` (n, n), float64."""

    x: np.ndarray
    P: np.ndarray


@dataclass(frozen=True)
class Innovation:
    """What one update saw: innovation ``y`` (3,), its covariance ``S`` (3, 3), squared Mahalanobis
    distance ``d2`` and Gaussian log-likelihood ``loglik`` of the measurement."""

    y: np.ndarray
    S: np.ndarray
    d2: float
    loglik: float


def position_matrix(n: int) -> np.ndarray:
    """H (3, n): observes the first three state entries (the position)."""
    H = np.zeros((3, n))
    H[:, :3] = np.eye(3)
    return H


def axis_blocks(block: np.ndarray) -> np.ndarray:
    """Spread a per-axis (order, order) block over 3 axes in (position, velocity, ...) ordering.

    Entry ``block[i, j]`` couples derivative ``i`` and derivative ``j`` of the same axis; the result
    is (3·order, 3·order) with state index ``3·i + axis``.
    """
    return np.kron(block, np.eye(3))


def ncv_transition(dt: float) -> np.ndarray:
    """F (6, 6) of the NCV model over ``dt`` seconds."""
    return axis_blocks(np.array([[1.0, dt], [0.0, 1.0]]))


def ncv_process_noise(dt: float, accel_psd: float) -> np.ndarray:
    """Q (6, 6) of the NCV model: white acceleration of spectral density ``accel_psd`` (m²/s³)."""
    return axis_blocks(accel_psd * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]]))


def predict(state: Gaussian, F: np.ndarray, Q: np.ndarray) -> Gaussian:
    """The Kalman prediction ``x' = F x``, ``P' = F P Fᵀ + Q``."""
    P = F @ state.P @ F.T + Q
    return Gaussian(F @ state.x, 0.5 * (P + P.T))


def innovation(state: Gaussian, z: np.ndarray, R: np.ndarray) -> Innovation:
    """Innovation of a position measurement ``z`` (3,) with noise ``R`` (3, 3) against ``state``."""
    H = position_matrix(len(state.x))
    y = np.asarray(z, float) - H @ state.x
    S = H @ state.P @ H.T + R
    d2 = float(y @ np.linalg.solve(S, y))
    _, logdet = np.linalg.slogdet(S)
    return Innovation(y, S, d2, -0.5 * (d2 + logdet + 3 * LOG_2PI))


def update(state: Gaussian, z: np.ndarray, R: np.ndarray) -> tuple[Gaussian, Innovation]:
    """The Kalman update with a position measurement, Joseph form (stays symmetric and PSD)."""
    n = len(state.x)
    H = position_matrix(n)
    inn = innovation(state, z, R)
    K = np.linalg.solve(inn.S, H @ state.P).T  # P Hᵀ S⁻¹, S symmetric
    I_KH = np.eye(n) - K @ H
    P = I_KH @ state.P @ I_KH.T + K @ R @ K.T
    return Gaussian(state.x + K @ inn.y, 0.5 * (P + P.T)), inn


class PositionMeasured:
    """The measurement side shared by single-Gaussian filters whose state starts with position (3)
    and velocity (3): a linear position measurement (:func:`update`, :func:`innovation`)."""

    def update(self, state: Gaussian, z: np.ndarray, R: np.ndarray) -> tuple[Gaussian, Innovation]:
        return update(state, z, R)

    def innovation(self, state: Gaussian, z: np.ndarray, R: np.ndarray) -> Innovation:
        return innovation(state, z, R)

    def kinematics(self, state: Gaussian) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (3,), velocity (3,) and their covariance (6, 6)."""
        return state.x[:3].copy(), state.x[3:6].copy(), state.P[:6, :6].copy()


@dataclass(frozen=True)
class NCVFilter(PositionMeasured):
    """The nearly-constant-velocity Kalman filter.

    Parameters
    ----------
    accel_psd : float, m²/s³
        Spectral density of the white acceleration noise per axis.
    init_speed_sigma : float, m/s
        Standard deviation of each velocity component of a new track (its velocity is unknown: 0).
    """

    accel_psd: float = 2.0
    init_speed_sigma: float = 5.0

    def initiate(self, z: np.ndarray, R: np.ndarray) -> Gaussian:
        """A new track at position ``z`` (3,) measured with noise ``R`` (3, 3), velocity 0."""
        P = np.zeros((6, 6))
        P[:3, :3] = R
        P[3:, 3:] = np.eye(3) * self.init_speed_sigma ** 2
        return Gaussian(np.concatenate([np.asarray(z, float), np.zeros(3)]), P)

    def predict(self, state: Gaussian, dt: float) -> Gaussian:
        return predict(state, ncv_transition(dt), ncv_process_noise(dt, self.accel_psd))
