"""The receding-horizon dual law (dualadapt.control.predictive).

H = 1 is the one-step law (11) to the bit. The cost J(u) of the module notes
is transcribed here for the UKF (sigma points built from a Cholesky factor
of P, each rolled out H steps in a plain loop, the textbook UT sums with the
weights written out from alpha, beta, kappa) and for the EKF (the mean rolled
out, tr(Q4 H_j P H_j') from the Jacobians at the predicted regressor), and the
law's u is checked against a dense grid minimum of that transcription on a
double integrator that is linear in its weights, and for the MLPs against
the transcription's gradient. On the integrator with unknown gain the cost
has a closed form (spread j^2 u^2 P through the sigma points, u^2 P for the
EKF). The batched, python-control and OnlineController paths give the
native loop's u, and the probing law composes with the horizon as
documented: exactly where the rolled-out outputs are affine in u, and with
the transcribed tail's gradient for the MLPs.
"""

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.control.predictive import RecedingHorizon

#: alpha of the UT in the transcription tests: with it the textbook sums
#: sum_i W_c(i) (Y_i - mean)^2 lose no digits (at the preset's alpha = 1e-3
#: W_c(0) is about -2e7 and they keep about 8: see the default-alpha test).
ALPHA = 0.5


def nominal_model(s):
    """Known f0(x), G0(x) for the nominal-model cases (they broadcast over x,
    and depend on x so that the rollout must re-evaluate them)."""

    def f0(x):
        return 0.4 * np.tanh(x[..., -s:]) + 0.05

    def G0(x):
        return (0.3 + 0.1 * np.cos(x[..., :1]))[..., None] * np.eye(s)

    return f0, G0


def controller(s, estimator="ukf", mode="dual", nominal=False, **kw):
    """A DualIDCController with the paper's MLPs, n = 1, p = 0 (or n = 2, p = 0
    for s = 1, so that the regressor has two entries for the nominal model)."""
    n = 1 if s == 2 else 2
    if nominal:
        kw["f0"], kw["G0"] = nominal_model(s)
    return da.DualIDCController(
        s, n, 0, estimator=estimator, mode=mode, hidden_f=4, hidden_g=3, **kw
    )


def advanced(core, rng, steps=4, y_scale=0.3):
    """The core's state after a few steps with random measurements and targets."""
    state = core.initial_state((), rng=7)
    for _ in range(steps):
        y = rng.normal(0.0, y_scale, core.s)
        _, state, _ = core.advance(state, y, rng.normal(0.0, y_scale, core.s))
    return state


def ut_weights(weights):
    """gamma, W_m, W_c of Section III-A written out from alpha, beta, kappa."""
    N, a, b, k = weights.n, weights.alpha, weights.beta, weights.kappa
    lam = a * a * (N + k) - N
    Wm = np.full(2 * N + 1, 0.5 / (N + lam))
    Wc = Wm.copy()
    Wm[0] = lam / (N + lam)
    Wc[0] = lam / (N + lam) + 1.0 - a * a + b
    return np.sqrt(N + lam), Wm, Wc


def ukf_steps(core, z, P, x, y_d, u, H):
    """Per-step cost (14) less tr(Q4 R) of the UKF's rolled-out sigma points.

    u : (C, s) candidates held over H. Returns (H, C). The points are
    z, z + gamma L[:, i], z - gamma L[:, i] with L = cholesky(P); each is
    rolled out by its own regressor, y_{k+j} = f + G u (nominal model
    included), x_{k+j} = shift(x_{k+j-1}, y_{k+j}, u).
    """
    lay, nominal = core.layout, core.estimator.nominal
    gamma, Wm, Wc = ut_weights(core.estimator.weights)
    L = np.linalg.cholesky(P)
    N = z.size
    points = [z] + [z + gamma * L[:, i] for i in range(N)]
    points += [z - gamma * L[:, i] for i in range(N)]
    C, s = u.shape
    Y = np.empty((2 * N + 1, H, C, s))
    for i, Zi in enumerate(points):
        xi = np.broadcast_to(x, (C, x.size))
        for j in range(H):
            f, G = lay.evaluate(Zi, xi)
            if nominal is not None:
                f0, G0 = nominal.evaluate(xi)
                f, G = f + f0, G + G0
            y = f + np.einsum("cij,cj->ci", G, u)
            Y[i, j] = y
            xi = lay.regressor.shift(xi, y, u)
    costs = np.empty((H, C))
    for j in range(H):
        mean = np.einsum("i,ics->cs", Wm, Y[:, j])
        dev = Y[:, j] - mean
        spread = np.einsum("i,ic->c", Wc, (dev * dev * core.q4).sum(-1))
        costs[j] = ((y_d - mean) ** 2 * core.q1).sum(-1) + spread
    return costs


