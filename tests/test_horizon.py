"""The horizon rule (dualadapt.study.horizon) against hand-computed responses.

held_step_response is checked on plants whose step response has a closed
form (a first-order lag, a sampled double integrator, a plant with a zero
outside the unit circle, the linearised pendulum), and horizon_for_problem
against the module's rule applied here to those closed forms.
"""

import dataclasses

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.study.horizon import (
    _FRACTION,
    _REACH,
    DEFAULT_WINDOW,
    held_step_response,
    horizon_for_problem,
)
from dualadapt.study.problem import Problem
from dualadapt.study.registry import predictive_controller, predictive_regressor


def zero_reference(n_samples, dt=1.0, **params):
    return np.zeros((1, n_samples))


def constant_gain(b):
    return lambda x: np.full((*np.shape(x)[:-1], 1, 1), b)


def lag_plant(dt=1.0, a=0.7, b=0.4):
    """y_{k+1} = a y_k + b u_k."""
    return da.affine_plant(lambda x: a * x[..., :1], constant_gain(b), s=1, dt=dt)


def wrong_way_plant(dt=1.0):
    """y_{k+1} = 0.9 y_k - 0.5 u_k + 0.6 u_{k-1}: G(z) = (-0.5 z + 0.6) / (z (z - 0.9)),
    a zero at z = 1.2, DC gain 0.1 / 0.1 = 1 (x = [y_k, u_{k-1}])."""
    return da.affine_plant(
        lambda x: 0.9 * x[..., :1] + 0.6 * x[..., 1:2],
        constant_gain(-0.5),
        s=1,
        n=1,
        p=1,
        dt=dt,
    )


def double_integrator_plant(dt=0.1, b=2.0):
    """x1' = x2, x2' = b u, y = x1, sampled with a zero-order hold."""
    return da.sampled_system(ct.ss([[0, 1], [0, 0]], [[0], [b]], [[1, 0]], [[0]]), dt)


def problem(plant, dt=1.0, u_max=None, x0=None, p=0, params=()):
    return Problem(
        name="test",
        plant=plant,
        reference=zero_reference,
        s=1,
        n=1,
        p=p,
        dt=dt,
        n_steps=10,
        noise_var=0.0,
        u_max=u_max,
        source="test",
        x0=x0,
        params=params,
    )


def rule(r, fraction=_FRACTION, reach=_REACH):
    """The module's gain-per-sample rule on a response r_1 ... r_W: 1 where
    r_1 >= fraction max_i r_i / i, else the first j >= 2 with
    r_j / j >= reach max_i r_i / i."""
    per_sample = np.abs(r) / np.arange(1, r.size + 1)
    best = per_sample.max()
    if per_sample[0] >= fraction * best:
        return 1
    return int(np.flatnonzero(per_sample[1:] >= reach * best)[0]) + 2


# -- held_step_response ---------------------------------------------------------


@pytest.mark.parametrize("x0", [None, (0.3,)])
@pytest.mark.parametrize("a,b", [(0.7, 0.4), (-0.5, 1.5), (0.95, -0.2)])
def test_lag_step_response_is_the_geometric_sum(a, b, x0):
    """S_j = b (1 - a^j) / (1 - a); from any x0 (the +-a responses differ by
    the forced response only, for a linear plant)."""
    pr = problem(lag_plant, x0=x0, params=(("a", a), ("b", b)))
    S = held_step_response(pr, n_samples=12, amplitude=0.7)
    assert S.shape == (12, 1, 1)
    j = np.arange(1, 13)
    np.testing.assert_allclose(S[:, 0, 0], b * (1 - a**j) / (1 - a), rtol=1e-13)


