"""NN-GD-CE: the dual controller's networks trained by a normalised gradient.

Reference values come from an independent transcription of the networks
(Definitions 1-3, loops over units), finite differences for the Jacobian,
and the normalised projection step written out again.
"""

import math

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.control.baselines.nn_gd import NNGDCEController, NNGDState

# -- the networks and the update, written out again ---------------------------


def hand_networks(z, x, s, lf, lg):
    """f~ (2) and G~ (3) from z ordered as Definition 3, x~ = [x; 1].

    q = [w_1 .. w_s, s_1 .. s_Lf], r = [v_11 .. v_1s .. v_ss, t_1 .. t_LG].
    """
    xt = list(x) + [1.0]
    la = len(xt)
    pos = 0

    def take(n):
        nonlocal pos
        out = list(z[pos : pos + n])
        pos += n
        return out

    w = [take(lf) for _ in range(s)]
    a = [take(la) for _ in range(lf)]
    v = [[take(lg) for _ in range(s)] for _ in range(s)]
    t = [take(la) for _ in range(lg)]
    assert pos == len(z)

    def sig(u):
        return 1.0 / (1.0 + math.exp(-u))

    phi_f = [sig(sum(a[j][m] * xt[m] for m in range(la))) for j in range(lf)]
    phi_g = [sig(sum(t[j][m] * xt[m] for m in range(la))) for j in range(lg)]
    f = [sum(w[i][j] * phi_f[j] for j in range(lf)) for i in range(s)]
    G = [
        [sum(v[i][m][j] * phi_g[j] for j in range(lg)) for m in range(s)]
        for i in range(s)
    ]
    return np.array(f), np.array(G)


def hand_prediction(z, x, u, s, lf, lg):
    f, G = hand_networks(z, x, s, lf, lg)
    return f + G @ u


def fd_jacobian(z, x, u, s, lf, lg, h=1e-6):
    """d y_hat / dz by central differences, shape (s, N)."""
    H = np.empty((s, len(z)))
    for n in range(len(z)):
        zp, zm = z.copy(), z.copy()
        zp[n] += h
        zm[n] -= h
        H[:, n] = (
            hand_prediction(zp, x, u, s, lf, lg) - hand_prediction(zm, x, u, s, lf, lg)
        ) / (2 * h)
    return H


def hand_ce_law(f, G, y_d, q1, q2):
    """argmin (f + G u - y_d)' Q1 (.) + u' Q2 u."""
    Q1, Q2 = np.diag(q1), np.diag(q2)
    return np.linalg.solve(G.T @ Q1 @ G + Q2, G.T @ Q1 @ (y_d - f))


def small_controller(**kw):
    return NNGDCEController(2, 2, 1, hidden_f=3, hidden_g=2, **kw)


# -- one step against the transcription ---------------------------------------


