import control as ct
import filterpy.kalman as fk
import numpy as np
import pytest

import dualadapt as da


def ct_trial(scenario, seed, controller=None):
    """One trial through ct.interconnect + ct.input_output_response."""
    plant = scenario.plant()
    ctrl = controller or scenario.controller()
    z0, noise = da.draw_trial_inputs(
        seed, ctrl.layout.n_weights, 2, scenario.n_steps, scenario.noise_var
    )
    y_d = scenario.reference()
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state(z0=z0)])
    T = scenario.dt * np.arange(scenario.n_steps)
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]), x0)
    return resp, ctrl


def test_ekf_controller_acceptance():
    for m in ["hce", "cautious", "dual"]:
        c = da.DualIDCController(s=2, n=1, p=0, dt=0.02, estimator="ekf", mode=m)
        assert c.core.estimator.name == "ekf" and c.mode == m


def test_public_types():
    c = da.DualIDCController(s=2, n=1, p=0, dt=0.02)
    assert isinstance(c, ct.NonlinearIOSystem) and c.isdtime()
    assert issubclass(da.PredictiveUKF, fk.UnscentedKalmanFilter)
    N = 65
    # z, P, x, u_prev, k, the three counters, regressors holding a substitute
    assert c.nstates == N + N * N + 2 + 2 + 1 + 3 + 1
    assert c.state_labels[-1] == "substituted"
    assert c.state_labels[N] == "P[0,0]" and c.state_labels[N + 1] == "P[0,1]"
    assert c.input_labels == ["y[0]", "y[1]", "r[0]", "r[1]"]
    assert c.output_labels == ["u[0]", "u[1]"]


def test_state_layout_roundtrip(rng):
    c = da.DualIDCController(2, 1, 0)
    z0 = rng.normal(size=65)
    x = c.initial_state(z0=z0)
    st = c.unpack(x)
    np.testing.assert_array_equal(st.z, z0)
    np.testing.assert_array_equal(st.P, np.eye(65))
    assert st.k == 0 and not st.x_prev.any() and not st.u_prev.any()
    assert not st.counts.any() and st.counts.shape == (3,)
    assert st.substituted.shape == () and st.substituted == 0
    np.testing.assert_array_equal(c.pack(st), x)
    # same seed, same z0: i.i.d. U(-0.2, 0.2)
    np.testing.assert_array_equal(c.initial_state(rng=5), c.initial_state(rng=5))
    zs = c.initial_weights(rng=1)
    assert zs.min() >= -0.2 and zs.max() <= 0.2


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
@pytest.mark.parametrize("mode", ["hce", "cautious", "dual", "probing"])
def test_python_control_loop_equals_native(mode, estimator):
    sc = da.PAPER.with_(mode=mode, estimator=estimator)
    resp, _ = ct_trial(sc, seed=7)
    native = da.simulate(sc, seed=7)
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-9)
    cost = da.tracking_cost(native.y_d, resp.outputs[:2])
    assert cost == pytest.approx(float(native.cost), rel=1e-9)


def test_estimator_update_runs_once_per_step(monkeypatch):
    sc = da.PAPER.with_(n_steps=20)
    ctrl = sc.controller()
    seen = []
    step = ctrl.core.step

    def counting_step(z, P, x_prev, u_prev, y, y_d, **kw):
        seen.append(
            (
                z.tobytes(),
                P.tobytes(),
                x_prev.tobytes(),
                u_prev.tobytes(),
                y.tobytes(),
                y_d.tobytes(),
            )
        )
        return step(z, P, x_prev, u_prev, y, y_d, **kw)

    object.__setattr__(ctrl.core, "step", counting_step)
    resp, _ = ct_trial(sc, seed=1, controller=ctrl)
    # python-control called the output function several times per step ...
    assert len(seen) == ctrl.n_evaluations
    # ... yet no (state, input) pair was computed twice, and the state moved
    # on exactly once per sample
    assert len(set(seen)) == len(seen)
    assert ctrl.n_updates == sc.n_steps
    # the measurements the estimator learned from are the plant outputs
    ys = {np.frombuffer(k[4]).tobytes() for k in seen}
    for k in range(sc.n_steps):
        assert resp.outputs[:2, k].tobytes() in ys


