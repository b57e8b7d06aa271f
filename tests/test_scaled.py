"""The model on normalised signals (dualadapt.model.scaled) and the defaults
that fit a problem (dualadapt.study.defaults).

The scaled approximator is checked against its formulas written out with
diagonal matrices, its spread against formed points, its Jacobians against
finite differences, and the whole controller against the equivariance the
scaling promises: on a plant whose outputs are a y and inputs b u, the
scaled controller (with R, Q1, Q2 in the new units) runs the same loop as
the unscaled one on the original plant. The defaults are checked against
values computed by hand from the reference and a linear plant's gain.
"""

import warnings

import numpy as np
import pytest

import dualadapt as da
from dualadapt.model.scaled import ScaledApproximator, SignalScales
from dualadapt.problems import PROBLEMS
from dualadapt.study.defaults import FITTED_APPROXIMATOR
from dualadapt.study.montecarlo import check_study

from .conftest import random_spd

SIZES = [(1, 2, 1), (2, 1, 0), (2, 2, 1)]


def random_scales(s, rng):
    return SignalScales(
        rng.normal(size=s), rng.uniform(0.1, 5, s), rng.uniform(0.1, 5, s)
    )


def transcribed(inner, scales, n, p, z, x):
    """c_y + S_y f_n(x~), S_y G_n(x~) S_u^-1, with x~ built block by block."""
    blocks_y = [
        (x[i * scales.s : (i + 1) * scales.s] - scales.y_centre) / scales.y_scale
        for i in range(n)
    ]
    off = n * scales.s
    blocks_u = [
        x[off + i * scales.s : off + (i + 1) * scales.s] / scales.u_scale
        for i in range(p)
    ]
    xt = np.concatenate(blocks_y + blocks_u)
    f_n, G_n = inner.evaluate(z, xt)
    Sy, Su_inv = np.diag(scales.y_scale), np.diag(1.0 / scales.u_scale)
    return scales.y_centre + Sy @ f_n, Sy @ G_n @ Su_inv


