from fractions import Fraction

import filterpy.kalman as fk
import numpy as np
import pytest
from filterpy.kalman import UnscentedKalmanFilter

import dualadapt as da

from .conftest import random_spd


def exact_paper_weights(N, alpha, beta, kappa):
    """Section III-A weight formulas in exact rational arithmetic."""
    lam = alpha**2 * (N + kappa) - N
    Wm0 = lam / (N + lam)
    return Wm0, Wm0 + 1 - alpha**2 + beta, 1 / (2 * (N + lam)), N + lam


@pytest.mark.parametrize("N,alpha", [(65, Fraction(1, 1000)), (7, Fraction(1, 2))])
def test_ut_weights_match_paper_formulas(N, alpha):
    w = da.UTWeights.create(N, float(alpha), 2.0)
    assert w.kappa == 3 - N
    Wm0, Wc0, Wi, n_lam = exact_paper_weights(N, alpha, Fraction(2), Fraction(3 - N))
    assert w.gamma == pytest.approx(np.sqrt(float(n_lam)), rel=1e-14)
    assert w.Wm[0] == pytest.approx(float(Wm0), rel=1e-12)
    assert w.Wc[0] == pytest.approx(float(Wc0), rel=1e-12)
    np.testing.assert_allclose(w.Wm[1:], float(Wi), rtol=1e-14)
    np.testing.assert_allclose(w.Wc[1:], float(Wi), rtol=1e-14)
    # filterpy's MerweScaledSigmaPoints implements the same formulas
    np.testing.assert_allclose(w.points.Wm, w.Wm, rtol=1e-8)
    np.testing.assert_allclose(w.points.Wc, w.Wc, rtol=1e-8)


def test_preset_central_weights_are_huge():
    w = da.UTWeights.create(65, 1e-3, 2.0)
    assert w.Wm[0] < -2e7 and w.Wm[1] > 1e5  # as docs/design.md warns


def test_sigma_points_are_paper_columns(rng):
    N = 6
    w = da.UTWeights.create(N, 0.5, 2.0, 0.0)
    z, P = rng.normal(size=N), random_spd(rng, N)
    Z, L = da.sigma_points(z, P, w)
    np.testing.assert_allclose(L @ L.T, P, rtol=1e-12)
    assert np.allclose(np.triu(L, 1), 0)
    np.testing.assert_array_equal(Z[0], z)
    np.testing.assert_allclose(Z[1 : N + 1] - z, w.gamma * L.T, rtol=1e-13)
    np.testing.assert_allclose(Z[N + 1 :] - z, -w.gamma * L.T, rtol=1e-13)
    # the weighted sample statistics reproduce the mean and covariance
    np.testing.assert_allclose(w.Wm @ Z, z, atol=1e-12)
    dev = Z - z
    np.testing.assert_allclose((w.Wc[:, None] * dev).T @ dev, P, rtol=1e-10)


@pytest.mark.parametrize("alpha", [1e-3, 0.5])
def test_central_form_equals_direct_weighted_sums(rng, alpha):
    """ut_mean / ut_cross against the paper's sums, in extended precision."""
    M, d = 2 * 65 + 1, 3
    w = da.UTWeights.create(65, alpha, 2.0)
    Y = rng.normal(size=(M, d))
    Y[1:] = Y[0] + 1e-3 * rng.normal(size=(M - 1, d))  # tight spread, as at small alpha
    mean, dev, m = da.estimation.ut_mean(Y, w)
    cov = da.estimation.ut_cross(dev, m, dev, m, w)
    Yl = Y.astype(np.longdouble)
    a = Fraction(alpha) if alpha == 0.5 else Fraction(1, 1000)
    Wm0, Wc0, Wi, _ = exact_paper_weights(65, a, Fraction(2), Fraction(3 - 65))
    to_ld = lambda q: np.longdouble(q.numerator) / np.longdouble(q.denominator)  # noqa: E731
    Wm = np.full(M, to_ld(Wi), dtype=np.longdouble)
    Wc = Wm.copy()
    Wm[0], Wc[0] = to_ld(Wm0), to_ld(Wc0)
    mean_ref = Wm @ Yl
    D = Yl - mean_ref
    cov_ref = (Wc[:, None] * D).T @ D
    np.testing.assert_allclose(mean, mean_ref.astype(float), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cov, cov_ref.astype(float), rtol=1e-7, atol=1e-15)