def test_input_bound_clips_and_estimator_sees_applied_input():
    sc = da.PAPER.with_(mode="hce", u_max=0.3, n_steps=30)
    trial = da.simulate(sc, seed=2)
    assert np.abs(trial.u).max() <= 0.3
    assert np.isclose(np.abs(trial.u).max(), 0.3)  # the bound is active
    ctrl = sc.controller()
    z0, _ = da.draw_trial_inputs(2, 65, 2, 30, sc.noise_var)
    state = ctrl.initial_state(z0=z0)
    y_d = sc.reference()
    u = ctrl.outfcn(0.0, state, np.r_[0.0, 0.0, y_d[:, 1]], {})
    new = ctrl.updfcn(0.0, state, np.r_[0.0, 0.0, y_d[:, 1]], {})
    np.testing.assert_array_equal(ctrl.unpack(new).u_prev, u)
    unbounded = da.simulate(sc.with_(u_max=None), seed=2)
    assert np.abs(unbounded.u).max() > 0.3


def siso_plant():
    return da.affine_plant(
        lambda x: 0.8 * np.sin(x), lambda x: (1.5 + 0.5 * np.cos(x))[..., None], s=1
    )


def mimo_n2p1_plant():
    def f(x):  # x = [y_{k-1}, y_k, u_{k-1}], each of length 2
        return np.stack(
            [
                0.5 * np.sin(x[..., 2]) + 0.2 * x[..., 0] + 0.1 * np.tanh(x[..., 4]),
                0.2 * np.cos(x[..., 3]) * x[..., 1] + 0.1 * x[..., 5],
            ],
            -1,
        )

    def G(x):
        row1 = np.stack(
            [1.5 + 0.3 * np.sin(x[..., 2]), 0.2 * np.ones_like(x[..., 0])], -1
        )
        row2 = np.stack([0.1 * np.cos(x[..., 3]), 1.2 + 0.2 * np.cos(x[..., 2])], -1)
        return np.stack([row1, row2], -2)

    return da.affine_plant(f, G, s=2, n=2, p=1)


@pytest.mark.parametrize(
    "plant_factory,s,n,p", [(siso_plant, 1, 1, 0), (mimo_n2p1_plant, 2, 2, 1)]
)
@pytest.mark.parametrize("mode", ["hce", "dual"])
def test_other_plants_track(plant_factory, s, n, p, mode):
    plant = plant_factory()
    ctrl = da.DualIDCController(s, n, p, mode=mode, u_max=5.0)
    T = 300
    r = da.filtered_square_wave(T + 1)
    y_d = np.tile(r, (s, 1)) * np.array([1, -1][:s])[:, None]
    rng = np.random.default_rng(0)
    z0, e = ctrl.initial_weights(rng), rng.normal(0, 0.02, (s, T))
    trial = da.run_closed_loop(plant, ctrl, y_d, e, z0)
    late = slice(T // 2, T)
    mse = np.mean((trial.y - trial.y_d)[:, late] ** 2)
    assert mse < 0.02 * np.mean(trial.y_d[:, late] ** 2)
    # and the python-control path agrees for the first samples
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(plant.nstates), ctrl.initial_state(z0=z0)])
    resp = ct.input_output_response(
        loop, trial.t[:40], np.vstack([y_d[:, 1:41], e[:, :40]]), x0
    )
    np.testing.assert_allclose(resp.outputs[:s], trial.y[:, :40], atol=1e-9)


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_innovation_timing_against_an_outside_computation(estimator):
    """i_k = y_k - y_hat(x_{k-1}, u_{k-1}; z_{k|k-1}), with y_hat computed here:
    filterpy's sigma points and weights (UKF) or the networks at z (EKF), the
    regressor taken from the plant's recorded outputs, not the controller's."""
    sc = da.PAPER.with_(estimator=estimator, n_steps=15)
    ctrl, plant = sc.controller(), sc.plant()
    layout, pol = ctrl.layout, ctrl.policy
    _, noise = da.draw_trial_inputs(1, layout.n_weights, 2, sc.n_steps, sc.noise_var)
    y_d = sc.reference()
    points = fk.MerweScaledSigmaPoints(layout.n_weights, sc.alpha, sc.beta, 3.0 - 65)
    state, x, ys, us = pol.initial_state((), rng=1), np.zeros(2), [], []
    checked = 0
    for k in range(sc.n_steps):
        y = x.copy()  # y_k (n = 1, p = 0: the plant's state is y_k)
        z_prior, P_prior = state.z.copy(), state.P.copy()
        u, state, diag = pol.advance(state, y, y_d[:, k + 1])
        if k >= 1:
            x_prev, u_prev = ys[k - 1], us[k - 1]  # x_{k-1} = y_{k-1}, u_{k-1}

            def y_hat(regressor, z=z_prior, P=P_prior, u_prev=u_prev):
                if estimator == "ekf":
                    f, G = layout.evaluate(z, regressor)
                    return f + G @ u_prev
                Z = points.sigma_points(z, P)
                F, G = layout.evaluate(Z, regressor[None, :])
                return points.Wm @ (F + np.einsum("nij,j->ni", G, u_prev))

            expected = y - y_hat(x_prev)
            np.testing.assert_allclose(diag.innovation, expected, rtol=0, atol=1e-7)
            # the test can tell the timing apart: x_k in place of x_{k-1} is off
            assert np.abs(diag.innovation - (y - y_hat(y))).max() > 1e-4
            checked += 1
        ys.append(y)
        us.append(u)
        x = plant.step(x, u, noise[:, k])
    assert checked == sc.n_steps - 1


