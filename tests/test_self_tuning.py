"""STRController: the indirect STR of Åström & Wittenmark (1995), Chapter 3.

RLS with forgetting and the pole-placement law are checked one step at a
time against the equations written out again here; the n_a = 2 design
against polynomial arithmetic and the closed loop it must produce; the
policy, the I/O system and the batch against each other; tracking against
the known-model controller on linear plants of the assumed structure.
"""

import math

import control as ct
import numpy as np
import pytest
from scipy.signal import lfilter

import dualadapt as da
from dualadapt.control.baselines.self_tuning import (
    STRController,
    STRState,
    rls_forgetting,
    str_design,
)

from .conftest import random_spd
from .test_mrac import (
    DT,
    decoupled_plant,
    last_quarter_cost,
    noise_of,
    siso_plant,
    square_reference,
)


def second_order_plant(a1=-1.5, a2=0.7, b0=0.5, b1=0.3, c=0.0):
    """y(k+1) = -a1 y(k) - a2 y(k-1) + b0 u(k) + b1 u(k-1) + c + e(k+1).

    As an AffinePlant with n = 2, p = 1: x_k = [y_{k-1}, y_k, u_{k-1}].
    Defaults: poles 0.75 +- 0.37i, zero -0.6.
    """

    def f(x):
        return (-a1 * x[..., 1] - a2 * x[..., 0] + b1 * x[..., 2] + c)[..., None]

    return da.affine_plant(
        f, lambda x: b0 * np.ones((*x.shape[:-1], 1, 1)), s=1, n=2, p=1, dt=DT
    )


def rls_by_hand(theta, P, phi, y, lam):
    """A&W Section 2.2 with forgetting, in plain floats (lists)."""
    d = len(theta)
    eps = y - sum(phi[j] * theta[j] for j in range(d))
    Pphi = [sum(P[j][m] * phi[m] for m in range(d)) for j in range(d)]
    phiP = [sum(phi[m] * P[m][j] for m in range(d)) for j in range(d)]
    den = lam + sum(phi[j] * Pphi[j] for j in range(d))
    K = [Pphi[j] / den for j in range(d)]
    theta = [theta[j] + K[j] * eps for j in range(d)]
    P = [[(P[j][m] - K[j] * phiP[m]) / lam for m in range(d)] for j in range(d)]
    return theta, P, eps


# -- one step against the equations written out by hand --------------------


def test_rls_with_forgetting_by_hand(rng):
    d, lam = 5, 0.97
    theta, P = rng.normal(size=d), random_spd(rng, d)
    phi, y = rng.normal(size=d), float(rng.normal())
    th, Pn, eps = rls_forgetting(theta, P, phi, np.float64(y), lam)
    th_h, P_h, eps_h = rls_by_hand(theta.tolist(), P.tolist(), phi.tolist(), y, lam)
    np.testing.assert_allclose(th, th_h, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Pn, P_h, rtol=0, atol=1e-13)
    assert eps == pytest.approx(eps_h, abs=1e-14)
    # batched over two leading axes
    B = (2, 3)
    thetas = rng.normal(size=(*B, d))
    Ps = np.stack([random_spd(rng, d) for _ in range(6)]).reshape(*B, d, d)
    phis, ys = rng.normal(size=(*B, d)), rng.normal(size=B)
    th_b, P_b, _ = rls_forgetting(thetas, Ps, phis, ys, lam)
    for idx in np.ndindex(*B):
        th_h, P_h, _ = rls_by_hand(
            thetas[idx].tolist(), Ps[idx].tolist(), phis[idx].tolist(), ys[idx], lam
        )
        np.testing.assert_allclose(th_b[idx], th_h, rtol=0, atol=1e-13)
        np.testing.assert_allclose(P_b[idx], P_h, rtol=0, atol=1e-13)