def test_double_integrator_step_response_is_b_dt2_j2_over_2():
    dt, b = 0.1, 2.0
    pr = problem(double_integrator_plant, dt=dt, u_max=3.0, params=(("b", b),))
    S = held_step_response(pr, n_samples=30)  # amplitude u_max / 2
    j = np.arange(1, 31)
    np.testing.assert_allclose(S[:, 0, 0], b * dt**2 * j**2 / 2, rtol=1e-9)
    # another dt: the plant is rebuilt for it
    S = held_step_response(pr, dt=0.05, n_samples=30)
    np.testing.assert_allclose(S[:, 0, 0], b * 0.05**2 * j**2 / 2, rtol=1e-9)


def test_wrong_way_step_response_by_hand():
    """S_1 = -0.5, S_j = 0.9 S_{j-1} + 0.1: -0.5, -0.35, -0.215, -0.0935,
    +0.01585: the sign changes at j = 5; S_j -> 1."""
    S = held_step_response(problem(wrong_way_plant, p=1), n_samples=8)[:, 0, 0]
    hand = [-0.5]
    for _ in range(7):
        hand.append(0.9 * hand[-1] + 0.1)
    np.testing.assert_allclose(S, hand, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(S[:5], [-0.5, -0.35, -0.215, -0.0935, 0.01585])


def pendulum_linear_response(j, dt, m=0.1, length=1.0, k=0.05, g=9.81):
    """Unit-step response of x1'' + (k/m) x1' + (g/l) x1 = u / (m l^2) at t = j dt:
    (b / w0^2) (1 - exp(-sigma t) (cos wd t + sigma / wd sin wd t))."""
    b, w0 = 1.0 / (m * length**2), np.sqrt(g / length)
    sigma = 0.5 * k / m
    wd = np.sqrt(w0**2 - sigma**2)
    t = j * dt
    return (b / w0**2) * (
        1 - np.exp(-sigma * t) * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))
    )


def test_pendulum_small_step_response_is_the_linearised_closed_form():
    pr = PROBLEMS["pendulum"]
    j = np.arange(1, 61)
    S = held_step_response(pr, n_samples=60, amplitude=1e-4)[:, 0, 0]
    want = pendulum_linear_response(j, pr.dt)
    # the odd part of sin: relative error ~ amplitude^2 (5e-7 seen at 200 samples)
    np.testing.assert_allclose(S, want, rtol=0, atol=2e-6 * np.abs(want).max())


# -- horizon_for_problem --------------------------------------------------------


def test_relative_degree_one_plants_get_one():
    assert horizon_for_problem(PROBLEMS["integrator-unknown-gain"]) == 1
    for a in (0.7, 0.95, -0.5):
        assert horizon_for_problem(problem(lag_plant, params=(("a", a),))) == 1


def test_double_integrator_grows_to_the_cap():
    """r_j / j = b dt^2 j / 2 grows over the whole window, so r_1 is 1 / W of
    the best and the rule picks j = ceil(0.2 W) (40 for W = 199); with one
    threshold of 0.3 (reach = fraction) ceil(0.3 W) = 60, and ceil(0.8 W) =
    160 at 0.8, which the cap cuts."""
    pr = problem(double_integrator_plant, dt=0.1, u_max=2.0)
    r = 0.01 * np.arange(1, 200) ** 2  # b dt^2 j^2 / 2, b = 2, dt = 0.1
    assert (_FRACTION, _REACH) == (0.3, 0.2)
    assert rule(r) == 40 and rule(r, 0.3, 0.3) == 60 and rule(r, 0.8, 0.8) == 160
    assert horizon_for_problem(pr, window=199, max_horizon=500) == 40
    assert horizon_for_problem(pr, window=199, max_horizon=500, reach=0.3) == 60
    both = {"fraction": 0.8, "reach": 0.8}
    assert horizon_for_problem(pr, window=199, max_horizon=500, **both) == 160
    assert horizon_for_problem(pr, window=199, **both) == 60  # the cap
    assert horizon_for_problem(pr, window=199, max_horizon=25) == 25
    assert horizon_for_problem(pr, window=199, max_horizon=500, fraction=0.5) == rule(
        r, 0.5
    )
    assert horizon_for_problem(pr, window=41, max_horizon=500) == rule(r[:41])


