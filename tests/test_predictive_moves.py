"""Moves along the horizon and a reference seen ahead (the predictive law).

On the integrator with unknown gain, y_{k+1} = y_k + b u_k with b ~
N(b_hat, P), every rolled-out output is affine in the moves: y_{k+j} =
y_k + b c_j with c_j = u_{k} + ... + u_{k+j-1}, so the expected cost of
the module notes is a quadratic in the M moves whose minimiser is written
here as a stacked least-squares problem (numpy's lstsq, not the package's
normal equations), its blocks (H = 6, M = 3: inputs 0 0 1 1 2 2) written
out by hand. The law's u_k is that minimiser's first move: Gauss-Newton's
model is exact for affine outputs. With M = 1 and no preview the law is the
held-input law to the bit; the preview's windows, the python-control
refusal and the bad inputs are checked too.
"""

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.control.predictive import (
    RecedingHorizon,
    move_starts,
    moves_solve,
)
from dualadapt.study.simulate import reference_windows

from .test_predictive import gain_core

#: H = 6, M = 3: the move each input u_{k+i}, i = 0 .. 5, is (blocks of two)
BLOCKS = np.array([0, 0, 1, 1, 2, 2])


def closed_form_moves(estimator, b_hat, P_b, y, refs, u_prev, q1, q4, q2, qd):
    """The minimising moves of J, from a stacked least-squares problem.

    c_j = sum_{i < j} u_{k+i} = (T U)_j; the UT of the linear b u gives the
    variance c_j^2 P, the EKF's H_j = u_{k+j-1} gives u_{k+j-1}^2 P.
    """
    H, M = BLOCKS.size, BLOCKS.max() + 1
    hold = np.zeros((H, M))  # u_{k+i} = (hold U)_i
    hold[np.arange(H), BLOCKS] = 1.0
    T = np.tril(np.ones((H, H))) @ hold  # c_j, j = 1 .. H
    spread = hold if estimator == "ekf" else T
    D = np.eye(M) - np.eye(M, k=-1)  # u_m - u_{m-1}
    rows = [np.sqrt(q1) * b_hat * T, np.sqrt(q4 * P_b) * spread]
    rows += [np.sqrt(q2) * np.eye(M), np.sqrt(qd) * D]
    rhs = [np.sqrt(q1) * (refs - y), np.zeros(H), np.zeros(M)]
    rhs += [np.sqrt(qd) * np.r_[u_prev, np.zeros(M - 1)]]
    U, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return U


@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
@pytest.mark.parametrize("preview", [False, True])
def test_moves_law_is_the_closed_form_minimiser(estimator, preview):
    b_hat, P_b, y, u_prev = 0.7, 0.4, 0.3, 0.2
    H, M = BLOCKS.size, BLOCKS.max() + 1
    core = gain_core(estimator, H, moves=M, preview=preview, Q_delta=0.1)
    window = np.array([1.0, 1.0, 0.4, -0.5, -0.5, 0.9])  # y_d,k+1 .. y_d,k+6
    refs = window if preview else np.full(H, window[0])
    z, x, P = np.array([b_hat]), np.array([y]), np.array([[P_b]])
    kept = np.sqrt(P) if estimator == "srukf" else P
    ev, _, _ = core.evaluate(z, kept, x)
    u = core.predictive_law(
        ev, z, x, window[:1], np.array([u_prev]), window[:, None] if preview else None
    )
    U = closed_form_moves(estimator, b_hat, P_b, y, refs, u_prev, 1.0, 0.3, 0.01, 0.1)
    assert abs(U[1] - U[0]) > 0.05  # the moves differ: the test can tell
    np.testing.assert_allclose(u, U[:1], rtol=1e-6, atol=1e-9)


def test_move_blocks_are_as_documented():
    np.testing.assert_array_equal(move_starts(6, 3), [0, 2, 4])
    np.testing.assert_array_equal(move_starts(60, 4), [0, 15, 30, 45])
    np.testing.assert_array_equal(move_starts(45, 4), [0, 11, 22, 33])
    np.testing.assert_array_equal(move_starts(5, 1), [0])
    np.testing.assert_array_equal(move_starts(3, 3), [0, 1, 2])


