"""CFDL model-free adaptive control (Hou and Jin), checked against its equations.

Every reference value here is computed from the equations written out again
in plain Python (loops over elements), never by calling the implementation
a second time.
"""

import math

import control as ct
import numpy as np
import pytest
from scipy.signal import square

import dualadapt as da
from dualadapt.control.baselines.mfac import MFACController, MFACState

# -- the equations, written out again ----------------------------------------


def hand_pjm_update(Phi, du, dy, eta, mu):
    """Phi(k) = Phi(k-1) + eta (dy - Phi(k-1) du) du' / (mu + ||du||^2)."""
    s = len(du)
    den = mu + sum(d * d for d in du)
    out = [[0.0] * s for _ in range(s)]
    for i in range(s):
        miss = dy[i] - sum(Phi[i][m] * du[m] for m in range(s))
        for j in range(s):
            out[i][j] = Phi[i][j] + eta * miss * du[j] / den
    return out


def sign(v):
    return int(v > 0) - int(v < 0)


def hand_reset(Phi, Phi1, du, b1, b2, alpha, epsilon=None):
    """Element-wise reset of TNN 2011, plus the optional ||du|| <= eps rule."""
    s = len(du)
    out = [row[:] for row in Phi]
    fired = False
    whole = epsilon is not None and math.sqrt(sum(d * d for d in du)) <= epsilon
    for i in range(s):
        for j in range(s):
            v, v1 = Phi[i][j], Phi1[i][j]
            if i == j:
                bad = abs(v) < b2 or abs(v) > alpha * b2 or sign(v) != sign(v1)
            else:
                bad = abs(v) > b1 or sign(v) != sign(v1)
            if bad or whole:
                out[i][j] = v1
                fired = fired or v1 != 0.0
    return out, fired


def spectral_norm_sq(Phi):
    """Largest eigenvalue of Phi' Phi (closed form for 1x1 and 2x2)."""
    if len(Phi) == 1:
        return Phi[0][0] ** 2
    (a, b), (c, d) = Phi
    p, q, r = a * a + c * c, a * b + c * d, b * b + d * d  # Phi' Phi
    return 0.5 * (p + r) + math.sqrt(0.25 * (p - r) ** 2 + q * q)


def hand_law(Phi, u_prev, y, y_d, rho, lam):
    """u(k) = u(k-1) + rho Phi' (y* - y) / (lambda + ||Phi||^2)."""
    s = len(y)
    den = lam + spectral_norm_sq(Phi)
    return [
        u_prev[j] + rho * sum(Phi[i][j] * (y_d[i] - y[i]) for i in range(s)) / den
        for j in range(s)
    ]


def as_lists(a):
    return np.asarray(a, dtype=float).tolist()


def hand_step(ctrl_args, state, y, y_d, u_max):
    """One MFAC sample from the equations: (u, Phi, fired)."""
    eta, mu, rho, lam, Phi1, b1, b2, alpha, eps = ctrl_args
    Phi, fired = as_lists(state.Phi), False
    if state.k >= 1:
        dy = [a - b for a, b in zip(y, as_lists(state.y_prev), strict=True)]
        du = as_lists(state.du_prev)
        Phi = hand_pjm_update(Phi, du, dy, eta, mu)
        Phi, fired = hand_reset(Phi, as_lists(Phi1), du, b1, b2, alpha, eps)
    u = hand_law(Phi, as_lists(state.u_prev), list(y), list(y_d), rho, lam)
    if u_max is not None:
        u = [min(max(v, -u_max), u_max) for v in u]
    return np.array(u), np.array(Phi), fired


# -- one step at a time against the transcription -----------------------------

SETTINGS = [
    # (s, kwargs): default bounds; tight bounds so that resets fire; the
    # epsilon rule; a coupled Phi1 whose off-diagonal elements adapt
    (1, {}),
    (2, {"u_max": 1.5}),
    (2, {"b1": 0.05, "b2": 0.3, "alpha": 2.0, "Phi1": 0.5, "eta": 1.5}),
    (2, {"epsilon": 0.05, "rho": 0.7, "lambda_": 0.2, "mu": 0.5}),
    (2, {"Phi1": [[1.0, 0.2], [-0.1, 0.8]], "b1": 0.4, "eta": 0.8}),
]


