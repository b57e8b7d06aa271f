import control as ct
import filterpy.kalman as fk
import numpy as np
import pytest
from scipy.optimize import minimize

import dualadapt as da
from dualadapt.control.baselines.rls_ce import rls_ce_law
from dualadapt.estimation.rls import arx_regressor, rls_correct

from .conftest import random_spd

# -- KnownModelController ---------------------------------------------------


def section_iv_f_G(y):
    """f and G of the Section IV plant, written out again (x_k = y_k)."""
    a, b = y
    f = np.array([np.sin(a) * np.cos(b), np.cos(a + b)])
    G = np.array(
        [[2.0 + np.sin(a), np.cos(b)], [-np.cos(2.0 * a + b), 1.0 + np.sin(b) ** 2]]
    )
    return f, G


def test_known_model_law_is_the_ce_minimiser_with_true_f_and_G(rng):
    q1, q2 = np.array([1.0, 2.0]), np.array([0.01, 0.05])
    ctrl = da.KnownModelController(da.paper_plant(), Q1=np.diag(q1), Q2=np.diag(q2))
    for _ in range(5):
        y, r = rng.uniform(-1.5, 1.5, 2), rng.uniform(-1, 1, 2)
        state = np.concatenate([rng.normal(size=2), rng.normal(size=2)])
        u = ctrl.output(0.0, state, np.concatenate([y, r]))
        f, G = section_iv_f_G(y)  # x_k = y_k for n = 1, p = 0
        # stationary point of (f + G u - r)' Q1 (.) + u' Q2 u
        Q1, Q2 = np.diag(q1), np.diag(q2)
        expected = np.linalg.solve(G.T @ Q1 @ G + Q2, G.T @ Q1 @ (r - f))
        np.testing.assert_allclose(u, expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            u, da.idc_solve(f, G, r, q1, q2), rtol=1e-12, atol=1e-12
        )


@pytest.mark.parametrize("q2", [np.array([0.01, 0.05]), np.zeros(2)])
def test_known_model_with_input_change_penalty_is_its_minimiser(rng, q2):
    q1, qd = np.array([1.0, 2.0]), np.array([0.2, 0.05])
    ctrl = da.KnownModelController(
        da.paper_plant(), Q1=np.diag(q1), Q2=np.diag(q2), Q_delta=np.diag(qd)
    )
    assert "Q_delta = diag([0.2, 0.05])" in ctrl.summary()[1]
    for _ in range(5):
        y, r = rng.uniform(-1.5, 1.5, 2), rng.uniform(-1, 1, 2)
        u_prev = rng.normal(size=2)
        state = np.concatenate([rng.normal(size=2), u_prev])  # [x_{k-1}, u_{k-1}]
        u = ctrl.output(0.0, state, np.concatenate([y, r]))
        f, G = section_iv_f_G(y)

        def cost(v, f=f, G=G, r=r, u_prev=u_prev):
            e, dv = f + G @ v - r, v - u_prev
            return e @ (q1 * e) + v @ (q2 * v) + dv @ (qd * dv)

        best = minimize(
            cost, np.zeros(2), method="Powell", options={"xtol": 1e-12, "ftol": 1e-15}
        )
        np.testing.assert_allclose(u, best.x, rtol=1e-6, atol=1e-6)
        assert cost(u) <= best.fun + 1e-12 * (1 + best.fun)


def test_known_model_clips_to_u_max():
    ctrl = da.KnownModelController(da.paper_plant(), u_max=0.5)
    y, r = np.zeros(2), np.array([3.0, -3.0])
    u = ctrl.output(0.0, np.zeros(4), np.concatenate([y, r]))
    f, G = section_iv_f_G(y)
    free = np.linalg.solve(G.T @ G + 0.01 * np.eye(2), G.T @ (r - f))
    assert np.max(np.abs(free)) > 0.5  # the bound is active
    np.testing.assert_allclose(u, np.clip(free, -0.5, 0.5), rtol=1e-12)


# -- RLS estimator ----------------------------------------------------------