def ekf_steps(core, z, P, x, y_d, u, H):
    """Per-step cost of the EKF's rollout, u (C, s) held: the mean at z and
    tr(Q4 H_j P H_j'), H_j = A_j + sum_l u_l C_j,l from the Jacobians at the
    predicted regressor x_{k+j-1} of each candidate. Returns (H, C)."""
    lay, nominal = core.layout, core.estimator.nominal
    C_, s = u.shape
    xi = np.broadcast_to(x, (C_, x.size))
    costs = np.empty((H, C_))
    for j in range(H):
        f, G, A, C = lay.jacobians(z, xi)
        if nominal is not None:
            f0, G0 = nominal.evaluate(xi)
            f, G = f + f0, G + G0
        y = f + np.einsum("cij,cj->ci", G, u)
        Hj = A + np.einsum("cimn,cm->cin", C, u)  # A + sum_m u_m C[:, m, :]
        spread = np.einsum("i,cin,nk,cik->c", core.q4, Hj, P, Hj)
        costs[j] = ((y_d - y) ** 2 * core.q1).sum(-1) + spread
        xi = lay.regressor.shift(xi, y, u)
    return costs


def input_cost(core, u, u_prev):
    """u' Q2 u + (u - u_prev)' Q_delta (u - u_prev), u (C, s)."""
    J = (u * u * core.q2).sum(-1)
    if core.q_delta is not None:
        J = J + ((u - u_prev) ** 2 * core.q_delta).sum(-1)
    return J


def package_cost(core, H, state, y_d, u):
    """RecedingHorizon._cost and the per-step rollout.cost at one u (s,)."""
    rollout = RecedingHorizon(H).horizon_of(
        core, state.evaluation, state.z, state.x_prev
    )
    outs = rollout.rollout(u[None, None, :], H)  # one candidate, one move
    per_step = rollout.cost(outs, core.q1, core.q4, y_d)
    J = RecedingHorizon._cost(core, rollout, outs, y_d, u, state.u_prev)
    return float(J), np.array([float(c[0]) for c in per_step])


# -- H = 1 ------------------------------------------------------------------

VARIANTS = {
    "plain": {},
    "q_delta_u_max": {"Q_delta": 0.05, "u_max": 0.05},
    "nominal": {"nominal": True, "Q_delta": 0.02, "u_max": 0.3},
}


@pytest.mark.parametrize("s", [1, 2])
@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("mode", ["hce", "cautious", "dual"])
@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
def test_horizon_one_is_the_one_step_law_to_the_bit(estimator, mode, variant, s, rng):
    core = controller(s, estimator, mode, **VARIANTS[variant]).core
    state = advanced(core, rng)
    for _ in range(2):  # two references, two warm starts
        y_d = rng.normal(0.0, 0.5, s)
        u_start = rng.normal(0.0, 1.0, s)
        u = RecedingHorizon(1).control(
            core, state.evaluation, state.z, state.x_prev, y_d, state.u_prev, u_start
        )
        np.testing.assert_array_equal(u, core.law(state.evaluation, y_d, state.u_prev))


# -- the cost -----------------------------------------------------------------


@pytest.mark.parametrize(
    "estimator,mode,s,nominal",
    [
        ("ukf", "dual", 2, False),
        ("ukf", "hce", 2, True),
        ("ukf", "cautious", 1, True),
        ("srukf", "dual", 2, False),
        ("srukf", "cautious", 1, False),
    ],
)
def test_sigma_point_cost_is_the_transcribed_expected_cost(
    estimator, mode, s, nominal, rng
):
    H = 4
    core = controller(
        s, estimator, mode, nominal, alpha=ALPHA, P0=0.3, Q_delta=0.02
    ).core
    state = advanced(core, rng)
    P = core.estimator.covariance(state[1])  # P, or S S' for the SR-UKF
    y_d = rng.normal(0.0, 0.3, s)
    for u in (np.zeros(s), rng.normal(0.0, 0.8, s), np.full(s, -1.5)):
        J, per_step = package_cost(core, H, state, y_d, u)
        want = ukf_steps(core, state.z, P, state.x_prev, y_d, u[None, :], H)[:, 0]
        np.testing.assert_allclose(per_step, want, rtol=1e-9, atol=1e-12)
        total = want.sum() + input_cost(core, u[None, :], state.u_prev)[0]
        np.testing.assert_allclose(J, total, rtol=1e-9, atol=1e-12)