def test_moves_solve_with_one_move_is_idc_solve(rng):
    s, H = 2, 4
    G = rng.normal(size=(3, H * s, s))
    f = rng.normal(size=(3, H * s))
    A = rng.normal(size=(3, s, s))
    N = A @ A.swapaxes(-1, -2)
    kappa = rng.normal(size=(3, s))
    Y = rng.normal(size=(3, H * s))
    q1, q2, qd = np.full(H * s, 1.3), np.array([0.02, 0.05]), np.array([0.1, 0.3])
    u_prev = rng.normal(size=(3, s))
    terms = da.control.idc.LawTerms(f, G, N, kappa)
    want = da.idc_solve(f, G, Y, q1, q2, N, kappa, q_delta=qd, u_prev=u_prev)
    got = moves_solve(terms, Y, q1, q2, qd, u_prev, 1)
    np.testing.assert_allclose(got, want, rtol=1e-10)


#: u_0 .. u_3 of the EKF law at H = 4 (dual, then probing), inputs below,
#: from the held-input law at commit 1db005c, before moves and the preview
HELD_BEFORE = np.array(
    [
        [-0.10945324518594883, -0.03563529008545954],
        [-0.09225951368821349, -0.0210034583989518],
        [-0.09136678305800285, -0.04475447948896256],
        [-0.05333998801768055, -0.059505553760873],
        [-0.03054679669930148, -0.01040242543303634],
        [-0.02067421713049356, -0.005445640576084],
        [-0.02176291799743379, -0.00662005895026326],
        [-0.01380806715684564, 0.01099839594482754],
    ]
)


def test_one_move_without_preview_is_the_held_law_of_before():
    """moves=1 and no preview give the held-input law's u as it was before
    the moves (values of commit 1db005c, Haswell kernels), in the dual and
    the probing mode. Under OPENBLAS_CORETYPE=Sandybridge and Nehalem the
    forward differences round differently: 3e-9 seen, hence 3e-8."""
    rng = np.random.default_rng(11)
    ys, rs = rng.normal(0.0, 0.3, (2, 4, 2))
    got = []
    for mode in ("dual", "probing"):
        core = da.DualIDCController(
            2, 1, 0, estimator="ekf", mode=mode, horizon=4, u_max=2.0, Q_delta=0.01
        ).core
        state = core.initial_state((), rng=3)
        for k in range(4):
            u, state, _ = core.advance(state, ys[k], rs[k])
            got.append(u)
    np.testing.assert_allclose(got, HELD_BEFORE, rtol=0, atol=3e-8)


def test_a_one_sample_preview_is_the_held_reference(rng):
    core = da.DualIDCController(2, 1, 0, horizon=4, u_max=2.0, Q_delta=0.01).core
    state = core.initial_state((), rng=3)
    for _ in range(3):
        _, state, _ = core.advance(state, *rng.normal(0.0, 0.3, (2, 2)))
    law = RecedingHorizon(4)
    args = (core, state.evaluation, state.z, state.x_prev)
    r = rng.normal(0.0, 0.3, 2)
    u_held = law.control(*args, r, state.u_prev, state.u_prev)
    u_one = law.control(*args, r, state.u_prev, state.u_prev, preview=r[None, :])
    np.testing.assert_allclose(u_one, u_held, rtol=1e-12, atol=1e-14)


def test_the_study_loop_gives_the_policy_the_windows():
    y_d = np.arange(2 * 6, dtype=float).reshape(2, 6)  # y_d,0 .. y_d,5
    w = reference_windows(y_d, 3)
    assert w.shape == (5, 3, 2)
    np.testing.assert_array_equal(w[0], y_d[:, 1:4].T)  # y_d,1 .. y_d,3
    np.testing.assert_array_equal(w[3], y_d[:, [4, 5, 5]].T)  # the last held
    np.testing.assert_array_equal(w[4], y_d[:, [5, 5, 5]].T)


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_preview_changes_u_only_where_the_reference_changes_ahead(estimator):
    """On a constant reference the preview is the held reference (the same
    u); on a step two samples ahead it differs before the step."""
    plant = da.paper_plant()
    kw = dict(horizon=4, moves=2, u_max=3.0, estimator=estimator, dt=0.02)
    seen = da.DualIDCController(2, 1, 0, preview=True, **kw)
    held = da.DualIDCController(2, 1, 0, **kw)
    noise = np.random.default_rng(0).normal(0.0, 0.03, (2, 2, 12))
    flat = np.full((2, 13), 0.5)
    step = flat.copy()
    step[:, 8:] = -0.5
    runs = {
        (c, name): da.run_closed_loop(plant, ctrl, ref, noise, rng=[0, 1]).u
        for c, ctrl in (("seen", seen), ("held", held))
        for name, ref in (("flat", flat), ("step", step))
    }
    np.testing.assert_allclose(
        runs["seen", "flat"], runs["held", "flat"], rtol=1e-9, atol=1e-12
    )
    # u_4 sees y_d,5 .. y_d,8, the step at 8: the held reference does not
    np.testing.assert_allclose(
        runs["seen", "step"][..., :4], runs["held", "step"][..., :4], atol=1e-12
    )
    assert (
        np.abs(runs["seen", "step"][..., 4] - runs["held", "step"][..., 4]).max() > 1e-3
    )


