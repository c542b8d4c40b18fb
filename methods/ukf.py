"""The unscented Kalman filter with a coordinated-turn motion model: a tracker for turning drones.

State ``x = (px, py, pz, vx, vy, vz, omega)`` in the world frame (m, m/s, rad/s). The horizontal
velocity turns at the rate ``omega`` about the vertical axis (gravity-aligned, so the turn is a
turn in the air); the vertical motion is nearly constant velocity. The turn makes the motion
nonlinear in the state, which the unscented transform (Julier and Uhlmann; the scaled sigma points
of van der Merwe) propagates without Jacobians. Measurements are positions, linear in the state, so
the update is the Kalman update on the unscented prediction (the unscented update with sigma points
redrawn from the prediction gives the same numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kalman import Gaussian, PositionMeasured, ncv_process_noise

#: Below this turn rate (rad/s) the coordinated turn is integrated as a straight line.
STRAIGHT_OMEGA = 1e-6


def merwe_weights(n: int, alpha: float, beta: float, kappa: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Mean and covariance weights (2n+1,) of the scaled sigma points, and ``lambda``."""
    lam = alpha ** 2 * (n + kappa) - n
    wm = np.full(2 * n + 1, 0.5 / (n + lam))
    wc = wm.copy()
    wm[0] = lam / (n + lam)
    wc[0] = lam / (n + lam) + (1 - alpha ** 2 + beta)
    return wm, wc, lam


def sigma_points(state: Gaussian, lam: float) -> np.ndarray:
    """The 2n+1 sigma points (2n+1, n): the mean, then mean ± columns of sqrt((n+lambda) P)."""
    n = len(state.x)
    L = np.linalg.cholesky((n + lam) * state.P)
    return np.vstack([state.x, state.x + L.T, state.x - L.T])


def unscented_transform(sigmas: np.ndarray, wm: np.ndarray, wc: np.ndarray,
                        noise: np.ndarray) -> Gaussian:
    """Mean and covariance of transformed sigma points (2n+1, n), plus additive ``noise`` (n, n)."""
    x = wm @ sigmas
    d = sigmas - x
    P = (d * wc[:, None]).T @ d + noise
    return Gaussian(x, 0.5 * (P + P.T))


def coordinated_turn(x: np.ndarray, dt: float) -> np.ndarray:
    """Move a state (7,) ``dt`` seconds along a horizontal turn at its rate ``omega``."""
    px, py, pz, vx, vy, vz, w = x
    if abs(w) < STRAIGHT_OMEGA:
        return np.array([px + vx * dt, py + vy * dt, pz + vz * dt, vx, vy, vz, w])
    s, c = np.sin(w * dt), np.cos(w * dt)
    return np.array([
        px + (vx * s - vy * (1 - c)) / w,
        py + (vx * (1 - c) + vy * s) / w,
        pz + vz * dt,
        vx * c - vy * s,
        vx * s + vy * c,
        vz,
        w,
    ])


def ct_process_noise(dt: float, accel_psd: float, turn_psd: float) -> np.ndarray:
    """Q (7, 7): NCV acceleration noise on position and velocity, a random walk on ``omega``."""
    Q = np.zeros((7, 7))
    Q[:6, :6] = ncv_process_noise(dt, accel_psd)
    Q[6, 6] = turn_psd * dt
    return Q


@dataclass(frozen=True)
class UKFCoordinatedTurn(PositionMeasured):
    """Unscented Kalman filter, coordinated-turn model.

    Parameters
    ----------
    accel_psd : float, m²/s³
        White acceleration noise per axis (speed changes, climbs).
    turn_psd : float, rad²/s³
        Random-walk density of the turn rate.
    init_speed_sigma : float, m/s
        Velocity standard deviation of a new track (velocity 0).
    init_turn_sigma : float, rad/s
        Turn-rate standard deviation of a new track (turn rate 0).
    alpha, beta, kappa : float
        Sigma-point spread, prior-knowledge and secondary scaling (van der Merwe).
    """

    accel_psd: float = 2.0
    turn_psd: float = 0.5
    init_speed_sigma: float = 5.0
    init_turn_sigma: float = 0.5
    alpha: float = 0.5
    beta: float = 2.0
    kappa: float = 0.0

    def initiate(self, z: np.ndarray, R: np.ndarray) -> Gaussian:
        P = np.zeros((7, 7))
        P[:3, :3] = R
        P[3:6, 3:6] = np.eye(3) * self.init_speed_sigma ** 2
        P[6, 6] = self.init_turn_sigma ** 2
        return Gaussian(np.concatenate([np.asarray(z, float), np.zeros(4)]), P)

    def predict(self, state: Gaussian, dt: float) -> Gaussian:
        wm, wc, lam = merwe_weights(len(state.x), self.alpha, self.beta, self.kappa)
        moved = np.array([coordinated_turn(s, dt) for s in sigma_points(state, lam)])
        return unscented_transform(moved, wm, wc, ct_process_noise(dt, self.accel_psd, self.turn_psd))