def test_first_order_step_by_hand(rng):
    """One full step (s = 2): RLS, then u = [(1 - p_m) r + (a1 + p_m) y - c] / b0,
    the u that makes -a1 y + b0 u + c = p_m y + (1 - p_m) r."""
    lam, p_m = 0.95, 0.3
    ctrl = STRController(2, lam=lam, p_m=p_m)
    theta = np.column_stack(
        [rng.uniform(-1, 0, 2), rng.uniform(0.5, 1.5, 2), rng.normal(size=2)]
    )
    P = np.stack([random_spd(rng, 3) for _ in range(2)])
    y_prev, u_prev = rng.normal(size=2), rng.normal(size=2)
    phi = np.column_stack([-y_prev, u_prev, np.ones(2)])
    design, _ = ctrl.policy.design(theta)
    state = STRState(theta, P, design, phi, rng.normal(size=2), 7, np.zeros(2))
    y, r = rng.normal(size=2), rng.normal(size=2)
    u, new, diag = ctrl.policy.advance(state, y, r)
    for i in range(2):
        th, P_i, eps = rls_by_hand(
            theta[i].tolist(), P[i].tolist(), phi[i].tolist(), float(y[i]), lam
        )
        a1, b0, c = th
        u_i = ((1 - p_m) * float(r[i]) + (a1 + p_m) * float(y[i]) - c) / b0
        assert u[i] == pytest.approx(u_i, abs=1e-12)
        np.testing.assert_allclose(new.theta[i], th, rtol=0, atol=1e-13)
        np.testing.assert_allclose(new.P[i], P_i, rtol=0, atol=1e-13)
        assert diag.innovation[i] == pytest.approx(eps, abs=1e-14)
        # phi(k) = [-y(k), u(k), 1]
        np.testing.assert_allclose(new.phi[i], [-y[i], u[i], 1.0], atol=0)
    assert diag.trace_P == pytest.approx(np.trace(new.P[0]) + np.trace(new.P[1]))
    np.testing.assert_array_equal(new.r_prev, r)


@pytest.mark.parametrize("n_b", [1, 2])
def test_second_order_design_solves_the_diophantine_equation(rng, n_b):
    p_m, p_o = 0.4, 0.2
    for _ in range(5):
        a1, a2 = rng.uniform(-1.5, 1.5), rng.uniform(-0.8, 0.8)
        b0, b1 = rng.uniform(0.3, 1.0), rng.uniform(-0.5, 0.5) if n_b == 2 else 0.0
        c = rng.normal()
        theta = np.array([a1, a2, b0] + ([b1] if n_b == 2 else []) + [c])
        design, defined = str_design(theta, 2, n_b, p_m, p_o, 0.01)
        r1, s0, s1, t0, t1, v = design
        assert defined
        A, B = [1.0, a1, a2], [b0, b1]
        A_c = np.polymul(np.polymul([1.0, -p_m], [1.0, -p_m]), [1.0, -p_o])
        lhs = np.polyadd(np.polymul(A, [1.0, r1]), np.polymul(B, [s0, s1]))
        np.testing.assert_allclose(lhs, A_c, rtol=0, atol=1e-12)  # A R + B S
        # the same unknowns from the Sylvester system by a linear solve
        M = [[1.0, b0, 0.0], [a1, b1, b0], [a2, 0.0, b1]]
        g = [A_c[1] - a1, A_c[2] - a2, A_c[3]]
        np.testing.assert_allclose(np.linalg.solve(M, g), [r1, s0, s1], atol=1e-10)
        assert t0 == pytest.approx((1 - p_m) ** 2 / (b0 + b1), abs=1e-14)  # A_m(1)/B(1)
        assert t1 == pytest.approx(-t0 * p_o, abs=1e-14)  # T = t0 (q - p_o)
        assert v == pytest.approx(-(1 + r1) * c / (b0 + b1), abs=1e-12)