@pytest.mark.parametrize("eta,mu", [(1.0, 1.0), (0.3, 0.05), (1.9, 10.0)])
def test_gradient_step_and_law_follow_the_equations(rng, eta, mu):
    s, n, p, lf, lg = 2, 2, 1, 3, 2
    q1, q2 = np.array([1.0, 2.0]), np.array([0.01, 0.05])
    ctrl = small_controller(eta=eta, mu=mu, Q1=np.diag(q1), Q2=np.diag(q2))
    pol = ctrl.policy
    N = ctrl.n_weights
    assert N == lf * (s + s * (n + p) + 1) + lg * (s * s + s * (n + p) + 1)
    for _ in range(4):
        z = rng.uniform(-1.0, 1.0, N)
        y2, y1, u2 = rng.normal(size=s), rng.normal(size=s), rng.normal(size=s)
        x_prev = np.concatenate([y2, y1, u2])  # x_{k-1} = [y_{k-2}, y_{k-1}, u_{k-2}]
        u1, y, y_d = rng.normal(size=s), rng.normal(size=s), rng.normal(size=s)
        state = NNGDState(z, x_prev, u1, 4, np.zeros(1), np.zeros(()))
        u, new, diag = pol.advance(state, y, y_d)
        # e_k = y_k - (f~(x_{k-1}) + G~(x_{k-1}) u_{k-1}), H = d y_hat / dz
        e = y - hand_prediction(z, x_prev, u1, s, lf, lg)
        H = fd_jacobian(z, x_prev, u1, s, lf, lg)
        z_new = z + eta * (H.T @ e) / (mu + np.sum(H * H))
        np.testing.assert_allclose(diag.innovation, e, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(new.z, z_new, rtol=1e-8, atol=1e-9)
        # the normalised step: the a-posteriori error on the linearised model
        # is e mu / (mu + ||H||^2) for s = 1; here it must at least shrink
        lin = e - H @ (z_new - z)
        assert np.linalg.norm(lin) < np.linalg.norm(e)
        # x_k = [y_{k-1}, y_k, u_{k-1}], then the CE law (11) at (z_new, x_k)
        x = np.concatenate([y1, y, u1])
        np.testing.assert_array_equal(new.x_prev, x)
        f, G = hand_networks(new.z, x, s, lf, lg)
        np.testing.assert_allclose(u, hand_ce_law(f, G, y_d, q1, q2), rtol=1e-10)
        np.testing.assert_array_equal(new.u_prev, u)


def test_law_with_input_change_penalty_follows_the_equation(rng):
    """u = (G' Q1 G + Q2 + Q_Delta)^{-1} (G' Q1 (y_d - f) + Q_Delta u_{k-1})."""
    s, lf, lg = 2, 3, 2
    q1, qd = np.array([1.0, 2.0]), np.array([0.3, 0.1])
    ctrl = small_controller(Q1=np.diag(q1), Q2=np.zeros((2, 2)), Q_delta=np.diag(qd))
    assert "Q_delta = diag([0.3, 0.1])" in ctrl.summary()[1]
    pol = ctrl.policy
    z = rng.uniform(-1.0, 1.0, ctrl.n_weights)
    x_prev, u1 = rng.normal(size=3 * s), rng.normal(size=s)
    y, y_d = rng.normal(size=s), rng.normal(size=s)
    u, new, _ = pol.advance(
        NNGDState(z, x_prev, u1, 4, np.zeros(1), np.zeros(())), y, y_d
    )
    f, G = hand_networks(new.z, new.x_prev, s, lf, lg)
    Q1, Qd = np.diag(q1), np.diag(qd)
    expected = np.linalg.solve(G.T @ Q1 @ G + Qd, G.T @ Q1 @ (y_d - f) + Qd @ u1)
    np.testing.assert_allclose(u, expected, rtol=1e-10)


def test_first_step_does_not_learn_and_u_max_bounds(rng):
    ctrl = NNGDCEController(1, u_max=0.5)
    pol = ctrl.policy
    state = pol.initial_state(rng=3)
    z0 = state.z.copy()
    u, new, diag = pol.advance(state, np.array([0.0]), np.array([5.0]))
    np.testing.assert_array_equal(new.z, z0)  # k = 0: nothing to learn from
    assert diag.innovation is None and diag.trace_P is None
    f, G = hand_networks(z0, [0.0], 1, 6, 5)
    free = hand_ce_law(f, G, np.array([5.0]), np.ones(1), 0.01 * np.ones(1))
    assert abs(free[0]) > 0.5  # the bound is active
    np.testing.assert_allclose(u, np.clip(free, -0.5, 0.5), rtol=1e-12)


# -- common random numbers, batches, python-control ---------------------------


def test_z0_is_the_dual_controllers_draw():
    """The same trial stream gives NN-GD-CE and UKF-Dual the same z_0."""
    seed = da.study.trial_seed(0, 4)
    _, draw_seq = da.study.trial_streams(seed)
    z0_ref, _ = da.draw_trial_inputs(seed, 65, 2, 5, 0.0015)
    dual = da.DualIDCController(2, 1, 0).core.initial_state((), draw_seq)
    ours = NNGDCEController(2).policy.initial_state((), draw_seq)
    np.testing.assert_array_equal(ours.z, z0_ref)
    np.testing.assert_array_equal(ours.z, dual.z)
    streams = [da.study.trial_streams(da.study.trial_seed(0, t))[1] for t in range(3)]
    batch = NNGDCEController(2).policy.initial_state((3,), streams)
    duals = da.DualIDCController(2, 1, 0).core.initial_state((3,), streams)
    np.testing.assert_array_equal(batch.z, duals.z)
    assert np.all(np.abs(batch.z) <= 0.2)
    wide = NNGDCEController(2, z0_bound=0.5).policy.initial_state((), draw_seq)
    np.testing.assert_allclose(wide.z, 2.5 * z0_ref, rtol=1e-12)


def paper_noise(seed, n_steps, batch=None):
    seeds = [seed] if batch is None else np.random.SeedSequence(seed).spawn(batch)
    noise = [da.draw_trial_inputs(q, 65, 2, n_steps, 0.0015)[1] for q in seeds]
    return noise[0] if batch is None else np.stack(noise)


def test_batched_equals_single_trials():
    plant, n_steps = da.paper_plant(), 126
    y_d = da.PAPER.reference()
    noise = paper_noise(11, n_steps, batch=3)
    ctrl = NNGDCEController(2, u_max=4.0)
    streams = [da.study.trial_streams(t)[1] for t in range(3)]
    batch = da.run_closed_loop(plant, ctrl, y_d, noise, rng=streams)
    for b in range(3):
        one = da.run_closed_loop(plant, ctrl, y_d, noise[b], rng=streams[b])
        np.testing.assert_allclose(batch.y[b], one.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.u[b], one.u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.innovation[b], one.innovation, atol=1e-12)
        np.testing.assert_allclose(
            batch.final_state.z[b], one.final_state.z, atol=1e-12
        )
    # z0 given explicitly is the same trial
    z0 = ctrl.policy.initial_weights((3,), streams)
    again = da.run_closed_loop(plant, ctrl, y_d, noise, z0)
    np.testing.assert_array_equal(again.y, batch.y)
    with pytest.raises(ValueError, match=r"expected \(3, 65\) but found \(3, 10\)"):
        da.run_closed_loop(plant, ctrl, y_d, noise, np.zeros((3, 10)))


def test_python_control_loop_equals_native():
    plant, n_steps = da.paper_plant(), 60
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise = paper_noise(3, n_steps)
    ctrl = NNGDCEController(2, u_max=4.0, name="nngd")
    seen, advance = [], ctrl.policy.advance

    def counting_advance(state, y, y_d):
        seen.append(ctrl.pack(state).tobytes() + y.tobytes() + y_d.tobytes())
        return advance(state, y, y_d)

    object.__setattr__(ctrl.policy, "advance", counting_advance)
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state(rng=5)])
    T = plant.dt * np.arange(n_steps)
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]), x0)
    native = da.run_closed_loop(
        plant, NNGDCEController(2, u_max=4.0), y_d, noise, rng=5
    )
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-12)
    # each (state, input) is computed once, the state moves on once per sample
    assert len(set(seen)) == len(seen) == ctrl.n_evaluations
    assert ctrl.n_updates == n_steps
    # a state unpacked from the vector (no cached Jacobians) gives the same step
    state = ctrl.unpack(resp.states[2:, 10])
    u_vec, new_vec, _ = advance(state, resp.outputs[:2, 10], y_d[:, 11])
    np.testing.assert_allclose(u_vec, native.u[:, 10], rtol=0, atol=1e-12)
    assert ctrl.state_labels[-2:] == ["n_lost", "substituted"]
    assert ctrl.nstates == 65 + 2 + 2 + 1 + 1 + 1