def test_sigma_point_cost_at_the_preset_alpha(rng):
    """alpha = 1e-3: the package's central-form sums against the textbook
    ones, which lose about eight digits to W_c(0) = -2e7 (1e-8 seen)."""
    core = controller(2, "ukf", "dual", P0=0.3).core
    state = advanced(core, rng)
    y_d = rng.normal(0.0, 0.3, 2)
    for u in (np.zeros(2), np.array([0.3, -0.7])):
        J, _ = package_cost(core, 3, state, y_d, u)
        want = ukf_steps(core, state.z, state.P, state.x_prev, y_d, u[None, :], 3)
        total = want.sum() + input_cost(core, u[None, :], state.u_prev)[0]
        np.testing.assert_allclose(J, total, rtol=1e-6)


@pytest.mark.parametrize(
    "mode,s,nominal", [("dual", 2, False), ("hce", 2, True), ("cautious", 1, True)]
)
def test_ekf_cost_is_the_transcribed_linearised_cost(mode, s, nominal, rng):
    H = 4
    core = controller(s, "ekf", mode, nominal, P0=0.3, Q_delta=0.02).core
    state = advanced(core, rng)
    y_d = rng.normal(0.0, 0.3, s)
    for u in (np.zeros(s), rng.normal(0.0, 0.8, s), np.full(s, 1.2)):
        J, per_step = package_cost(core, H, state, y_d, u)
        want = ekf_steps(core, state.z, state.P, state.x_prev, y_d, u[None, :], H)[:, 0]
        np.testing.assert_allclose(per_step, want, rtol=1e-9, atol=1e-12)
        total = want.sum() + input_cost(core, u[None, :], state.u_prev)[0]
        np.testing.assert_allclose(J, total, rtol=1e-9, atol=1e-12)


def gain_core(estimator, H, mode="dual", **kw):
    """The integrator with unknown gain: f0 = y_k known, G~ = b one weight."""
    basis = da.BasisApproximator(
        lambda x: np.zeros((*np.shape(x)[:-1], 0)),
        lambda x: np.ones((*np.shape(x)[:-1], 1)),
        s=1,
        n=1,
        p=0,
        n_f=0,
        n_g=1,
        name="gain",
    )
    return da.DualIDCController(
        1, 1, 0, approximator=basis, estimator=estimator, horizon=H, mode=mode,
        f0=lambda x: x[..., :1], alpha=ALPHA, **kw,
    ).core  # fmt: skip


@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
def test_cost_of_the_integrator_with_unknown_gain_in_closed_form(estimator):
    """y_{k+1} = y_k + b u_k, b ~ N(b_hat, P): with u held y_{k+j} = y + j b u,
    mean y + j b_hat u and variance j^2 u^2 P, which the UT of a linear
    function gives exactly; the EKF's spread is u^2 P at every step (the
    Jacobian at the predicted regressor, its dependence on b left out)."""
    b_hat, P_b, y, y_d, H = 0.7, 0.4, 0.3, 1.0, 4
    core = gain_core(estimator, H, mode="dual", Q_delta=0.1)
    z, x, P = np.array([b_hat]), np.array([y]), np.array([[P_b]])
    state = core.initial_state((), z0=z)._replace(x_prev=x, u_prev=np.array([0.2]))
    kept = np.sqrt(P) if estimator == "srukf" else P
    evaluation, _, _ = core.evaluate(z, kept, x)
    state = state._replace(evaluation=evaluation)
    j = np.arange(1, H + 1)
    for u in (0.0, 0.5, -1.3):
        J, per_step = package_cost(core, H, state, np.array([y_d]), np.array([u]))
        spread = j**2 if estimator != "ekf" else np.ones(H)
        q4 = 0.3  # dual: Q4 = Q1 + Q3 = (1 - 0.7) Q1
        want = (y_d - y - j * b_hat * u) ** 2 + q4 * spread * u * u * P_b
        np.testing.assert_allclose(per_step, want, rtol=1e-12, atol=1e-14)
        total = want.sum() + 0.01 * u * u + 0.1 * (u - 0.2) ** 2
        np.testing.assert_allclose(J, total, rtol=1e-12)


