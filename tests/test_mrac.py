"""MRACController: the discrete MRAS of Åström & Wittenmark (1995), Chapter 5.

Each update law is checked one step at a time against the equations
written out again here with plain floats; the policy, the I/O system and
the batch are checked against each other; and tracking is compared with
the known-model controller on linear plants of the assumed structure.
"""

import math

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.control.baselines.mrac import (
    MRACController,
    MRACState,
    reference_model_pole,
)

DT = 0.02
NOISE_VAR = 0.0015  # the paper's e_k ~ N(0, 0.0015)


def siso_plant():
    """y(k+1) = 0.9 y(k) + 0.5 u(k) + e(k+1): a = 0.9, b = 0.5 > 0."""
    return da.affine_plant(
        lambda x: 0.9 * x, lambda x: 0.5 * np.ones((*x.shape, 1)), s=1, dt=DT
    )


def decoupled_plant():
    """Two independent first-order loops: a = (0.9, 0.8), b = (0.5, 1.0)."""

    def G(x):
        g = np.zeros((*x.shape[:-1], 2, 2))
        g[..., 0, 0], g[..., 1, 1] = 0.5, 1.0
        return g

    return da.affine_plant(lambda x: x * np.array([0.9, 0.8]), G, s=2, dt=DT)


def noise_of(seed, s, n_steps, batch=None, var=NOISE_VAR):
    shape = (s, n_steps) if batch is None else (batch, s, n_steps)
    return math.sqrt(var) * np.random.default_rng(seed).standard_normal(shape)


def square_reference(s, n_steps):
    """The preset's filtered 0.5 Hz square wave: r, or [r, -r] for s = 2."""
    r = da.filtered_square_wave(n_steps + 1, dt=DT)
    return r[None] if s == 1 else np.stack([r, -r])


def random_state(rng, s, m, k=5):
    return MRACState(
        rng.uniform(-1.0, 2.0, (s, m)),
        rng.normal(size=s),
        rng.normal(size=s),
        rng.normal(size=s),
        rng.normal(size=s),
        k,
        np.zeros(s),
    )


# -- one step against the equations written out by hand --------------------


@pytest.mark.parametrize("offset", [False, True])
def test_normalised_rule_one_step_by_hand(rng, offset):
    gamma, alpha, a_m = 0.7, 0.3, 0.4
    ctrl = MRACController(2, gamma=gamma, alpha=alpha, a_m=a_m, offset=offset)
    state = random_state(rng, 2, 3 if offset else 2)
    y, r = rng.normal(size=2), rng.normal(size=2)
    u, new, diag = ctrl.policy.advance(state, y, r)
    for i in range(2):
        th = [float(v) for v in state.theta[i]]
        y_i, r_i = float(y[i]), float(r[i])
        y_m, psi = float(state.y_m[i]), float(state.psi_y[i])
        y_prev, r_prev = float(state.y_prev[i]), float(state.r_prev[i])
        e = y_i - y_m  # e(k) = y(k) - y_m(k)
        # phi(k-1) = [r(k-1), -y(k-1), (-1)]
        den = alpha + r_prev**2 + y_prev**2 + (1.0 if offset else 0.0)
        th1 = th[0] - gamma * e * r_prev / den
        th2 = th[1] + gamma * e * y_prev / den  # - gamma e (-y(k-1)) / den
        u_i = th1 * r_i - th2 * y_i
        if offset:
            th3 = th[2] + gamma * e / den  # - gamma e (-1) / den
            u_i -= th3
            assert new.theta[i, 2] == pytest.approx(th3, abs=1e-14)
        assert new.theta[i, 0] == pytest.approx(th1, abs=1e-14)
        assert new.theta[i, 1] == pytest.approx(th2, abs=1e-14)
        assert u[i] == pytest.approx(u_i, abs=1e-14)
        assert diag.innovation[i] == pytest.approx(e, abs=1e-15)
        # the reference model and the sensitivity filter move on with r(k), y(k)
        assert new.y_m[i] == pytest.approx(a_m * y_m + (1 - a_m) * r_i, abs=1e-15)
        assert new.psi_y[i] == pytest.approx(a_m * psi + (1 - a_m) * y_i, abs=1e-15)
    np.testing.assert_array_equal(new.y_prev, y)
    np.testing.assert_array_equal(new.r_prev, r)
    assert new.k == state.k + 1 and diag.trace_P is None