def test_u_max_as_a_simulation_parameter_equals_a_controller_built_so():
    plant, n_steps = da.paper_plant(), 30
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise = paper_noise(1, n_steps)
    T = plant.dt * np.arange(n_steps)
    U = np.vstack([y_d[:, 1:], noise])

    def run(ctrl, **kw):
        x0 = np.concatenate([np.zeros(2), ctrl.initial_state(rng=2)])
        return ct.input_output_response(da.closed_loop(plant, ctrl), T, U, x0, **kw)

    via = run(NNGDCEController(2), params={"u_max": 0.3})
    built = run(NNGDCEController(2, u_max=0.3))
    free = run(NNGDCEController(2))
    np.testing.assert_array_equal(via.outputs, built.outputs)
    assert np.max(np.abs(via.outputs[2:])) <= 0.3
    assert not np.array_equal(via.outputs, free.outputs)


def test_a_lost_sample_takes_the_prediction_and_skips_n_plus_one_steps(rng):
    """n = 2: a lost y_k is replaced in x_k by y_hat_k = f~(x_{k-1}) +
    G~(x_{k-1}) u_{k-1} (the networks written out again); no gradient step
    at k, k + 1, k + 2 (x_k, x_{k+1} hold y_hat_k), one at k + 3, where
    x_{k+2} holds measured outputs only."""
    s, lf, lg = 2, 3, 2
    ctrl = small_controller()
    pol = ctrl.policy
    state = pol.initial_state(rng=0)
    for y in ([0.1, 0.2], [0.3, -0.1]):
        _, state, _ = pol.advance(state, np.array(y), np.ones(2))
    u, lost, diag = pol.advance(state, np.full(2, np.nan), np.ones(2))
    np.testing.assert_array_equal(lost.z, state.z)
    y_hat = hand_prediction(state.z, state.x_prev, state.u_prev, s, lf, lg)
    # x_k = [y_{k-1}, y_hat_k, u_{k-1}]
    np.testing.assert_array_equal(lost.x_prev[:2], state.x_prev[2:4])
    np.testing.assert_allclose(lost.x_prev[2:4], y_hat, rtol=1e-12)
    np.testing.assert_array_equal(lost.x_prev[4:], state.u_prev)
    assert np.all(np.isfinite(u)) and np.isnan(diag.innovation).all()
    assert lost.counts[0] == 1
    state = lost
    for k, y in enumerate(([0.2, 0.1], [0.25, 0.05], [0.3, 0.0])):
        before = state
        _, state, diag = pol.advance(state, np.array(y), np.ones(2))
        if k < 2:  # x_{k-1} holds y_hat
            np.testing.assert_array_equal(state.z, before.z)
            assert np.isnan(diag.innovation).all()
    # the step with y_{k+3} against x_{k+2}: z + eta H' e / (mu + ||H||^2)
    e = np.array(y) - hand_prediction(before.z, before.x_prev, before.u_prev, s, lf, lg)
    H = fd_jacobian(before.z, before.x_prev, before.u_prev, s, lf, lg)
    expected = before.z + H.T @ e / (1.0 + np.sum(H * H))
    np.testing.assert_allclose(diag.innovation, e, rtol=1e-12)
    np.testing.assert_allclose(state.z, expected, rtol=1e-6, atol=1e-9)
    assert not np.allclose(state.z, before.z)
    oc = da.OnlineController(ctrl, rng=0)
    oc.step([0.1, 0.2], [1.0, 1.0])
    oc.step(None, [1.0, 1.0])
    assert np.all(np.isfinite(oc.step([0.2, 0.1], [1.0, 1.0])))
    assert oc.counts == {"n_lost": 1}