def test_pendulum_horizon_from_the_linearised_response():
    """Seen: r_j / j relative to its peak (j = 5) is 0.35, 0.64, 0.85, ...:
    H = 1 at the fraction 0.3 (u_k shows in y_{k+1} with a third of the
    best gain per sample); at 0.8, H = 2 with the reach 0.2 and 3 with the
    reach 0.8."""
    pr = PROBLEMS["pendulum"]
    r = pendulum_linear_response(np.arange(1, 201), pr.dt)
    H = rule(r)
    assert H == 1 and rule(r, 0.8) == 2 and rule(r, 0.8, 0.8) == 3
    assert horizon_for_problem(pr, amplitude=1e-4, fraction=0.8) == 2
    assert horizon_for_problem(pr, amplitude=1e-4, fraction=0.8, reach=0.8) == 3
    assert horizon_for_problem(pr, amplitude=1e-4) == H
    assert horizon_for_problem(pr) == H  # the default step, u_max / 2, too
    assert horizon_for_problem(pr, amplitude=1e-4, fraction=0.95) == rule(r, 0.95)


@pytest.mark.parametrize("dt, want, single", [(0.05, 2, 3), (0.03, 3, 5), (0.02, 5, 7)])
def test_pendulum_sampled_faster_looks_as_far_as_the_reach(dt, want, single):
    """Sampled faster than the library's dt, r_1 is under 0.3 of the best
    gain per sample (0.12, 0.07 and 0.05 on the closed form), and H is the
    first j >= 2 at which r_j / j reaches 0.2 of it; the single threshold
    0.3 (reach = fraction) looks further."""
    pr = PROBLEMS["pendulum"]
    r = pendulum_linear_response(np.arange(1, 101), dt)
    assert rule(r) == want and rule(r, 0.3, 0.3) == single
    assert horizon_for_problem(pr, dt, amplitude=1e-4) == want
    assert horizon_for_problem(pr, dt, amplitude=1e-4, reach=0.3) == single


def test_a_fraction_below_the_reach_takes_it_as_the_reach():
    """reach left at its default is min(0.2, fraction): a caller's fraction
    of 0.1 is one threshold for both (the double integrator's r_j / j = j / W
    reaches 0.1 at j = ceil(0.1 W) = 20 for W = 199)."""
    pr = problem(double_integrator_plant, dt=0.1, u_max=2.0)
    r = 0.01 * np.arange(1, 200) ** 2
    assert rule(r, 0.1, 0.1) == 20
    assert horizon_for_problem(pr, window=199, fraction=0.1) == 20


def test_wrong_way_plant_reaches_past_the_sign_change():
    """r_j / j peaks at j = 1 (0.5), so the gain rule alone gives 1; the step
    response takes its final sign at j = 5, which sets H."""
    pr = problem(wrong_way_plant, p=1)
    S = held_step_response(pr, n_samples=200)[:, 0, 0]
    assert rule(np.abs(S)) == 1
    assert horizon_for_problem(pr) == 5
    assert horizon_for_problem(pr, max_horizon=3) == 3
    # with the zero inside (y_{k+1} = 0.9 y_k + 0.5 u_k + 0.4 u_{k-1}, zero at
    # -0.8) the response keeps its sign, S_j = 0.9 S_{j-1} + 0.9 from 0.5, and
    # only the gain rule speaks: r_j / j = 0.5, 0.675, 0.705, 0.70, ...: H = 2
    # at the fraction 0.8, and H = 1 at 0.3
    hand = [0.5]
    for _ in range(199):
        hand.append(0.9 * hand[-1] + 0.9)
    assert rule(np.array(hand), 0.8) == 2 and rule(np.array(hand)) == 1
    pr_min = problem(
        lambda dt=1.0: da.affine_plant(
            lambda x: 0.9 * x[..., :1] + 0.4 * x[..., 1:2],
            constant_gain(0.5),
            s=1,
            n=1,
            p=1,
            dt=dt,
        ),
        p=1,
    )
    assert horizon_for_problem(pr_min, fraction=0.8) == 2
    assert horizon_for_problem(pr_min) == 1


