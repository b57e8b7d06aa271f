"""The square-root UKF equals the UKF on one-step maps, and keeps P definite."""

import numpy as np
import pytest

import dualadapt as da
from dualadapt.estimation.square_root import (
    lower_factor,
    sqrt_covariance_update,
    sqrt_kalman_gain,
    sqrt_ut_correct,
)


def cores(mode="dual"):
    ukf = da.DualIDCController(2, 1, 0, mode=mode, u_max=4.0).core
    sr = da.DualIDCController(2, 1, 0, mode=mode, u_max=4.0, estimator="srukf").core
    return ukf, sr


@pytest.mark.parametrize("mode", ["hce", "cautious", "dual"])
def test_one_step_map_equals_the_ukf(mode, rng):
    """Same z, P (S = chol P) and inputs in: the same u, z and P out."""
    ukf, sr = cores(mode)
    N = 65
    A = rng.normal(size=(N, N))
    P = 0.05 * (A @ A.T / N) + 0.2 * np.eye(N)
    S = np.linalg.cholesky(P)
    z = rng.uniform(-0.2, 0.2, N)
    x_prev, u_prev = np.array([0.3, -0.2]), np.array([0.5, -0.4])
    y, y_d = np.array([0.35, -0.25]), np.array([0.4, -0.4])
    a = ukf.step(z, P, x_prev, u_prev, y, y_d)
    b = sr.step(z, S, x_prev, u_prev, y, y_d)
    np.testing.assert_allclose(b.z, a.z, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(b.P @ b.P.T, a.P, rtol=1e-10, atol=1e-10)
    # the law's u at the new state: both factor the same P, but the sigma
    # points' 1e-13 rounding difference is amplified by the UT weights
    # (w = 1.7e5 at alpha = 1e-3), so u agrees to 5e-10 rather than 1e-10
    np.testing.assert_allclose(b.u, a.u, rtol=1e-9, atol=1e-9)
    assert np.allclose(b.P, np.tril(b.P)) and np.all(np.diag(b.P) > 0)


def test_the_factor_update_is_p_minus_k_pyy_k_plus_q(rng):
    N, s = 7, 2
    A = rng.normal(size=(N, N))
    P = A @ A.T / N + 0.1 * np.eye(N)
    S = np.linalg.cholesky(P)
    Pzy = 0.3 * rng.normal(size=(N, s))
    Pyy = Pzy.T @ np.linalg.solve(P, Pzy) + np.diag([0.2, 0.1])  # >= H P H'
    K = Pzy @ np.linalg.inv(Pyy)
    q = np.full(N, 1e-3)
    S1 = sqrt_covariance_update(S, K, Pzy, Pyy, q)
    expected = P - K @ Pyy @ K.T + np.diag(q)  # written out, no square roots
    np.testing.assert_allclose(S1 @ S1.T, expected, rtol=1e-12, atol=1e-12)
    M = rng.normal(size=(5, 4, 3))
    L = lower_factor(M)
    np.testing.assert_allclose(L @ np.swapaxes(L, -1, -2), np.swapaxes(M, -1, -2) @ M)


def test_a_closed_loop_run_tracks_the_ukf_and_stays_definite():
    sc = da.PAPER.with_(n_steps=126)
    noise_seq, draw_seq = da.trial_streams(0)
    noise = da.trial_noise(noise_seq, 2, sc.n_steps, sc.noise_var)
    ukf = da.run_closed_loop(
        sc.plant(), sc.controller(), sc.reference(), noise, rng=draw_seq
    )
    srukf = da.run_closed_loop(
        sc.plant(),
        sc.with_(estimator="srukf").controller(),
        sc.reference(),
        noise,
        rng=draw_seq,
    )
    # one trial of a chaotic loop: the two agree closely early on ...
    np.testing.assert_allclose(srukf.y[:, :20], ukf.y[:, :20], rtol=0, atol=1e-6)
    # ... and the factor kept P positive definite throughout
    S = srukf.final_state.S  # the field is named for what it holds
    assert np.all(np.diag(S) > 0) and np.allclose(S, np.tril(S))
    assert srukf.final_state.counts[2] == 0  # never repaired
    assert da.build_controller("SRUKF-Dual", sc).core.estimator.name == "srukf"
    labels = sc.with_(estimator="srukf").controller().state_labels
    assert "S[0,0]" in labels and "P[0,0]" not in labels


def ill_conditioned_factor(rng, N, cond):
    """A lower factor S with cond(S S') = cond, eigenvalues 1 down to 1/cond."""
    V, _ = np.linalg.qr(rng.normal(size=(N, N)))
    lam = np.logspace(0, -np.log10(cond), N)
    return lower_factor(np.sqrt(lam)[:, None] * V.T)  # S S' = V diag(lam) V'


def test_at_cond_1e15_the_factor_update_agrees_with_the_ukf(rng):
    """The paper's networks, P with cond 1e15: the same one-step correction."""
    ukf, sr = cores()
    N = 65
    x, u, y = np.array([0.3, -0.2]), np.array([0.5, -0.4]), np.array([0.35, -0.25])
    for _ in range(3):
        S = ill_conditioned_factor(rng, N, 1e15)
        P = S @ S.T
        assert np.linalg.cond(P) > 1e14
        z = rng.uniform(-0.2, 0.2, N)
        evaluation, P_used, repaired = ukf.estimator.evaluate(z, P, x)
        assert not repaired and P_used is P  # the UKF factors this very P
        z_u, P_u, _ = ukf.estimator.correct(z, P, evaluation, u, y)
        evaluation, _, _ = sr.estimator.evaluate(z, S, x)
        z_s, S_s, info = sr.estimator.correct(z, S, evaluation, u, y)
        assert np.isfinite(S_s).all() and not info.skipped
        scale = np.abs(P).max()
        # the two differ by the rounding of their sigma points (S against
        # the UKF's own Cholesky factor of P): 3e-11 of the scale measured
        np.testing.assert_allclose(S_s @ S_s.T, P_u, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(z_s, z_u, rtol=0, atol=1e-9)


def test_at_cond_1e15_a_linear_correction_is_exact(rng):
    """h linear: the UKF is the Kalman filter, so both must give P - K S K' + Q
    written out, to rounding of the scale of P."""
    N, s = 65, 2
    w = da.UTWeights.create(N)
    for r in (1.5e-3, 1e-8):
        S = ill_conditioned_factor(rng, N, 1e15)
        P = S @ S.T
        H, R, q = rng.normal(size=(s, N)), r * np.eye(s), np.full(N, 1e-8)
        z, y = rng.uniform(-0.2, 0.2, N), rng.normal(size=s)
        Z = np.concatenate([z[None], z + w.gamma * S.T, z - w.gamma * S.T])
        z_s, S_s, info = sqrt_ut_correct(z, S, Z @ H.T, y, R, q, w)
        Z_u, L = da.sigma_points(z, P, w)
        z_u, P_u, _ = da.ut_correct(z, P, L, Z_u @ H.T, y, R, q, w)
        S_yy = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S_yy)
        exact = P - K @ S_yy @ K.T + np.diag(q)
        scale = np.abs(P).max()
        assert np.isfinite(S_s).all() and not info.skipped
        np.testing.assert_allclose(S_s @ S_s.T, exact, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(S_s @ S_s.T, P_u, rtol=0, atol=1e-12 * scale)
        # z to the rounding that cond(P) = 1e15 allows: 2e-9 apart under
        # OpenBLAS's Sandybridge kernels (0 under Haswell's) at R = 1e-8 I;
        # a wrong gain is off by 1e-2 and more
        np.testing.assert_allclose(z_s, z + K @ (y - H @ z), rtol=0, atol=1e-7)


def quadratic_case():
    """N = 2, s = 1, h(z) = 2 z_1 + |z|^2 at z = 0, S = I, with alpha = 1,
    beta = 0, kappa = -1 (W_c's m m' weight beta - alpha^2 = -1): by hand,
    P_yy = 3 but R_e = R - 2 = -1, so the UT's joint covariance of (z, y)
    is indefinite."""
    w = da.UTWeights.create(2, alpha=1.0, beta=0.0, kappa=-1.0)
    z, S = np.zeros(2), np.eye(2)
    Z = np.concatenate([z[None], z + w.gamma * S.T, z - w.gamma * S.T])
    Y = 2.0 * Z[:, :1] + (Z**2).sum(axis=1, keepdims=True)
    return z, S, Y, np.eye(1), np.full(2, 1e-3), w


def test_a_factor_of_r_e_that_fails_skips_the_correction():
    z, S, Y, R, q, w = quadratic_case()
    y = np.array([0.7])
    z1, S1, info = sqrt_ut_correct(z, S, Y, y, R, q, w)
    np.testing.assert_allclose(info.Pyy, [[3.0]])  # P_yy alone is fine ...
    assert info.skipped and not info.lost  # ... but no factor of R_e: skipped
    np.testing.assert_array_equal(z1, z)
    np.testing.assert_allclose(S1 @ S1.T, S @ S.T + np.diag(q), rtol=1e-15)
    # the plain UKF takes the correction and loses definiteness (its strategy
    # repairs P at the next evaluation): there is no factor to keep
    z_u, P_u, _ = da.ut_correct(z, S @ S.T, S, Y, y, R, q, w)
    assert np.linalg.eigvalsh(P_u).min() < 0
    with pytest.raises(np.linalg.LinAlgError, match="R_e"):
        sqrt_covariance_update(S, info.K, S @ np.array([[2.0], [0.0]]), info.Pyy, q)


@pytest.mark.parametrize("seed,fails", [(0, True), (2, False)])
def test_a_failed_factor_is_counted_where_the_ukf_counts_a_repair(seed, fails):
    """beta - alpha^2 < 0 and a wide spread: where R_e has no factor the
    SR-UKF counts a skipped correction, and the UKF from the same P counts
    a repaired one; where it has one, neither counts anything."""
    settings = dict(alpha=1.0, beta=-50.0, kappa=3.0 - 65)
    sr = da.DualIDCController(2, 1, 0, estimator="srukf", **settings).core
    ukf = da.DualIDCController(2, 1, 0, estimator="ukf", **settings).core
    z = np.random.default_rng(seed).uniform(-0.2, 0.2, 65)
    S = 3.0 * np.eye(65)
    x, u, y = np.array([0.3, -0.2]), np.array([0.5, -0.4]), np.array([0.35, -0.25])
    y_d = np.array([0.4, -0.4])
    start = sr.initial_state(z0=z)._replace(S=S, k=1, x_prev=x, u_prev=u)
    _, after, _ = sr.advance(start, y, y_d)
    np.testing.assert_array_equal(after.counts, [0, int(fails), 0])
    assert np.isfinite(after.S).all() and np.all(np.diag(after.S) > 0)
    start = ukf.initial_state(z0=z)._replace(P=S @ S.T, k=1, x_prev=x, u_prev=u)
    _, after, _ = ukf.advance(start, y, y_d)
    np.testing.assert_array_equal(after.counts, [0, 0, int(fails)])


def test_the_gain_is_two_triangular_solves(rng):
    from scipy.linalg import solve_triangular as scipy_solve_triangular

    from dualadapt.estimation.stacked import solve_triangular

    C = np.tril(rng.normal(size=(4, 3, 3))) + 3 * np.eye(3)
    B = rng.normal(size=(4, 3, 5))
    for transpose in (False, True):
        expected = [
            scipy_solve_triangular(c, b, lower=True, trans=int(transpose))
            for c, b in zip(C, B, strict=True)
        ]
        np.testing.assert_allclose(
            solve_triangular(C, B, transpose=transpose), expected, rtol=1e-13
        )
    Pzy, A = rng.normal(size=(4, 6, 2)), rng.normal(size=(4, 2, 2))
    Pyy = A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(2)
    y, y_hat = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    y[1] = np.nan  # a lost sample: no correction
    gain = sqrt_kalman_gain(Pzy, Pyy, y, y_hat, np.zeros(4, bool))
    expected = Pzy @ np.linalg.inv(Pyy)
    expected[1] = 0.0
    np.testing.assert_allclose(gain.K, expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(gain.skipped, [False, True, False, False])