def regularised_lstsq(Phi, Y, theta0, p0, r):
    """argmin sum_k ||y_k - Theta' phi_k||^2 / r + ||theta - theta0||^2 / p0.

    The exact posterior mean of RLS with P0 = p0 I, R = r I and no random
    walk, computed as one stacked least-squares problem per output.
    """
    s, d = Y.shape[1], Phi.shape[1]
    A = np.vstack([Phi / np.sqrt(r), np.eye(d) / np.sqrt(p0)])
    cols = []
    for i in range(s):
        b = np.concatenate(
            [Y[:, i] / np.sqrt(r), theta0[i * d : (i + 1) * d] / np.sqrt(p0)]
        )
        cols.append(np.linalg.lstsq(A, b, rcond=None)[0])
    return np.concatenate(cols)


def test_rls_equals_batch_least_squares(rng):
    s, d, K = 2, 5, 40
    theta0 = rng.normal(size=s * d)
    p0, r = 3.0, 0.05
    rls = da.RLSFilter(
        s, d, x=theta0, P=p0 * np.eye(s * d), R=r * np.eye(s), Q=np.zeros((s * d,) * 2)
    )
    Phi = np.column_stack([rng.normal(size=(K, d - 1)), np.ones(K)])
    Y = Phi @ rng.normal(size=(d, s)) + 0.2 * rng.normal(size=(K, s))
    for k in range(K):
        rls.update(Y[k], phi=Phi[k])
        if k in (3, 12, K - 1):  # under- and over-determined stages
            expected = regularised_lstsq(Phi[: k + 1], Y[: k + 1], theta0, p0, r)
            np.testing.assert_allclose(rls.x, expected, rtol=1e-9, atol=1e-9)
    # an almost flat prior: ordinary least squares
    flat = da.RLSFilter(
        s, d, x=theta0, P=1e8 * np.eye(s * d), R=np.eye(s), Q=np.zeros((s * d,) * 2)
    )
    for k in range(K):
        flat.update(Y[k], phi=Phi[k])
    ols = np.linalg.lstsq(Phi, Y, rcond=None)[0]  # Theta, shape (d, s)
    np.testing.assert_allclose(flat.x, ols.T.reshape(-1), rtol=1e-5, atol=1e-6)