def test_quadruple_tank_phases():
    non_min = horizon_for_problem(PROBLEMS["quadruple-tank-non-min-phase"])
    assert 1 < non_min <= 60
    assert horizon_for_problem(PROBLEMS["quadruple-tank-min-phase"]) == 1
    # the non-minimum-phase tank's 2 x 2 step-response matrix changes the sign
    # of its determinant, and H is the first sample with the final sign
    S = held_step_response(PROBLEMS["quadruple-tank-non-min-phase"], n_samples=200)
    sign = np.sign(np.linalg.det(S))
    assert sign[0] != sign[-1]
    assert non_min == int(np.flatnonzero(sign == sign[-1])[0]) + 1


# -- bad input -----------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"max_horizon": 0}, "max_horizon"),
        ({"max_horizon": 2.5}, "max_horizon"),
        ({"fraction": 1.5}, "fraction"),
        ({"fraction": 0.0}, "fraction"),
        ({"fraction": -0.2}, "fraction"),
        ({"reach": 0.0}, "reach"),
        ({"reach": 0.5}, "reach"),  # above the fraction, 0.3
        ({"window": 0}, "window"),
        ({"amplitude": 0.0}, "amplitude"),
        ({"amplitude": -1.0}, "amplitude"),
    ],
)
def test_bad_settings_are_named(kwargs, name):
    with pytest.raises((ValueError, TypeError), match=f"'{name}' parameter"):
        horizon_for_problem(PROBLEMS["integrator-unknown-gain"], **kwargs)


@pytest.mark.parametrize("bad", [None, "pendulum", lag_plant()])
def test_a_non_problem_is_named(bad):
    with pytest.raises(TypeError, match="'problem' parameter"):
        horizon_for_problem(bad)
    with pytest.raises(TypeError, match="'problem' parameter"):
        held_step_response(bad, n_samples=5)


def test_bad_n_samples_is_named():
    with pytest.raises((ValueError, TypeError), match="'n_samples' parameter"):
        held_step_response(PROBLEMS["integrator-unknown-gain"], n_samples=0)


def test_predictive_rows_keep_n_minus_1_past_inputs():
    """The predictive rows' regressor for H > 1: p = max(p, n - 1), the
    numerator degree of a ZOH-sampled linear plant of order n; the plant
    and the other rows keep the problem's regressor."""
    for name, want in (("paper", 0), ("pendulum", 1), ("quadruple-tank-min-phase", 1)):
        problem = PROBLEMS[name]
        assert predictive_regressor(problem).p == want
        scenario = da.Scenario.for_problem(problem)
        ctrl = predictive_controller(scenario, "ukf", 3)
        assert (ctrl.layout.regressor.n, ctrl.layout.regressor.p) == (problem.n, want)
        assert ctrl.core.horizon == 3 and ctrl.core.probing
        assert da.build_controller("UKF-Dual", scenario).layout.regressor.p == problem.p
    assert predictive_regressor(PROBLEMS["paper"]) is PROBLEMS["paper"]


@pytest.mark.parametrize("name", ["paper", "pendulum", "quadruple-tank-min-phase"])
def test_predictive_rows_are_the_probing_rows_where_H_is_1(name):
    """Where the rule gives H = 1 the row is UKF-Probing itself (the
    predictive law at H = 1 is the one-step law); where H > 1 it is the
    horizon on the ARX + MLP model."""
    scenario = da.Scenario.for_problem(PROBLEMS[name])
    H = horizon_for_problem(PROBLEMS[name])
    row = da.build_controller("UKF-Predictive", scenario)
    assert row.core.horizon == H
    if H == 1:
        probing = da.build_controller("UKF-Probing", scenario)
        assert row.summary() == probing.summary()
    else:
        assert (
            row.layout.n_weights
            == predictive_controller(scenario, "ukf", H).layout.n_weights
        )
        assert getattr(row.layout, "inner", row.layout).name == "ARX + MLP"


