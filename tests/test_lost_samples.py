"""A lost sample never teaches the IDC controllers something false.

The rule (dualadapt.control.lost_samples): the model's prediction stands in
for a lost y_k in the regressor, and no correction pairs a measurement with
a regressor that holds such a prediction. Checked on plants whose model is
exact, so that a correct prior must stay put whatever is lost.
"""

import numpy as np
import pytest

import dualadapt as da
from dualadapt.control.lost_samples import (
    correction_allowed,
    regressor_holds_substitute,
    substitute_lost,
    withhold_from_correction,
)
from dualadapt.problems.astrom_helmersson import INTEGRATOR
from dualadapt.study.registry import build_controller

#: y(k+1) = 0.5 y(k) - 0.2 y(k-1) + 0.1 u(k-1) + (1 + 0.3 sin y(k)) u(k):
#: n = 2, p = 1, linear in its six weights [theta_f (4), theta_G (2)].
TRUE_WEIGHTS = np.array([0.0, -0.2, 0.5, 0.1, 1.0, 0.3])


def exact_basis():
    """phi_f = [1, y(k-1), y(k), u(k-1)], phi_G = [1, sin y(k)]."""
    return da.BasisApproximator(
        lambda x: np.concatenate([np.ones_like(x[..., :1]), x], axis=-1),
        lambda x: np.concatenate(
            [np.ones_like(x[..., :1]), np.sin(x[..., 1:2])], axis=-1
        ),
        s=1,
        n=2,
        p=1,
        n_f=4,
        n_g=2,
    )


def exact_plant(basis):
    """The plant whose f and G are the basis at TRUE_WEIGHTS, written out."""

    def f(x):  # 0.5 y(k) - 0.2 y(k-1) + 0.1 u(k-1)
        return 0.5 * x[..., 1:2] - 0.2 * x[..., 0:1] + 0.1 * x[..., 2:3]

    def G(x):  # 1 + 0.3 sin y(k)
        return (1.0 + 0.3 * np.sin(x[..., 1:2]))[..., None]

    return da.affine_plant(f, G, s=1, n=2, p=1, dt=1.0)


def run(estimator, lost, mode="cautious"):
    basis = exact_basis()
    ctrl = da.DualIDCController(
        1,
        2,
        1,
        approximator=basis,
        estimator=estimator,
        mode=mode,
        Q_rho=np.zeros((6, 6)),
        P0=0.5 * np.eye(6),
        dt=1.0,
    )
    T = len(lost)
    y_d = 0.8 * np.sin(0.4 * np.arange(T + 1))[None, :]
    return da.run_closed_loop(
        exact_plant(basis), ctrl, y_d, np.zeros((1, T)), z0=TRUE_WEIGHTS, lost=lost
    )


def test_the_exact_basis_is_the_plant():
    basis, rng = exact_basis(), np.random.default_rng(3)
    x = rng.uniform(-1, 1, (5, 3))
    f, G = basis.evaluate(TRUE_WEIGHTS, x)
    plant = exact_plant(basis)
    np.testing.assert_allclose(f, plant.f(x), rtol=1e-14)
    np.testing.assert_allclose(G, plant.G(x), rtol=1e-14)


@pytest.mark.parametrize("estimator", ["ukf", "ekf", "srukf"])
def test_a_correct_prior_stays_put_through_lost_samples(estimator):
    lost = np.zeros(30, bool)
    lost[[3, 12, 13, 20]] = True  # one alone, two in a row, one more
    clean, lossy = run(estimator, np.zeros(30, bool)), run(estimator, lost)
    # the loss-free run keeps the true weights (the model is exact) ...
    np.testing.assert_allclose(clean.final_state.z, TRUE_WEIGHTS, atol=1e-9)
    # ... and so does the run with losses: nothing false was learnt
    np.testing.assert_allclose(lossy.final_state.z, TRUE_WEIGHTS, atol=1e-9)
    assert np.isfinite(lossy.cost)
    n_lost, n_skipped, _ = lossy.final_state.counts
    # n = 2: a loss at k skips the corrections at k, k+1, k+2
    assert n_lost == 4 and n_skipped == 3 + 4 + 3