def test_second_order_law_by_hand(rng):
    ctrl = STRController(1, 2, p_m=0.5, p_o=0.3, lam=0.99)
    theta = np.array([[-1.2, 0.5, 0.6, 0.2, 0.1]])
    P = 1e-3 * random_spd(rng, 5)[None]
    y1, y2, u1, u2 = 0.4, 0.1, -0.3, 0.2  # y(k-1), y(k-2), u(k-1), u(k-2)
    phi = np.array([[-y1, -y2, u1, u2, 1.0]])
    design = ctrl.policy.design(theta)[0]
    state = STRState(theta, P, design, phi, np.array([0.7]), 9, np.zeros(1))
    y, r, r_prev = 0.45, 0.8, 0.7
    u, new, _ = ctrl.policy.advance(state, np.array([y]), np.array([r]))
    th, _, _ = rls_by_hand(theta[0].tolist(), P[0].tolist(), phi[0].tolist(), y, 0.99)
    (r1, s0, s1, t0, t1, v), _ = str_design(np.array(th), 2, 2, 0.5, 0.3, 0.01)
    # R u = T r - S y + v, R = q + r1, S = s0 q + s1, T = t0 (q - p_o)
    u_hand = -r1 * u1 + t0 * (r - 0.3 * r_prev) - s0 * y - s1 * y1 + v
    assert u[0] == pytest.approx(u_hand, abs=1e-12)
    # phi(k) = [-y(k), -y(k-1), u(k), u(k-1), 1]
    np.testing.assert_allclose(new.phi[0], [-y, -y1, u[0], u1, 1.0], atol=0)


# -- the closed loop that the design promises --------------------------------


def frozen_true_model(theta, n_a, **kwargs):
    """An STR that starts at the true parameters (noise-free: eps = 0)."""
    return STRController(1, n_a, theta0=theta, lam=1.0, **kwargs)


def test_first_order_loop_is_the_reference_model_despite_an_offset():
    p_m, n_steps = 0.6, 200
    plant = da.affine_plant(
        lambda x: 0.9 * x + 0.3, lambda x: 0.5 * np.ones((*x.shape, 1)), s=1, dt=DT
    )
    ctrl = frozen_true_model([-0.9, 0.5, 0.3], 1, p_m=p_m)
    y_d = square_reference(1, n_steps)
    trial = da.run_closed_loop(plant, ctrl, y_d, np.zeros((1, n_steps)))
    # y(k+1) = p_m y(k) + (1 - p_m) r(k), r(k) = y_d,k+1, y(0) = 0
    expected = lfilter([0.0, 1 - p_m], [1.0, -p_m], y_d[0, 1:])
    np.testing.assert_allclose(trial.y[0], expected, rtol=0, atol=1e-12)


def test_second_order_loop_has_the_designed_poles_and_unit_gain():
    p_m, p_o, n_steps = 0.5, 0.2, 300
    a1, a2, b0, b1 = -1.5, 0.7, 0.5, 0.3
    y_d = square_reference(1, n_steps)
    r = y_d[0, 1:]
    ctrl = frozen_true_model([a1, a2, b0, b1, 0.0], 2, p_m=p_m, p_o=p_o)
    trial = da.run_closed_loop(second_order_plant(), ctrl, y_d, np.zeros((1, n_steps)))
    # y = t0 B A_o / (A_m A_o) r with t0 = A_m(1) / B(1), zero initial state
    t0 = (1 - p_m) ** 2 / (b0 + b1)
    den = np.polymul(np.polymul([1.0, -p_m], [1.0, -p_m]), [1.0, -p_o])
    num = np.concatenate([[0.0], t0 * np.polymul([b0, b1], [1.0, -p_o])])
    np.testing.assert_allclose(trial.y[0], lfilter(num, den, r), rtol=0, atol=1e-12)
    # with an offset the transient differs, but the closed loop obeys
    # A_m A_o y = t0 B A_o r from k = 3 on: the offset is cancelled
    c = 0.4
    ctrl = frozen_true_model([a1, a2, b0, b1, c], 2, p_m=p_m, p_o=p_o)
    y = da.run_closed_loop(
        second_order_plant(c=c), ctrl, y_d, np.zeros((1, n_steps))
    ).y[0]
    k = np.arange(3, n_steps - 1)
    lhs = y[k + 1] + den[1] * y[k] + den[2] * y[k - 1] + den[3] * y[k - 2]
    rhs = num[1] * r[k] + num[2] * r[k - 1] + num[3] * r[k - 2]
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-12)