def test_wrong_way_plants_get_moves_and_their_input_penalty():
    """The fitted defaults' moves (docs/reproduction.md, "Moves along the
    horizon"): the hand-made wrong-way plant above (sign change at j = 5)
    and the tank at P+ get WRONG_WAY_MOVES moves (at most H) and q2 =
    WRONG_WAY_Q2; the minimum-phase plants of the library get neither."""
    from dualadapt.study.defaults import WRONG_WAY_MOVES, WRONG_WAY_Q2
    from dualadapt.study.horizon import wrong_way_sample

    pr = problem(wrong_way_plant, p=1)
    assert wrong_way_sample(held_step_response(pr, n_samples=100)) == 5
    fitted = da.study.problem_defaults(pr)
    assert (fitted["horizon"], fitted["moves"], fitted["q2"]) == (5, 4, WRONG_WAY_Q2)
    tank = da.Scenario.for_problem(PROBLEMS["quadruple-tank-non-min-phase"])
    assert (tank.moves, tank.q2) == (WRONG_WAY_MOVES, WRONG_WAY_Q2) == (4, 1.0)
    assert tank.controller().core.moves == 4
    assert tank.with_(horizon=3).controller().core.moves == 3  # capped at H
    for name in PROBLEMS:
        if name != "quadruple-tank-non-min-phase":
            assert "moves" not in da.study.problem_defaults(PROBLEMS[name]), name
            assert da.Scenario.for_problem(PROBLEMS[name]).moves == 1
    # the tank at P- keeps the q2 its problem states
    assert da.Scenario.for_problem(PROBLEMS["quadruple-tank-min-phase"]).q2 == 0.003
    # a response that keeps its sign has no wrong-way sample
    lag = problem(lag_plant)
    assert wrong_way_sample(held_step_response(lag, n_samples=50)) is None


# -- the one-step spread of z_0 (dualadapt.study.defaults) -----------------------


def state_output_plant(update, states, dt):
    """A discrete ct.nlsys x_{k+1} = update(x_k, u_k), y = x."""
    return ct.nlsys(
        lambda t, x, u, params: update(x, u),
        lambda t, x, u, params: x,
        inputs=states,
        outputs=states,
        states=states,
        dt=dt,
        name="plant",
    )


def cubic_input_plant(dt=1.0, c=2.0):
    """x_{k+1} = 0.5 x_k + u_k + c u_k^3, y = x: S_j(a) = (1 + c a^2) times
    the lag's geometric sum (the half-difference of the +-a responses)."""
    return state_output_plant(lambda x, u: 0.5 * x + u + c * u**3, 1, dt)


def _refuse_steps(x, u):
    if np.any(u != 0.0):
        raise FloatingPointError("this plant takes no input")
    return 0.5 * x


def refuses_steps_plant(dt=1.0):
    """x_{k+1} = 0.5 x_k, raising for any input: the step test cannot run."""
    return state_output_plant(_refuse_steps, 1, dt)


@pytest.mark.parametrize("c", [0.5, 2.0, 20.0])
def test_step_nonlinearity_of_a_cubic_input_by_hand(c):
    """With a = u_max / 10 the index is ((1 + 9 c a^2) - (1 + c a^2)) / (1 + c a^2)
    = 8 c a^2 / (1 + c a^2) at every j, so also over the window."""
    pr = problem(cubic_input_plant, u_max=1.0, x0=(0.2,), params=(("c", c),))
    a = 0.1
    expected = 8 * c * a**2 / (1 + c * a**2)
    assert da.step_nonlinearity(pr) == pytest.approx(expected, rel=1e-9)
    # the caller's S_j(a) is the function's own
    S = held_step_response(pr, n_samples=DEFAULT_WINDOW)
    assert da.step_nonlinearity(pr, response=S) == da.step_nonlinearity(pr)
    # another bound, another a: u_max = 0.2, a = 0.02
    pr = problem(cubic_input_plant, u_max=0.2, x0=(0.2,), params=(("c", c),))
    a = 0.02
    assert da.step_nonlinearity(pr) == pytest.approx(
        8 * c * a**2 / (1 + c * a**2), rel=1e-9
    )