def test_help_on_the_constructor_shows_our_parameters():
    import pydoc

    import control as ct

    text = pydoc.render_doc(da.DualIDCController.__init__, renderer=pydoc.plaintext)
    assert "Build a DualIDCController" in text and "Q3 :" in text and "u_max" in text
    generic = (ct.NonlinearIOSystem.__init__.__doc__ or "").strip().splitlines()[0]
    assert generic not in text  # python-control's own first line
    for cls in (da.RLSCEController, da.MRACController, da.PolicyIOSystem):
        assert cls.__init__.__doc__.startswith(f"Build a {cls.__name__}.")


# -- the input-change penalty Q_delta ---------------------------------------


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_zero_input_change_penalty_is_todays_controller(estimator):
    sc = da.PAPER.with_(estimator=estimator, n_steps=40)
    today = da.simulate(sc, seed=4)
    for ctrl in (
        sc.with_(q_delta=0.0).controller(),
        da.DualIDCController(2, 1, 0, estimator=estimator, u_max=4.0, Q_delta=None),
        da.DualIDCController(
            2, 1, 0, estimator=estimator, u_max=4.0, Q_delta=np.zeros((2, 2))
        ),
    ):
        assert ctrl.core.q_delta is None
        z0, noise = da.draw_trial_inputs(4, 65, 2, 40, sc.noise_var)
        trial = da.run_closed_loop(sc.plant(), ctrl, sc.reference(), noise, z0)
        np.testing.assert_array_equal(trial.u, today.u)
        np.testing.assert_array_equal(trial.y, today.y)


def test_law_penalises_the_change_from_the_applied_input():
    """u_k by (11) + Q_Delta terms, with u_{k-1} the bounded input applied."""
    sc = da.PAPER.with_(mode="hce", u_max=0.3, n_steps=25)
    ctrl = da.DualIDCController(
        2, 1, 0, mode="hce", u_max=0.3, Q2=np.zeros((2, 2)), Q_delta=0.05 * np.eye(2)
    )
    core, seen = ctrl.core, []
    law = core.law

    def recording_law(evaluation, y_d, u_prev=None):
        u = law(evaluation, y_d, u_prev)
        terms = core.estimator.law_terms(evaluation, core.q4)
        # (G' Q1 G + Q2 + Q_Delta) u = G' Q1 (y_d - f) + Q_Delta u_{k-1}, HCE
        G, f = terms.G_hat, terms.f_hat
        lhs = G.swapaxes(-1, -2) @ G + 0.05 * np.eye(2)
        rhs = (G.swapaxes(-1, -2) @ (y_d - f)[..., None])[..., 0] + 0.05 * u_prev
        free = np.linalg.solve(lhs, rhs[..., None])[..., 0]
        np.testing.assert_allclose(u, np.clip(free, -0.3, 0.3), rtol=1e-10, atol=1e-12)
        seen.append(np.array(u_prev, copy=True))
        return u

    object.__setattr__(core, "law", recording_law)
    z0, noise = da.draw_trial_inputs(2, 65, 2, 25, sc.noise_var)
    trial = da.run_closed_loop(sc.plant(), ctrl, sc.reference(), noise, z0)
    assert np.isclose(np.abs(trial.u).max(), 0.3)  # the bound is active
    assert len(seen) == 25
    np.testing.assert_array_equal(seen[0], np.zeros(2))  # u_{-1} = 0
    for k in range(1, 25):  # the applied (clipped) u_{k-1}
        np.testing.assert_array_equal(seen[k], trial.u[:, k - 1])