@pytest.mark.parametrize(
    "estimator",
    [
        "ukf",
        "srukf",
        "ekf",
    ],
)
@pytest.mark.parametrize("H", [3, 5])
def test_the_law_is_a_stationary_point_of_its_cost(estimator, H, rng):
    """MLP, no bound: the gradient of the transcribed J (central differences)
    vanishes at the law's u (2e-7 seen for the UKF)."""
    core = controller(2, estimator, "dual", horizon=H, alpha=ALPHA, P0=0.3).core
    state = advanced(core, rng)
    P = core.estimator.covariance(state[1])
    y_d = rng.normal(0.0, 0.3, 2)
    u = core.predictive_law(state.evaluation, state.z, state.x_prev, y_d, state.u_prev)
    steps = ekf_steps if estimator == "ekf" else ukf_steps

    def J(c):
        J_ = steps(core, state.z, P, state.x_prev, y_d, c, H).sum(0)
        return J_ + input_cost(core, c, state.u_prev)

    h, E = 1e-5, np.eye(2)
    grad = (J(u + h * E) - J(u - h * E)) / (2 * h)
    curvature = (J(u + 1e-2 * E) + J(u - 1e-2 * E) - 2 * J(u[None])) / 1e-4
    assert np.all(curvature > 0)  # a minimum, not a saddle
    # |grad| / curvature bounds the distance to the minimum
    assert np.all(np.abs(grad) / curvature < 1e-5), (u, grad, curvature)


# -- the minimiser, on a double integrator linear in its weights --------------


def arx_basis(s):
    """phi_f(x) = x, phi_G = [1]: an ARX model, n = 2, p = 1, linear in z.

    x = [y_{k-1}, y_k, u_{k-1}] (blocks of s), f_i = theta_i' x, G = Gamma.
    """
    return da.BasisApproximator(
        lambda x: np.asarray(x, dtype=float),
        lambda x: np.ones((*np.shape(x)[:-1], 1)),
        s=s,
        n=2,
        p=1,
        n_f=3 * s,
        n_g=1,
        name="ARX",
    )


def double_integrator_weights(*g):
    """y_{k+1} = 2 y_k - y_{k-1} + g (u_k + u_{k-1}) per output, decoupled."""
    s = len(g)
    theta = np.zeros((s, 3 * s))
    for i, gi in enumerate(g):
        theta[i, i], theta[i, s + i], theta[i, 2 * s + i] = -1.0, 2.0, gi
    return np.concatenate([theta.ravel(), np.diag(g).ravel()])