def model_class_plant(ctrl, z_true):
    """The plant y(k+1) = f~(x_k; z_true) + G~(x_k; z_true) u(k): the model
    class of ``ctrl`` holds it exactly."""
    layout = ctrl.layout
    return da.affine_plant(
        lambda x: layout.evaluate(z_true, x)[0],
        lambda x: layout.evaluate(z_true, x)[1],
        s=2,
        n=2,
        p=1,
    )


def test_lost_samples_leave_the_true_weights_where_they_are():
    """Noise-free plant in the model class, z_0 = its weights: lost samples
    (one, then two in a row) leave z and the inputs where the loss-free run
    has them; a jump of the plant hidden in each lost sample, which the
    prediction that stands in cannot know, teaches nothing either (a step
    that paired y_{k+1} with an x_k holding it would)."""
    ctrl = small_controller(u_max=2.0)
    z_true = np.random.default_rng(5).uniform(-1.0, 1.0, ctrl.n_weights)
    plant, n_steps = model_class_plant(ctrl, z_true), 40
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise = np.zeros((2, n_steps))
    lost = np.zeros(n_steps, dtype=bool)
    lost[[6, 15, 16]] = True
    free = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z_true)
    run = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z_true, lost=lost)
    np.testing.assert_allclose(free.final_state.z, z_true, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(run.final_state.z, free.final_state.z, rtol=1e-9)
    np.testing.assert_allclose(run.u, free.u, rtol=1e-9, atol=1e-12)
    for k in np.flatnonzero(lost):
        noise[:, k - 1] = [0.3, -0.2]  # e_k: y_k jumps, unseen
    jumps = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z_true, lost=lost)
    np.testing.assert_allclose(jumps.final_state.z, z_true, rtol=1e-9, atol=1e-12)
    seen = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z_true)  # the test can tell
    assert not np.allclose(seen.final_state.z, z_true, rtol=1e-3)


