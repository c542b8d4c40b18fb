"""The tracking filters against filterpy, an independent implementation of the same algebra."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import IMMEstimator, KalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.linalg import block_diag

from skyscan.methods import imm, kalman, ukf

DT = 0.1
R = np.eye(3) * 0.04


def _measurements(rng, n=30, turn=0.0):
    """Positions of a target turning at ``turn`` rad/s at 5 m/s, plus 0.2 m noise."""
    t = np.arange(n) * DT
    if turn:
        xy = np.stack([np.sin(turn * t), 1 - np.cos(turn * t)], 1) * 5.0 / turn
    else:
        xy = np.stack([5.0 * t, np.zeros(n)], 1)
    truth = np.column_stack([xy, 0.3 * t])
    return truth + rng.normal(0, 0.2, truth.shape)


def _per_axis_to_ours(block_per_axis: list[np.ndarray], order: int) -> np.ndarray:
    """filterpy's (x, vx, y, vy, ...) layout to ours (x, y, z, vx, vy, vz, ...)."""
    perm = [axis * order + d for d in range(order) for axis in range(3)]
    big = block_diag(*block_per_axis)
    return big[np.ix_(perm, perm)]


def test_ncv_matrices_match_filterpy_white_noise_model():
    q = Q_continuous_white_noise(dim=2, dt=DT, spectral_density=2.5)
    ours = kalman.ncv_process_noise(DT, 2.5)
    assert np.allclose(ours, _per_axis_to_ours([q] * 3, 2))
    F = kalman.ncv_transition(DT)
    assert np.allclose(F @ np.array([1, 2, 3, 10, 20, 30.0]), [2, 4, 6, 10, 20, 30])


def test_ncv_filter_matches_filterpy_kalman_filter():
    rng = np.random.default_rng(0)
    zs = _measurements(rng)
    flt = kalman.NCVFilter(accel_psd=3.0, init_speed_sigma=4.0)
    state = flt.initiate(zs[0], R)

    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.x = state.x.copy()
    kf.P = state.P.copy()
    kf.F = kalman.ncv_transition(DT)
    kf.Q = _per_axis_to_ours([Q_continuous_white_noise(2, DT, 3.0)] * 3, 2)
    kf.H = kalman.position_matrix(6)
    kf.R = R
    for z in zs[1:]:
        state = flt.predict(state, DT)
        kf.predict()
        assert np.allclose(state.x, kf.x) and np.allclose(state.P, kf.P)
        state, inn = flt.update(state, z, R)
        kf.update(z)
        assert np.allclose(state.x, kf.x) and np.allclose(state.P, kf.P, atol=1e-12)
        assert inn.d2 == pytest.approx(float(kf.mahalanobis) ** 2)
        assert inn.loglik == pytest.approx(float(kf.log_likelihood))


def test_ukf_coordinated_turn_matches_filterpy_ukf():
    rng = np.random.default_rng(1)
    zs = _measurements(rng, n=25, turn=0.8)
    flt = ukf.UKFCoordinatedTurn(accel_psd=1.0, turn_psd=0.3, alpha=0.5, beta=2.0, kappa=0.0)
    state = flt.initiate(zs[0], R)

    points = MerweScaledSigmaPoints(7, alpha=0.5, beta=2.0, kappa=0.0)
    fp = UnscentedKalmanFilter(dim_x=7, dim_z=3, dt=DT, hx=lambda x: x[:3],
                               fx=ukf.coordinated_turn, points=points)
    fp.x = state.x.copy()
    fp.P = state.P.copy()
    fp.Q = ukf.ct_process_noise(DT, 1.0, 0.3)
    fp.R = R
    for z in zs[1:]:
        state = flt.predict(state, DT)
        fp.predict()
        assert np.allclose(state.x, fp.x) and np.allclose(state.P, fp.P)
        state, _ = flt.update(state, z, R)
        fp.update(z)
        assert np.allclose(state.x, fp.x) and np.allclose(state.P, fp.P, atol=1e-10)
    assert state.x[6] == pytest.approx(0.8, abs=0.3)  # it learned the turn rate