def test_step_nonlinearity_does_not_depend_on_a_channels_units():
    """Two decoupled channels, a linear one in units a thousand times larger
    and the cubic one (c = 2): the index is the cubic's, 8 c a^2 / (1 + c a^2),
    since each output is read against its own response."""
    c, a = 2.0, 0.1

    def plant(dt=1.0):
        return state_output_plant(
            lambda x, u: np.stack(
                [0.5 * x[0] + 1000.0 * u[0], 0.5 * x[1] + u[1] + c * u[1] ** 3]
            ),
            2,
            dt,
        )

    pr = Problem(
        name="two channels",
        plant=plant,
        reference=lambda n, dt=1.0: np.zeros((2, n)),
        s=2,
        n=1,
        p=0,
        dt=1.0,
        n_steps=10,
        noise_var=0.0,
        u_max=1.0,
        source="test",
        x0=(0.1, 0.1),
    )
    assert da.step_nonlinearity(pr) == pytest.approx(
        8 * c * a**2 / (1 + c * a**2), rel=1e-9
    )


def test_one_step_plants_start_the_arx_mlp_model_with_a_small_spread():
    """ONE_STEP_Z0_BOUND where the rule's H is 1, whether the step test
    finds the plant linear (a lag: index 0 to rounding) or bent (the cubic
    input with c = 2: 8 * 0.02 / 1.02 = 0.157); the preset's 0.2 where
    H > 1, on a model that is not the ARX + MLP one, where the step test
    cannot run, and where the problem or the caller states it."""
    from dualadapt import preset
    from dualadapt.study.defaults import ONE_STEP_Z0_BOUND

    lag = problem(lag_plant, u_max=2.0, x0=(0.1,))
    assert da.step_nonlinearity(lag) < 1e-12
    assert da.study.problem_defaults(lag)["z0_bound"] == ONE_STEP_Z0_BOUND == 0.05
    assert da.Scenario.for_problem(lag).z0_bound == ONE_STEP_Z0_BOUND
    assert da.Scenario.for_problem(lag, fit=False).z0_bound == preset.Z0_BOUND
    assert da.Scenario.for_problem(lag, approximator="mlp").z0_bound == 0.2
    assert da.Scenario.for_problem(lag, z0_bound=0.3).z0_bound == 0.3
    stated = dataclasses.replace(lag, settings=(("z0_bound", 0.15),))
    assert da.Scenario.for_problem(stated).z0_bound == 0.15
    stated = dataclasses.replace(lag, settings=(("approximator", "mlp"),))
    assert da.Scenario.for_problem(stated).z0_bound == preset.Z0_BOUND
    # a linear plant that the horizon rule gives H > 1 keeps the spread
    di = problem(double_integrator_plant, dt=0.1, u_max=3.0, x0=(0.1, 0.0))
    assert da.step_nonlinearity(di) < 1e-9
    assert da.study.problem_defaults(di)["horizon"] > 1
    assert "z0_bound" not in da.study.problem_defaults(di)
    # a bent step response at H = 1 gets the small spread too
    cubic = problem(cubic_input_plant, u_max=1.0, x0=(0.2,), params=(("c", 2.0),))
    assert da.step_nonlinearity(cubic) == pytest.approx(8 * 0.02 / 1.02, rel=1e-6)
    assert da.study.problem_defaults(cubic)["horizon"] == 1
    assert da.Scenario.for_problem(cubic).z0_bound == ONE_STEP_Z0_BOUND
    # a plant that the step test cannot run keeps it (and the defaults say so)
    stuck = problem(refuses_steps_plant, u_max=1.0, x0=(0.2,))
    with pytest.warns(UserWarning, match="could not step"):
        fitted = da.study.problem_defaults(stuck)
    assert fitted["horizon"] == 1 and "z0_bound" not in fitted
    # the library: H > 1 and the paper's MLPs keep the spread
    for name, spread in [
        ("van-der-pol", 0.2),  # H = 2
        ("narendra-parthasarathy", 0.2),  # its problem states the MLPs
        ("narendra-parthasarathy-mimo", 0.2),
        ("integrator-unknown-gain", 0.05),
        ("quadruple-tank-min-phase", 0.05),
        ("quadruple-tank-non-min-phase", 0.2),  # H = 45
        ("pendulum", 0.05),  # its index, 0.075, no longer matters
    ]:
        assert da.Scenario.for_problem(PROBLEMS[name]).z0_bound == spread, name
    # and the controller draws z_0 from it
    ctrl = da.Scenario.for_problem(lag).controller()
    z0 = ctrl.core.initial_weights((), np.random.default_rng(0))
    assert np.max(np.abs(z0)) <= ONE_STEP_Z0_BOUND
    assert np.max(np.abs(z0)) > 0.5 * ONE_STEP_Z0_BOUND