@pytest.mark.parametrize("s,kwargs", SETTINGS)
def test_each_step_follows_the_equations(rng, s, kwargs):
    ctrl = MFACController(s, **kwargs)
    pol = ctrl.policy
    args = (
        pol.eta,
        pol.mu,
        pol.rho,
        pol.lambda_,
        pol.Phi1,
        pol.b1,
        pol.b2,
        pol.alpha,
        pol.epsilon,
    )
    state = pol.initial_state()
    fired_total = 0
    y = rng.normal(size=s)
    for k in range(60):
        # a noisy, coupled plant in the loop, so Phi_hat wanders and resets
        y_d = np.sign(np.sin(0.2 * k + np.arange(s))) + 0.1 * rng.normal(size=s)
        u_exp, Phi_exp, fired = hand_step(args, state, y, y_d, pol.u_max)
        u, state, diag = pol.advance(state, y, y_d)
        np.testing.assert_allclose(state.Phi, Phi_exp, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(u, u_exp, rtol=1e-13, atol=1e-13)
        fired_total += fired
        assert state.counts[1] == fired_total
        assert (diag.innovation is None) == (k == 0)
        coupling = 0.3 * np.roll(u, 1) if s > 1 else 0.0
        y = 0.6 * y + 0.8 * u + coupling + 0.05 * rng.normal(size=s)
    if "b2" in kwargs or "epsilon" in kwargs:
        assert fired_total > 0  # the reset rule did fire in these settings


def _targeted_state(pol, Phi_prev, target, du, rng):
    """A state and y(k) whose update moves Phi(k-1) by g du' towards target.

    Phi(k) - Phi(k-1) = c m du' with c = eta / (mu + |du|^2) and m = dy -
    Phi(k-1) du (rank one): dy = g / c + Phi(k-1) du gives m = g / c.
    """
    c = pol.eta / (pol.mu + du @ du)
    g = (target - Phi_prev) @ du / (du @ du)  # target = Phi_prev + g du'
    y_prev = rng.normal(size=len(du))
    dy = g / c + Phi_prev @ du
    s = len(du)
    state = MFACState(
        Phi_prev.copy(), y_prev, rng.normal(size=s), du.copy(), 5, np.zeros(2), 0.0
    )
    return state, y_prev + dy


@pytest.mark.parametrize(
    "case,new_diag,new_off,expect",
    [
        ("inside the bounds", [0.8, 1.2], 0.1, [False, False, False, False]),
        ("diagonal below b2", [0.05, 1.2], 0.1, [True, False, False, False]),
        ("diagonal above alpha b2", [0.8, 2.5], 0.1, [False, False, False, True]),
        ("diagonal changes sign", [-0.8, 1.2], 0.1, [True, False, False, False]),
        ("off-diagonal above b1", [0.8, 1.2], 0.45, [False, True, True, False]),
        ("off-diagonal changes sign", [0.8, 1.2], -0.1, [False, True, True, False]),
    ],
)
def test_the_reset_rule_fires_element_by_element(rng, case, new_diag, new_off, expect):
    Phi1 = np.array([[1.0, 0.2], [0.2, 1.0]])
    ctrl = MFACController(2, Phi1=Phi1, b1=0.4, b2=0.1, alpha=20.0)
    pol = ctrl.policy
    # Phi_hat(k-1) holds the wanted column 1; du = [1, ~0] moves column 0 only,
    # onto the wanted column 0
    target = np.array([[new_diag[0], new_off], [new_off, new_diag[1]]])
    du = np.array([1.0, 1e-12])
    Phi_prev = target.copy()
    Phi_prev[:, 0] -= [0.05, 0.05]
    state, y = _targeted_state(pol, Phi_prev, target, du, rng)
    # target, what the update gives before the reset, by the equations
    pre = np.array(
        hand_pjm_update(
            as_lists(Phi_prev), as_lists(du), as_lists(y - state.y_prev), 1.0, 1.0
        )
    )
    np.testing.assert_allclose(pre[:, 0], target[:, 0], atol=1e-12)
    expected, fired = hand_reset(
        as_lists(pre), as_lists(Phi1), as_lists(du), 0.4, 0.1, 20.0
    )
    _, new, _ = pol.advance(state, y, np.zeros(2))
    np.testing.assert_allclose(new.Phi, expected, rtol=0, atol=1e-14)
    was_reset = (np.asarray(expected) == Phi1) & (pre != Phi1)
    assert was_reset.ravel().tolist() == expect, case
    assert new.counts[1] == fired == any(expect)


def test_epsilon_resets_the_whole_matrix_when_the_input_stalls():
    Phi1 = np.array([[1.0, 0.1], [0.1, 1.0]])
    ctrl = MFACController(2, Phi1=Phi1, b1=0.5, epsilon=1e-3)
    pol = ctrl.policy
    Phi_prev = np.array([[1.3, 0.2], [0.15, 0.7]])
    for du, reset in (([4e-4, -5e-4], True), ([2e-3, 0.0], False)):
        du = np.array(du)
        state = MFACState(Phi_prev, np.zeros(2), np.ones(2), du, 3, np.zeros(2), 0.0)
        y = np.array([1e-4, -2e-4])
        _, new, _ = pol.advance(state, y, np.ones(2))
        pre = hand_pjm_update(as_lists(Phi_prev), as_lists(du), as_lists(y), 1.0, 1.0)
        expected, _ = hand_reset(
            pre, as_lists(Phi1), as_lists(du), 0.5, 0.01, 1000.0, 1e-3
        )
        np.testing.assert_allclose(new.Phi, expected, atol=1e-15)
        assert np.array_equal(new.Phi, Phi1) == reset


def test_a_zero_element_of_phi1_is_held_at_zero():
    """sign(0) = 0: the rule as written keeps such an element at 0."""
    ctrl = MFACController(2)  # Phi1 = I
    pol = ctrl.policy
    state = pol.initial_state()
    y = np.zeros(2)
    for _ in range(30):
        u, state, _ = pol.advance(state, y, np.array([1.0, -0.5]))
        y = 0.5 * y + np.array([[1.0, 0.4], [0.3, 1.0]]) @ u
        assert state.Phi[0, 1] == state.Phi[1, 0] == 0.0
    assert state.counts[1] == 0  # held elements are not counted as resets


def test_first_step_and_law_by_hand():
    """k = 0: Phi_hat(0) = Phi1, u(-1) = 0, no estimate update."""
    ctrl = MFACController(1, Phi1=2.0, rho=0.5, lambda_=1.0)
    u, state, diag = ctrl.policy.advance(
        ctrl.policy.initial_state(), np.array([0.2]), np.array([1.2])
    )
    # u = 0 + 0.5 * 2 * (1.2 - 0.2) / (1 + 4) = 0.2
    np.testing.assert_allclose(u, [0.2], rtol=1e-15)
    assert state.Phi[0, 0] == 2.0 and diag.innovation is None and state.k == 1
    np.testing.assert_array_equal(state.du_prev, [0.2])


# -- batches, python-control, parameters --------------------------------------


def paper_noise(seed, n_steps, batch=None):
    seeds = [seed] if batch is None else np.random.SeedSequence(seed).spawn(batch)
    noise = [da.draw_trial_inputs(q, 65, 2, n_steps, 0.0015)[1] for q in seeds]
    return noise[0] if batch is None else np.stack(noise)


def coupled_phi1():
    return np.array([[2.0, 0.5], [-0.5, 1.0]])


def test_batched_equals_single_trials():
    plant, n_steps = da.paper_plant(), 126
    y_d = da.PAPER.reference()
    noise = paper_noise(7, n_steps, batch=4)
    ctrl = MFACController(2, Phi1=coupled_phi1(), b1=1.0, u_max=4.0)
    batch = da.run_closed_loop(plant, ctrl, y_d, noise)
    assert batch.y.shape == (4, 2, n_steps)
    for b in range(4):
        one = da.run_closed_loop(plant, ctrl, y_d, noise[b])
        np.testing.assert_allclose(batch.y[b], one.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.u[b], one.u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.innovation[b], one.innovation, atol=1e-12)
        np.testing.assert_allclose(
            batch.final_state.Phi[b], one.final_state.Phi, atol=1e-12
        )
        np.testing.assert_array_equal(
            batch.final_state.counts[b], one.final_state.counts
        )


def test_python_control_loop_equals_native():
    plant, n_steps = da.paper_plant(), 60
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise = paper_noise(3, n_steps)
    ctrl = MFACController(2, Phi1=coupled_phi1(), b1=1.0, u_max=4.0, name="mfac")
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state()])
    T = plant.dt * np.arange(n_steps)
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]), x0)
    native = da.run_closed_loop(
        plant, MFACController(2, Phi1=coupled_phi1(), b1=1.0, u_max=4.0), y_d, noise
    )
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-12)
    assert ctrl.n_updates == n_steps
    # the state at the last sample time: after n_steps - 1 updates
    before = da.run_closed_loop(
        plant,
        MFACController(2, Phi1=coupled_phi1(), b1=1.0, u_max=4.0),
        y_d[:, :n_steps],
        noise[:, : n_steps - 1],
    )
    np.testing.assert_allclose(
        resp.states[2:, -1], ctrl.pack(before.final_state), rtol=0, atol=1e-12
    )
    assert ctrl.state_labels[:4] == [
        "Phi_hat[0,0]",
        "Phi_hat[0,1]",
        "Phi_hat[1,0]",
        "Phi_hat[1,1]",
    ]
    assert ctrl.state_labels[-3:] == ["n_lost", "n_reset", "substituted"]


