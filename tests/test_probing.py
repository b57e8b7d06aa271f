"""The probing dual law (dualadapt.control.probing).

Its lookahead cost is checked against an independent transcription in Åström
and Helmersson's integrator with unknown gain, where every term has a closed
form; its loss there against the Bellman optimum of the issue's value
iteration; and for the neural models, that it runs batched, MIMO, for every
estimator, the same in python-control as natively.
"""

import os

import numpy as np
import pytest

import dualadapt as da
from dualadapt.problems.astrom_helmersson import random_gain_problem
from dualadapt.study.registry import build_controller

FULL = os.environ.get("DUALADAPT_FULL") == "1"

#: V_30(0, b0) / 30 of the issue's independent value iteration (error ~4e-5).
BELLMAN = {0.0: 1.2983, 0.5: 1.2907, 1.0: 1.2576, 2.0: 1.1240, 4.0: 1.0381}


def gain_scenario(b0=1.0, sigma2=1.0, n_steps=31, **changes):
    """The normalised integrator: sigma^2 = 1, P0 = 1, no bound, T = 30.

    ``fit=False``: the gain rows build their own one-weight model and take
    no scales (and at b0 = 0 the step test behind the scales sees no gain)."""
    problem = random_gain_problem(b0=b0, P0=1.0)
    return da.Scenario.for_problem(
        problem,
        fit=False,
        noise_var=sigma2,
        r=sigma2,
        u_max=None,
        n_steps=n_steps,
        **changes,
    )


def gain_terms(core, b_hat, P, y):
    """The probing law's inputs at b_hat, P and regressor y (one trial)."""
    z, P = np.array([b_hat]), np.array([[P]])
    x = np.array([y])
    evaluation, P, _ = core.evaluate(z, P, x)
    terms = core.estimator.law_terms(evaluation, core.q4)
    return evaluation, terms, z, P, x


def transcribed_cost(u, b_hat, P, y, sigma2, H, q2):
    """J(u) for y(k+1) = y(k) + b u(k) + e, written out by hand.

    Stage: E (y + b u)^2 = (y + b_hat u)^2 + P u^2 (+ q2 u^2, less sigma^2).
    Innovation S = P u^2 + sigma^2, nodes 0, +-sqrt(3 S) with weights 2/3,
    1/6, 1/6; posterior b_hat' = b_hat + K nu, P' = P - K^2 S, K = P u / S.
    Next step: c = y'^2 - (b_hat' y')^2 / (b_hat'^2 + P' + q2) and
    m = -b_hat'^2 sigma^2 / (b_hat'^2 + P' + q2).
    """
    S = P * u * u + sigma2
    K = P * u / S
    P_post = P - K * K * S
    J = (y + b_hat * u) ** 2 + P * u * u + q2 * u * u
    for nu, w in ((0.0, 2 / 3), (np.sqrt(3 * S), 1 / 6), (-np.sqrt(3 * S), 1 / 6)):
        b_post, y_next = b_hat + K * nu, y + b_hat * u + nu
        den = b_post**2 + P_post + q2
        c = y_next**2 - (b_post * y_next) ** 2 / den
        m = -(b_post**2) * sigma2 / den
        J += w * (c + (H - 1) * m)
    return J


@pytest.mark.parametrize(
    "b_hat,P,y", [(0.0, 1.0, 0.0), (0.7, 0.4, 1.3), (-2.0, 0.05, -0.4)]
)
def test_lookahead_cost_is_the_transcribed_integrator_cost(b_hat, P, y):
    sigma2, H = 0.3, 7
    core = build_controller(
        "Gain-Probing", gain_scenario(probe_horizon=H, sigma2=sigma2)
    ).core
    evaluation, terms, z, P_arr, x = gain_terms(core, b_hat, P, y)
    u = np.array([-3.0, -0.8, 0.0, 0.25, 1.9])[:, None]
    J = core.lookahead.cost(
        core, evaluation, terms, z, P_arr, x, np.zeros(1), np.zeros(1), u
    )
    want = [transcribed_cost(v, b_hat, P, y, sigma2, H, core.q2[0]) for v in u[:, 0]]
    # rounding: the UT sums and K = P u / S cancel digits (7e-11 seen)
    np.testing.assert_allclose(J, want, rtol=1e-9, atol=1e-9)


def test_probing_does_not_turn_off_where_the_gain_is_unknown():
    """At b_hat = 0 the cautious law applies u = 0 for ever; the probing law
    excites the plant, of about the optimal size (|nu_0| = 1.19 at T = 30)."""
    sc = gain_scenario(b0=0.0)
    for name, probes in (("Gain-Cautious", False), ("Gain-Probing", True)):
        core = build_controller(name, sc).core
        state = core.initial_state((), z0=np.zeros(1))
        u, _, _ = core.advance(state, np.zeros(1), np.zeros(1))
        assert (abs(u[0]) > 0.5) == probes, name
        if probes:
            assert abs(u[0]) < 2.0  # sigma / sqrt(P) = 1: nu = u
    # over a trial on b = 1 the probing law learns the gain, the cautious not
    rng = np.random.default_rng(3)
    for name in ("Gain-Cautious", "Gain-Probing"):
        core = build_controller(name, sc).core
        state, y = core.initial_state((), z0=np.zeros(1)), np.zeros(1)
        for _ in range(30):
            u, state, _ = core.advance(state, y, np.zeros(1))
            y = y + 1.0 * u + rng.normal(size=1)
        P_end = float(state.P[0, 0])
        assert (P_end < 0.1) == (name == "Gain-Probing"), (name, P_end)