@pytest.mark.parametrize("offset", [False, True])
def test_mit_rule_one_step_by_hand(rng, offset):
    """Example 5.2 discretised: sensitivities through (1 - a_m) / (q - a_m)."""
    gamma, a_m = 0.3, 0.6
    ctrl = MRACController(2, gamma=gamma, a_m=a_m, rule="mit", offset=offset)
    state = random_state(rng, 2, 3 if offset else 2)
    y, r = rng.normal(size=2), rng.normal(size=2)
    u, new, _ = ctrl.policy.advance(state, y, r)
    for i in range(2):
        th = [float(v) for v in state.theta[i]]
        e = float(y[i]) - float(state.y_m[i])
        # de/dtheta1 ~ (filtered r) = y_m(k); de/dtheta2 ~ -(filtered y) = -psi_y(k)
        th1 = th[0] - gamma * e * float(state.y_m[i])
        th2 = th[1] + gamma * e * float(state.psi_y[i])
        u_i = th1 * float(r[i]) - th2 * float(y[i])
        if offset:
            th3 = th[2] + gamma * e
            u_i -= th3
            assert new.theta[i, 2] == pytest.approx(th3, abs=1e-14)
        assert new.theta[i, 0] == pytest.approx(th1, abs=1e-14)
        assert new.theta[i, 1] == pytest.approx(th2, abs=1e-14)
        assert u[i] == pytest.approx(u_i, abs=1e-14)


def test_signs_follow_the_gradient_with_b_positive():
    """Output above the model with r, y > 0: theta1 falls, theta2 rises."""
    ctrl = MRACController(1, a_m=0.5)
    one = [np.array([v]) for v in (0.2, 0.2, 0.3, 1.0)]  # y_m, psi_y, y, r
    state = MRACState(np.array([[1.0, 0.5]]), *one, 3, np.zeros(1))
    _, new, _ = ctrl.policy.advance(state, np.array([0.4]), np.array([1.0]))
    assert new.theta[0, 0] < 1.0 and new.theta[0, 1] > 0.5


def test_first_step_does_not_adapt_and_starts_the_model_at_the_plant():
    ctrl = MRACController(1, a_m=0.3, theta0=[0.8, 0.4], u_max=0.5)
    state = ctrl.policy.initial_state()
    u, new, diag = ctrl.policy.advance(state, np.array([0.2]), np.array([1.0]))
    np.testing.assert_array_equal(new.theta, [[0.8, 0.4]])
    assert u[0] == 0.5  # 0.8 * 1 - 0.4 * 0.2 = 0.72, clipped at u_max
    assert new.y_m[0] == pytest.approx(0.3 * 0.2 + 0.7 * 1.0, abs=1e-15)
    assert new.psi_y[0] == pytest.approx(0.2, abs=1e-15)
    assert diag.innovation is None


def test_a_lost_sample_takes_y_m_and_skips_two_adaptations(rng):
    """Loop 0 loses y_0(k): y_m,0(k) stands in for it in the law, in phi(k)
    and in psi_y(k+1); loop 0 is not adapted at k, nor at k + 1 (phi(k)
    holds the stand-in), and is again at k + 2, by the normalised rule
    written out; loop 1 adapts throughout."""
    ctrl = MRACController(2, a_m=0.3)  # gamma = 0.5, alpha = 0.1
    pol = ctrl.policy
    state = random_state(rng, 2, 2)
    r = np.array([0.5, -0.5])
    u, new, diag = pol.advance(state, np.array([np.nan, 0.3]), r)
    np.testing.assert_array_equal(new.theta[0], state.theta[0])  # held
    assert not np.array_equal(new.theta[1], state.theta[1])
    stand_in = state.y_m[0]  # the model's y_m(k), not the last good y(k-1)
    assert u[0] == pytest.approx(
        state.theta[0, 0] * 0.5 - state.theta[0, 1] * stand_in, abs=1e-15
    )
    assert new.y_prev[0] == stand_in
    assert new.psi_y[0] == pytest.approx(
        0.3 * state.psi_y[0] + 0.7 * stand_in, abs=1e-15
    )
    assert np.isnan(diag.innovation[0]) and np.isfinite(diag.innovation[1])
    assert np.all(np.isfinite(new.y_m)) and np.all(np.isfinite(u))
    # k + 1: e_0(k+1) is measured again, but phi(k) holds the stand-in
    y1 = np.array([0.2, 0.1])
    _, after, diag = pol.advance(new, y1, r)
    np.testing.assert_array_equal(after.theta[0], new.theta[0])
    assert not np.array_equal(after.theta[1], new.theta[1])
    assert diag.innovation[0] == pytest.approx(y1[0] - new.y_m[0], abs=1e-15)
    # k + 2: theta - gamma e(k+2) phi(k+1) / (alpha + |phi(k+1)|^2)
    y2 = np.array([0.25, 0.05])
    _, last, _ = pol.advance(after, y2, r)
    phi = [r[0], -y1[0]]
    e = y2[0] - after.y_m[0]
    norm = 0.1 + phi[0] ** 2 + phi[1] ** 2
    expected = [after.theta[0, m] - 0.5 * e * phi[m] / norm for m in range(2)]
    np.testing.assert_allclose(last.theta[0], expected, rtol=1e-14)