@pytest.mark.parametrize(
    "gains,H,u_max",
    [
        ((0.02,), 3, 6.0),
        ((0.02,), 5, 1.2),
        ((0.02, 0.05), 3, 4.0),
        ((0.02, 0.05), 5, 1.2),
    ],
)
@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_the_law_is_the_grid_minimum_of_the_transcribed_cost(
    estimator, gains, H, u_max
):
    """J is a quadratic in u here (the rolled-out outputs are affine in u), so
    Gauss-Newton must land on its box-bounded minimum; a dense grid (s = 1) or
    a coarse grid refined around its best point (s = 2) finds it independently.
    The cases include minima inside the box and on its edge. For s = 2 the
    two loops are decoupled (diagonal P), J is a sum of a function of u_1 and
    one of u_2, so clipping each input is the box-bounded minimum (with
    correlated weights it is not, and the law, which clips, is off by ~4e-10
    in J here: the documented "bounded by u_max", not a minimum on the box)."""
    s = len(gains)
    core = da.DualIDCController(
        s, 2, 1, approximator=arx_basis(s), horizon=H, mode="dual",
        Q2=0.01, P0=1e-6, u_max=u_max, alpha=ALPHA, estimator=estimator,
    ).core  # fmt: skip
    z = double_integrator_weights(*gains)
    P = 1e-6 * np.eye(z.size)
    if s == 1:  # correlated weights; for s = 2 they stay apart (decoupled)
        P = P + 1e-7 * np.ones((z.size, z.size))
    x = (
        np.array([0.1, 0.15, 0.3])
        if s == 1
        else np.array([0.1, -0.2, 0.15, -0.1, 0.3, -0.2])
    )
    y_d = np.ones(1) if s == 1 else np.array([1.0, -0.5])
    u_prev = x[-s:]
    evaluation, P, _ = core.evaluate(z, P, x)
    u = core.predictive_law(evaluation, z, x, y_d, u_prev)

    steps = ukf_steps if estimator == "ukf" else ekf_steps

    def J(cand):
        return steps(core, z, P, x, y_d, cand, H).sum(0) + input_cost(
            core, cand, u_prev
        )

    if s == 1:
        grid = np.linspace(-u_max, u_max, 24001)[:, None]
        step = grid[1, 0] - grid[0, 0]
    else:
        coarse = np.linspace(-u_max, u_max, 81)
        mesh = np.stack(np.meshgrid(coarse, coarse, indexing="ij"), -1).reshape(-1, 2)
        best = mesh[J(mesh).argmin()]
        step = (coarse[1] - coarse[0]) / 40
        fine = np.arange(-80, 81) * step
        mesh = best + np.stack(np.meshgrid(fine, fine, indexing="ij"), -1).reshape(
            -1, 2
        )
        grid = mesh[np.all(np.abs(mesh) <= u_max + 1e-12, axis=-1)]
    values = J(grid)
    u_grid = grid[values.argmin()]
    np.testing.assert_allclose(u, u_grid, rtol=0, atol=1.01 * step)
    assert J(u[None, :])[0] <= values.min() + 1e-12 * (1 + abs(values.min()))
    assert np.all(np.abs(u) <= u_max)


def test_the_horizon_settles_a_double_integrator_the_one_step_law_cannot():
    """y_{k+1} = 2 y_k - y_{k-1} + g (u_k + u_{k-1}), g = 0.02, Q2 = 0.01 =
    25 g^2, the model known (tiny P0), a unit step. With H = 1 the loop is
    the one-step inverse with gain K = g / (g^2 + Q2), whose poles have
    modulus sqrt(Q2 / (g^2 + Q2)) = 0.981: after 60 samples the error is
    still about 0.98^60 = 0.3 of its start (0.16 seen). H = 3 settles
    (2.5e-6 seen)."""
    g, q2, T = 0.02, 0.01, 60
    K = g / (g * g + q2)
    a = 1.0 - g * K
    M = np.array([[2 * a, -a, a * g], [1, 0, 0], [-2 * K, K, -K * g]])
    assert np.isclose(np.abs(np.linalg.eigvals(M)).max(), np.sqrt(a))
    final = {}
    for H in (1, 3):
        core = da.DualIDCController(
            1, 2, 1, approximator=arx_basis(1), horizon=H, Q2=q2, P0=1e-8, R=1e-4
        ).core
        state = core.initial_state((), z0=double_integrator_weights(g))
        y, u_prev = [0.0, 0.0], 0.0
        for _ in range(T):
            u, state, _ = core.advance(state, np.array([y[-1]]), np.ones(1))
            y.append(2 * y[-1] - y[-2] + g * (u[0] + u_prev))
            u_prev = u[0]
        final[H] = np.abs(np.array(y[-5:]) - 1.0).max()
    assert final[3] < 1e-2, final
    assert final[1] > 0.05, final


# -- batched, python-control, OnlineController -------------------------------


def trial_of(evaluation, t):
    """Trial t of a batched evaluation (its arrays' first axis)."""
    return type(evaluation)(
        *(a[t] if isinstance(a, np.ndarray) else a for a in evaluation)
    )


