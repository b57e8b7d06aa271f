import numpy as np
import pytest
from scipy.optimize import minimize

import dualadapt as da


def direct_cost(u, F, G, y_d, Q1, Q2, Q4, R, Wm, Wc):
    """(14) with (7)-(9) evaluated as the paper writes them (extended precision)."""
    u = np.asarray(u, dtype=np.longdouble)
    f_hat = Wm @ F
    G_hat = np.tensordot(Wm, G, axes=1)
    DF, DG = F - f_hat, G - G_hat  # (10)
    y_hat = f_hat + G_hat @ u  # (7)
    dev = DF + DG @ u
    Pyy = R + (Wc[:, None] * dev).T @ dev  # (9)
    e = y_hat - y_d
    return float(e @ Q1 @ e + np.trace(Q4 @ Pyy) + u @ Q2 @ u)


def random_problem(rng, N, s, spread):
    F = rng.normal(size=s) + spread * rng.normal(size=(2 * N + 1, s))
    G = (
        2 * np.eye(s)
        + 0.3 * rng.normal(size=(s, s))
        + spread * rng.normal(size=(2 * N + 1, s, s))
    )
    Q1 = np.diag(rng.uniform(0.5, 2.0, s))
    Q2 = np.diag(rng.uniform(0.01, 0.5, s))
    Q3 = -np.diag(rng.uniform(0, 1, s)) @ Q1
    return F, G, rng.normal(size=s), Q1, Q2, Q3


@pytest.mark.parametrize(
    "N,s,alpha,spread",
    [(4, 2, 0.8, 0.5), (6, 3, 1.0, 0.5), (65, 2, 1e-3, 1e-3), (10, 1, 0.3, 0.2)],
)
def test_theorem1_is_the_minimiser_of_14(rng, N, s, alpha, spread):
    w = da.UTWeights.create(N, alpha, 2.0)
    Wm = w.Wm.astype(np.longdouble)
    Wc = w.Wc.astype(np.longdouble)
    for _ in range(3):
        F, G, y_d, Q1, Q2, Q3 = random_problem(rng, N, s, spread)
        R = 0.01 * np.eye(s)
        u = da.ut_control_law(F, G, y_d, np.diag(Q1), np.diag(Q2), np.diag(Q3), w)
        args = tuple(
            a.astype(np.longdouble) for a in (F, G, y_d, Q1, Q2, Q1 + Q3, R)
        ) + (Wm, Wc)
        res = minimize(
            direct_cost, np.zeros(s), args=args, method="BFGS", options={"gtol": 1e-10}
        )
        np.testing.assert_allclose(u, res.x, rtol=1e-5, atol=1e-6)
        # no worse than the optimiser's minimum, up to the rounding of the
        # law's float64 UT sums: relative eps * sum |W| (about 1e-8 at
        # alpha = 1e-3, where |W_0| = 2.2e7), whatever the BLAS kernels
        rounding = 16 * np.finfo(float).eps * np.abs(w.Wc).sum() + 1e-12
        assert direct_cost(u, *args) <= res.fun * (1 + rounding)


def test_hce_reduces_to_certainty_equivalence(rng):
    N, s = 65, 2
    w = da.UTWeights.create(N)
    F, G, y_d, Q1, Q2, _ = random_problem(rng, N, s, 1e-3)
    u = da.ut_control_law(F, G, y_d, np.diag(Q1), np.diag(Q2), -np.diag(Q1), w)
    f_hat = F[0] + w.w * (F[1:] - F[0]).sum(0)
    G_hat = G[0] + w.w * (G[1:] - G[0]).sum(0)
    # CE law: minimise ||Q1^(1/2) (f + G u - y_d)||^2 + ||Q2^(1/2) u||^2 by least squares
    A = np.vstack([np.sqrt(Q1) @ G_hat, np.sqrt(Q2)])
    b = np.concatenate([np.sqrt(Q1) @ (y_d - f_hat), np.zeros(s)])
    np.testing.assert_allclose(u, np.linalg.lstsq(A, b, rcond=None)[0], rtol=1e-10)
    # and differs from it once caution is switched on
    u_caut = da.ut_control_law(F, G, y_d, np.diag(Q1), np.diag(Q2), 0 * np.diag(Q1), w)
    assert not np.allclose(u_caut, u, rtol=1e-6)