@pytest.mark.parametrize("rule", ["normalised", "mit"])
def test_the_ideal_gains_stay_put_through_lost_samples(rule):
    """Noise-free plant of the assumed structure, theta_0 = theta*: model
    following is exact, and lost samples (one, then two in a row) leave the
    gains and the inputs where the loss-free run has them."""
    a, b, c = np.array([0.9, 0.8]), np.array([0.5, 1.0]), np.array([0.05, -0.1])

    def G(x):
        g = np.zeros((*x.shape[:-1], 2, 2))
        g[..., 0, 0], g[..., 1, 1] = b
        return g

    plant = da.affine_plant(lambda x: x * a + c, G, s=2, dt=DT)
    a_m = reference_model_pole(DT)
    # y(k+1) = a y + b (theta1 r - theta2 y - theta3) + c = a_m y + (1 - a_m) r
    ideal = np.stack([(1 - a_m) / b, (a - a_m) / b, c / b], axis=-1)
    ctrl = MRACController(2, offset=True, rule=rule)
    n_steps = 60
    y_d, noise = square_reference(2, n_steps), np.zeros((2, n_steps))
    x0, z0 = np.array([0.2, -0.1]), ideal.ravel()
    free = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z0, x0=x0)
    lost = np.zeros(n_steps, dtype=bool)
    lost[[5, 20, 21]] = True
    run = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z0, x0=x0, lost=lost)
    np.testing.assert_allclose(free.final_state.theta, ideal, rtol=1e-12)
    np.testing.assert_allclose(run.final_state.theta, free.final_state.theta, rtol=1e-9)
    np.testing.assert_allclose(run.u, free.u, rtol=1e-9, atol=1e-12)


def test_reference_model_pole():
    assert reference_model_pole(0.02, tau_m=0.1) == pytest.approx(math.exp(-0.2))
    assert reference_model_pole(0.02) == pytest.approx(math.exp(-1.0))  # default
    assert reference_model_pole(0.02, a_m=0.0) == 0.0
    assert MRACController(1, tau_m=0.5, dt=0.1).policy.a_m == pytest.approx(
        math.exp(-0.2)
    )


# -- batch, python-control and the native loop ------------------------------


@pytest.mark.parametrize("rule", ["normalised", "mit"])
def test_batched_equals_single_trials(rule):
    plant, n_steps = decoupled_plant(), 300
    y_d, noise = square_reference(2, n_steps), noise_of(4, 2, n_steps, batch=3)
    ctrl = MRACController(2, rule=rule, u_max=3.0, offset=True)
    z0 = np.random.default_rng(1).uniform(0.0, 1.0, (3, 6))
    batch = da.run_closed_loop(plant, ctrl, y_d, noise, z0)
    assert batch.y.shape == (3, 2, n_steps)
    for b in range(3):
        one = da.run_closed_loop(plant, ctrl, y_d, noise[b], z0[b])
        np.testing.assert_allclose(batch.y[b], one.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.u[b], one.u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            batch.final_state.theta[b], one.final_state.theta, rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            batch.innovation[b], one.innovation, rtol=0, atol=1e-12
        )
    with pytest.raises(ValueError, match=r"expected \(3, 6\) but found \(3, 4\)"):
        da.run_closed_loop(plant, ctrl, y_d, noise, np.zeros((3, 4)))