@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
def test_batched_gauss_newton_equals_each_trial_alone(estimator, rng):
    """The rollout, its stacked terms and the choice of the best iterate are
    per trial: one Gauss-Newton iteration on a batch of 3 gives each trial's
    own u (the default iterations: see the test after)."""
    core = controller(2, estimator, "dual", u_max=2.0, Q_delta=0.01).core
    state = core.initial_state(z0=core.initial_weights((3,), rng=[0, 1, 2]))
    for _ in range(4):  # H = 1 steps: batched and alone agree to the bit
        _, state, _ = core.advance(state, *rng.normal(0.0, 0.3, (2, 3, 2)))
    y_d = rng.normal(0.0, 0.3, (3, 2))
    ev, z, x, u_prev = state.evaluation, state.z, state.x_prev, state.u_prev
    law = RecedingHorizon(3, iterations=1)
    u = law.control(core, ev, z, x, y_d, u_prev, u_prev)
    for t in range(3):
        alone = law.control(
            core, trial_of(ev, t), z[t], x[t], y_d[t], u_prev[t], u_prev[t]
        )
        np.testing.assert_allclose(u[t], alone, rtol=1e-12, atol=1e-12)
    assert np.abs(u - u_prev).max() > 1e-3  # it moved


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_batched_law_equals_each_trial_alone(estimator, rng):
    """Batch independence across BLAS kernels. At the preset's alpha = 1e-3
    the forward differences of the rolled-out sigma points carry rounding
    that the UT weights amplify (about 1e-3 of u under
    OPENBLAS_CORETYPE=Sandybridge, where batched and single products round
    differently), so the check runs at alpha = 0.5; there the UKF's closed
    loop still moves the last bits to 9e-9 of u under Sandybridge kernels
    (exact under Haswell and Nehalem), hence its 1e-7. The batch-dependent
    early stop this test caught moved u by 1.8e-5 (UKF) and 1.7e-8 (EKF)."""
    tol = 1e-7 if estimator == "ukf" else 1e-12
    core = controller(
        2, estimator, "dual", horizon=3, u_max=2.0, Q_delta=0.01, alpha=ALPHA
    ).core
    z0 = core.initial_weights((3,), rng=[0, 1, 2])
    ys = rng.normal(0.0, 0.3, (5, 3, 2))
    refs = rng.normal(0.0, 0.3, (5, 3, 2))
    batch = core.initial_state(z0=z0)
    alone = [core.initial_state(z0=z0[t]) for t in range(3)]
    for k in range(5):
        u, batch, _ = core.advance(batch, ys[k], refs[k])
        for t in range(3):
            u_t, alone[t], _ = core.advance(alone[t], ys[k, t], refs[k, t])
            np.testing.assert_allclose(u[t], u_t, rtol=tol, atol=tol)


def test_python_control_and_online_controller_give_the_native_u():
    T = 5
    plant = da.paper_plant()
    ctrl = da.DualIDCController(2, 1, 0, horizon=3, u_max=4.0, dt=0.02, name="ctrl")
    assert ctrl.core.horizon == 3
    z0 = ctrl.initial_weights(rng=4)
    loop = ct.interconnect(
        [plant, ctrl],
        inplist=["ctrl.r[0]", "ctrl.r[1]", "plant.e[0]", "plant.e[1]"],
        outlist=["plant.y[0]", "plant.y[1]", "ctrl.u[0]", "ctrl.u[1]"],
    )
    t = 0.02 * np.arange(T)
    r = np.vstack([0.1 * np.sin(np.arange(1, T + 1)), 0.05 * np.ones(T)])
    e = np.random.default_rng(5).normal(0.0, 0.01, (2, T))
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state(z0=z0)])
    resp = ct.input_output_response(loop, t, np.vstack([r, e]), x0)
    y_ct, u_ct = resp.outputs[:2], resp.outputs[2:]
    assert np.abs(u_ct).max() > 1e-3  # the loop moved
    core = ctrl.core
    state = core.initial_state((1,), z0=z0[None])
    oc = da.OnlineController(ctrl, z0=z0)
    for k in range(T):
        u, state, _ = core.advance(state, y_ct[None, :, k], r[None, :, k])
        np.testing.assert_allclose(u[0], u_ct[:, k], rtol=1e-10, atol=1e-10)
        u_oc = oc.step(y_ct[:, k], r[:, k])
        np.testing.assert_allclose(u_oc, u_ct[:, k], rtol=1e-10, atol=1e-10)


# -- composition with the probing law -----------------------------------------


def probing_cores(estimator, horizons):
    return [
        controller(2, estimator, "probing", horizon=H, alpha=ALPHA, P0=0.3).core
        for H in horizons
    ]


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_probing_with_horizon_one_or_two_is_the_probing_law(estimator, rng):
    cores = probing_cores(estimator, (1, 2))
    ys = rng.normal(0.0, 0.3, (5, 2))
    refs = rng.normal(0.0, 0.3, (5, 2))
    states = [c.initial_state((), rng=3) for c in cores]
    for k in range(5):
        outs = [
            c.advance(st, ys[k], refs[k]) for c, st in zip(cores, states, strict=True)
        ]
        np.testing.assert_array_equal(outs[1][0], outs[0][0])
        states = [o[1] for o in outs]