@pytest.mark.parametrize(
    "kwargs,name,kind",
    [
        ({"s": 0}, "s", ValueError),
        ({"p": 2}, "p", ValueError),
        ({"hidden_f": 0}, "hidden_f", ValueError),
        ({"hidden_g": 2.0}, "hidden_g", TypeError),
        ({"eta": 0.0}, "eta", ValueError),
        ({"eta": 2.0}, "eta", ValueError),
        ({"eta": "1"}, "eta", TypeError),
        ({"mu": 0.0}, "mu", ValueError),
        ({"Q1": -np.eye(2)}, "Q1", ValueError),
        ({"Q2": np.ones((2, 2))}, "Q2", ValueError),
        ({"z0_bound": 0.0}, "z0_bound", ValueError),
        ({"u_max": -1.0}, "u_max", ValueError),
        ({"dt": -0.02}, "dt", ValueError),
    ],
)
def test_bad_parameters_are_named(kwargs, name, kind):
    args = {"s": 2, **kwargs}
    with pytest.raises(kind, match=rf"'{name}' parameter of"):
        NNGDCEController(**args)


def test_bad_parameter_messages_follow_the_template():
    with pytest.raises(
        ValueError,
        match=r"^The 'eta' parameter of NNGDCEController must be a real number in "
        r"\(0, 2\)\. Got 2\.5 instead\.$",
    ):
        NNGDCEController(1, eta=2.5)
    with pytest.raises(ValueError, match=r"'u_max' parameter of NNGDCEController"):
        NNGDCEController(1).policy.with_params(u_max=0.0)
    with pytest.raises(ValueError, match=r"'z0' parameter of NNGDCEController"):
        NNGDCEController(1).initial_state(z0=np.zeros(3))


def test_summary_and_policy_protocol():
    ctrl = NNGDCEController(2, u_max=4.0, name="nngd")
    text = str(ctrl)
    assert "<NNGDCEController>: nngd" in text and "N = 65" in text
    assert "eta = 1, mu = 1" in text and "u_max = 4" in text
    assert isinstance(ctrl.policy, da.Policy)
    assert sum(f.size for f in ctrl.policy.state_fields) == ctrl.nstates
    one = ctrl.policy.initial_state(rng=0)
    np.testing.assert_array_equal(
        ctrl.pack(ctrl.unpack(ctrl.pack(one))), ctrl.pack(one)
    )


# -- convergence ---------------------------------------------------------------