@pytest.mark.parametrize(("s", "n", "p"), SIZES)
@pytest.mark.parametrize("kind", ["mlp", "arx-mlp"])
def test_evaluate_is_the_documented_map(s, n, p, kind, rng):
    inner = (
        da.NetworkLayout(s, n, p, 6, 5)
        if kind == "mlp"
        else da.linear_residual_approximator(s, n, p)
    )
    scales = random_scales(s, rng)
    model = ScaledApproximator(inner, scales)
    z = rng.normal(size=(3, inner.n_weights))
    x = rng.normal(size=(3, s * (n + p)))
    f, G = model.evaluate(z, x)
    for i in range(3):
        f_i, G_i = transcribed(inner, scales, n, p, z[i], x[i])
        np.testing.assert_allclose(f[i], f_i, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(G[i], G_i, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("s", "n", "p"), SIZES)
@pytest.mark.parametrize("upper", [False, True])
def test_evaluate_spread_is_evaluate_at_the_points(s, n, p, upper, rng):
    inner = da.linear_residual_approximator(s, n, p)
    model = ScaledApproximator(inner, random_scales(s, rng))
    N = inner.n_weights
    z = rng.normal(size=N)
    D = np.linalg.cholesky(random_spd(rng, N)).T if upper else rng.normal(size=(4, N))
    x = rng.normal(size=s * (n + p))
    F, G = model.evaluate_spread(z, D, x, 0.7, upper=upper)
    points = np.concatenate([z[None], z + 0.7 * D, z - 0.7 * D])
    F_ref, G_ref = model.evaluate(points, x)
    np.testing.assert_allclose(F, F_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(G, G_ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(("s", "n", "p"), SIZES)
def test_jacobians_are_central_differences_of_evaluate(s, n, p, rng):
    model = ScaledApproximator(da.NetworkLayout(s, n, p, 6, 5), random_scales(s, rng))
    N = model.n_weights
    z, x = rng.normal(size=N), rng.normal(size=s * (n + p))
    f, G, A, C = model.jacobians(z, x)
    f0, G0 = model.evaluate(z, x)
    np.testing.assert_allclose(f, f0, rtol=1e-12)
    np.testing.assert_allclose(G, G0, rtol=1e-12)
    h = 1e-6
    for j in range(N):
        e = np.zeros(N)
        e[j] = h
        fp, Gp = model.evaluate(z + e, x)
        fm, Gm = model.evaluate(z - e, x)
        np.testing.assert_allclose(A[:, j], (fp - fm) / (2 * h), rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(C[..., j], (Gp - Gm) / (2 * h), rtol=1e-5, atol=1e-7)


def test_identity_scales_change_nothing():
    sc = da.PAPER.with_(n_steps=30)
    one = SignalScales(np.zeros(2), np.ones(2), np.ones(2))
    plain = da.simulate(sc, seed=3)
    scaled = da.simulate(sc.with_(scales=one), seed=3)
    np.testing.assert_array_equal(plain.u, scaled.u)


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_the_scaled_controller_on_a_rescaled_plant_runs_the_same_loop(estimator):
    """Outputs a y + c and inputs b u: the controller on scales (c, a, b), with
    R a^2, Q1 / a^2 and Q2 / b^2, gives u / b and (y - c) / a of the
    unscaled controller on the original plant, to rounding."""
    a, b, c = np.array([1e-3, 30.0]), np.array([50.0, 0.2]), np.array([2.0, -1.0])
    base = da.paper_plant()

    def f_new(x):  # x = a x_old + c
        return a * da.paper_f((x - c) / a) + c

    def G_new(x):
        return a[:, None] * da.paper_G((x - c) / a) / b[None, :]

    plant_new = da.affine_plant(f_new, G_new, 2)
    T = 60
    rng = np.random.default_rng(0)
    noise = rng.normal(scale=0.03, size=(2, T))
    y_d = da.PAPER.with_(n_steps=T).reference()
    kw = dict(estimator=estimator, mode="dual", u_max=None, alpha=0.5)
    old = da.DualIDCController(2, 1, 0, R=0.0015, Q2=0.01, **kw)
    new = da.DualIDCController(
        2,
        1,
        0,
        R=np.diag(0.0015 * a**2),
        Q1=np.diag(1.0 / a**2),
        Q2=np.diag(0.01 / b**2),
        scales=SignalScales(c, a, b),
        **kw,
    )
    x0 = np.array([0.3, -0.2])
    run_old = da.run_closed_loop(base, old, y_d, noise, x0=x0, rng=5)
    run_new = da.run_closed_loop(
        plant_new,
        new,
        a[:, None] * y_d + c[:, None],
        a[:, None] * noise,
        x0=a * x0 + c,
        rng=5,
    )
    np.testing.assert_allclose(run_new.u / b[:, None], run_old.u, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(
        (run_new.y - c[:, None]) / a[:, None], run_old.y, rtol=1e-6, atol=1e-8
    )


def test_signal_scales_refuse_bad_values():
    with pytest.raises(ValueError, match="y_scale"):
        SignalScales([0.0], [0.0], [1.0])
    with pytest.raises(ValueError, match="u_scale"):
        SignalScales([0.0], [1.0], [-1.0])
    with pytest.raises(ValueError, match="u_scale"):
        SignalScales([0.0, 0.0], [1.0, 1.0], [1.0])
    with pytest.raises(ValueError, match="y_centre"):
        SignalScales([np.nan], [1.0], [1.0])
    with pytest.raises(TypeError, match="scales"):
        da.DualIDCController(1, 1, 0, scales=(0.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="scales"):
        ScaledApproximator(da.NetworkLayout(2, 1, 0, 6, 5), SignalScales([0], [1], [1]))


# -- the defaults that fit a problem ----------------------------------------
def _first_order_plant(dt):
    """y_{k+1} = 0.9 y_k + 0.25 u_k: gain 0.25 per sample."""
    return da.affine_plant(
        lambda x: 0.9 * x, lambda x: np.full((*np.shape(x), 1), 0.25), s=1, dt=dt
    )


def _square(n_samples, dt):
    k = np.arange(n_samples)
    return np.where((k // 20) % 2 == 0, 1.5, -0.5)[None, :]


LAG = da.Problem(
    name="lag",
    plant=_first_order_plant,
    reference=_square,
    s=1,
    n=1,
    p=0,
    dt=0.1,
    n_steps=80,
    noise_var=1e-4,
    u_max=10.0,
    source="a test's first-order lag",
    x0=(0.0,),
)


def test_problem_scales_by_hand():
    sc = da.problem_scales(LAG)
    # the reference runs between -0.5 and 1.5: centre 0.5, half range 1
    np.testing.assert_allclose(sc.y_centre, [0.5])
    np.testing.assert_allclose(sc.y_scale, [1.0])
    # H = 1 (relative degree 1): one sample of a step moves y by 0.25 u, so
    # the input that moves y by s_y = 1 is 4, below u_max = 10
    assert da.horizon_for_problem(LAG) == 1
    np.testing.assert_allclose(sc.u_scale, [4.0], rtol=1e-9)
    tight = da.problem_scales(LAG.__class__(**{**LAG.__dict__, "u_max": 2.0}))
    np.testing.assert_allclose(tight.u_scale, [2.0])  # at most u_max


def test_a_constant_reference_is_scaled_by_its_level_or_the_noise():
    def flat(n_samples, dt):
        return np.full((1, n_samples), 4.0)

    pr = da.Problem(**{**LAG.__dict__, "reference": flat, "name": "flat"})
    sc = da.problem_scales(pr)
    np.testing.assert_allclose(sc.y_centre, [4.0])
    np.testing.assert_allclose(sc.y_scale, [0.4])  # 0.1 |c_y| > 3 sigma = 0.03


def test_for_problem_fits_and_the_paper_keeps_its_preset():
    sc = da.Scenario.for_problem(LAG)
    assert sc.scales == da.problem_scales(LAG)
    assert sc.approximator == FITTED_APPROXIMATOR and sc.horizon == 1
    assert sc.r == LAG.noise_var
    Q1, Q2, Q_delta = sc.with_(q_delta=0.5).cost_weights()
    np.testing.assert_allclose(Q1, [[1.0]])  # q1 / s_y^2, s_y = 1
    np.testing.assert_allclose(Q2, [[sc.q2 / 16.0]])  # q2 / s_u^2, s_u = 4
    np.testing.assert_allclose(Q_delta, [[0.5 / 16.0]])
    plain = da.Scenario.for_problem(LAG, fit=False)
    assert (
        plain.scales is None and plain.approximator == "mlp" and plain.horizon is None
    )
    # the paper's problem states the preset, and a change overrides a default
    from dualadapt.study.scenario import PAPER_PROBLEM

    assert da.Scenario.for_problem(PAPER_PROBLEM) == da.PAPER
    assert da.Scenario.for_problem(LAG, approximator="mlp").approximator == "mlp"


def test_a_horizon_above_one_brings_past_inputs_into_the_regressor():
    sc = da.Scenario.for_problem(PROBLEMS["van-der-pol"])
    assert sc.horizon > 1
    assert sc.problem.p == max(PROBLEMS["van-der-pol"].p, sc.problem.n - 1)
    given = da.Scenario.for_problem(PROBLEMS["van-der-pol"], horizon=1)
    assert given.problem is PROBLEMS["van-der-pol"]


def _tiny_lag(dt):
    """The lag in millimetres: y_{k+1} = 0.9 y_k + 2.5e-4 u_k."""
    return da.affine_plant(
        lambda x: 0.9 * x, lambda x: np.full((*np.shape(x), 1), 2.5e-4), s=1, dt=dt
    )


def _square_mm(n_samples, dt):
    return 1e-3 * _square(n_samples, dt)


def _rms_ratio(problem, fit=True):
    sc = da.Scenario.for_problem(problem, fit=fit)
    res = da.run_study(sc, ["EKF-Dual"], trials=4, seed=1, jobs=1)
    ref = float(np.sum(sc.reference()[:, :-1] ** 2))
    return np.sqrt(np.median(res.costs["EKF-Dual"]) / ref)


def test_the_fitted_rows_track_a_plant_in_other_units_as_in_units_of_one():
    """The lag with y in millimetres (noise too): with the preset's numbers
    as they are the prior P0 = I swamps the gain 2.5e-4 and nothing tracks;
    with the fitted defaults the loop is the loop in units of one."""
    kw = {**LAG.__dict__, "plant": _tiny_lag, "reference": _square_mm}
    lag_mm = da.Problem(**{**kw, "name": "lag-mm", "noise_var": 1e-10})
    unit = _rms_ratio(LAG)
    assert unit < 0.5  # the learning transient of 4 trials of 80 samples
    np.testing.assert_allclose(_rms_ratio(lag_mm), unit, rtol=1e-3)
    assert _rms_ratio(lag_mm, fit=False) > 0.9


def test_the_horizon_rule_reads_an_unstable_plant_only_while_it_is_in_range():
    """y_{k+1} = 1.2 y_k + u_k held at a = 0.01: r_j = sum_{m<j} 1.2^m grows
    without bound, so over the whole window the gain per sample peaks at its
    end; read while a r_j <= 0.06 (through j = 5, r_5 = 7.44) it is
    [1, 1.1, 1.213, 1.342, 1.488], and with one threshold of 0.8 (fraction
    and reach) 0.8 of 1.488 is first reached at j = 3 (at the default
    fraction 0.3, j = 1)."""
    from tests.test_study import RUNAWAY

    kw = {"max_horizon": 200, "fraction": 0.8, "reach": 0.8, "window": 200}
    assert da.horizon_for_problem(RUNAWAY, y_range=0.06, **kw) == 3
    assert da.horizon_for_problem(RUNAWAY, **kw) > 150


def _slow_plant(dt):
    """y_{k+1} = 0.9 y_k + 1e-4 u_k: at u_max / 10 = 0.1 the one-step effect
    1e-5 is far below the noise sigma 0.1."""
    return da.affine_plant(
        lambda x: 0.9 * x, lambda x: np.full((*np.shape(x), 1), 1e-4), s=1, dt=dt
    )


def test_a_one_step_law_on_a_plant_it_cannot_see_warns():
    slow = da.Problem(**{**LAG.__dict__, "plant": _slow_plant, "name": "slow"})
    slow = da.Problem(**{**slow.__dict__, "noise_var": 0.01, "u_max": 1.0})
    report = da.check_one_step_gain(slow)
    assert not report.ok
    sc = da.Scenario.for_problem(slow, fit=False)
    with pytest.warns(UserWarning, match="does not show in y_"):
        check_study(sc, ["UKF-Dual"])
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_study(sc, ["RLS-CE", "UKF-Predictive"])  # not the IDC one-step
        check_study(sc.with_(horizon=3), ["UKF-Dual"])  # a horizon: no warning
        check_study(da.Scenario.for_problem(LAG), ["UKF-Dual"])  # it shows


def _lag_in_other_units(dt, a=0.01, b=20.0):
    """The lag with y' = a y and u' = b u: y'_{k+1} = 0.9 y'_k + (0.25 a / b) u'_k."""
    return da.affine_plant(
        lambda x: 0.9 * x,
        lambda x: np.full((*np.shape(x), 1), 0.25 * a / b),
        s=1,
        dt=dt,
    )


@pytest.mark.parametrize("row", ["RLS-CE"])
def test_the_classical_rows_on_scales_run_the_same_loop_in_other_units(row):
    """RLS-CE's weights, prior, random walk and B_0 follow the scales: the row
    on scales (0, a, b) on the lag in other units gives b u and a y of the
    row on unit scales on the lag. (STR, GPC and MFAC have only their
    control weight and gain guard put on the scales, not their RLS priors,
    so they are not equivariant: docs/reproduction.md.)"""
    a, b = 0.01, 20.0
    unit = da.Scenario.for_problem(LAG, fit=False, scales=SignalScales([0], [1], [1]))
    other = da.Scenario.for_problem(
        da.Problem(**{**LAG.__dict__, "plant": _lag_in_other_units}),
        fit=False,
        scales=SignalScales([0], [a], [b]),
        r=unit.r * a**2,
        u_max=unit.u_max * b,
    )
    T = 60
    noise = np.random.default_rng(2).normal(scale=0.01, size=(1, T))
    y_d = unit.with_(n_steps=T).reference()
    run_u = da.run_closed_loop(
        unit.plant(), da.build_controller(row, unit), y_d, noise, x0=[0.2]
    )
    run_o = da.run_closed_loop(
        other.plant(), da.build_controller(row, other), a * y_d, a * noise, x0=[0.2 * a]
    )
    np.testing.assert_allclose(run_o.u / b, run_u.u, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(run_o.y / a, run_u.y, rtol=1e-6, atol=1e-9)


def test_for_problem_fits_the_problem_as_changed():
    """A bound, noise or dt given to for_problem is the one the defaults fit."""
    changed = da.Scenario.for_problem(LAG, u_max=2.0, noise_var=4e-4)
    by_hand = da.Problem(**{**LAG.__dict__, "u_max": 2.0, "noise_var": 4e-4})
    assert changed.scales == da.problem_scales(by_hand)
    np.testing.assert_allclose(changed.scales.u_scale, [2.0])  # at most u_max
    assert changed.r == 4e-4


@pytest.mark.parametrize("estimator", ["ukf", "ekf"])
def test_the_gain_prior_starts_the_model_at_b0_times_the_normalised_unit(estimator):
    """With z_0 = 0 the networks and the ARX part give f~ = c_y and G~ = 0
    (their UT means too: the sigma points are symmetric about z = 0), so
    with gain_prior b0 the first certainty-equivalence input is the
    one-step law on f = c_y, G = b0 s_y / s_u, written out here."""
    sc = da.Scenario.for_problem(LAG).with_(
        estimator=estimator, mode="hce", z0_bound=0.0, gain_prior=2.0
    )
    assert da.Scenario.for_problem(LAG).gain_prior == 1.0  # H = 1: the default
    np.testing.assert_allclose(sc.nominal_gain(), [[1.0 / 4.0]])  # s_y / s_u
    ctrl = sc.controller()
    state = ctrl.core.initial_state()
    y0, y_d1 = np.array([0.2]), np.array([1.5])
    u0 = ctrl.core.advance(state, y0, y_d1)[0]
    Q1, Q2, _ = sc.cost_weights()
    G = 2.0 * 0.25 * np.eye(1)
    f = sc.scales.y_centre
    by_hand = np.linalg.solve(G.T @ Q1 @ G + Q2, G.T @ Q1 @ (y_d1 - f))
    np.testing.assert_allclose(u0, by_hand, rtol=1e-7)
    # without the prior the model has no gain yet, and HCE does nothing
    plain = sc.with_(gain_prior=0.0).controller()
    np.testing.assert_allclose(
        plain.core.advance(plain.core.initial_state(), y0, y_d1)[0], [0.0], atol=1e-8
    )


def test_the_gain_prior_is_checked_and_kept_off_where_the_horizon_is_longer():
    with pytest.raises(TypeError, match="gain_prior"):
        da.Scenario(gain_prior="1")
    with pytest.raises(ValueError, match="gain_prior"):
        da.Scenario(gain_prior=float("nan"))
    assert da.PAPER.gain_prior == 0.0
    sc = da.Scenario.for_problem(PROBLEMS["van-der-pol"])
    assert sc.horizon > 1 and sc.gain_prior == 0.0


def _reversed_lag(dt):
    """The lag acting the other way: y_{k+1} = 0.9 y_k - 0.25 u_k."""
    return da.affine_plant(
        lambda x: 0.9 * x, lambda x: np.full((*np.shape(x), 1), -0.25), s=1, dt=dt
    )


def test_the_gain_prior_takes_the_step_tests_sign_and_tracks_a_reversed_plant():
    """b_0 is the sign of the step test's one-step gain: on the lag acting the
    other way the defaults start the model from -B_0, and UKF-Dual tracks
    both (rms error under 0.3 of the reference's rms, 4 trials)."""
    reversed_lag = da.Problem(**{**LAG.__dict__, "plant": _reversed_lag})
    sc = da.Scenario.for_problem(reversed_lag)
    assert sc.gain_prior == -1.0
    assert da.Scenario.for_problem(LAG).gain_prior == 1.0
    energy = float((sc.reference()[:, :-1] ** 2).sum())
    for problem in (LAG, reversed_lag):
        res = da.run_study(problem, ["UKF-Dual"], trials=4, seed=3, jobs=1)
        rms_ratio = np.sqrt(np.median(res.costs["UKF-Dual"]) / energy)
        assert rms_ratio < 0.3, (problem.name, rms_ratio)


def test_a_small_one_step_gain_gives_the_measured_gain_as_the_prior():
    """A plant whose input u_max caps far below the reference's range: the
    test's normalised gain is below 1/3, B_0 would overstate it tenfold, and
    the prior is the gain itself: G0 = b_0 s_y / s_u is the plant's 0.01."""

    def weak(dt):
        return da.affine_plant(
            lambda x: 0.9 * x, lambda x: np.full((*np.shape(x), 1), 0.01), s=1, dt=dt
        )

    pr = da.Problem(**{**LAG.__dict__, "plant": weak, "name": "weak"})
    sc = da.Scenario.for_problem(pr)
    # u_max = 10 moves y by 0.1 in one sample, a tenth of s_y = 1
    np.testing.assert_allclose(sc.scales.u_scale, [10.0])
    assert sc.horizon == 1 and sc.gain_prior == pytest.approx(0.1, rel=1e-3)
    np.testing.assert_allclose(sc.gain_prior * sc.nominal_gain(), [[0.01]], rtol=1e-3)


@pytest.mark.parametrize("gain, expected", [(0.05, 0.5), (-0.09, -0.9), (0.2, 1.0)])
def test_a_capped_siso_input_gives_the_measured_gain_as_the_prior(gain, expected):
    """On a SISO plant whose u_max = 10 caps s_u, b_0 is the test's
    normalised gain 10 g / s_y (s_y = 1) however close to one unit (0.5,
    -0.9); where the gain needs less than u_max (g = 0.2: s_u = 5) it is
    one unit, +-1."""

    def plant(dt):
        return da.affine_plant(
            lambda x: 0.9 * x, lambda x: np.full((*np.shape(x), 1), gain), s=1, dt=dt
        )

    pr = da.Problem(**{**LAG.__dict__, "plant": plant, "name": "capped"})
    sc = da.Scenario.for_problem(pr)
    assert sc.horizon == 1
    np.testing.assert_allclose(sc.scales.u_scale, [min(10.0, 1.0 / abs(gain))])
    assert sc.gain_prior == pytest.approx(expected, rel=1e-12)


def _two_channel(gains):
    """y_{k+1} = 0.9 y_k + G u_k on two outputs, G fixed."""
    G = np.asarray(gains, float)

    def plant(dt):
        return da.affine_plant(
            lambda x: 0.9 * x,
            lambda x: np.broadcast_to(G, (*np.shape(x)[:-1], 2, 2)),
            s=2,
            dt=dt,
        )

    return plant


def _two_channel_reference(n_samples, dt):
    t = np.arange(n_samples)
    return np.stack([np.sin(2 * np.pi * t / 40), np.cos(2 * np.pi * t / 40)])


@pytest.mark.parametrize(
    "gains, expected",
    [
        ([[0.5, 0.0], [0.0, 0.04]], 0.04 * 5.0 / 1.0),  # the weak channel's gain
        ([[-0.5, 0.0], [0.0, -0.04]], -0.04 * 5.0),  # with its sign
        ([[0.5, 0.0], [0.0, 0.0123456]], 0.0617),  # 5 x 0.0123456, 3 digits
        ([[-0.5, 0.0], [0.0, -0.5]], -1.0),  # both within a factor of three
        ([[0.1, 0.0], [0.0, 0.1]], 1.0),  # capped, 0.5 on both: +-1, not 0.5
        ([[0.5, 0.0], [0.0, -0.04]], 0.0),  # the diagonal's signs differ
        ([[0.02, 0.5], [0.5, 0.02]], 0.0),  # across channels, s_u = 2 < u_max
    ],
)
def test_the_mimo_gain_prior_reads_the_weakest_channel(gains, expected):
    """With u_max = 5 and s_y = 1, s_u,i = min(u_max, 1 / max_o |g_oi|): on
    decoupled channels the normalised diagonal is 5 g_i where u_max caps
    s_u: b_0 is the least of them (three digits) where one is under 1/3,
    +-1 where none is, 0 where the signs differ; on coupled ones whose
    scale is not capped (s_u = 2) the small diagonal, 0.04, says that the
    inputs act across channels, and b_0 is 0."""
    pr = da.Problem(
        name="two-channel",
        plant=_two_channel(gains),
        reference=_two_channel_reference,
        s=2,
        n=1,
        p=0,
        dt=1.0,
        n_steps=80,
        noise_var=1e-4,
        u_max=5.0,
        source="ours (tests/test_scaled.py)",
        x0=(0.0, 0.0),
    )
    sc = da.Scenario.for_problem(pr)
    assert sc.horizon == 1
    assert sc.gain_prior == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_a_step_test_that_moves_nothing_warns():
    """The random-gain integrator at b0 = 0: its nominal plant has no gain, so
    the step test sees none, and the defaults say that their scale is a
    guess (with b0 = 1 they do not) and keep the preset's spread of z_0."""
    from dualadapt import preset
    from dualadapt.problems.astrom_helmersson import random_gain_problem

    with pytest.warns(UserWarning, match=r"moved no output .* input\(s\) \[0\]"):
        da.Scenario.for_problem(random_gain_problem(b0=0.0, P0=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        da.Scenario.for_problem(random_gain_problem(b0=1.0, P0=1.0))
    # the priors then rest on a guess, and z_0 keeps the preset's spread
    with pytest.warns(UserWarning, match="moved no output"):
        guessed = da.Scenario.for_problem(random_gain_problem(b0=0.0, P0=1.0))
    assert guessed.horizon == 1 and guessed.gain_prior == 0.0
    assert guessed.z0_bound == preset.Z0_BOUND
    assert da.Scenario.for_problem(random_gain_problem(b0=1.0, P0=1.0)).z0_bound == 0.05