# -- the guard -----------------------------------------------------------------


def test_guard_keeps_the_last_defined_design(rng):
    ctrl = STRController(2, b_min=0.05)
    theta = np.array([[-0.8, 0.01, 0.0], [-0.8, 0.6, 0.0]])  # loop 0: b0 < b_min
    P = np.broadcast_to(1e-12 * np.eye(3), (2, 3, 3)).copy()  # theta barely moves
    old = rng.normal(size=(2, 6))
    phi = np.array([[-0.1, 0.2, 1.0]] * 2)
    state = STRState(theta, P, old, phi, np.zeros(2), 4, np.zeros(2))
    u, new, _ = ctrl.policy.advance(state, np.array([0.1, 0.1]), np.array([0.5, 0.5]))
    np.testing.assert_array_equal(new.design[0], old[0])  # held
    np.testing.assert_allclose(new.design[1], ctrl.policy.design(new.theta[1])[0])
    r1, s0, s1, t0, t1, v = old[0]
    expected = -r1 * 0.2 + t0 * 0.5 + t1 * 0.0 - s0 * 0.1 - s1 * 0.1 + v
    assert u[0] == pytest.approx(expected, abs=1e-14)
    # a common factor of A and B (n_a = 2 on a first-order model) is refused
    design, defined = str_design(np.array([0.0, 0.0, 1.0, 0.0]), 2, 2, 0.5, 0.0, 0.01)
    assert not defined and np.all(np.isnan(design))


def test_a_lost_sample_skips_that_loops_corrections_while_phi_holds_it(rng):
    """n_a = 2, loop 0 loses y_0(k): its prediction phi_0(k-1)' theta_0
    stands in for y_0(k) in the law and in phi_0(k); loop 0 is not
    corrected at k, k + 1, k + 2 (phi_0(k), phi_0(k+1) hold the stand-in)
    and is at k + 3, by RLS with forgetting written out; loop 1 throughout."""
    ctrl = STRController(2, 2)
    pol = ctrl.policy
    state = pol.initial_state()
    for y in ([0.1, 0.2], [0.15, 0.1]):
        _, state, _ = pol.advance(state, np.array(y), np.array([0.5, 0.5]))
    u, new, diag = pol.advance(state, np.array([np.nan, 0.3]), np.ones(2))
    np.testing.assert_array_equal(new.theta[0], state.theta[0])
    np.testing.assert_array_equal(new.P[0], state.P[0])
    assert not np.array_equal(new.theta[1], state.theta[1])
    prediction = float(state.phi[0] @ state.theta[0])  # stands in for y_0
    assert new.phi[0, 0] == pytest.approx(-prediction, abs=1e-15)
    assert new.phi[0, 1] == state.phi[0, 0]  # -y_0(k-1), measured
    assert np.isnan(diag.innovation[0]) and np.all(np.isfinite(u))
    for y in ([0.2, 0.25], [0.3, 0.2]):  # k + 1, k + 2: phi_0 holds it
        before = new
        _, new, diag = pol.advance(new, np.array(y), np.ones(2))
        np.testing.assert_array_equal(new.theta[0], before.theta[0])
        np.testing.assert_array_equal(new.P[0], before.P[0])
        assert not np.array_equal(new.theta[1], before.theta[1])
        assert np.isnan(diag.innovation[0]) and np.isfinite(diag.innovation[1])
    before, y = new, 0.35  # k + 3: phi_0(k+2) holds measured outputs only
    _, new, diag = pol.advance(new, np.array([y, 0.2]), np.ones(2))
    th, P_i, eps = rls_by_hand(
        before.theta[0].tolist(), before.P[0].tolist(), before.phi[0].tolist(), y, 0.95
    )
    np.testing.assert_allclose(new.theta[0], th, rtol=1e-13)
    np.testing.assert_allclose(new.P[0], P_i, rtol=1e-12)
    assert diag.innovation[0] == pytest.approx(eps, abs=1e-15)