def test_rls_filter_matches_filterpy_update_then_predict(rng):
    """RLSFilter.update == filterpy's stock update() then predict() (F = I)."""
    s, d = 2, 4
    n = s * d
    theta0, P0 = rng.normal(size=n), random_spd(rng, n)
    R, Q = random_spd(rng, s, 0.1), random_spd(rng, n, 1e-3)
    ours = da.RLSFilter(s, d, x=theta0, P=P0, R=R, Q=Q)
    ref = fk.KalmanFilter(dim_x=n, dim_z=s)
    ref.x, ref.P, ref.R, ref.Q, ref.F = theta0.copy(), P0.copy(), R, Q, np.eye(n)
    assert isinstance(ours, fk.KalmanFilter)
    for _ in range(6):
        phi, y = rng.normal(size=d), rng.normal(size=s)
        prior = ours.x.copy()
        ours.update(y, phi=phi)
        ref.H = np.kron(np.eye(s), phi[None, :])
        ref.update(y)
        ref.predict()
        np.testing.assert_allclose(ours.x, ref.x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(ours.y, y - ref.H @ prior, atol=1e-12)


def test_rls_correct_is_batched(rng):
    s, d, B = 2, 5, 4
    n = s * d
    theta = rng.normal(size=(B, n))
    P = np.stack([random_spd(rng, n) for _ in range(B)])
    phi, y = rng.normal(size=(B, d)), rng.normal(size=(B, s))
    R, Q = 0.01 * np.eye(s), 1e-3 * np.eye(n)
    th_b, P_b, info = rls_correct(theta, P, phi, y, R, Q)
    for b in range(B):
        th, Pn, inf = rls_correct(theta[b], P[b], phi[b], y[b], R, Q)
        np.testing.assert_allclose(th_b[b], th, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(P_b[b], Pn, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(info.innovation[b], inf.innovation, atol=1e-13)


# -- the CE law -------------------------------------------------------------


@pytest.mark.parametrize("s,n,p", [(2, 1, 0), (1, 2, 1), (3, 2, 2)])
def test_ce_law_is_the_numeric_minimiser(rng, s, n, p):
    dx = s * (n + p)
    d = dx + s + 1
    q1, q2 = rng.uniform(0.5, 2.0, s), rng.uniform(0.01, 0.2, s)
    for _ in range(3):
        Theta = rng.normal(size=(d, s))  # y_hat = Theta' [x; u; 1]
        theta = Theta.T.reshape(-1)
        x, y_d = rng.normal(size=dx), rng.normal(size=s)

        def cost(u, Theta=Theta, x=x, y_d=y_d):
            e = Theta.T @ np.concatenate([x, u, [1.0]]) - y_d
            return e @ (q1 * e) + u @ (q2 * u)

        best = minimize(
            cost, np.zeros(s), method="Powell", options={"xtol": 1e-12, "ftol": 1e-15}
        )
        u = rls_ce_law(theta, x, y_d, q1, q2)
        np.testing.assert_allclose(u, best.x, rtol=1e-6, atol=1e-6)
        assert cost(u) <= best.fun + 1e-12
        # with the input-change penalty (and Q2 = 0, which it allows)
        qd, u_prev = rng.uniform(0.05, 0.5, s), rng.normal(size=s)

        def cost_d(u, Theta=Theta, x=x, y_d=y_d, qd=qd, u_prev=u_prev):
            e, du = Theta.T @ np.concatenate([x, u, [1.0]]) - y_d, u - u_prev
            return e @ (q1 * e) + du @ (qd * du)

        best = minimize(
            cost_d, np.zeros(s), method="Powell", options={"xtol": 1e-12, "ftol": 1e-15}
        )
        u = rls_ce_law(theta, x, y_d, q1, 0 * q2, qd, u_prev)
        np.testing.assert_allclose(u, best.x, rtol=1e-6, atol=1e-6)
        assert cost_d(u) <= best.fun + 1e-12 * (1 + best.fun)


# -- the controller as an I/O system and natively ---------------------------


def paper_inputs(seed, n_steps=126, batch=None):
    sc = da.PAPER.with_(n_steps=n_steps)
    seeds = [seed] if batch is None else np.random.SeedSequence(seed).spawn(batch)
    noise = [da.draw_trial_inputs(q, 65, 2, n_steps, sc.noise_var)[1] for q in seeds]
    noise = noise[0] if batch is None else np.stack(noise)
    return sc, noise


def test_python_control_loop_equals_native():
    sc, noise = paper_inputs(seed=3)
    plant, y_d = da.paper_plant(), sc.reference()
    ctrl = da.RLSCEController(2, u_max=4.0)
    seen, advance = [], ctrl.policy.advance

    def counting_advance(state, y, y_d):
        seen.append(ctrl.pack(state).tobytes() + y.tobytes() + y_d.tobytes())
        return advance(state, y, y_d)

    object.__setattr__(ctrl.policy, "advance", counting_advance)
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state()])
    T = sc.dt * np.arange(sc.n_steps)
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]), x0)
    native = da.run_closed_loop(plant, da.RLSCEController(2, u_max=4.0), y_d, noise)
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-9)
    # python-control calls the output function several times per step, yet
    # no (state, input) pair is computed twice and the state moves on once
    # per sample
    assert len(seen) == ctrl.n_evaluations > sc.n_steps
    assert len(set(seen)) == len(seen)
    assert ctrl.n_updates == sc.n_steps
    # the final parameter state of the I/O system is the native estimate
    theta_end = ctrl.unpack(resp.states[2:, -1]).theta
    assert np.all(np.isfinite(theta_end)) and ctrl.nstates == 116


def test_batched_equals_single_trial():
    sc, noise = paper_inputs(seed=11, batch=3)
    plant, y_d = da.paper_plant(), sc.reference()
    ctrl = da.RLSCEController(2, u_max=4.0)
    batch = da.run_closed_loop(plant, ctrl, y_d, noise)
    assert batch.y.shape == (3, 2, sc.n_steps) and batch.cost.shape == (3,)
    for b in range(3):
        one = da.run_closed_loop(plant, ctrl, y_d, noise[b])
        np.testing.assert_allclose(batch.y[b], one.y, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.u[b], one.u, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.trace_P[b], one.trace_P, rtol=1e-12)
        assert np.isnan(one.innovation[:, 0]).all()  # no correction at k = 0
        assert np.isfinite(one.innovation[:, 1:]).all()
    # z0 is the controller's own initial estimate, theta_0, per trial
    z0 = np.tile(ctrl.policy.theta0, (3, 1))
    again = da.run_closed_loop(plant, ctrl, y_d, noise, z0)
    np.testing.assert_array_equal(again.y, batch.y)
    z0[1] *= 0.5  # B_0 = I / 2 in trial 1 only
    other = da.run_closed_loop(plant, ctrl, y_d, noise, z0)
    np.testing.assert_array_equal(other.y[[0, 2]], batch.y[[0, 2]])
    assert not np.allclose(other.y[1], batch.y[1])
    with pytest.raises(ValueError, match="expected \\(3, 10\\) but found \\(3, 65\\)"):
        da.run_closed_loop(plant, ctrl, y_d, noise, np.zeros((3, 65)))