@pytest.mark.parametrize("rule", ["normalised", "mit"])
def test_python_control_loop_equals_native(rule):
    plant, n_steps = decoupled_plant(), 250
    y_d, noise = square_reference(2, n_steps), noise_of(5, 2, n_steps)
    ctrl = MRACController(2, rule=rule, u_max=3.0)
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state()])
    T = DT * np.arange(n_steps)
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]), x0)
    native = da.run_closed_loop(
        plant, MRACController(2, rule=rule, u_max=3.0), y_d, noise
    )
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-12)
    assert ctrl.n_updates == n_steps  # the state moved on once per sample
    # python-control's last state is x_{T-1}: the native state after T - 1 samples
    shorter = da.run_closed_loop(
        plant, MRACController(2, rule=rule, u_max=3.0), y_d[:, :-1], noise[:, :-1]
    )
    np.testing.assert_allclose(
        ctrl.unpack(resp.states[2:, -1]).theta,
        shorter.final_state.theta,
        rtol=0,
        atol=1e-12,
    )
    # theta = 0 is Example 5.2's start: python-control's zero X0 is valid
    zero = ct.input_output_response(
        da.closed_loop(plant, MRACController(2, rule=rule, u_max=3.0)),
        T,
        np.vstack([y_d[:, 1:], noise]),
    )
    np.testing.assert_allclose(zero.outputs, resp.outputs, rtol=0, atol=1e-12)


def test_u_max_at_simulation_time_equals_a_controller_built_so():
    plant, n_steps = siso_plant(), 60
    y_d, noise = square_reference(1, n_steps), noise_of(6, 1, n_steps)
    T, U = DT * np.arange(n_steps), np.vstack([y_d[:, 1:], noise])
    x0 = np.zeros(1 + MRACController(1).nstates)
    via = ct.input_output_response(
        da.closed_loop(plant, MRACController(1)), T, U, x0, params={"u_max": 0.2}
    )
    built = ct.input_output_response(
        da.closed_loop(plant, MRACController(1, u_max=0.2)), T, U, x0
    )
    free = ct.input_output_response(da.closed_loop(plant, MRACController(1)), T, U, x0)
    np.testing.assert_array_equal(via.outputs, built.outputs)
    assert np.max(np.abs(via.outputs[1])) <= 0.2
    assert not np.array_equal(via.outputs, free.outputs)


# -- convergence where the theory promises it --------------------------------