def test_u_max_as_a_simulation_parameter_equals_a_controller_built_so():
    plant, n_steps = da.paper_plant(), 30
    y_d = 3.0 * da.PAPER.with_(n_steps=n_steps).reference()
    noise = paper_noise(1, n_steps)
    T = plant.dt * np.arange(n_steps)
    U = np.vstack([y_d[:, 1:], noise])

    def run(ctrl, **kw):
        x0 = np.concatenate([np.zeros(2), ctrl.initial_state()])
        return ct.input_output_response(da.closed_loop(plant, ctrl), T, U, x0, **kw)

    via = run(MFACController(2), params={"u_max": 0.3})
    built = run(MFACController(2, u_max=0.3))
    free = run(MFACController(2))
    np.testing.assert_array_equal(via.outputs, built.outputs)
    assert np.max(np.abs(via.outputs[2:])) <= 0.3
    assert not np.array_equal(via.outputs, free.outputs)
    assert MFACController(2, u_max=1.0).policy.with_params().u_max is None


def test_a_lost_sample_takes_the_cfdl_prediction_and_skips_two_updates():
    """A lost y(k): y(k-1) + Phi_hat(k-1) Delta u(k-1) stands in for it in
    the law (u still moves) and as y(k-1) of step k + 1; the PJM is not
    updated at k nor at k + 1 (Delta y(k+1) holds the stand-in), and is at
    k + 2, by the projection step written out, from measured increments."""
    ctrl = MFACController(2, Phi1=coupled_phi1(), b1=1.0)
    pol = ctrl.policy
    state = pol.initial_state()
    for y in ([0.1, 0.2], [0.3, -0.1]):
        u, state, _ = pol.advance(state, np.array(y), np.ones(2))
    u_lost, lost, diag = pol.advance(state, np.full(2, np.nan), np.ones(2))
    y_hat = as_lists(state.y_prev + state.Phi @ state.du_prev)
    np.testing.assert_allclose(lost.y_prev, y_hat, rtol=1e-14)
    expected = hand_law(
        as_lists(state.Phi), as_lists(state.u_prev), y_hat, [1.0, 1.0], 1.0, 0.5
    )
    np.testing.assert_allclose(u_lost, expected, rtol=1e-13)
    assert not np.allclose(u_lost, state.u_prev)  # the input is not held
    np.testing.assert_array_equal(lost.Phi, state.Phi)
    assert np.isnan(diag.innovation).all() and lost.counts[0] == 1
    # k + 1: Delta u(k) != 0, but Delta y(k+1) holds the stand-in
    u1, after, diag = pol.advance(lost, np.array([0.2, 0.1]), np.ones(2))
    np.testing.assert_array_equal(after.Phi, lost.Phi)
    assert np.isnan(diag.innovation).all()
    # k + 2: the projection step with Delta y(k+2), Delta u(k+1), both measured
    y2 = [0.25, 0.05]
    _, last, diag = pol.advance(after, np.array(y2), np.ones(2))
    dy = [y2[i] - [0.2, 0.1][i] for i in range(2)]
    Phi = hand_pjm_update(as_lists(after.Phi), as_lists(after.du_prev), dy, 1.0, 1.0)
    np.testing.assert_allclose(last.Phi, Phi, rtol=1e-13)
    assert np.all(np.isfinite(diag.innovation))
    # the online loop counts the loss
    oc = da.OnlineController(ctrl)
    oc.step([0.1, 0.2], [1.0, 1.0])
    assert np.all(np.isfinite(oc.step(None, [1.0, 1.0])))
    assert np.all(np.isfinite(oc.step([0.2, 0.1], [1.0, 1.0])))
    assert oc.counts == {"n_lost": 1, "n_reset": 0}