def test_coordinated_turn_by_hand():
    # a quarter turn at 1 rad/s, speed 1 m/s heading +x, from the origin: ends at (1, 1) heading +y
    x = ukf.coordinated_turn(np.array([0, 0, 0, 1.0, 0, 0.5, 1.0]), np.pi / 2)
    assert np.allclose(x, [1, 1, 0.5 * np.pi / 2, 0, 1, 0.5, 1.0])
    straight = ukf.coordinated_turn(np.array([0, 0, 0, 1.0, 2.0, 0, 0.0]), 2.0)
    assert np.allclose(straight[:3], [2, 4, 0])
    # at 0.5 rad/s the radius is 2 m: a quarter turn takes pi s and ends at (2, 2), heading +y
    slow = ukf.coordinated_turn(np.array([0, 0, 1.0, 1.0, 0, -0.5, 0.5]), np.pi)
    assert np.allclose(slow, [2, 2, 1 - 0.5 * np.pi, 0, 1, -0.5, 0.5])
    climbing = ukf.coordinated_turn(np.array([1.0, 2.0, 3.0, 1.0, 2.0, 0.5, 0.0]), 2.0)
    assert np.allclose(climbing, [3, 6, 4, 1, 2, 0.5, 0])


def test_cv_and_ca_transitions_by_hand_and_cv_noise_against_filterpy():
    """The IMM's two models in the 9-state (p, v, a) layout: CV carries no acceleration (its F
    zeroes it, its Q has none); CA integrates it. The filterpy comparisons below use these matrices
    as given, so they are held here against hand values and filterpy's white-noise model."""
    dt = 0.5
    x = np.array([1.0, 2.0, 3.0, 10.0, 20.0, 30.0, 4.0, -2.0, 6.0])  # p, v, a
    F, Q = imm.cv_matrices(dt, 2.5)
    np.testing.assert_allclose(F @ x, [6, 12, 18, 10, 20, 30, 0, 0, 0])
    q = np.zeros((3, 3))
    q[:2, :2] = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=2.5)
    np.testing.assert_allclose(Q, _per_axis_to_ours([q] * 3, 3))
    F, _ = imm.ca_matrices(dt, 7.0)
    # p + v dt + a dt^2 / 2, v + a dt, a
    np.testing.assert_allclose(F @ x, [6.5, 11.75, 18.75, 12, 19, 33, 4, -2, 6])


def test_ca_matrices_match_filterpy_white_noise_model():
    _, Q = imm.ca_matrices(DT, 7.0)
    q = Q_continuous_white_noise(dim=3, dt=DT, spectral_density=7.0)
    assert np.allclose(Q, _per_axis_to_ours([q] * 3, 3))


def test_imm_matches_filterpy_imm_estimator():
    rng = np.random.default_rng(2)
    zs = _measurements(rng, n=30, turn=1.2)
    flt = imm.IMMFilter(accel_psd=0.5, jerk_psd=30.0, switch_prob=0.05)
    state = flt.initiate(zs[0], R)

    filters = []
    for (F, Q), g in zip(flt._models(DT), state.modes):
        kf = KalmanFilter(dim_x=9, dim_z=3)
        kf.x, kf.P, kf.F, kf.Q = g.x.copy(), g.P.copy(), F, Q
        kf.H, kf.R = kalman.position_matrix(9), R
        filters.append(kf)
    est = IMMEstimator(filters, state.mu.copy(), flt.transition)
    for z in zs[1:]:
        state = flt.predict(state, DT)
        est.predict()
        for g, kf in zip(state.modes, est.filters):
            assert np.allclose(g.x, kf.x) and np.allclose(g.P, kf.P)
        state, _ = flt.update(state, z, R)
        est.update(z)
        assert np.allclose(state.mu, est.mu)
        assert np.allclose(state.x, est.x) and np.allclose(state.P, est.P, atol=1e-10)
    assert state.mu[1] > 0.5  # a turning target is better explained by constant acceleration


def test_imm_without_measurements_relaxes_towards_the_chain_stationary_mix():
    flt = imm.IMMFilter(switch_prob=0.1, init_ca_prob=0.0)
    state = flt.initiate(np.zeros(3), R)
    for _ in range(3):
        state = flt.predict(state, DT)
    # mu_k = mu_0 M^k for a symmetric chain: P(CA) = (1 - (1 - 2p)^k) / 2 = (1 - 0.8^3) / 2
    assert state.mu[1] == pytest.approx((1 - 0.8 ** 3) / 2)