def last_quarter_cost(trial):
    n = trial.y.shape[-1]
    err = trial.y_d[..., 3 * n // 4 :] - trial.y[..., 3 * n // 4 :]
    return np.sum(err**2, axis=(-2, -1))


@pytest.mark.parametrize("plant_kind", ["siso", "2x2"])
@pytest.mark.parametrize("rule", ["normalised", "mit"])
def test_tracks_within_twice_the_known_model_cost(plant_kind, rule):
    """2000 samples of the filtered square wave, 4 noise sequences.

    Measured (default gamma, alpha, tau_m; noise seed 7): last-quarter cost
    over the known-model controller's, SISO 1.24-1.38 (normalised) and
    1.39-1.68 (MIT), 2x2 1.32-1.42 (normalised) and 1.42-1.50 (MIT). The
    first quarter, while theta adapts from 0, costs 2-9 times the last.
    """
    plant = siso_plant() if plant_kind == "siso" else decoupled_plant()
    s, n_steps = plant.s, 2000
    y_d, noise = square_reference(s, n_steps), noise_of(7, s, n_steps, batch=4)
    known = da.run_closed_loop(
        plant, da.KnownModelController(plant, u_max=10.0), y_d, noise
    )
    trial = da.run_closed_loop(
        plant, MRACController(s, rule=rule, u_max=10.0), y_d, noise
    )
    ratio = last_quarter_cost(trial) / last_quarter_cost(known)
    assert np.all(ratio < 2.0), ratio
    early = np.sum((trial.y_d - trial.y)[..., : n_steps // 4] ** 2, axis=(-2, -1))
    assert np.all(early > last_quarter_cost(trial))  # it learnt


def test_deadbeat_model_gains_approach_model_matching():
    """a_m = 0: theta -> ((1 - a_m) / b, (a - a_m) / b) = (2, 1.8), the
    model error to the noise level (measured: theta = (1.92, 1.72) after
    4000 samples, RMS e over the last 500 samples 0.0018 at noise 0.001)."""
    plant, n_steps = siso_plant(), 4000
    y_d = square_reference(1, n_steps)
    trial = da.run_closed_loop(
        plant, MRACController(1, a_m=0.0), y_d, noise_of(8, 1, n_steps, var=1e-6)
    )
    theta = trial.final_state.theta[0]
    # the closed loop's static gain b theta1 / (1 - a + b theta2) is 1
    assert 0.5 * theta[0] / (1.0 - 0.9 + 0.5 * theta[1]) == pytest.approx(1.0, abs=0.01)
    assert np.allclose(theta, [2.0, 1.8], atol=0.3)
    assert np.sqrt(np.mean(trial.innovation[0, -500:] ** 2)) < 0.01


# -- parameters ----------------------------------------------------------------

BAD = [
    ({"s": 0}, ValueError, "'s' parameter of MRACController must be an integer >= 1"),
    ({"gamma": 0.0}, ValueError, "'gamma' parameter of MRACController must be a real number > 0. Got 0.0"),
    ({"gamma": "fast"}, TypeError, "'gamma' parameter of MRACController must be a real number > 0"),
    ({"alpha": -1.0}, ValueError, "'alpha' parameter of MRACController must be a real number > 0"),
    ({"tau_m": 0.0}, ValueError, "'tau_m' parameter of MRACController must be a real number > 0"),
    ({"a_m": 1.0}, ValueError, r"'a_m' parameter of MRACController must be a real number in \[0, 1\). Got 1.0"),
    ({"a_m": True}, TypeError, r"'a_m' parameter of MRACController must be a real number in \[0, 1\)"),
    ({"a_m": 0.5, "tau_m": 0.1}, ValueError, "'a_m' parameter of MRACController must be None when tau_m is given"),
    ({"rule": "lyapunov"}, ValueError, r"'rule' parameter of MRACController must be one of \['mit', 'normalised'\]. Got 'lyapunov'"),
    ({"offset": 1}, TypeError, "'offset' parameter of MRACController must be True or False. Got 1"),
    ({"theta0": [1.0, 2.0, 3.0]}, ValueError, r"'theta0' parameter of MRACController; expected \(2,\) but found \(3,\)"),
    ({"theta0": [[1.0, 2.0]]}, ValueError, r"'theta0' parameter of MRACController; expected \(2, 2\) but found \(1, 2\)"),
    ({"theta0": [np.nan, 0.0]}, ValueError, "'theta0' parameter of MRACController must have finite entries"),
    ({"u_max": -1.0}, ValueError, "'u_max' parameter of MRACController must be a real number > 0"),
    ({"dt": 0}, ValueError, "'dt' parameter of MRACController must be a real number > 0"),
]  # fmt: skip


@pytest.mark.parametrize("changes,kind,message", BAD)
def test_bad_parameters_are_named(changes, kind, message):
    kwargs = {"s": 2, **changes}
    with pytest.raises(kind, match=message):
        MRACController(**kwargs)


def test_bad_run_time_parameters_are_named():
    ctrl = MRACController(2)
    with pytest.raises(ValueError, match="'u_max' parameter of MRACController"):
        ctrl.policy.with_params(u_max=0.0)
    with pytest.raises(ct.ControlDimension, match=r"'z0' parameter .* expected \(4,\)"):
        ctrl.policy.initial_state(z0=np.zeros(3))


def test_summary_and_printing():
    ctrl = MRACController(2, a_m=0.2, offset=True, rule="mit", u_max=4.0, name="mrac")
    text = str(ctrl)
    assert "<MRACController>: mrac" in text
    assert "a_m = 0.2" in text and "rule = mit" in text and "theta3_i" in text
    assert "States (17): theta[0..1,0..2], y_m[0..1], psi_y[0..1]" in text
    assert ctrl.policy.with_params(u_max=1.0).u_max == 1.0
    assert ctrl.policy.with_params().u_max is None


def test_protocol_contracts_and_the_live_loop():
    """As tests/test_policy.py asks of every registered controller, and
    OnlineController (reusing its buffers) equals the native trial bit for bit."""
    plant, n_steps = decoupled_plant(), 40
    y_d, noise = square_reference(2, n_steps), noise_of(9, 2, n_steps)
    for ctrl in (MRACController(2), MRACController(2, rule="mit", offset=True)):
        fields = ctrl.policy.state_fields
        assert sum(f.size for f in fields) == ctrl.nstates
        assert [lbl for f in fields for lbl in f.names()] == ctrl.state_labels
        assert isinstance(ctrl.policy, da.Policy)
        assert isinstance(ctrl.policy.initial_state((3,), rng=0), MRACState)
        one = ctrl.policy.initial_state()
        np.testing.assert_array_equal(
            ctrl.pack(ctrl.unpack(ctrl.pack(one))), ctrl.pack(one)
        )
        native = da.run_closed_loop(plant, ctrl, y_d, noise)
        oc, y_buf, r_buf = da.OnlineController(ctrl), np.empty(2), np.empty(2)
        for k in range(n_steps):
            y_buf[:], r_buf[:] = native.y[:, k], y_d[:, k + 1]
            np.testing.assert_array_equal(oc.step(y_buf, r_buf), native.u[:, k])