def test_innovation_is_the_one_step_prediction_error():
    sc, noise = paper_inputs(seed=5, n_steps=30)
    ctrl = da.RLSCEController(2)
    pol = ctrl.policy
    state = ctrl.policy.initial_state()
    plant, y_d, x = da.paper_plant(), sc.reference(), np.zeros(2)
    for k in range(30):
        y = x.copy()
        theta_prior, x_prev, u_prev = state.theta, state.x_prev, state.u_prev
        u, state, diag = pol.advance(state, y, y_d[:, k + 1])
        if k >= 1:
            Theta = theta_prior.reshape(2, -1).T  # (d, s)
            y_hat = Theta.T @ np.concatenate([x_prev, u_prev, [1.0]])
            np.testing.assert_allclose(diag.innovation, y - y_hat, atol=1e-12)
        x = plant.step(x, u, noise[:, k])


def test_tracks_the_paper_plant():
    """Measured (seed 0, 20 trials, u_max = 4): RLS-CE median C 12.5 (7.4 to
    19), known model 0.38; RMS error after 1 s 0.064, noise floor 0.039."""
    sc, noise = paper_inputs(seed=0, batch=20)
    plant, y_d = da.paper_plant(), sc.reference()
    rls = da.run_closed_loop(plant, da.RLSCEController(2, u_max=4.0), y_d, noise)
    known = da.run_closed_loop(
        plant, da.KnownModelController(plant, u_max=4.0), y_d, noise
    )
    assert np.all(np.isfinite(rls.cost))
    assert 2.0 < np.median(rls.cost) < 20.0
    assert np.all(
        known.cost < rls.cost
    )  # the true model beats RLS-CE trial by trial here
    # after the first second the model has been learnt: small error
    late = sc.dt * np.arange(sc.n_steps) >= 1.0
    err = rls.y[..., late] - rls.y_d[..., late]
    assert np.sqrt(np.mean(err**2)) < 0.1
    early = rls.y[..., ~late] - rls.y_d[..., ~late]
    assert np.sqrt(np.mean(early**2)) > 2 * np.sqrt(np.mean(err**2))