def test_lost_samples_leave_an_exact_pseudo_jacobian_where_it_is():
    """On a static plant y(k+1) = B u(k) + c the CFDL model Delta y(k+1) =
    B Delta u(k) is exact; with Phi1 = B and no noise, lost samples (one,
    then two in a row) leave the estimate, the inputs and the outputs where
    the loss-free run has them (the prediction that stands in is exact)."""
    B, c = np.array([[1.2, 0.3], [-0.2, 0.8]]), np.array([0.1, -0.05])
    plant = da.affine_plant(
        lambda x: np.broadcast_to(c, x.shape),
        lambda x: np.broadcast_to(B, (*x.shape[:-1], 2, 2)),
        s=2,
    )
    n_steps = 40
    y_d = da.PAPER.with_(n_steps=n_steps).reference()
    noise = np.zeros((2, n_steps))
    ctrl = MFACController(2, Phi1=B)
    x0 = c  # y(0) = B u(-1) + c with the controller's u(-1) = 0
    free = da.run_closed_loop(plant, ctrl, y_d, noise, x0=x0)
    lost = np.zeros(n_steps, dtype=bool)
    lost[[6, 15, 16]] = True
    run = da.run_closed_loop(plant, ctrl, y_d, noise, x0=x0, lost=lost)
    np.testing.assert_allclose(free.final_state.Phi, B, rtol=1e-12)
    np.testing.assert_allclose(run.final_state.Phi, free.final_state.Phi, rtol=1e-9)
    np.testing.assert_allclose(run.u, free.u, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(run.y, free.y, rtol=1e-9, atol=1e-12)
    assert run.final_state.counts[0] == 3


@pytest.mark.parametrize(
    "kwargs,name,kind",
    [
        ({"s": 0}, "s", ValueError),
        ({"s": 1.5}, "s", TypeError),
        ({"eta": 0.0}, "eta", ValueError),
        ({"eta": 2.5}, "eta", ValueError),
        ({"mu": -1.0}, "mu", ValueError),
        ({"rho": 1.5}, "rho", ValueError),
        ({"rho": "1"}, "rho", TypeError),
        ({"lambda_": 0.0}, "lambda_", ValueError),
        ({"b1": -0.1}, "b1", ValueError),
        ({"b2": 0.0}, "b2", ValueError),
        ({"alpha": 0.5}, "alpha", ValueError),
        ({"epsilon": 0.0}, "epsilon", ValueError),
        ({"u_max": -4.0}, "u_max", ValueError),
        ({"dt": 0.0}, "dt", ValueError),
        ({"Phi1": np.ones((3, 3))}, "Phi1", ValueError),
        ({"Phi1": [[1.0, 0.0], [0.0, 0.0]]}, "Phi1", ValueError),
        ({"Phi1": [[1.0, 0.9], [0.0, 1.0]]}, "Phi1", ValueError),
        ({"Phi1": 50.0}, "Phi1", ValueError),
    ],
)
def test_bad_parameters_are_named(kwargs, name, kind):
    args = {"s": 2, **kwargs}
    with pytest.raises(kind, match=rf"'{name}' parameter of MFACController"):
        MFACController(**args)


def test_bad_parameter_messages_follow_the_template():
    with pytest.raises(
        ValueError,
        match=r"^The 'eta' parameter of MFACController must be a real number in "
        r"\(0, 2\]\. Got 3\.0 instead\.$",
    ):
        MFACController(1, eta=3.0)
    with pytest.raises(TypeError, match=r"'z0' parameter of MFACController"):
        MFACController(1).policy.initial_state(z0=np.ones(1))
    with pytest.raises(ValueError, match=r"'u_max' parameter of MFACController"):
        MFACController(1).policy.with_params(u_max=0.0)


def test_summary_and_policy_protocol():
    ctrl = MFACController(2, u_max=4.0, name="mfac")
    text = str(ctrl)
    assert "<MFACController>: mfac" in text
    assert "lambda = 0.5" in text and "u_max = 4" in text
    assert "Phi_hat[0..1,0..1]" in text
    assert isinstance(ctrl.policy, da.Policy)
    fields = ctrl.policy.state_fields
    assert sum(f.size for f in fields) == ctrl.nstates == 14
    state = ctrl.policy.initial_state((3,), rng=0)
    assert state.Phi.shape == (3, 2, 2) and state.counts.shape == (3, 2)
    one = ctrl.policy.initial_state()
    np.testing.assert_array_equal(
        ctrl.pack(ctrl.unpack(ctrl.pack(one))), ctrl.pack(one)
    )


# -- convergence where the theory promises it ---------------------------------

N_STEPS = 2000
LAST = slice(3 * N_STEPS // 4, N_STEPS)


def first_order_plant(a):
    return da.affine_plant(lambda x: a * x, lambda x: 0.5 * np.ones((*x.shape, 1)), s=1)


def decoupled_plant(a=(0.5, 0.3), g=(0.5, 1.0)):
    A, G = np.array(a), np.diag(g)
    return da.affine_plant(
        lambda x: A * x, lambda x: np.broadcast_to(G, (*x.shape[:-1], 2, 2)), s=2
    )


def last_quarter_cost(trial):
    return np.sum((trial.y_d - trial.y)[..., LAST] ** 2, axis=(-2, -1))


def test_tracking_error_of_a_piecewise_constant_reference_converges_to_zero():
    """Regulation (Hou and Jin's convergence theorem, no noise): the error
    at the end of every 500-sample plateau of a square wave is below 1e-9
    (measured: 0 to machine precision), SISO with a = 0.9 and 2 x 2."""
    k = np.arange(N_STEPS + 1)
    ends = np.arange(499, N_STEPS, 500)
    sq = square(2 * np.pi * k / 1000)
    cases = [
        (first_order_plant(0.9), sq[None]),
        (decoupled_plant((0.9, 0.6)), np.stack([sq, -0.5 * sq])),
    ]
    for plant, y_d in cases:
        s = plant.s
        trial = da.run_closed_loop(
            plant, MFACController(s, u_max=4.0), y_d, np.zeros((s, N_STEPS))
        )
        err = np.abs(trial.y_d - trial.y)[:, ends]
        assert np.max(err) < 1e-9, err
        assert np.max(np.abs(trial.u)) <= 4.0


@pytest.mark.parametrize(
    "plant,s,bound",
    [
        # measured ratios, 8 trials (noise seed 0): a = 0.5: 0.38 to 0.53
        # (the known-model law's Q2 = 0.01 I costs it a steady offset that
        # MFAC's integral action does not have); 2 x 2, a = (0.5, 0.3):
        # 0.62 to 0.70
        (first_order_plant(0.5), 1, 2.0),
        (decoupled_plant(), 2, 2.0),
        # a = 0.9: 5.4 to 9.5. The one-step law is an integral controller
        # whose poles on this plant have modulus >= sqrt(0.9) = 0.95 for
        # any gain: slow transients and amplified noise; 2x is out of reach
        (first_order_plant(0.9), 1, 12.0),
    ],
    ids=["siso-a0.5", "2x2-decoupled", "siso-a0.9"],
)
def test_last_quarter_cost_against_the_known_model(plant, s, bound):
    noise = 0.01 * np.random.default_rng(0).normal(size=(8, s, N_STEPS))
    r = da.filtered_square_wave(N_STEPS + 1, freq=0.05)  # 1000-sample period
    y_d = r[None] if s == 1 else np.stack([r, -r])
    mfac = da.run_closed_loop(plant, MFACController(s, u_max=4.0), y_d, noise)
    known = da.run_closed_loop(
        plant, da.KnownModelController(plant, u_max=4.0), y_d, noise
    )
    ratio = last_quarter_cost(mfac) / last_quarter_cost(known)
    assert np.all(np.isfinite(ratio))
    assert np.all(ratio < bound), ratio