def test_q_delta_as_a_run_time_parameter():
    sc = da.PAPER.with_(n_steps=12)
    z0, noise = da.draw_trial_inputs(5, 65, 2, 12, sc.noise_var)
    T = sc.dt * np.arange(12)
    U = np.vstack([sc.reference()[:, 1:], noise])
    outputs = []
    for ctrl, params in (
        (da.DualIDCController(2, 1, 0, u_max=4.0), {"Q_delta": 0.05 * np.eye(2)}),
        (da.DualIDCController(2, 1, 0, u_max=4.0, Q_delta=0.05 * np.eye(2)), {}),
    ):
        x0 = np.concatenate([np.zeros(2), ctrl.initial_state(z0=z0)])
        loop = da.closed_loop(sc.plant(), ctrl)
        resp = ct.input_output_response(loop, T, U, x0, params=params)
        outputs.append(resp.outputs)
    np.testing.assert_array_equal(outputs[0], outputs[1])
    plain = ct_trial(sc, seed=5)[0].outputs  # the same trial without it
    assert not np.allclose(plain[2:], outputs[0][2:], rtol=1e-3)
    core = da.DualIDCController(2, 1, 0, Q2=0.0 * np.eye(2), Q_delta=0.01 * np.eye(2))
    np.testing.assert_array_equal(
        core.core.with_params(Q_delta=0.1 * np.eye(2)).q_delta, [0.1, 0.1]
    )
    with pytest.raises(ValueError, match="'Q2' parameter .* real positive"):
        core.core.with_params(Q_delta=None)  # Q2 = 0 needs the penalty
    assert core.core.with_params(mode="hce").q_delta is core.core.q_delta
    assert "Q_delta = 0.01 I" in core.summary()[1]