def network_hx(layout, x, u):
    def hx(Z):
        F, G = layout.evaluate(Z, x[None, :])
        return da.affine_output(F, G, u)

    return hx


@pytest.mark.parametrize("alpha,rtol", [(0.5, 1e-9), (1e-3, 1e-6)])
def test_matches_filterpy_update_then_predict(rng, alpha, rtol):
    """PredictiveUKF.update == filterpy's stock update() then predict()."""
    layout = da.NetworkLayout(2, 1, 0, 3, 2)
    N = layout.n_weights
    R, Q = 0.01 * np.eye(2), 1e-4 * np.eye(N)
    z0, P0 = rng.uniform(-0.5, 0.5, N), 0.3 * np.eye(N)
    ours = da.PredictiveUKF(N, 2, layout=layout, x=z0, P=P0, R=R, Q=Q, alpha=alpha)
    ref = UnscentedKalmanFilter(
        N,
        2,
        1.0,
        hx=None,
        fx=lambda z, dt: z,
        points=da.UTWeights.create(N, alpha, 2.0).points,
    )
    ref.x, ref.P, ref.R, ref.Q = z0.copy(), P0.copy(), R, Q
    ref.sigmas_f = ref.points_fn.sigma_points(ref.x, ref.P)
    for _ in range(4):
        x, u, y = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        ours.propagate(x)
        ours.update(y, u=u)
        hx = network_hx(layout, x, u)
        ref.update(y, hx=lambda z, hx=hx: hx(z[None, :])[0])
        ref.predict()  # identity transition, adds Q
        np.testing.assert_allclose(ours.x, ref.x, rtol=rtol, atol=rtol)
        np.testing.assert_allclose(ours.P, ref.P, rtol=rtol, atol=rtol)