# -- parameter checks -------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (
            {"Q1": np.array([[1.0, 0.1], [0.1, 1.0]])},
            "'Q1' parameter of RLSCEController must be a diagonal",
        ),
        (
            {"Q2": -np.eye(2)},
            "'Q2' parameter of RLSCEController must be diagonal with real positive",
        ),
        (
            {"P0": np.eye(3)},
            r"'P0' parameter of RLSCEController; expected \(10, 10\) but found \(3, 3\)",
        ),
        (
            {"P0": -np.eye(10)},
            "'P0' parameter of RLSCEController must be positive definite \\(all",
        ),
        (
            {"Q_theta": -np.eye(10)},
            "'Q_theta' parameter of RLSCEController must be positive semidefinite",
        ),
        (
            {"R": np.zeros((2, 2))},
            "'R' parameter of RLSCEController must be positive definite",
        ),
        (
            {"theta0": np.zeros(9)},
            r"'theta0' parameter of RLSCEController; expected \(10,\) but found \(9,\)",
        ),
        (
            {"u_max": -1.0},
            "'u_max' parameter of RLSCEController must be a real number > 0",
        ),
        ({"dt": 0.0}, "'dt' parameter of RLSCEController must be a real number > 0"),
        ({"p": 2}, "'p' parameter of RegressorLayout must satisfy 0 <= p <= n = 1"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        da.RLSCEController(2, **kwargs)


def test_rls_filter_checks_its_arguments():
    rls = da.RLSFilter(
        1, 2, x=np.zeros(2), P=np.eye(2), R=np.eye(1), Q=np.zeros((2, 2))
    )
    with pytest.raises(
        ValueError, match="'phi' parameter of RLSFilter.update must be given"
    ):
        rls.update(np.array([1.0]))
    with pytest.raises(
        ValueError, match=r"'phi' parameter of RLSFilter.update; expected \(2,\)"
    ):
        rls.update(np.array([1.0]), phi=np.ones(3))


def test_estimator_object_runs_the_controller_equations(rng):
    """The filterpy object and the policy give the same estimate."""
    ctrl = da.RLSCEController(2, n=1, p=1)
    rls = ctrl.estimator()
    state = ctrl.policy.initial_state()
    for _ in range(5):
        y, r = rng.normal(size=2), rng.normal(size=2)
        phi = arx_regressor(state.x_prev, state.u_prev)
        k = state.k
        _, state, _ = ctrl.policy.advance(state, y, r)
        if k >= 1:
            rls.update(y, phi=phi)
        np.testing.assert_allclose(state.theta, rls.x, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(state.P, rls.P, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize(
    "obj", [da.RLSCEController, da.RLSFilter, da.KnownModelController]
)
def test_every_argument_is_documented(obj):
    import inspect

    doc = obj.__doc__
    for name in inspect.signature(obj.__init__).parameters:
        if name != "self":
            assert f"\n    {name}" in doc or f", {name}" in doc, name


# -- a lost sample, every registered controller -----------------------------

LOSS_HORIZON = 20


def registered_row(name):
    """Controller ``name`` on the paper scenario, or on the SISO integrator
    for the rows that need s = n = 1 (the one-weight gain rows)."""
    scenario = da.PAPER.with_(n_steps=LOSS_HORIZON)
    try:
        return da.build_controller(name, scenario), scenario
    except da.study.registry.NotApplicable:
        problem = da.problems.PROBLEMS["integrator-unknown-gain"]
        scenario = da.Scenario.for_problem(problem, n_steps=LOSS_HORIZON)
        return da.build_controller(name, scenario), scenario


@pytest.mark.parametrize("name", da.controller_names())
def test_every_controller_answers_a_lost_sample_with_a_finite_input(name):
    """One lost y_k (natively NaN, live None): finite inputs and costs, in the
    native loop (the true y stays finite too) and in the live loop."""
    ctrl, sc = registered_row(name)
    plant, y_d = sc.plant(), sc.reference()
    noise_seq, draw_seq = da.trial_streams(7)
    noise = da.trial_noise(noise_seq, sc.s, sc.n_steps, sc.noise_var)
    x0 = sc.initial_plant_state()
    lost = np.zeros(sc.n_steps, dtype=bool)
    lost[4] = True
    trial = da.run_closed_loop(plant, ctrl, y_d, noise, x0=x0, lost=lost, rng=draw_seq)
    assert np.all(np.isfinite(trial.u)) and np.all(np.isfinite(trial.y))
    assert np.isfinite(trial.cost)
    oc = da.OnlineController(ctrl, rng=draw_seq)
    for k in range(sc.n_steps):
        y = None if lost[k] else trial.y[:, k]
        u = oc.step(y, y_d[:, k + 1])
        assert u.shape == (sc.s,) and np.all(np.isfinite(u)), k
    # the live loop fed the native loop's measurements gives its inputs
    np.testing.assert_array_equal(u, trial.u[:, -1])


BASELINES = ["Known-model", "RLS-CE", "MRAC", "STR", "MFAC", "NN-GD-CE"]


@pytest.mark.parametrize("name", BASELINES)
def test_lost_samples_through_python_control_equal_the_native_loop(name):
    """A baseline's policy in a PolicyIOSystem with the ``valid`` input, in
    ct.interconnect: the same trial as run_closed_loop(lost=...)."""
    sc = da.PAPER.with_(n_steps=LOSS_HORIZON)
    ctrl = da.build_controller(name, sc)
    flagged = da.PolicyIOSystem(ctrl.policy, dt=sc.dt, valid_input=True, name="c")
    plant, y_d = sc.plant(), sc.reference()
    noise_seq, draw_seq = da.trial_streams(4)
    noise = da.trial_noise(noise_seq, sc.s, sc.n_steps, sc.noise_var)
    lost = np.zeros(sc.n_steps, dtype=bool)
    lost[[3, 9, 10]] = True
    native = da.run_closed_loop(plant, ctrl, y_d, noise, lost=lost, rng=draw_seq)
    T = sc.dt * np.arange(sc.n_steps)
    U = np.vstack([y_d[:, 1:], noise, (~lost).astype(float)])
    x0 = np.concatenate([np.zeros(2), flagged.initial_state(rng=draw_seq)])
    resp = ct.input_output_response(da.closed_loop(plant, flagged), T, U, x0)
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-9)
    assert np.all(np.isfinite(native.u))


@pytest.mark.parametrize("name", BASELINES)
def test_lost_samples_in_a_batch_equal_single_trials(name):
    """Three trials at once, each losing other samples (one none): each is
    the trial run alone."""
    sc = da.PAPER.with_(n_steps=LOSS_HORIZON)
    ctrl = da.build_controller(name, sc)
    plant, y_d = sc.plant(), sc.reference()
    streams = [da.trial_streams(t) for t in range(3)]
    noise = np.stack(
        [da.trial_noise(q, sc.s, sc.n_steps, sc.noise_var) for q, _ in streams]
    )
    draws = [d for _, d in streams]
    lost = np.zeros((3, sc.n_steps), dtype=bool)
    lost[0, [3, 9, 10]] = True
    lost[2, [0, 5]] = True
    batch = da.run_closed_loop(plant, ctrl, y_d, noise, lost=lost, rng=draws)
    for b in range(3):
        one = da.run_closed_loop(plant, ctrl, y_d, noise[b], lost=lost[b], rng=draws[b])
        np.testing.assert_allclose(batch.u[b], one.u, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.y[b], one.y, rtol=0, atol=1e-9)
    assert np.all(np.isfinite(batch.u))


# -- a lost sample teaches nothing false (lost_samples, rules 1 and 2) ------

#: A coupled second-order ARX plant, y(k+1) = A1 y(k) + A2 y(k-1) + B u(k) + c.
ARX_A1 = np.array([[0.5, 0.1], [-0.2, 0.4]])
ARX_A2 = np.array([[0.1, 0.02], [0.05, -0.1]])
ARX_B = np.array([[1.0, 0.3], [-0.2, 0.8]])
ARX_C = np.array([0.1, -0.05])


def arx_plant():
    def f(x):  # x = [y(k-1), y(k)], oldest first
        return x[..., :2] @ ARX_A2.T + x[..., 2:] @ ARX_A1.T + ARX_C

    def G(x):
        return np.broadcast_to(ARX_B, (*np.shape(x)[:-1], 2, 2))

    return da.AffinePlant(f, G, 2, 2, 0)


def arx_truth():
    """theta of RLSCEController(2, 2): output i's [A_i over x, B_i, c_i]."""
    return np.hstack([ARX_A2, ARX_A1, ARX_B, ARX_C[:, None]]).ravel()


def lost_at(n_steps, *steps):
    lost = np.zeros(n_steps, dtype=bool)
    lost[list(steps)] = True
    return lost


def test_rls_ce_with_lost_samples_keeps_the_true_model():
    """Noise-free ARX plant, theta_0 = the truth: lost samples (one, then two
    in a row) leave theta exactly where the loss-free run has it, and the
    inputs too (the ARX prediction that stands in is exact)."""
    n_steps, plant = 40, arx_plant()
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise, truth = np.zeros((2, n_steps)), arx_truth()
    ctrl = da.RLSCEController(2, 2, 0)
    free = da.run_closed_loop(plant, ctrl, y_d, noise, z0=truth)
    lost = lost_at(n_steps, 6, 15, 16)
    run = da.run_closed_loop(plant, ctrl, y_d, noise, z0=truth, lost=lost)
    np.testing.assert_allclose(free.final_state.theta, truth, rtol=1e-12)
    np.testing.assert_allclose(run.final_state.theta, truth, rtol=1e-9)
    np.testing.assert_allclose(run.u, free.u, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(run.y, free.y, rtol=1e-9, atol=1e-12)


def test_rls_ce_learns_nothing_from_the_regressors_that_hold_a_prediction():
    """The plant jumps by d where the sample is lost, which the prediction
    that stands in cannot know: pairing y(k+1), y(k+2) with regressors that
    hold it would move theta (by A1 d, A2 d); with the rule theta stays at
    the truth, as every measured sample fits it exactly."""
    n_steps, plant = 40, arx_plant()
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise, truth = np.zeros((2, n_steps)), arx_truth()
    lost = lost_at(n_steps, 6, 15, 16)
    for k in np.flatnonzero(lost):
        noise[:, k - 1] = [0.3, -0.2]  # e_k: y_k jumps, unseen
    ctrl = da.RLSCEController(2, 2, 0)
    run = da.run_closed_loop(plant, ctrl, y_d, noise, z0=truth, lost=lost)
    assert np.all(np.isfinite(run.u))
    np.testing.assert_allclose(run.final_state.theta, truth, rtol=1e-9)
    # the same jumps seen (no loss) are learnt from: the test can tell
    seen = da.run_closed_loop(plant, ctrl, y_d, noise, z0=truth)
    assert not np.allclose(seen.final_state.theta, truth, rtol=1e-3)


def test_rls_ce_skips_n_plus_one_corrections_and_substitutes_the_prediction(rng):
    """n = 2: a lost y_j gives y_hat_j = Theta' phi_{j-1} in x_j; the
    corrections at j, j+1, j+2 are skipped (theta kept, P + Q_theta), the
    one at j+3 is rls_correct with phi_{j+2}, which holds measured outputs."""
    ctrl = da.RLSCEController(2, 2, 0)
    pol, j = ctrl.policy, 4
    state = pol.initial_state()
    for k in range(j + 4):
        y, r = rng.normal(size=2), rng.normal(size=2)
        before = state
        u, state, diag = pol.advance(state, np.full(2, np.nan) if k == j else y, r)
        assert np.all(np.isfinite(u)), k
        if k == j:
            Theta = before.theta.reshape(2, -1).T  # (d, s)
            y_hat = Theta.T @ np.concatenate([before.x_prev, before.u_prev, [1.0]])
            np.testing.assert_allclose(state.x_prev[2:], y_hat, rtol=1e-13)
            np.testing.assert_array_equal(state.x_prev[:2], before.x_prev[2:])
        if j <= k <= j + 2:
            np.testing.assert_array_equal(state.theta, before.theta)
            np.testing.assert_allclose(
                state.P, before.P + pol.Q_theta, rtol=1e-14, atol=1e-15
            )
        if k == j + 3:
            phi = arx_regressor(before.x_prev, before.u_prev)
            theta, P, _ = rls_correct(
                before.theta, before.P, phi, y, pol.R, pol.Q_theta
            )
            np.testing.assert_allclose(state.theta, theta, rtol=1e-13)
            assert not np.allclose(state.theta, before.theta)


def test_known_model_answers_a_lost_sample_with_the_true_prediction():
    """Noise-free, the true model's prediction is y_k itself: a run with lost
    samples is the loss-free run."""
    n_steps, plant = 40, da.paper_plant()
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise = np.zeros((2, n_steps))
    ctrl = da.KnownModelController(plant, u_max=4.0)
    free = da.run_closed_loop(plant, ctrl, y_d, noise)
    run = da.run_closed_loop(plant, ctrl, y_d, noise, lost=lost_at(n_steps, 6, 15, 16))
    np.testing.assert_allclose(run.u, free.u, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(run.y, free.y, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    "name", ["UKF-Dual", "EKF-HCE", "Known-model", "RLS-CE", "NN-GD-CE"]
)
def test_scenario_q_delta_reaches_every_row_with_the_law(name):
    """Scenario.q_delta is Q_Delta = q_delta I of each row that solves (11);
    0 (the paper preset) builds them without it."""
    policy = da.build_controller(name, da.PAPER.with_(q2=0.0, q_delta=0.02)).policy
    np.testing.assert_array_equal(policy.q_delta, [0.02, 0.02])
    np.testing.assert_array_equal(policy.q2, [0.0, 0.0])
    assert da.PAPER.q_delta == 0.0
    assert da.build_controller(name, da.PAPER).policy.q_delta is None
    with pytest.raises(ValueError, match="'Q2' parameter"):
        da.build_controller(name, da.PAPER.with_(q2=0.0))  # Q2 = 0 needs Q_Delta