def first_order_plant_with_offset():
    """y(k+1) = 0.9 y(k) + 0.5 u(k) + 0.3: theta = [-0.9, 0.5, 0.3]."""
    return da.affine_plant(
        lambda x: 0.9 * x + 0.3, lambda x: 0.5 * np.ones((*x.shape, 1)), s=1, dt=DT
    )


LOSS_CASES = {
    1: (first_order_plant_with_offset, [-0.9, 0.5, 0.3]),
    2: (lambda: second_order_plant(c=0.4), [-1.5, 0.7, 0.5, 0.3, 0.4]),
}


@pytest.mark.parametrize("n_a", [1, 2])
def test_lost_samples_leave_the_true_model_where_it_is(n_a):
    """Noise-free plant of the model's structure, theta_0 = the truth (and
    the default forgetting). Lost samples (one, then two in a row) leave
    theta and the inputs where the loss-free run has them; and a jump of
    the plant hidden in each lost sample, which the prediction that stands
    in cannot know, teaches nothing either (every measured sample fits the
    truth; a correction with phi(k) holding the stand-in would not)."""
    make_plant, truth = LOSS_CASES[n_a]
    n_steps = 60
    y_d, noise = square_reference(1, n_steps), np.zeros((1, n_steps))
    lost = np.zeros(n_steps, dtype=bool)
    lost[[10, 30, 31]] = True
    ctrl = STRController(1, n_a, theta0=truth)
    free = da.run_closed_loop(make_plant(), ctrl, y_d, noise)
    run = da.run_closed_loop(make_plant(), ctrl, y_d, noise, lost=lost)
    np.testing.assert_allclose(free.final_state.theta[0], truth, rtol=1e-12)
    np.testing.assert_allclose(run.final_state.theta, free.final_state.theta, rtol=1e-9)
    np.testing.assert_allclose(run.u, free.u, rtol=1e-9, atol=1e-12)
    for k in np.flatnonzero(lost):
        noise[:, k - 1] = 0.2  # e(k): y(k) jumps, unseen
    jumps = da.run_closed_loop(make_plant(), ctrl, y_d, noise, lost=lost)
    np.testing.assert_allclose(jumps.final_state.theta[0], truth, rtol=1e-9)
    seen = da.run_closed_loop(make_plant(), ctrl, y_d, noise)  # the test can tell
    assert not np.allclose(seen.final_state.theta[0], truth, rtol=1e-3)


# -- batch, python-control and the native loop ------------------------------