def test_nn_gd_ce_keeps_its_own_spread_on_a_one_step_plant():
    """The one-step spread is the dual rows' (Scenario.z0_bound); the
    MLP-only NN-GD-CE keeps its constructor's 0.2 unless its settings say."""
    lag = da.Scenario.for_problem(problem(lag_plant, u_max=2.0, x0=(0.1,)))
    assert lag.z0_bound == 0.05
    assert da.build_controller("NN-GD-CE", lag).policy.z0_bound == 0.2
    assert da.build_controller("NN-GD-CE", lag, z0_bound=0.1).policy.z0_bound == 0.1


# -- the weights' prior where H > 1 (dualadapt.study.defaults) ------------------


def test_plants_that_need_a_horizon_start_from_a_narrower_prior():
    """P0 = LOOKAHEAD_P0 I where the rule's H > 1 (the sampled double
    integrator at dt = 0.1, van der Pol), the preset's I where H = 1 (a lag,
    the integrator), the problem's own where it states one (the tanks) and
    the caller's where given. It reaches the controller's P_0 as
    p0 diag(prior_variance) of the ARX + MLP model."""
    from dualadapt import preset
    from dualadapt.study.defaults import LOOKAHEAD_P0

    assert LOOKAHEAD_P0 == 0.3 and preset.P0 == 1.0
    di = problem(double_integrator_plant, dt=0.1, u_max=3.0, x0=(0.1, 0.0))
    fitted = da.study.problem_defaults(di)
    assert fitted["horizon"] > 1 and fitted["p0"] == LOOKAHEAD_P0
    sc = da.Scenario.for_problem(di)
    assert sc.p0 == LOOKAHEAD_P0
    ctrl = sc.controller()
    prior = ctrl.core.layout.prior_variance
    np.testing.assert_array_equal(np.diag(ctrl.core.P0), LOOKAHEAD_P0 * prior)
    assert da.Scenario.for_problem(di, p0=2.0).p0 == 2.0
    assert da.Scenario.for_problem(di, fit=False).p0 == preset.P0
    stated = dataclasses.replace(di, settings=(("p0", 0.05),))
    assert da.Scenario.for_problem(stated).p0 == 0.05
    lag = problem(lag_plant, u_max=2.0, x0=(0.1,))
    assert "p0" not in da.study.problem_defaults(lag)
    assert da.Scenario.for_problem(lag).p0 == preset.P0
    for name, p0 in [
        ("van-der-pol", LOOKAHEAD_P0),  # H = 2
        ("integrator-unknown-gain", preset.P0),
        ("pendulum", preset.P0),
        ("quadruple-tank-min-phase", 0.1),  # their problems state it
        ("quadruple-tank-non-min-phase", 0.1),
    ]:
        assert da.Scenario.for_problem(PROBLEMS[name]).p0 == p0, name