N_STEPS = 2000
LAST = slice(3 * N_STEPS // 4, N_STEPS)


def first_order_plant():
    return da.affine_plant(
        lambda x: 0.9 * x, lambda x: 0.5 * np.ones((*x.shape, 1)), s=1
    )


def network_plant():
    """A plant in the model class: f~, G~ of fixed weights z* (G~ > 0)."""
    layout = da.NetworkLayout(1, 1, 0, 6, 5)
    z_star = np.random.default_rng(5).uniform(-0.5, 0.5, layout.n_weights)
    _, _, v, _ = layout.split(z_star)
    v[...] = np.abs(v) + 0.3  # a view into z_star: G~ > 0.3 sum(phi_G)
    return da.affine_plant(
        lambda x: layout.evaluate(z_star, x)[0],
        lambda x: layout.evaluate(z_star, x)[1],
        s=1,
    )


def last_quarter(trial):
    return np.sum((trial.y_d - trial.y)[..., LAST] ** 2, axis=(-2, -1))


def test_prediction_error_dies_out_when_the_plant_is_in_the_model_class():
    """What the normalised gradient promises (Goodwin and Sin, for an exact
    parametrisation; locally for the networks): noise-free, the prediction
    error dies out. Measured (4 trials): mean e^2 over the last quarter is
    3e-6 to 5e-4 times that of samples 1 to 100."""
    y_d = 0.5 * da.filtered_square_wave(N_STEPS + 1, freq=0.05)[None]
    streams = list(np.random.SeedSequence(1).spawn(4))
    trial = da.run_closed_loop(
        network_plant(),
        NNGDCEController(1, u_max=4.0),
        y_d,
        np.zeros((4, 1, N_STEPS)),
        rng=streams,
    )
    e2 = trial.innovation[:, 0] ** 2
    early, late = np.mean(e2[:, 1:101], axis=-1), np.mean(e2[:, LAST], axis=-1)
    assert np.all(late < 1e-2 * early), late / early


def test_within_2x_of_the_known_model_when_the_plant_is_in_the_model_class():
    """The paper's noise level (variance 0.0015), 2000 samples of a slow
    filtered square wave (1000-sample period): the last-quarter cost is
    within 2x of the known model's. Measured, 16 trials: 1.39 to 1.70."""
    plant = network_plant()
    noise = np.sqrt(da.preset.NOISE_VAR) * np.random.default_rng(0).normal(
        size=(16, 1, N_STEPS)
    )
    streams = list(np.random.SeedSequence(1).spawn(16))
    y_d = da.filtered_square_wave(N_STEPS + 1, freq=0.05)[None]
    nn = da.run_closed_loop(
        plant, NNGDCEController(1, u_max=4.0), y_d, noise, rng=streams
    )
    known = da.run_closed_loop(
        plant, da.KnownModelController(plant, u_max=4.0), y_d, noise
    )
    ratio = last_quarter(nn) / last_quarter(known)
    assert np.all(ratio < 2.0), ratio


def test_first_order_linear_plant_against_the_known_model():
    """y(k+1) = 0.9 y(k) + 0.5 u(k), noise sigma = 0.01, 2000 samples of the
    same reference. Measured, 8 trials: last-quarter cost 7.0 to 9.5 times
    the known model's (RLS-CE, whose linear model is exact here: 1.25
    to 1.41), so 2x is not reached: the networks, nearly linear with a small
    slope near z_0, fit each operating point by moving their bias, and
    every transition costs a model error. On settled plateaus (the last 100
    samples before each switch of an unfiltered square wave, after the
    first period) the ratio is 1.6 to 2.1."""
    plant = first_order_plant()
    noise = 0.01 * np.random.default_rng(0).normal(size=(8, 1, N_STEPS))
    streams = list(np.random.SeedSequence(1).spawn(8))
    known_ctrl = da.KnownModelController(plant, u_max=4.0)
    y_d = da.filtered_square_wave(N_STEPS + 1, freq=0.05)[None]
    nn = da.run_closed_loop(
        plant, NNGDCEController(1, u_max=4.0), y_d, noise, rng=streams
    )
    known = da.run_closed_loop(plant, known_ctrl, y_d, noise)
    ratio = last_quarter(nn) / last_quarter(known)
    assert np.all(ratio < 12.0), ratio
    k = np.arange(N_STEPS + 1)
    sq = np.where((k // 500) % 2 == 0, 1.0, -1.0)[None]
    nn = da.run_closed_loop(
        plant, NNGDCEController(1, u_max=4.0), sq, noise, rng=streams
    )
    known = da.run_closed_loop(plant, known_ctrl, sq, noise)
    settled = np.zeros(N_STEPS, bool)
    for j in range(1000, N_STEPS + 1, 500):
        settled[j - 100 : j] = True

    def plateau(t):
        return np.sum((t.y_d - t.y)[..., settled] ** 2, axis=(-2, -1))

    assert np.all(plateau(nn) < 3.0 * plateau(known)), plateau(nn) / plateau(known)