def test_law_is_batched(rng):
    N, s = 5, 2
    w = da.UTWeights.create(N, 0.9, 2.0)
    Fs, Gs, yds = [], [], []
    for _ in range(3):
        F, G, y_d, Q1, Q2, Q3 = random_problem(rng, N, s, 0.3)
        Fs.append(F), Gs.append(G), yds.append(y_d)
    q = (np.diag(Q1), np.diag(Q2), np.diag(Q3))
    ub = da.ut_control_law(np.array(Fs), np.array(Gs), np.array(yds), *q, w)
    for b in range(3):
        np.testing.assert_allclose(
            ub[b], da.ut_control_law(Fs[b], Gs[b], yds[b], *q, w), rtol=1e-12
        )


def test_modes_set_q3():
    Q1 = np.diag([2.0, 3.0])
    np.testing.assert_array_equal(da.q3_for_mode("hce", Q1), -Q1)
    np.testing.assert_array_equal(da.q3_for_mode("cautious", Q1), 0 * Q1)
    np.testing.assert_allclose(da.q3_for_mode("dual", Q1), -0.7 * Q1)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (
            {"Q1": np.array([[1.0, 0.1], [0.1, 1.0]])},
            "'Q1' parameter of DualIDCController must be a diagonal",
        ),
        ({"Q1": -np.eye(2)}, "'Q1' parameter .* real positive"),
        ({"Q2": np.zeros((2, 2))}, "'Q2' parameter .* real positive"),
        (
            {"Q3": 0.5 * np.eye(2)},
            r"'Q3' parameter of DualIDCController must satisfy -Q1 <= Q3 <= 0 element-wise. Got diag\(\[0.5, 0.5\]\)",
        ),
        ({"Q3": -2 * np.eye(2)}, "'Q3' parameter .* -Q1 <= Q3 <= 0"),
        (
            {"Q1": np.eye(3)},
            r"'Q1' parameter of DualIDCController; expected \(2, 2\) but found \(3, 3\)",
        ),
        ({"R": np.eye(3)}, r"'R' parameter .* expected \(2, 2\)"),
        ({"P0": np.eye(3)}, r"'P0' parameter .* expected \(65, 65\)"),
        ({"Q_rho": np.eye(2)}, r"'Q_rho' parameter .* expected \(65, 65\)"),
        ({"mode": "bold"}, "'mode' parameter"),
        ({"estimator": "pf"}, "'estimator' parameter"),
        ({"u_max": -1.0}, "'u_max' parameter"),
        ({"alpha": -1.0}, "'alpha' parameter"),
        ({"Q_delta": -0.1 * np.eye(2)}, "'Q_delta' parameter .* elements >= 0"),
        ({"Q_delta": np.ones((2, 2))}, "'Q_delta' parameter .* diagonal"),
        ({"Q_delta": np.eye(3)}, r"'Q_delta' parameter .* expected \(2, 2\)"),
        (
            {"Q2": np.zeros((2, 2)), "Q_delta": np.diag([0.01, 0.0])},
            r"'Q2' parameter of DualIDCController must be positive where Q_delta "
            r"is 0 \(Q2 \+ Q_delta > 0\)",
        ),
        ({"Q2": -np.eye(2), "Q_delta": np.eye(2)}, "'Q2' parameter .* >= 0"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        da.DualIDCController(2, 1, 0, **kwargs)


def linearised_cost(u, f, G, A, C, P, y_d, Q1, Q2, Q4, R):
    """(14) with the EKF's covariance P_yy(u) = R + H(u) P H(u)'."""
    H = A + np.einsum("ijn,j->in", C, u)
    e = f + G @ u - y_d
    return e @ Q1 @ e + np.trace(Q4 @ (R + H @ P @ H.T)) + u @ Q2 @ u


@pytest.mark.parametrize("s,N", [(2, 65), (3, 12), (1, 7)])
def test_linearised_law_is_the_minimiser_of_14(rng, s, N):
    for _ in range(3):
        f, y_d = rng.normal(size=s), rng.normal(size=s)
        G = 2 * np.eye(s) + 0.3 * rng.normal(size=(s, s))
        A, C = rng.normal(size=(s, N)), rng.normal(size=(s, s, N))
        B = rng.normal(size=(N, N))
        P = 0.05 * B @ B.T / N
        Q1 = np.diag(rng.uniform(0.5, 2, s))
        Q2 = np.diag(rng.uniform(0.01, 0.5, s))
        Q3 = -np.diag(rng.uniform(0, 1, s)) @ Q1
        R = 0.01 * np.eye(s)
        u = da.linearised_control_law(
            f, G, A, C, P, y_d, np.diag(Q1), np.diag(Q2), np.diag(Q3)
        )
        args = (f, G, A, C, P, y_d, Q1, Q2, Q1 + Q3, R)
        res = minimize(
            linearised_cost,
            np.zeros(s),
            args=args,
            method="BFGS",
            options={"gtol": 1e-10},
        )
        np.testing.assert_allclose(u, res.x, rtol=1e-6, atol=1e-7)


def test_linearised_and_unscented_laws_agree_for_tiny_spread(rng):
    """With alpha -> 0 the UT of a smooth map is its linearisation."""
    layout = da.NetworkLayout(2, 1, 0)
    N = layout.n_weights
    z, x = rng.uniform(-0.2, 0.2, N), rng.normal(size=2)
    P = 1e-4 * np.eye(N)
    w = da.UTWeights.create(N, 1e-3, 0.0)  # beta = 0: no kurtosis correction
    Z, _ = da.sigma_points(z, P, w)
    F, G = layout.evaluate(Z, x[None, :])
    f, G0, A, C = layout.jacobians(z, x)
    q = (np.ones(2), 0.01 * np.ones(2), np.zeros(2))
    y_d = np.array([0.5, -0.5])
    u_ut = da.ut_control_law(F, G, y_d, *q, w)
    u_lin = da.linearised_control_law(f, G0, A, C, P, y_d, *q)
    np.testing.assert_allclose(u_ut, u_lin, rtol=1e-4)


# -- the input-change penalty Q_Delta ||u_k - u_{k-1}||^2 ---------------------


def delta_cost(u, u_prev, Qd, *args):
    """(14) + (u - u_{k-1})' Q_Delta (u - u_{k-1}) (extended precision)."""
    du = np.asarray(u, dtype=np.longdouble) - u_prev
    return direct_cost(u, *args) + float(du @ Qd @ du)


def linearised_delta_cost(u, u_prev, Qd, *args):
    """The EKF's (14) + (u - u_{k-1})' Q_Delta (u - u_{k-1})."""
    du = u - u_prev
    return linearised_cost(u, *args) + du @ Qd @ du


def delta_problem(rng, s, zero_q2):
    """Q_Delta > 0, u_{k-1}, and Q2 (0 when ``zero_q2``: Q_Delta regularises)."""
    Qd = np.diag(rng.uniform(0.05, 1.0, s))
    Q2 = np.zeros((s, s)) if zero_q2 else np.diag(rng.uniform(0.01, 0.5, s))
    return Qd, Q2, rng.normal(size=s)


@pytest.mark.parametrize("zero_q2", [False, True])
@pytest.mark.parametrize(
    "N,s,alpha,spread",
    [(4, 2, 0.8, 0.5), (6, 3, 1.0, 0.5), (65, 2, 1e-3, 1e-3), (10, 1, 0.3, 0.2)],
)
def test_input_change_law_is_the_minimiser_of_14_plus_the_penalty(
    rng, N, s, alpha, spread, zero_q2
):
    """(14) + (u - u_{k-1})' Q_Delta (u - u_{k-1}), minimised by BFGS."""
    w = da.UTWeights.create(N, alpha, 2.0)
    Wm = w.Wm.astype(np.longdouble)
    Wc = w.Wc.astype(np.longdouble)
    for _ in range(3):
        F, G, y_d, Q1, _, Q3 = random_problem(rng, N, s, spread)
        Qd, Q2, u_prev = delta_problem(rng, s, zero_q2)
        R = 0.01 * np.eye(s)
        q = (np.diag(Q1), np.diag(Q2), np.diag(Q3))
        u = da.ut_control_law(F, G, y_d, *q, w, np.diag(Qd), u_prev)
        args = tuple(
            a.astype(np.longdouble) for a in (u_prev, Qd, F, G, y_d, Q1, Q2, Q1 + Q3, R)
        ) + (Wm, Wc)
        res = minimize(
            delta_cost, np.zeros(s), args=args, method="BFGS", options={"gtol": 1e-10}
        )
        # tolerances relative to the cost's scale: the law's float64 UT sums
        # round to eps * sum |W| of it (about 1e-8 at alpha = 1e-3)
        scale = abs(res.fun) + 1.0
        rounding = 16 * np.finfo(float).eps * np.abs(w.Wc).sum() + 1e-12
        gap = res.fun - delta_cost(u, *args)
        assert gap >= -rounding * scale  # no worse than the optimiser
        # J is quadratic with Hessian 2 (G' Q1 G + N_GG + Q2 + Q_Delta), at
        # least 2 min(Q2 + Q_Delta): where J(x) - J(u) bounds |x - u|, the
        # optimiser's x says u is the minimum (BFGS stops early in the stiff
        # directions of N_GG at alpha = 1e-3, so x alone would not do)
        m = np.min(np.diag(Q2) + np.diag(Qd))
        assert m * np.sum((res.x - u) ** 2) <= gap + rounding * scale
        # and BFGS started at u finds nothing lower
        again = minimize(
            delta_cost, u, args=args, method="BFGS", options={"gtol": 1e-10}
        )
        assert again.fun >= delta_cost(u, *args) - rounding * scale


@pytest.mark.parametrize("s,N", [(2, 65), (3, 12), (1, 7)])
def test_linearised_input_change_law_is_its_minimiser(rng, s, N):
    for zero_q2 in (False, True):
        f, y_d = rng.normal(size=s), rng.normal(size=s)
        G = 2 * np.eye(s) + 0.3 * rng.normal(size=(s, s))
        A, C = rng.normal(size=(s, N)), rng.normal(size=(s, s, N))
        B = rng.normal(size=(N, N))
        P = 0.05 * B @ B.T / N
        Q1 = np.diag(rng.uniform(0.5, 2, s))
        Q3 = -np.diag(rng.uniform(0, 1, s)) @ Q1
        Qd, Q2, u_prev = delta_problem(rng, s, zero_q2)
        R = 0.01 * np.eye(s)
        q = (np.diag(Q1), np.diag(Q2), np.diag(Q3))
        u = da.linearised_control_law(f, G, A, C, P, y_d, *q, np.diag(Qd), u_prev)
        args = (u_prev, Qd, f, G, A, C, P, y_d, Q1, Q2, Q1 + Q3, R)
        res = minimize(
            linearised_delta_cost,
            np.zeros(s),
            args=args,
            method="BFGS",
            options={"gtol": 1e-10},
        )
        np.testing.assert_allclose(u, res.x, rtol=1e-6, atol=1e-7)
        scale = abs(res.fun) + 1.0  # the cost's scale
        gap = res.fun - linearised_delta_cost(u, *args)
        assert gap >= -1e-12 * scale
        m = np.min(np.diag(Q2) + np.diag(Qd))  # the Hessian is at least 2 m I
        assert m * np.sum((res.x - u) ** 2) <= gap + 1e-12 * scale


def test_zero_input_change_penalty_is_the_law_of_11_bit_for_bit(rng):
    N, s = 65, 2
    w = da.UTWeights.create(N)
    F, G, y_d, Q1, Q2, Q3 = random_problem(rng, N, s, 1e-3)
    q = (np.diag(Q1), np.diag(Q2), np.diag(Q3))
    u_prev = rng.normal(size=s)
    u = da.ut_control_law(F, G, y_d, *q, w)
    for q_delta in (None, np.zeros(s)):
        u_d = da.ut_control_law(F, G, y_d, *q, w, q_delta, u_prev)
        np.testing.assert_array_equal(u_d, u)
        terms = da.ut_law_terms(F, G, q[0] + q[2], w)
        np.testing.assert_array_equal(
            da.solve_law(terms, y_d, q[0], q[1], q_delta, u_prev), u
        )
        f_hat, G_hat = terms.f_hat, terms.G_hat
        np.testing.assert_array_equal(
            da.idc_solve(f_hat, G_hat, y_d, *q[:2], q_delta=q_delta, u_prev=u_prev),
            da.idc_solve(f_hat, G_hat, y_d, *q[:2]),
        )
    # q_delta = 0 needs no u_prev; a nonzero one does
    da.idc_solve(f_hat, G_hat, y_d, *q[:2], q_delta=np.zeros(s))
    with pytest.raises(TypeError, match="'u_prev' parameter of idc_solve"):
        da.idc_solve(f_hat, G_hat, y_d, *q[:2], q_delta=np.ones(s))


def test_input_change_penalty_leaves_the_steady_input_of_11(rng):
    """At u_{k-1} = u of (11) the Q_Delta terms cancel: u_k = u_{k-1}."""
    N, s = 6, 3
    w = da.UTWeights.create(N, 1.0, 2.0)
    F, G, y_d, Q1, Q2, Q3 = random_problem(rng, N, s, 0.5)
    q = (np.diag(Q1), np.diag(Q2), np.diag(Q3))
    u_star = da.ut_control_law(F, G, y_d, *q, w)
    q_delta = rng.uniform(0.1, 5.0, s)
    u = da.ut_control_law(F, G, y_d, *q, w, q_delta, u_star)
    np.testing.assert_allclose(u, u_star, rtol=1e-12, atol=1e-14)
    # from another u_{k-1} it moves only part of the way to u_star
    u_prev = u_star + rng.normal(size=s)
    u = da.ut_control_law(F, G, y_d, *q, w, q_delta, u_prev)
    assert 0 < np.linalg.norm(u - u_star) < np.linalg.norm(u_prev - u_star)


def test_input_change_law_is_batched(rng):
    N, s = 5, 2
    w = da.UTWeights.create(N, 0.9, 2.0)
    problems = [random_problem(rng, N, s, 0.3) for _ in range(3)]
    Q1, Q2, Q3 = problems[0][3:]
    q = (np.diag(Q1), np.diag(Q2), np.diag(Q3))
    Fs, Gs, yds = (np.array([pr[i] for pr in problems]) for i in range(3))
    u_prev = rng.normal(size=(3, s))
    q_delta = np.array([0.2, 0.7])
    ub = da.ut_control_law(Fs, Gs, yds, *q, w, q_delta, u_prev)
    for b in range(3):
        np.testing.assert_allclose(
            ub[b],
            da.ut_control_law(Fs[b], Gs[b], yds[b], *q, w, q_delta, u_prev[b]),
            rtol=1e-12,
        )