def test_batched_moves_and_preview_equal_each_trial_alone(rng):
    core = da.DualIDCController(
        2, 1, 0, estimator="ekf", horizon=5, moves=3, preview=True, u_max=2.0
    ).core
    z0 = core.initial_weights((3,), rng=[0, 1, 2])
    batch = core.initial_state(z0=z0)
    alone = [core.initial_state(z0=z0[t]) for t in range(3)]
    for _ in range(4):
        y = rng.normal(0.0, 0.3, (3, 2))
        window = rng.normal(0.0, 0.3, (3, 5, 2))
        u, batch, _ = core.advance(batch, y, window)
        for t in range(3):
            u_t, alone[t], _ = core.advance(alone[t], y[t], window[t])
            np.testing.assert_allclose(u[t], u_t, rtol=1e-12, atol=1e-12)


def test_python_control_refuses_a_preview_and_says_why():
    ctrl = da.DualIDCController(2, 1, 0, horizon=3, preview=True, dt=0.02, name="c")
    x0 = ctrl.initial_state(rng=0)
    with pytest.raises(ValueError, match="preview=True.*Run it natively"):
        ct.input_output_response(ctrl, [0.0, 0.02], np.zeros((4, 2)), x0)


def test_bad_moves_and_preview_are_named():
    with pytest.raises(
        ValueError,
        match="'moves' parameter of DualIDCController.*at most the horizon H = 3",
    ):
        da.DualIDCController(2, 1, 0, horizon=3, moves=4)
    with pytest.raises(TypeError, match="'moves' parameter"):
        da.DualIDCController(2, 1, 0, horizon=3, moves=0)
    with pytest.raises(TypeError, match="'preview' parameter"):
        da.DualIDCController(2, 1, 0, horizon=3, preview=1)
    with pytest.raises(TypeError, match="'moves' parameter of Scenario"):
        da.Scenario(horizon=2, moves=0)
    # a scenario's moves are capped at each row's horizon, as documented
    assert da.Scenario(horizon=2, moves=3).controller().core.moves == 2
    assert da.Scenario(moves=3).controller().core.moves == 1
    core = da.DualIDCController(2, 1, 0, horizon=3, preview=True).core
    state = core.initial_state((), rng=0)
    with pytest.raises(ct.ControlDimension, match=r"expected \(\.\.\., 3, 2\)"):
        core.advance(state, np.zeros(2), np.zeros(2))


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
@pytest.mark.parametrize("preview", [False, True])
def test_probing_tail_with_moves_is_the_transcribed_tail_in_u_k(estimator, preview):
    """The tail the probing law adds (steps 3 .. H) with the later moves held
    at the law's solution: on the integrator with unknown gain it is, in
    u_k, the transcribed cost of those steps up to a constant (exact: the
    outputs are affine in the moves), read against y_d,k+1 held as the
    probing law reads it, plus the change from u_k to the second move,
    (u^(1) - u_k)' Q_Delta (u^(1) - u_k), which the probing law's own cost
    does not hold."""
    from dualadapt.control.probing import quadratic_cost

    b_hat, P_b, y, u_prev = 0.7, 0.4, 0.3, 0.2
    H, M = BLOCKS.size, BLOCKS.max() + 1
    core = gain_core(estimator, H, moves=M, preview=preview, Q_delta=0.1)
    window = np.array([1.0, 1.0, 0.4, -0.5, -0.5, 0.9])
    refs = window if preview else np.full(H, window[0])
    z, x, P = np.array([b_hat]), np.array([y]), np.array([[P_b]])
    ev, _, _ = core.evaluate(z, P, x)
    u0, tail = core.predictor.control(
        core, ev, z, x, window[:1], np.array([u_prev]), np.array([u_prev]), 2,
        window[:, None] if preview else None,
    )  # fmt: skip
    U = closed_form_moves(estimator, b_hat, P_b, y, refs, u_prev, 1.0, 0.3, 0.01, 0.1)
    cand = np.array([[-1.0], [0.0], [0.5], [2.0]])
    y_tail = np.tile(window[:1], H - 2)
    got = quadratic_cost(tail, cand, y_tail, np.ones(H - 2), np.zeros(1))
    hold = np.zeros((H, M))
    hold[np.arange(H), BLOCKS] = 1.0
    inputs = hold @ U  # u_{k+i}, with u_k varied below
    want = []
    for c in cand[:, 0]:
        u = inputs.copy()
        u[BLOCKS == 0] = c
        cum = np.cumsum(u)  # c_j, j = 1 .. H
        spread = u if estimator == "ekf" else cum
        J = (refs - y - b_hat * cum) ** 2 + 0.3 * P_b * spread**2
        want.append(J[2:].sum() + 0.1 * (U[1] - c) ** 2)  # and Q_Delta to u^(1)
    want = np.array(want)
    np.testing.assert_allclose(u0, U[:1], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(got - got[1], want - want[1], rtol=1e-6, atol=1e-9)


def test_online_controller_takes_the_preview_and_gives_the_studys_u():
    """OnlineController.step with r the next H samples, shape (H, s), gives
    run_closed_loop's u on the same plant, noise and weights; r of shape
    (s,) is refused with the expected shape."""
    plant = da.paper_plant()
    ctrl = da.DualIDCController(
        2, 1, 0, horizon=4, moves=2, preview=True, u_max=3.0, estimator="ekf"
    )
    T = 8
    y_d = np.vstack([np.sin(0.7 * np.arange(T + 1)), 0.3 * np.ones(T + 1)])
    noise = np.random.default_rng(2).normal(0.0, 0.02, (2, T))
    z0 = ctrl.initial_weights(rng=4)
    trial = da.run_closed_loop(plant, ctrl, y_d, noise, z0=z0)
    oc = da.OnlineController(ctrl, z0=z0)
    windows = reference_windows(y_d, 4)
    for k in range(T):
        u = oc.step(trial.y[:, k], windows[k])
        np.testing.assert_allclose(u, trial.u[:, k], rtol=1e-10, atol=1e-12)
    with pytest.raises(ct.ControlDimension, match=r"expected \(4, 2\)"):
        oc.step(trial.y[:, 0], y_d[:, 1])


def test_step_refuses_a_reference_that_is_not_a_window():
    """IDCCore.step itself checks the preview's shape (one sample, (s,) or
    batched (B, s) with B != H, is refused with the shape expected; a
    (H, s) array is a window for every trial, as documented)."""
    core = da.DualIDCController(2, 1, 0, horizon=3, preview=True).core
    z0 = core.initial_weights((3,), rng=[0, 1, 2])
    state = core.initial_state(z0=z0)
    args = (state.z, state.P, state.x_prev, state.u_prev, np.zeros((3, 2)))
    for bad in (np.zeros(2), np.zeros((4, 2)), np.zeros((3, 2, 2))):
        with pytest.raises(
            ct.ControlDimension, match=r"IDCCore.step.*\(\.\.\., 3, 2\)"
        ):
            core.step(*args, bad, correct=False)


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_moves_take_an_unbatched_previous_input(estimator, rng):
    """u_prev (s,) against a batched state: the same u as u_prev broadcast."""
    core = da.DualIDCController(
        2, 1, 0, estimator=estimator, horizon=4, moves=2, Q_delta=0.05, u_max=2.0
    ).core
    z0 = core.initial_weights((3,), rng=[0, 1, 2])
    state = core.initial_state(z0=z0)
    for _ in range(2):
        _, state, _ = core.advance(state, *rng.normal(0.0, 0.3, (2, 3, 2)))
    args = (state.evaluation, state.z, state.x_prev, rng.normal(0.0, 0.3, (3, 2)))
    u_prev = np.array([0.1, -0.2])
    one = core.predictive_law(*args, u_prev)
    full = core.predictive_law(*args, np.broadcast_to(u_prev, (3, 2)))
    np.testing.assert_allclose(one, full, rtol=1e-12, atol=1e-14)


def test_receding_horizon_checks_its_moves():
    with pytest.raises(ValueError, match="'moves' parameter of RecedingHorizon"):
        RecedingHorizon(3, moves=4)
    with pytest.raises(TypeError, match="'moves' parameter of RecedingHorizon"):
        RecedingHorizon(3, moves=0)
    with pytest.raises(TypeError, match="'iterations' parameter of RecedingHorizon"):
        RecedingHorizon(3, iterations=0)