def test_exact_for_linear_measurement(rng):
    """h linear in z: the predictive UKF is the exact Kalman filter."""
    N, s = 5, 2
    R, Q = random_spd(rng, s, 0.1), 1e-3 * np.eye(N)
    z, P = rng.normal(size=N), random_spd(rng, N)
    ukf = da.PredictiveUKF(N, s, hx=lambda Z, H: Z @ H.T, x=z, P=P, R=R, Q=Q)
    for _ in range(20):
        H, y = rng.normal(size=(s, N)), rng.normal(size=s)
        ukf.update(y, H=H)
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        z = z + K @ (y - H @ z)
        P = P - K @ S @ K.T + Q
        np.testing.assert_allclose(ukf.x, z, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(ukf.P, P, rtol=1e-7, atol=1e-9)
    assert np.array_equal(ukf.P, ukf.P.T)


def test_batched_correction_equals_single(rng):
    layout = da.NetworkLayout(2, 1, 0)
    N = layout.n_weights
    w = da.UTWeights.create(N)
    z = rng.uniform(-0.2, 0.2, (3, N))
    P = np.broadcast_to(np.eye(N), (3, N, N)).copy()
    x, u, y = rng.normal(size=(3, 2)), rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    Z, L = da.sigma_points(z, P, w)
    F, G = layout.evaluate(Z, x[:, None, :])
    Y = da.affine_output(F, G, u[:, None, :])
    zb, Pb, _ = da.ut_correct(z, P, L, Y, y, 0.0015 * np.eye(2), 1e-8 * np.eye(N), w)
    for b in range(3):
        z1, P1, _ = da.ut_correct(
            z[b], P[b], L[b], Y[b], y[b], 0.0015 * np.eye(2), 1e-8 * np.eye(N), w
        )
        np.testing.assert_allclose(zb[b], z1, rtol=1e-12)
        np.testing.assert_allclose(Pb[b], P1, rtol=1e-12, atol=1e-15)


def test_constructor_checks_shapes():
    with pytest.raises(
        ValueError,
        match="'R' parameter of PredictiveUKF; expected \\(2, 2\\) but found \\(3, 3\\)",
    ):
        da.PredictiveUKF(
            3,
            2,
            hx=lambda Z: Z[:, :2],
            x=np.zeros(3),
            P=np.eye(3),
            R=np.eye(3),
            Q=np.eye(3),
        )
    with pytest.raises(ValueError, match="'alpha' parameter"):
        da.PredictiveUKF(
            3,
            2,
            hx=lambda Z: Z[:, :2],
            x=np.zeros(3),
            P=np.eye(3),
            R=np.eye(2),
            Q=np.eye(3),
            alpha=0.0,
        )


def test_ekf_matches_filterpy_update_then_predict(rng):
    """PredictiveEKF.update == filterpy's ExtendedKalmanFilter update + predict."""
    layout = da.NetworkLayout(2, 1, 0, 3, 2)
    N = layout.n_weights
    R, Q = 0.01 * np.eye(2), 1e-4 * np.eye(N)
    z0, P0 = rng.uniform(-0.5, 0.5, N), 0.3 * np.eye(N)
    ours = da.PredictiveEKF(N, 2, layout=layout, x=z0, P=P0, R=R, Q=Q)
    ref = fk.ExtendedKalmanFilter(N, 2)
    ref.x, ref.P, ref.R, ref.Q, ref.F = z0.copy(), P0.copy(), R, Q, np.eye(N)
    for _ in range(4):
        x, u, y = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        ours.propagate(x)
        ours.update(y, u=u)

        def hx(z, x=x, u=u):
            f, G = layout.evaluate(z, x)
            return f + G @ u

        def jac(z, x=x, u=u):
            _, _, A, C = layout.jacobians(z, x)
            return A + np.einsum("ijn,j->in", C, u)

        ref.update(y, jac, hx)
        ref.predict()  # F = I, adds Q
        np.testing.assert_allclose(ours.x, ref.x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-9, atol=1e-12)


def test_ekf_exact_for_linear_measurement(rng):
    N, s = 4, 2
    R, Q = random_spd(rng, s, 0.1), 1e-3 * np.eye(N)
    z, P = rng.normal(size=N), random_spd(rng, N)
    ekf = da.PredictiveEKF(N, s, x=z, P=P, R=R, Q=Q)
    for _ in range(10):
        H, y = rng.normal(size=(s, N)), rng.normal(size=s)
        ekf.update(y, lambda _z, H=H: H, lambda zz, H=H: H @ zz)
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        z, P = z + K @ (y - H @ z), P - K @ S @ K.T + Q
        np.testing.assert_allclose(ekf.x, z, rtol=1e-10)
        np.testing.assert_allclose(ekf.P, P, rtol=1e-10, atol=1e-12)


def _diagnostics(filt):
    return filt.log_likelihood, filt.likelihood, filt.mahalanobis


@pytest.mark.parametrize("kind", ["ukf", "ekf"])
def test_filterpy_diagnostics_are_set_on_every_update(rng, kind):
    """y, S, SI, log_likelihood, likelihood, mahalanobis mean what they mean in
    filterpy, checked against its own filter's update and against scipy."""
    from scipy.stats import multivariate_normal

    layout = da.NetworkLayout(2, 1, 0, 3, 2)
    N = layout.n_weights
    R, Q = 0.01 * np.eye(2), 1e-4 * np.eye(N)
    z0, P0 = rng.uniform(-0.5, 0.5, N), 0.3 * np.eye(N)
    if kind == "ukf":
        ours = da.PredictiveUKF(N, 2, layout=layout, x=z0, P=P0, R=R, Q=Q, alpha=0.5)
        ref = UnscentedKalmanFilter(
            N,
            2,
            1.0,
            hx=None,
            fx=lambda z, dt: z,
            points=da.UTWeights.create(N, 0.5, 2.0).points,
        )
        ref.sigmas_f = ref.points_fn.sigma_points(z0, P0)
    else:
        ours = da.PredictiveEKF(N, 2, layout=layout, x=z0, P=P0, R=R, Q=Q)
        ref = fk.ExtendedKalmanFilter(N, 2)
        ref.F = np.eye(N)
    ref.x, ref.P, ref.R, ref.Q = z0.copy(), P0.copy(), R, Q
    seen = []
    for _ in range(3):
        x, u, y = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        ours.propagate(x)
        ours.update(y, u=u)
        hx = network_hx(layout, x, u)
        if kind == "ukf":
            ref.update(y, hx=lambda z, hx=hx: hx(z[None, :])[0])
        else:

            def jac(z, x=x, u=u):
                _, _, A, C = layout.jacobians(z, x)
                return A + np.einsum("ijn,j->in", C, u)

            ref.update(y, jac, lambda z, hx=hx: hx(z[None, :])[0])
        np.testing.assert_allclose(ours.y, ref.y, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ours.S, ref.S, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ours.SI, np.linalg.inv(ref.S), rtol=1e-8)
        np.testing.assert_allclose(_diagnostics(ours), _diagnostics(ref), rtol=1e-8)
        logpdf = multivariate_normal(mean=np.zeros(2), cov=ours.S).logpdf(ours.y)
        assert ours.log_likelihood == pytest.approx(logpdf, rel=1e-10)
        seen.append(ours.log_likelihood)
        ref.predict()
    assert len(set(seen)) == 3  # fresh every update, not the initial value
    ours.propagate(np.zeros(2))
    ours.update(None, u=np.zeros(2))  # a lost sample has no likelihood
    assert np.all(ours.y == 0) and np.isnan(_diagnostics(ours)).all()


def test_predictive_filters_state_how_they_differ_from_filterpy():
    for cls in (da.PredictiveUKF, da.PredictiveEKF, da.RLSFilter):
        doc = " ".join(cls.__doc__.split())
        assert "differ" in doc and "predict" in doc and "Q" in doc, cls
    ukf = da.PredictiveUKF(
        2,
        1,
        hx=lambda Z: Z[:, :1],
        x=np.zeros(2),
        P=np.eye(2),
        R=np.eye(1),
        Q=0.5 * np.eye(2),
    )
    ukf.predict()  # the identity of (4): nothing moves, Q is not added here
    np.testing.assert_array_equal(ukf.P, np.eye(2))
    ukf.update(np.array([1.0]))  # Q is added in the predictive update
    np.testing.assert_allclose(ukf.P, np.diag([0.5, 1.0]) + 0.5 * np.eye(2))


# --- Every public callable inherited from filterpy keeps its promise --------


def random_walk_posterior(x0, P0, Q, R, H, ys, given, target):
    """E and Cov of z*_target given the y_k, k in ``given``, by conditioning
    the joint Gaussian of z*_0 ~ N(x0, P0), z*_{k+1} = z*_k + rho_k
    (rho ~ N(0, Q)), y_k = H z*_k + e_k (e ~ N(0, R)): no recursion."""

    def cov_z(j, k):
        return P0 + min(j, k) * Q

    given = [k for k in given if ys[k] is not None]
    C_zy = np.hstack([cov_z(target, k) @ H.T for k in given])
    C_yy = np.block(
        [
            [H @ cov_z(j, k) @ H.T + (R if j == k else 0 * R) for k in given]
            for j in given
        ]
    )
    innovation = np.concatenate([ys[k] - H @ x0 for k in given])
    gain = C_zy @ np.linalg.inv(C_yy)
    return x0 + gain @ innovation, cov_z(target, target) - gain @ C_zy.T


def linear_problem(rng, n_steps=6):
    N, s = 3, 2
    x0, P0 = rng.normal(size=N), random_spd(rng, N)
    Q, R, H = (
        0.05 * random_spd(rng, N),
        random_spd(rng, s, 0.2),
        rng.normal(size=(s, N)),
    )
    ys = [rng.normal(size=s) for _ in range(n_steps)]
    ys[2] = None  # a lost sample
    return x0, P0, Q, R, H, ys


def linear_ukf(x0, P0, Q, R, H, **kwargs):
    N, s = H.shape[1], H.shape[0]
    return da.PredictiveUKF(N, s, hx=lambda Z: Z @ H.T, x=x0, P=P0, R=R, Q=Q, **kwargs)


def test_ukf_batch_filter_gives_the_predictions(rng):
    """Row k: z*_{k+1} given y_0..y_k, as the joint Gaussian gives it."""
    x0, P0, Q, R, H, ys = linear_problem(rng)
    means, covariances = linear_ukf(x0, P0, Q, R, H).batch_filter(ys)
    for k in range(len(ys)):
        mean, cov = random_walk_posterior(x0, P0, Q, R, H, ys, range(k + 1), k + 1)
        np.testing.assert_allclose(means[k], mean, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(covariances[k], cov, rtol=1e-7, atol=1e-9)


def test_ukf_rts_smoother_gives_the_smoothed_rows(rng):
    """Row k: z*_{k+1} given every y; filterpy's own smoother does not."""
    x0, P0, Q, R, H, ys = linear_problem(rng)
    ukf = linear_ukf(x0, P0, Q, R, H)
    Xs, Ps = ukf.batch_filter(ys)
    xs, ps, Ks = ukf.rts_smoother(Xs, Ps)
    everything = range(len(ys))
    for k in everything:
        mean, cov = random_walk_posterior(x0, P0, Q, R, H, ys, everything, k + 1)
        np.testing.assert_allclose(xs[k], mean, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(ps[k], cov, rtol=1e-7, atol=1e-9)
    assert not Ks[-1].any()
    inherited, _, _ = UnscentedKalmanFilter.rts_smoother(ukf, Xs, Ps)
    mean, _ = random_walk_posterior(x0, P0, Q, R, H, ys, everything, 1)
    assert not np.allclose(inherited[0], mean, rtol=1e-3)  # why it is overridden


def test_ukf_cross_variance_is_the_ut_cross_covariance(rng):
    N, s = 4, 2
    H = rng.normal(size=(s, N))
    x, P = rng.normal(size=N), random_spd(rng, N)
    for alpha in (1e-3, 0.5):
        ukf = linear_ukf(x, P, np.eye(N), np.eye(s), H, alpha=alpha)
        Y = ukf.hx(ukf.sigmas_f)
        # h linear: the UT is exact, P_xy = P H' at the means (x, H x)
        np.testing.assert_allclose(
            ukf.cross_variance(x, H @ x, ukf.sigmas_f, Y), P @ H.T, rtol=1e-8
        )
    # any (x, z): filterpy's definition sum_i W_c(i) (X_i - x)(Y_i - z)'
    a, b = rng.normal(size=N), rng.normal(size=s)
    direct = sum(
        wc * np.outer(Xi - a, Yi - b)
        for wc, Xi, Yi in zip(ukf.Wc, ukf.sigmas_f, Y, strict=True)
    )
    np.testing.assert_allclose(
        ukf.cross_variance(a, b, ukf.sigmas_f, Y), direct, rtol=1e-10
    )


def test_ukf_sigma_points_follow_x_and_p(rng):
    """compute_process_sigmas after a hand-made change of x and P: the points
    z, z +- gamma L[:, i] of numpy's Cholesky factor."""
    N = 3
    ukf = linear_ukf(np.zeros(N), np.eye(N), np.eye(N), np.eye(1), np.ones((1, N)))
    x, P = rng.normal(size=N), random_spd(rng, N)
    gamma = np.sqrt(1e-6 * (N + 3 - N))
    L = np.linalg.cholesky(P)
    expected = np.vstack([x, x + gamma * L.T, x - gamma * L.T])
    for method in (ukf.compute_process_sigmas, ukf.compute_sigma_points):
        ukf.x, ukf.P = x, P
        method()
        np.testing.assert_allclose(ukf.sigmas_f, expected, rtol=1e-12)
        np.testing.assert_allclose(ukf.chol, L, rtol=1e-12)


@pytest.mark.parametrize("kind", ["ukf", "ekf"])
def test_predict_is_the_identity_of_4(rng, kind):
    """x and P stay (Q is added in update); predict records the prior, as
    filterpy's does, and predict_x (filterpy's mean-only step) does not."""
    N = 3
    x, P = rng.normal(size=N), random_spd(rng, N)
    if kind == "ukf":
        filt = linear_ukf(x, P, np.eye(N), np.eye(1), np.ones((1, N)))
        calls = [(filt.predict, True), (lambda: filt.predict(dt=0.5), True)]
    else:
        filt = da.PredictiveEKF(N, 1, x=x, P=P, R=np.eye(1), Q=np.eye(N))
        calls = [(filt.predict, True), (lambda: filt.predict(u=3.0), True)]
        calls.append((filt.predict_x, False))
    for call, records_prior in calls:
        filt.x_prior = filt.P_prior = None
        call()
        np.testing.assert_array_equal(filt.x, x)
        np.testing.assert_array_equal(filt.P, P)
        if records_prior:
            np.testing.assert_array_equal(filt.x_prior, x)
            np.testing.assert_array_equal(filt.P_prior, P)
        else:
            assert filt.x_prior is None


def test_scalar_measurements_and_noise_as_in_filterpy(rng):
    """dim_z = 1 takes a scalar y and R (R I), as filterpy's filters do."""
    N = 3
    H = rng.normal(size=(1, N))
    x, P, Q = rng.normal(size=N), random_spd(rng, N), 1e-2 * np.eye(N)
    S = H @ P @ H.T + 0.3
    K = P @ H.T / S
    x1, P1 = x + K[:, 0] * (1.5 - H @ x), P - K @ S @ K.T + Q
    ukf = linear_ukf(x, P, Q, np.eye(1), H)
    ukf.update(1.5, R=0.3)
    ekf = da.PredictiveEKF(N, 1, x=x, P=P, R=np.eye(1), Q=Q)
    ekf.update(1.5, lambda z: H, lambda z: H @ z, R=0.3)
    for filt in (ukf, ekf):
        np.testing.assert_allclose(filt.x, x1, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(filt.P, P1, rtol=1e-8, atol=1e-10)


def test_ekf_predict_update_is_one_predictive_step(rng):
    """predict_update over the samples gives the joint Gaussian's predictions."""
    x0, P0, Q, R, H, ys = linear_problem(rng)
    ekf = da.PredictiveEKF(3, 2, x=x0, P=P0, R=R, Q=Q)
    offset = 0.25  # passed as one object, not a tuple, as filterpy allows
    for k, y in enumerate(ys):
        ekf.predict_update(
            y, lambda z, c: H, lambda z, c: H @ z + c - offset, offset, offset
        )
        mean, cov = random_walk_posterior(x0, P0, Q, R, H, ys, range(k + 1), k + 1)
        np.testing.assert_allclose(ekf.x, mean, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ekf.P, cov, rtol=1e-9, atol=1e-12)


def test_what_the_predictive_form_cannot_do_raises(rng):
    N = 3
    x0, P0, Q, R, H, ys = linear_problem(rng)
    ukf = linear_ukf(x0, P0, Q, R, H)
    refusals = [
        lambda: ukf.predict(fx=lambda z, dt: 2 * z),
        lambda: ukf.predict(UT=object()),
        lambda: ukf.compute_process_sigmas(1.0, fx=lambda z, dt: 2 * z),
        lambda: ukf.batch_filter(ys, UT=object()),
        lambda: ukf.rts_smoother(np.zeros((2, N)), np.zeros((2, N, N)), UT=object()),
    ]
    layout = da.NetworkLayout(2, 1, 0, 3, 2)
    M = layout.n_weights
    arrays = dict(x=np.zeros(M), P=np.eye(M), R=np.eye(2), Q=np.eye(M))
    networked = da.PredictiveUKF(M, 2, layout=layout, **arrays)
    refusals.append(lambda: networked.batch_filter([np.zeros(2)]))
    ekf = da.PredictiveEKF(N, 2, x=x0, P=P0, R=R, Q=Q)
    for attr, value in (("F", 2 * np.eye(N)), ("B", np.ones((N, 1)))):
        changed = da.PredictiveEKF(N, 2, x=x0, P=P0, R=R, Q=Q)
        setattr(changed, attr, value)
        refusals += [
            changed.predict,
            changed.predict_x,
            lambda c=changed: c.predict_update(ys[0], lambda z: H, lambda z: H @ z),
        ]
    for refuse in refusals:
        with pytest.raises(NotImplementedError, match="identity|UT|propagate"):
            refuse()
    ekf.predict_update(ys[0], lambda z: H, lambda z: H @ z)  # the defaults work


def test_replaced_filterpy_hooks_raise(rng):
    """A hook the predictive form fixes is refused, never silently ignored."""
    x0, P0, Q, R, H, ys = linear_problem(rng)
    N = x0.size
    uses = {
        "fx": lambda f: [
            f.predict,
            lambda: f.compute_process_sigmas(1.0),
            lambda: f.rts_smoother(np.zeros((2, N)), np.tile(np.eye(N), (2, 1, 1))),
        ],
        "residual_x": lambda f: [
            lambda: f.cross_variance(x0, H @ x0, f.sigmas_f, f.hx(f.sigmas_f))
        ],
        "residual_z": lambda f: [lambda: f.update(ys[0])],
    }
    for name in UKF_HOOKS:
        ukf = linear_ukf(x0, P0, Q, R, H)
        setattr(ukf, name, lambda *args, **kwargs: None)
        calls = uses.get(name, lambda f: [])(ukf)
        if name != "fx":  # update does not use the transition
            calls.append(lambda f=ukf: f.update(ys[0]))
        for call in calls:
            with pytest.raises(NotImplementedError, match=f"custom '{name}'"):
                call()


#: The public callables of the two filters that give the predictive form's
#: answer, each with the test that checks it against an independent one.
WORKS = {
    "PredictiveUKF": {
        "batch_filter": "test_ukf_batch_filter_gives_the_predictions",
        "rts_smoother": "test_ukf_rts_smoother_gives_the_smoothed_rows",
        "cross_variance": "test_ukf_cross_variance_is_the_ut_cross_covariance",
        "compute_process_sigmas": "test_ukf_sigma_points_follow_x_and_p",
        "compute_sigma_points": "test_ukf_sigma_points_follow_x_and_p",
        "predict": "test_predict_is_the_identity_of_4",
        "update": "test_exact_for_linear_measurement",
        "hx": "test_exact_for_linear_measurement",
        "propagate": "test_matches_filterpy_update_then_predict",
    },
    "PredictiveEKF": {
        "predict": "test_predict_is_the_identity_of_4",
        "predict_x": "test_predict_is_the_identity_of_4",
        "predict_update": "test_ekf_predict_update_is_one_predictive_step",
        "update": "test_ekf_exact_for_linear_measurement",
        "propagate": "test_ekf_matches_filterpy_update_then_predict",
    },
}
#: filterpy's hooks on a PredictiveUKF that must keep their defaults: a
#: method that would use a replaced one raises NotImplementedError.
UKF_HOOKS = (
    "fx",
    "residual_x",
    "residual_z",
    "state_add",
    "x_mean",
    "z_mean",
    "msqrt",
    "inv",
)


def _public_callables(obj):
    return {
        name
        for name in dir(obj)
        if not name.startswith("_") and callable(getattr(obj, name))
    }


def test_every_public_callable_works_or_refuses(rng):
    """A method filterpy adds later fails this test until it is looked at."""
    x0, P0, Q, R, H, ys = linear_problem(rng)
    ukf = linear_ukf(x0, P0, Q, R, H)
    ekf = da.PredictiveEKF(3, 2, x=x0, P=P0, R=R, Q=Q)
    hooks = set(UKF_HOOKS) - {"x_mean", "z_mean"}  # None, so not callable
    assert _public_callables(ukf) == set(WORKS["PredictiveUKF"]) | hooks
    assert _public_callables(da.PredictiveUKF) == set(WORKS["PredictiveUKF"]) - {"hx"}
    assert _public_callables(ekf) == set(WORKS["PredictiveEKF"])
    assert _public_callables(da.PredictiveEKF) == set(WORKS["PredictiveEKF"])
    for cls, methods in WORKS.items():
        for method, test in methods.items():
            assert callable(globals().get(test)), (cls, method, test)
            if method != "hx":  # defined here, not inherited unchanged
                assert method in vars(getattr(da, cls)), (cls, method)