def test_imm_initiate_by_hand():
    """A new IMM track at z: position covariance R in both models, velocity sigma^2 in both,
    acceleration sigma^2 in the CA model and none in the CV one; mode probabilities
    (1 - init_ca_prob, init_ca_prob); the combination's mean z and zero velocity."""
    flt = imm.IMMFilter(init_speed_sigma=4.0, init_accel_sigma=1.5, init_ca_prob=0.3)
    z, Rz = np.array([1.0, -2.0, 3.0]), np.diag([0.01, 0.04, 0.09])
    state = flt.initiate(z, Rz)
    cv, ca = state.modes
    for g in (cv, ca):
        np.testing.assert_array_equal(g.x, [1.0, -2.0, 3.0, 0, 0, 0, 0, 0, 0])
        np.testing.assert_array_equal(g.P[:3, :3], Rz)
        np.testing.assert_array_equal(g.P[3:6, 3:6], np.eye(3) * 16.0)
    np.testing.assert_array_equal(ca.P[6:, 6:], np.eye(3) * 2.25)
    assert not cv.P[6:, :].any() and not cv.P[:, 6:].any()  # CV holds no acceleration
    assert not (ca.P - np.diag(np.diag(ca.P))).any()  # nothing coupled at the start
    np.testing.assert_allclose(state.mu, [0.7, 0.3])
    np.testing.assert_allclose(state.x, ca.x, atol=1e-15)
    # both means equal: the mixture's covariance is the weighted one, 0.3 * 2.25 in acceleration
    np.testing.assert_allclose(state.P, 0.7 * cv.P + 0.3 * ca.P)


def test_imm_mode_weights_survive_a_measurement_both_models_find_unlikely():
    """A measurement 2 km off: both models' log-likelihoods are below -1e6, whose exponentials are
    0 in floating point; the weights are taken relative to the larger one, so they stay finite,
    sum to 1, and go to the model whose own Kalman update finds the measurement likelier (they
    differ by thousands in log-likelihood: the other's weight is exp(-thousands) = 0)."""
    flt = imm.IMMFilter()
    state = flt.predict(flt.initiate(np.zeros(3), R), DT)
    z = np.array([2000.0, 0.0, 0.0])
    updated, _ = flt.update(state, z, R)
    ll = np.array([kalman.update(g, z, R)[1].loglik for g in state.modes])
    assert (ll < -1e6).all() and abs(ll[0] - ll[1]) > 1000
    assert np.isfinite(updated.mu).all()
    np.testing.assert_array_equal(updated.mu, np.eye(2)[np.argmax(ll)])


def test_a_turn_from_a_heading_along_y_by_hand():
    # heading +y at 1 m/s, turning left at 1 rad/s for a quarter turn: ends at (-1, 1), heading -x
    x = ukf.coordinated_turn(np.array([0, 0, 2.0, 0, 1.0, 0, 1.0]), np.pi / 2)
    assert np.allclose(x, [-1, 1, 2, -1, 0, 0, 1.0])
    # and turning right (-0.5 rad/s, radius 2 m) for a half turn: ends at (4, 0), heading -y
    x = ukf.coordinated_turn(np.array([0, 0, 0, 0, 1.0, 0, -0.5]), 2 * np.pi)
    assert np.allclose(x, [4, 0, 0, 0, -1, 0, -0.5])


@pytest.mark.parametrize("kappa", [0.0, 1.0, -4.0])
def test_sigma_point_weights_match_filterpy_for_any_kappa(kappa):
    wm, wc, lam = ukf.merwe_weights(7, 0.5, 2.0, kappa)
    points = MerweScaledSigmaPoints(7, alpha=0.5, beta=2.0, kappa=kappa)
    np.testing.assert_allclose(wm, points.Wm)
    np.testing.assert_allclose(wc, points.Wc)
    assert lam == pytest.approx(0.25 * (7 + kappa) - 7)


def test_ukf_initiate_by_hand():
    flt = ukf.UKFCoordinatedTurn(init_speed_sigma=4.0, init_turn_sigma=0.2)
    z, Rz = np.array([1.0, -2.0, 3.0]), np.diag([0.01, 0.04, 0.09])
    g = flt.initiate(z, Rz)
    np.testing.assert_array_equal(g.x, [1.0, -2.0, 3.0, 0, 0, 0, 0])
    np.testing.assert_allclose(g.P, np.diag([0.01, 0.04, 0.09, 16.0, 16.0, 16.0, 0.04]))