def normalised_loss(name, b0, trials, seed=11, T=30):
    """Mean (1/T) sum y_t^2 and its standard error, b ~ N(b0, 1) per trial."""
    core = build_controller(name, gain_scenario(b0=b0, n_steps=T + 1)).core
    rng = np.random.default_rng(seed)
    b = rng.normal(b0, 1.0, trials)
    e = rng.normal(size=(T, trials))
    y = np.zeros(trials)
    state = core.initial_state((trials,), z0=np.full((trials, 1), b0))
    loss = np.zeros(trials)
    for t in range(T):
        u, state, _ = core.advance(state, y[:, None], np.zeros((trials, 1)))
        y = y + b * u[:, 0] + e[t]
        loss += y * y
    loss /= T
    return loss.mean(), loss.std(ddof=1) / np.sqrt(trials)


@pytest.mark.slow
@pytest.mark.parametrize("b0", sorted(BELLMAN))
def test_probing_is_within_5_percent_of_the_bellman_optimum(b0):
    """The issue's goal, against the independent value iteration's V_30 / 30.

    Monte Carlo on the package's Gain-Probing row; the bound allows two
    standard errors of the estimate (CI runs 600 trials, full 4,000)."""
    trials = 4000 if FULL else 600
    mean, se = normalised_loss("Gain-Probing", b0, trials)
    assert mean <= 1.05 * BELLMAN[b0] + 2 * se, (mean, se)
    # and it is not better than the optimum by more than the sampling error
    assert mean >= BELLMAN[b0] - 3 * se - 0.01, (mean, se)


@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
def test_batched_trials_equal_single_trials(estimator):
    """MIMO paper plant: a batch of 3 gives each trial's own run."""
    sc = da.PAPER.with_(estimator=estimator, mode="probing", n_steps=15)
    name = f"{estimator.upper()}-Probing"
    costs, diverged = da.study.run_unit(name, sc, 0, [0, 1, 2])
    for trial in range(3):
        alone, _ = da.study.run_unit(name, sc, 0, [trial])
        np.testing.assert_allclose(costs[trial], alone[0], rtol=1e-6)
    assert np.all(np.isfinite(costs)) and not diverged.any()


def test_square_root_and_plain_ukf_probe_alike():
    """The SR-UKF's posterior is the UKF's to rounding, so are its inputs."""
    sc = da.PAPER.with_(mode="probing", n_steps=20)
    ukf = da.simulate(sc, seed=2)
    sr = da.simulate(sc.with_(estimator="srukf"), seed=2)
    np.testing.assert_allclose(sr.u, ukf.u, rtol=0, atol=1e-6)


def test_probing_differs_from_the_cautious_law_it_starts_from():
    sc = da.PAPER.with_(n_steps=20)
    probing = da.simulate(sc.with_(mode="probing"), seed=1)
    cautious = da.simulate(sc.with_(mode="cautious"), seed=1)
    assert np.abs(probing.u - cautious.u).max() > 1e-3


@pytest.mark.parametrize("bad", [0, 2.5, True, "10"])
def test_bad_probe_horizon_is_named(bad):
    with pytest.raises(
        TypeError, match="'probe_horizon' parameter of DualIDCController"
    ):
        da.DualIDCController(2, 1, 0, mode="probing", probe_horizon=bad)
    with pytest.raises(TypeError, match="'probe_horizon' parameter of Scenario"):
        da.PAPER.with_(probe_horizon=bad)


def test_mode_and_summary_name_the_probing_law():
    ctrl = da.DualIDCController(2, 1, 0, mode="probing", probe_horizon=4)
    assert ctrl.core.mode == "probing" and ctrl.params["mode"].value == "probing"
    assert "probing (H = 4)" in ctrl.summary()[1]
    cautious = ctrl.core.with_params(mode="cautious")
    assert not cautious.probing and cautious.mode == "cautious"
    assert cautious.with_params(mode="probing").probe_horizon == 4


@pytest.mark.parametrize(
    "b_hat,P,y", [(0.0, 1.0, 0.0), (0.3, 1.0, 0.5), (1.0, 0.5, 2.0)]
)
def test_the_search_finds_the_transcribed_minimum(b_hat, P, y):
    """The grid search and its parabolic step land near the minimum of the
    hand-transcribed J over a fine grid of u: they keep 98% of what the best
    u gains over the cautious u the search starts from (0.04% to 1.2% left
    here; without the parabolic step 2.2% and 100%)."""
    sigma2, H = 1.0, 10
    sc = gain_scenario(probe_horizon=H, sigma2=sigma2)
    core = build_controller("Gain-Probing", sc).core
    state = core.initial_state((), z0=np.array([b_hat]))
    state = state._replace(P=np.array([[P]]), x_prev=np.array([y]))
    z, P_arr, x = state.z, state.P, np.array([y])
    evaluation, P_arr, _ = core.evaluate(z, P_arr, x)
    u = core.probing_law(evaluation, z, P_arr, x, np.zeros(1), np.zeros(1), True)
    grid = np.linspace(-4, 4, 8001)
    J = np.array(
        [transcribed_cost(v, b_hat, P, y, sigma2, H, core.q2[0]) for v in grid]
    )
    J_u = transcribed_cost(u[0], b_hat, P, y, sigma2, H, core.q2[0])
    # the cautious u (the search's start) against the best: what probing
    # buys; the search must keep 98% of it
    u_c = -b_hat * y / (b_hat**2 + P + core.q2[0])
    gain = transcribed_cost(u_c, b_hat, P, y, sigma2, H, core.q2[0]) - J.min()
    assert J_u - J.min() <= 0.02 * gain + 1e-9, (u, grid[J.argmin()], gain)
