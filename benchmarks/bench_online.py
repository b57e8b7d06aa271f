"""Latency of the live loop: one ``OnlineController.step`` of the paper preset.

Dual UKF, N = 65, |u_i| <= 4, driven through a 126-sample trial of the
Section IV plant and timed after a warm-up. Reports medians (microseconds)
of

* ``OnlineController.step`` (what a hardware loop calls),
* the policy's ``advance`` alone on the same state (the controller's maths),
  so that the wrapper's per-call overhead is their difference,
* its parts: the Cholesky factor of P, the networks at the 131 sigma
  points, the predictive correction, the law terms (8), (12), (13) and the
  solve (11),

and the ratio of one live step to one trial-step of the batched Monte Carlo
path (50 trials per batch, one BLAS thread).

    python benchmarks/bench_online.py [--steps 2000]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt import study
from dualadapt.estimation.covariance import robust_sigma_factor


def median_us(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` in microseconds, after a warm-up."""
    for _ in range(50):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def live_trial_state(steps: int = 60):
    """An OnlineController part-way through a trial, and its last inputs."""
    sc = da.PAPER
    ctrl, plant = sc.controller(), sc.plant()
    oc = da.OnlineController(ctrl, rng=0)
    y_d, x = sc.reference(), np.zeros(2)
    for k in range(steps):
        u = oc.step(x, y_d[:, k + 1])
        x = plant.step(x, u, np.zeros(2))
    return oc, x, y_d[:, steps + 1]


def batched_us_per_trial_step(repeats: int = 3) -> float:
    """Microseconds per trial-step of the Monte Carlo path (UKF-Dual)."""
    trials = list(range(50))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        study.run_unit("UKF-Dual", da.PAPER, 0, trials)
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times) / (len(trials) * da.PAPER.n_steps)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="timed calls each")
    args = parser.parse_args(argv)
    n = args.steps
    with threadpool_limits(1):
        oc, y, r = live_trial_state()
        core, state = oc.controller.core, oc.state
        est = core.estimator
        ev, P = state.evaluation, state.P
        step = median_us(lambda: oc.step(y, r), n)
        oc.reset(rng=0)
        oc, y, r = live_trial_state()
        state = oc.state
        advance = median_us(lambda: core.advance(state, y, r), n)
        _, U, _, _ = robust_sigma_factor(P)
        q4 = core.q1 + core.q3
        terms = est.law_terms(ev, q4)
        parts = {
            "Cholesky of P (robust_sigma_factor)": median_us(
                lambda: robust_sigma_factor(P), n
            ),
            "networks at 131 sigma points": median_us(
                lambda: core.layout.evaluate_spread(
                    state.z, U, state.x_prev, scale=est.weights.gamma, upper=True
                ),
                n,
            ),
            "predictive correction": median_us(
                lambda: est.correct(state.z, P, ev, state.u_prev, y), n
            ),
            "law terms (8), (12), (13)": median_us(lambda: est.law_terms(ev, q4), n),
            "solve (11)": median_us(
                lambda: da.solve_law(terms, r, core.q1, core.q2), n
            ),
        }
        batched = batched_us_per_trial_step()
    print(
        f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}"
    )
    print(f"OnlineController.step     {step:8.1f} us  (median of {n})")
    print(f"  policy advance alone    {advance:8.1f} us")
    print(f"  wrapper overhead        {step - advance:8.1f} us")
    for name, value in parts.items():
        print(f"    {name:34s} {value:7.1f} us")
    rest = advance - sum(parts.values())
    print(f"    {'the rest (small calls, cache misses)':34s} {rest:7.1f} us")
    print(
        f"batched trial-step        {batched:8.1f} us  (UKF-Dual, 50 trials per batch)"
    )
    print(f"live step / batched trial-step: {step / batched:.1f}x")


if __name__ == "__main__":
    main()