@pytest.mark.parametrize("n_a", [1, 2])
def test_batched_equals_single_trials(n_a):
    plant = decoupled_plant() if n_a == 1 else second_order_plant()
    s, n_steps = plant.s, 300
    y_d, noise = square_reference(s, n_steps), noise_of(4, s, n_steps, batch=3)
    ctrl = STRController(s, n_a, u_max=5.0)
    batch = da.run_closed_loop(plant, ctrl, y_d, noise)
    z0 = np.tile(ctrl.policy.theta0.ravel(), (3, 1))
    z0[1, n_a] = 0.7  # b0 = 0.7 in trial 1 only
    other = da.run_closed_loop(plant, ctrl, y_d, noise, z0)
    for b in range(3):
        one = da.run_closed_loop(plant, ctrl, y_d, noise[b])
        np.testing.assert_allclose(batch.y[b], one.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.u[b], one.u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.trace_P[b], one.trace_P, rtol=1e-12)
        np.testing.assert_allclose(
            batch.final_state.theta[b], one.final_state.theta, rtol=0, atol=1e-12
        )
        assert np.isnan(one.innovation[:, 0]).all()  # no correction at k = 0
        alone = da.run_closed_loop(plant, ctrl, y_d, noise[b], z0[b])
        np.testing.assert_allclose(other.y[b], alone.y, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(other.y[[0, 2]], batch.y[[0, 2]])
    assert not np.allclose(other.y[1], batch.y[1])


def test_python_control_loop_equals_native():
    plant, n_steps = decoupled_plant(), 250
    y_d, noise = square_reference(2, n_steps), noise_of(5, 2, n_steps)
    ctrl = STRController(2, u_max=3.0)
    loop = da.closed_loop(plant, ctrl)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state()])
    T = DT * np.arange(n_steps)
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]), x0)
    native = da.run_closed_loop(plant, STRController(2, u_max=3.0), y_d, noise)
    np.testing.assert_allclose(resp.outputs[:2], native.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.outputs[2:], native.u, rtol=0, atol=1e-12)
    assert ctrl.n_updates == n_steps
    shorter = da.run_closed_loop(
        plant, STRController(2, u_max=3.0), y_d[:, :-1], noise[:, :-1]
    )
    end = ctrl.unpack(resp.states[2:, -1])  # x_{T-1}
    np.testing.assert_allclose(end.theta, shorter.final_state.theta, atol=1e-12)
    np.testing.assert_allclose(end.P, shorter.final_state.P, atol=1e-12)
    # the zero state has P = 0: refused with the clear message
    with pytest.raises(ValueError, match=r"initial_state\(rng\)"):
        ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], noise]))


def test_u_max_at_simulation_time_equals_a_controller_built_so():
    plant, n_steps = siso_plant(), 60
    y_d, noise = square_reference(1, n_steps), noise_of(6, 1, n_steps)
    T, U = DT * np.arange(n_steps), np.vstack([y_d[:, 1:], noise])
    x0 = np.concatenate([[0.0], STRController(1).initial_state()])
    via = ct.input_output_response(
        da.closed_loop(plant, STRController(1)), T, U, x0, params={"u_max": 0.2}
    )
    built = ct.input_output_response(
        da.closed_loop(plant, STRController(1, u_max=0.2)), T, U, x0
    )
    free = ct.input_output_response(da.closed_loop(plant, STRController(1)), T, U, x0)
    np.testing.assert_array_equal(via.outputs, built.outputs)
    assert np.max(np.abs(via.outputs[1])) <= 0.2
    assert not np.array_equal(via.outputs, free.outputs)


# -- convergence where the theory promises it --------------------------------


@pytest.mark.parametrize("plant_kind", ["siso", "2x2"])
def test_tracks_within_twice_the_known_model_cost(plant_kind):
    """2000 samples of the filtered square wave, 4 noise sequences.

    Measured (defaults lambda = 0.95, P0 = 10 I, tau_m = 0.02 s; noise seed
    7): last-quarter cost over the known-model controller's, SISO
    1.46-1.50, 2x2 1.48-1.50 (with lambda = 0.99: 1.39-1.48 and
    1.35-1.43; the reference model's lag: with p_m = 0, 1.00-1.02).
    """
    plant = siso_plant() if plant_kind == "siso" else decoupled_plant()
    s, n_steps = plant.s, 2000
    y_d, noise = square_reference(s, n_steps), noise_of(7, s, n_steps, batch=4)
    known = da.run_closed_loop(
        plant, da.KnownModelController(plant, u_max=10.0), y_d, noise
    )
    trial = da.run_closed_loop(plant, STRController(s, u_max=10.0), y_d, noise)
    ratio = last_quarter_cost(trial) / last_quarter_cost(known)
    assert np.all(ratio < 2.0), ratio
    # without forgetting, least squares on the ARX model with white
    # equation error is consistent: theta -> (a1, b0, c) = (-a, b, 0)
    # (measured: within 0.04)
    trial = da.run_closed_loop(plant, STRController(s, lam=1.0, u_max=10.0), y_d, noise)
    truth = np.array([[-0.9, 0.5, 0.0], [-0.8, 1.0, 0.0]][:s])
    np.testing.assert_allclose(
        trial.final_state.theta, np.broadcast_to(truth, (4, s, 3)), atol=0.05
    )