def test_the_prediction_stands_in_for_the_lost_sample():
    """With an exact model the substitute is the true y_k: x_k is exact and
    the certainty-equivalence input equals the loss-free run's (the cautious
    one differs, since P shrinks less)."""
    lost = np.zeros(30, bool)
    lost[[3, 12, 13, 20]] = True
    clean, lossy = run("ukf", np.zeros(30, bool), "hce"), run("ukf", lost, "hce")
    # atol: the UT sums with weights of 1e7 (alpha = 1e-3) round at ~1e-10
    np.testing.assert_allclose(lossy.u, clean.u, rtol=0, atol=1e-8)


def test_no_correction_while_the_regressor_holds_a_prediction():
    """A wrong prior: after a loss the weights stay as they are for n more
    samples, then learning resumes."""
    basis = exact_basis()
    ctrl = da.DualIDCController(
        1, 2, 1, approximator=basis, mode="cautious", Q_rho=np.zeros((6, 6)), dt=1.0
    )
    oc = da.OnlineController(ctrl, z0=TRUE_WEIGHTS + 0.2)
    plant, rng = exact_plant(basis), np.random.default_rng(0)
    x, zs = np.zeros(3), []
    for k in range(12):
        y = x[1:2]  # x_k = [y(k-1), y(k), u(k-1)]
        u = oc.step(None if k == 5 else y, np.array([rng.uniform(-1, 1)]))
        zs.append(oc.state.z.copy())
        x = plant.step(x, u, np.zeros(1))
    moved = [not np.array_equal(zs[k], zs[k - 1]) for k in range(2, 12)]
    # k = 5 lost, k = 6 and 7 pair y with a regressor holding its prediction
    assert moved == [True, True, True, False, False, False, True, True, True, True]


def test_the_gain_row_keeps_the_true_gain_through_a_loss():
    """The issue's case: noise-free integrator, b = 1, Gain-Cautious from
    b_hat = 1, y(0) = 1, one lost sample at k = 2 (b_hat went to 1.47)."""
    ctrl = build_controller("Gain-Cautious", da.Scenario.for_problem(INTEGRATOR))
    b_hat = []
    for lose in (None, 2):
        oc, y = da.OnlineController(ctrl, z0=np.array([1.0])), np.array([1.0])
        for k in range(12):
            u = oc.step(None if k == lose else y, np.zeros(1))
            y = y + u  # y(k+1) = y(k) + b u(k), b = 1, no noise
        b_hat.append(oc.state.z[0])
    np.testing.assert_allclose(b_hat, [1.0, 1.0], atol=1e-12)


def test_the_rule_counts_the_regressors_that_hold_a_substitute():
    count, seen = np.zeros(2, int), []
    losses = [[True, False], [False, False], [False, True], [False, False]]
    for lost in np.array(losses):
        seen.append(correction_allowed(count, lost).tolist())
        count = regressor_holds_substitute(count, lost, 2)
    # trial 0 lost at 0: corrections at 0, 1, 2 barred; trial 1 at 2: 2, 3
    assert seen == [[False, True], [False, True], [False, False], [True, False]]
    y = np.array([[1.0], [np.nan]])
    out = substitute_lost(y, np.array([False, True]), np.array([[9.0], [2.0]]))
    np.testing.assert_array_equal(out, [[1.0], [2.0]])
    # what the correction sees: NaN where x_{k-1} holds a substitute
    seen = withhold_from_correction(np.array([[1.0], [2.0]]), np.array([0, 2]))
    np.testing.assert_array_equal(seen, [[1.0], [np.nan]])
    clean = np.array([[1.0], [2.0]])
    assert withhold_from_correction(clean, np.zeros(2)) is clean  # no copy
    assert (
        regressor_holds_substitute(count := np.zeros(2), np.zeros(2, bool), 2) is count
    )