def settled_offset(trial, settled=25):
    """Mean of sign(y_d) (y_d - y) over the settled samples of the second half.

    The reference (+-1 cm, switching every 50 samples) is flat for the
    ``settled`` samples k before each switch of y_d,k+1 and at the end.
    """
    y_d, T = trial.y_d, trial.y_d.shape[-1]
    moves = np.flatnonzero(np.abs(np.diff(y_d[0])) > 0.05)
    starts = moves[np.concatenate([[True], np.diff(moves) > 1])]
    ends = [e for e in [*starts.tolist(), T] if e - settled >= T // 2]
    idx = np.concatenate([np.arange(e - settled, e) for e in ends])
    assert idx.size >= 3 * settled
    return np.mean((np.sign(y_d) * (y_d - trial.y))[..., idx], axis=(-2, -1))


def test_q2_offset_on_the_quadruple_tank_goes_with_q2_zero():
    """Q2 > 0 leaves the levels short of +-1 cm (Q2 u* / one-step gain, about
    0.02-0.03 cm at the paper's Q2 = 0.01 I and the 0.4 V the levels need);
    Q2 = 0 with Q_Delta = 0.01 I regularising instead removes it.

    At output-noise variance 1e-6, where the Q2 offset stands out from the
    one the noise causes (docs/reproduction.md, "The input-change penalty
    Q_Delta"); 4 trials of UKF-Dual, the trials of run_study (seed 0).
    """
    problem = da.problems.get_problem("quadruple-tank-min-phase")
    offsets = {}
    for label, changes in {
        "Q2": {"q2": 0.01},
        "Q_delta": {"q2": 0.0, "q_delta": 0.01},
    }.items():
        sc = da.Scenario.for_problem(  # the preset numbers the docstring reads
            problem, fit=False, noise_var=1e-6, r=1e-6, **changes
        )
        plant, ctrl = sc.plant(), sc.controller()
        seeds = [da.study.trial_seed(0, t) for t in range(4)]
        streams = [da.trial_streams(q) for q in seeds]
        noise = np.array(
            [da.trial_noise(ns, 2, sc.n_steps, sc.noise_var) for ns, _ in streams]
        )
        x0 = sc.initial_plant_state([da.study.plant_stream(q) for q in seeds])
        trial = da.run_closed_loop(
            plant, ctrl, sc.reference(), noise, x0=x0, rng=[d for _, d in streams]
        )
        offsets[label] = settled_offset(trial)
    assert np.all(offsets["Q2"] > 0.015)  # short of the reference
    assert np.all(np.abs(offsets["Q_delta"]) < 0.2 * offsets["Q2"].min())


def _gain_controller(**kw):
    """y(k+1) = y(k) + b u(k) with f0 = y(k) known and b_hat = 1 held
    (P0 = 1e-12, Q_rho = 0): a model that is right but for a bias."""
    gain = da.BasisApproximator(
        lambda x: np.zeros((*np.shape(x)[:-1], 0)),
        lambda x: np.ones((*np.shape(x)[:-1], 1)),
        s=1,
        n=1,
        p=0,
        n_f=0,
        n_g=1,
    )
    return da.DualIDCController(
        1,
        1,
        0,
        approximator=gain,
        f0=lambda x: np.asarray(x)[..., -1:],
        mode="hce",
        Q2=1e-9,
        Q_rho=np.zeros((1, 1)),
        P0=1e-12,
        z0_bound=0.0,
        z0_center=1.0,
        dt=1.0,
        **kw,
    )


def _bias_run(ctrl, d=0.2, steps=40, lost=()):
    oc, y, errors = da.OnlineController(ctrl), np.array([0.0]), []
    for k in range(steps):
        u = oc.step(None if k in lost else y, np.array([1.0]))
        y = y + u + d  # the plant: b = 1 and a bias d the model lacks
        errors.append(1.0 - y[0])
    return np.array(errors), oc


def test_integral_action_removes_the_offset_of_a_biased_model():
    """I_{k+1} = (1 - Ki) I_k - d settles at -d / Ki, where y = y_d."""
    plain, _ = _bias_run(_gain_controller())
    np.testing.assert_allclose(plain[5:], -0.2, atol=1e-9)  # offset -d for ever
    ki = 0.5
    errors, oc = _bias_run(_gain_controller(Ki=ki))
    # the error recursion by hand: errors[k] = e_{k+1} = y_d - y_{k+1};
    # e_1 = -d (nothing integrated yet), then e_{k+1} = -Ki I_k - d with
    # I_k = e_1 + ... + e_k
    expect = [-0.2]
    integral = expect[0]
    for _ in range(39):
        e = -ki * integral - 0.2
        integral += e
        expect.append(e)
    np.testing.assert_allclose(errors, expect, atol=1e-9)
    assert abs(errors[-1]) < 1e-9
    assert oc.state.integral[0] == pytest.approx(-0.2 / ki, abs=1e-9)


def test_no_integral_gain_is_the_controller_without_it():
    a, b = _gain_controller(), _gain_controller(Ki=0.0)
    assert a.nstates == b.nstates and "integral[0]" not in a.state_labels
    with_ki = _gain_controller(Ki=0.3)
    assert with_ki.nstates == a.nstates + 2
    assert with_ki.state_labels[-2:] == ["integral[0]", "r_prev[0]"]
    for bad in (-0.1, 2.0):
        with pytest.raises(ValueError, match="'Ki' parameter of DualIDCController"):
            _gain_controller(Ki=bad)


def test_integral_action_holds_through_a_lost_sample_and_in_python_control():
    errors, oc = _bias_run(_gain_controller(Ki=0.5), lost=(10,))
    assert abs(errors[-1]) < 1e-6 and oc.counts["n_lost"] == 1
    ctrl = _gain_controller(Ki=0.5, name="c")
    plant = da.affine_plant(
        lambda x: x + 0.2, lambda x: np.ones((*x.shape, 1)), s=1, dt=1.0
    )
    loop = da.closed_loop(plant, ctrl)
    T, n = np.arange(30.0), 30
    x0 = np.concatenate([[0.0], ctrl.initial_state()])
    resp = ct.input_output_response(loop, T, np.vstack([np.ones(n), np.zeros(n)]), x0)
    native = da.run_closed_loop(plant, ctrl, np.ones((1, n + 1)), np.zeros((1, n)))
    np.testing.assert_allclose(resp.outputs[0], native.y[0], rtol=0, atol=1e-12)
    assert abs(1.0 - native.y[0, -1]) < 1e-6