def tail_of(four, ev, z, x, y_d, u_prev):
    """The predictive u and the stacked terms of steps 3 ... H the composed
    probing law adds (IDCCore.probing_law's own call)."""
    return four.predictor.control(four, ev, z, x, y_d, u_prev, u_prev, tail_from=2)


@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
def test_probing_with_horizon_four_adds_the_closed_form_tail(estimator):
    """On the integrator with unknown gain, y_{k+1} = y_k + b u_k, every
    rolled-out output is affine in u (y_{k+j} = y_k + j b u), so the
    Gauss-Newton model of steps 3 and 4 is exact: J_4 - J_1 is (Q1 = 1)
    sum_{j=3,4} (y_d - y - j b_hat u)^2 + s_j u^2 P with s_j = j^2 for
    the sigma points (the variance of j b u) and s_j = 1 for the EKF (its
    H_j = u at every step: the regressor's dependence on b left out)."""
    b_hat, P_b, y, y_d = 0.7, 0.4, 0.3, np.array([1.0])
    one, four = (gain_core(estimator, H, mode="probing", Q_delta=0.1) for H in (1, 4))
    z, x, u_prev = np.array([b_hat]), np.array([y]), np.array([0.2])
    P = np.array([[P_b]])
    kept = np.sqrt(P) if estimator == "srukf" else P  # what the state keeps
    ev, _, _ = one.evaluate(z, kept, x)
    terms = one.estimator.law_terms(ev, one.q4)
    u0, tail = tail_of(four, ev, z, x, y_d, u_prev)
    cand = np.array([[0.0], [0.5], [-1.3], [2.0], u0])
    args = (ev, terms, z, kept, x, y_d, u_prev, cand)
    J1 = one.lookahead.cost(one, *args)
    J4 = four.lookahead.cost(four, *args, tail)
    j = np.array([3.0, 4.0])[:, None]
    u = cand[:, 0]
    spread = j**2 if estimator != "ekf" else np.ones_like(j)
    want = ((y_d[0] - y - j * b_hat * u) ** 2 + spread * u * u * P_b).sum(0)
    np.testing.assert_allclose(J4 - J1, want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    "estimator",
    [
        "ukf",
        "srukf",
        "ekf",
    ],
)
def test_probing_tail_has_the_gradient_of_the_transcribed_tail(estimator, rng):
    """For the MLPs the tail is a Gauss-Newton model about the predictive u_0:
    each rolled-out output linearised in u. Its value drops a constant, but
    its gradient at u_0 is the transcribed tail's (residuals linearised
    exactly to first order); checked by central differences of both."""
    one, four = probing_cores(estimator, (1, 4))
    state = advanced(one, rng)
    ev, z, kept, x = state.evaluation, state.z, state[1], state.x_prev
    P = one.estimator.covariance(kept)
    y_d = rng.normal(0.0, 0.3, 2)
    terms = one.estimator.law_terms(ev, one.q4)
    u0, tail = tail_of(four, ev, z, x, y_d, state.u_prev)
    steps = ekf_steps if estimator == "ekf" else ukf_steps

    def added(c):
        args = (ev, terms, z, kept, x, y_d, state.u_prev, c)
        return four.lookahead.cost(four, *args, tail) - one.lookahead.cost(one, *args)

    def transcribed(c):
        return steps(four, z, P, x, y_d, c, 4)[2:].sum(0)

    E = np.eye(2)
    grad = [
        (f(u0 + h * E) - f(u0 - h * E)) / (2 * h)
        for f, h in ((added, 1e-3), (transcribed, 1e-5))
    ]
    assert np.abs(grad[1]).max() > 1e-3  # a gradient to compare
    np.testing.assert_allclose(
        grad[0], grad[1], rtol=0, atol=1e-4 * np.abs(grad[1]).max()
    )


# -- bad input ----------------------------------------------------------------


@pytest.mark.parametrize("bad", [0, 1.5, True, -3, "3"])
def test_bad_horizon_is_named(bad):
    with pytest.raises(TypeError, match="'horizon' parameter of DualIDCController"):
        da.DualIDCController(2, 1, 0, horizon=bad)