def test_second_order_plant_estimates_converge_and_track():
    """n_a = n_b = 2 on A = q^2 - 1.5 q + 0.7, B = 0.5 q + 0.3, p_m = 0.

    Measured (seed 7, 4 sequences): last-quarter cost 1.36-1.44 times the
    known-model controller's (which cancels B's zero; this design keeps it:
    y(k) = (b0 r(k-1) + b1 r(k-2)) / B(1)); with the default p_m = 0.37,
    whose double pole lags more, 4.0-4.9. Without forgetting theta is
    within 0.04 of the truth.
    """
    plant, n_steps = second_order_plant(), 2000
    y_d, noise = square_reference(1, n_steps), noise_of(7, 1, n_steps, batch=4)
    known = da.run_closed_loop(
        plant, da.KnownModelController(plant, u_max=10.0), y_d, noise
    )
    trial = da.run_closed_loop(
        plant, STRController(1, 2, p_m=0.0, u_max=10.0), y_d, noise
    )
    ratio = last_quarter_cost(trial) / last_quarter_cost(known)
    assert np.all(ratio < 2.0), ratio
    trial = da.run_closed_loop(
        plant, STRController(1, 2, p_m=0.0, lam=1.0, u_max=10.0), y_d, noise
    )
    truth = np.broadcast_to([-1.5, 0.7, 0.5, 0.3, 0.0], (4, 1, 5))
    np.testing.assert_allclose(trial.final_state.theta, truth, atol=0.05)


# -- parameters ----------------------------------------------------------------

BAD = [
    ({"s": 0}, ValueError, "'s' parameter of STRController must be an integer >= 1"),
    ({"n_a": 3}, ValueError, "'n_a' parameter of STRController must be 1 or 2. Got 3"),
    ({"n_a": 1.0}, TypeError, "'n_a' parameter of STRController must be an integer >= 1"),
    ({"n_a": 1, "n_b": 2}, ValueError, "'n_b' parameter of STRController must satisfy 1 <= n_b <= n_a = 1. Got 2"),
    ({"offset": "yes"}, TypeError, "'offset' parameter of STRController must be True or False"),
    ({"lam": 0.0}, ValueError, r"'lam' parameter of STRController must be a real number in \(0, 1\]. Got 0.0"),
    ({"lam": 1.01}, ValueError, r"'lam' parameter of STRController must be a real number in \(0, 1\]"),
    ({"lam": None}, TypeError, r"'lam' parameter of STRController must be a real number in \(0, 1\]"),
    ({"P0": -1.0}, ValueError, "'P0' parameter of STRController must be a real number > 0"),
    ({"P0": np.diag([1.0, 1.0, -1.0])}, ValueError, "'P0' parameter of STRController must be positive definite"),
    ({"P0": np.eye(2)}, ValueError, r"'P0' parameter of STRController; expected \(3, 3\) but found \(2, 2\)"),
    ({"theta0": [0.0, 1.0]}, ValueError, r"'theta0' parameter of STRController; expected \(3,\) but found \(2,\)"),
    ({"theta0": [0.0, 0.001, 0.0]}, ValueError, "'theta0' parameter of STRController must give a model whose pole-placement design is defined"),
    ({"n_a": 2, "theta0": [0.0, 0.0, 1.0, 0.0, 0.0]}, ValueError, "'theta0' parameter of STRController must give a model whose pole-placement design is defined"),
    ({"tau_m": -0.1}, ValueError, "'tau_m' parameter of STRController must be a real number > 0"),
    ({"p_m": 1.5}, ValueError, r"'p_m' parameter of STRController must be a real number in \[0, 1\). Got 1.5"),
    ({"p_m": 0.5, "tau_m": 0.1}, ValueError, "'p_m' parameter of STRController must be None when tau_m is given"),
    ({"p_o": -0.2}, ValueError, r"'p_o' parameter of STRController must be a real number in \[0, 1\)"),
    ({"b_min": 0.0}, ValueError, "'b_min' parameter of STRController must be a real number > 0"),
    ({"u_max": 0}, ValueError, "'u_max' parameter of STRController must be a real number > 0"),
    ({"dt": -0.02}, ValueError, "'dt' parameter of STRController must be a real number > 0"),
]  # fmt: skip


@pytest.mark.parametrize("changes,kind,message", BAD)
def test_bad_parameters_are_named(changes, kind, message):
    kwargs = {"s": 2, **changes}
    with pytest.raises(kind, match=message):
        STRController(**kwargs)


def test_bad_run_time_parameters_are_named():
    ctrl = STRController(2)
    with pytest.raises(ValueError, match="'u_max' parameter of STRController"):
        ctrl.policy.with_params(u_max=-2.0)
    with pytest.raises(ct.ControlDimension, match=r"'z0' parameter .* expected \(6,\)"):
        ctrl.policy.initial_state(z0=np.zeros(5))
    with pytest.raises(
        ValueError, match="'z0' parameter of STRController.initial_state"
    ):
        ctrl.policy.initial_state(z0=np.zeros(6))  # b0 = 0: no design


def test_defaults_summary_and_printing():
    ctrl = STRController(2, 2, p_o=0.1, u_max=4.0, name="str")
    pol = ctrl.policy
    assert pol.lam == 0.95 and pol.b_min == 0.01  # chosen on the suite
    assert pol.p_m == pytest.approx(math.exp(-1.0))  # tau_m = 0.02 s = dt
    np.testing.assert_array_equal(pol.P0, 10.0 * np.eye(5))
    np.testing.assert_array_equal(pol.theta0, [[-1.0, 0.25, 1.0, 0.0, 0.0]] * 2)
    text = str(ctrl)
    assert "<STRController>: str" in text
    assert "a1, a2, b0, b1, c" in text and "A_o = q - 0.1" in text
    assert "lambda = 0.95, P0 = 10 I, b_min = 0.01, u_max = 4" in text
    assert "States (87): theta[0..1,0..4], P[0..1,0..4,0..4], design[0..1,0..5]" in text
    one = STRController(1, offset=False)
    assert one.nstates == 2 + 4 + 6 + 2 + 1 + 1 + 1 and "a1, b0)" in str(one)


def test_protocol_contracts_and_the_live_loop():
    """As tests/test_policy.py asks of every registered controller, and
    OnlineController (reusing its buffers) equals the native trial bit for bit."""
    for plant, ctrl in (
        (decoupled_plant(), STRController(2)),
        (second_order_plant(), STRController(1, 2, offset=False)),
    ):
        s, n_steps = plant.s, 40
        y_d, noise = square_reference(s, n_steps), noise_of(9, s, n_steps)
        fields = ctrl.policy.state_fields
        assert sum(f.size for f in fields) == ctrl.nstates
        assert [lbl for f in fields for lbl in f.names()] == ctrl.state_labels
        assert isinstance(ctrl.policy, da.Policy)
        assert isinstance(ctrl.policy.initial_state((3,), rng=0), STRState)
        one = ctrl.policy.initial_state()
        np.testing.assert_array_equal(
            ctrl.pack(ctrl.unpack(ctrl.pack(one))), ctrl.pack(one)
        )
        native = da.run_closed_loop(plant, ctrl, y_d, noise)
        oc, y_buf, r_buf = da.OnlineController(ctrl), np.empty(s), np.empty(s)
        for k in range(n_steps):
            y_buf[:], r_buf[:] = native.y[:, k], y_d[:, k + 1]
            np.testing.assert_array_equal(oc.step(y_buf, r_buf), native.u[:, k])
