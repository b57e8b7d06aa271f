"""Speed of the Table I controllers, and of the full default ``dualadapt table1``.

Reports, for each estimator, trial-steps per second of

* the batched native path that ``dualadapt table1`` runs (one BLAS thread,
  50 trials per batch, the size the per-trial-step targets are stated for;
  the microseconds per trial-step are also given at ``montecarlo.CHUNK``,
  the batch ``dualadapt table1`` uses), and
* the same controller built on filterpy's stock ``UnscentedKalmanFilter``
  (or ``ExtendedKalmanFilter``) ``predict()`` / ``update()``, one trial at a
  time, with the networks evaluated at filterpy's sigma points,

with the ratio, then the wall time of the full default table (3,500 trials)
in a subprocess. Medians over ``--repeats`` runs.

    python benchmarks/bench_table1.py [--repeats 3] [--skip-full] [--problems]

A line for the square-root UKF (``estimator="srukf"``) gives its rate
against the UKF's. ``--problems`` adds a line per benchmark problem
(``dualadapt problems``): its number of weights N and the batched UKF-Dual
and EKF-Dual rates.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter, UnscentedKalmanFilter
from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt import study as mc

#: The batch the issue's per-trial-step targets are stated for.
BATCH = 50


def batched_rate(
    estimator: str, repeats: int, scenario=da.PAPER, batch: int = BATCH
) -> float:
    """Trial-steps per second of the native batched path on ``scenario``."""
    name = f"{estimator.upper()}-Dual"
    trials = list(range(batch))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        mc.run_unit(name, scenario, 0, trials)
        times.append(time.perf_counter() - t0)
    return len(trials) * scenario.n_steps / statistics.median(times)


def problem_rates(repeats: int) -> None:
    """One line per benchmark problem: batched UKF-Dual and EKF-Dual rates."""
    from dualadapt.problems import PROBLEMS

    print(f"{'problem':30s} {'N':>4s} {'UKF /s':>9s} {'EKF /s':>9s}")
    for problem in PROBLEMS.values():
        sc = da.Scenario.for_problem(problem)
        n_weights = sc.controller().layout.n_weights
        rates = [batched_rate(est, repeats, sc) for est in ("ukf", "ekf")]
        print(f"{problem.name:30s} {n_weights:4d} {rates[0]:9.0f} {rates[1]:9.0f}")


def stock_trial(estimator: str, seed, n_steps: int) -> float:
    """One dual trial with filterpy's stock filter; returns its cost C."""
    sc = da.PAPER.with_(estimator=estimator, n_steps=n_steps)
    plant, ctrl = sc.plant(), sc.controller()
    core, layout = ctrl.core, ctrl.layout
    est = core.estimator
    N = layout.n_weights
    z0, noise = da.draw_trial_inputs(seed, N, 2, n_steps, sc.noise_var)
    y_d = sc.reference()
    Q_rho = np.diag(est.Q_rho) if est.Q_rho.ndim == 1 else est.Q_rho
    if estimator == "ukf":
        filt = UnscentedKalmanFilter(
            N, 2, 1.0, hx=None, fx=lambda z, dt: z, points=est.weights.points
        )
    else:
        filt = ExtendedKalmanFilter(N, 2)
        filt.F = np.eye(N)
    filt.x, filt.P, filt.R, filt.Q = z0.copy(), ctrl.P0.copy(), est.R, Q_rho
    if estimator == "ukf":
        filt.sigmas_f = filt.points_fn.sigma_points(filt.x, filt.P)
    x = np.zeros(2)
    x_prev, u_prev = np.zeros(2), np.zeros(2)
    cost = 0.0
    for k in range(n_steps):
        y = x.copy()
        cost += float(np.sum((y_d[:, k] - y) ** 2))
        if k >= 1:

            def hx(z, xr=x_prev, u=u_prev):
                f, G = layout.evaluate(z, xr)
                return f + G @ u

            if estimator == "ukf":
                filt.update(y, hx=hx)  # filterpy calls hx once per sigma point
            else:

                def jac(z, xr=x_prev, u=u_prev):
                    _, _, A, C = layout.jacobians(z, xr)
                    return A + np.einsum("ijn,j->in", C, u)

                filt.update(y, jac, hx)
            filt.predict()  # identity transition, adds Q_rho
        x_prev = y.copy()
        if estimator == "ukf":
            F, G = layout.evaluate(filt.sigmas_f, x_prev[None, :])
            u = da.ut_control_law(
                F, G, y_d[:, k + 1], core.q1, core.q2, core.q3, est.weights
            )
        else:
            f, G, A, C = layout.jacobians(filt.x, x_prev)
            u = da.linearised_control_law(
                f, G, A, C, filt.P, y_d[:, k + 1], core.q1, core.q2, core.q3
            )
        u = np.clip(u, -sc.u_max, sc.u_max)
        u_prev = u
        x = plant.step(x, u, noise[:, k])
    return cost


def stock_rate(estimator: str, repeats: int, n_steps: int = 60) -> float:
    """Trial-steps per second of the stock-filterpy controller."""
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        stock_trial(estimator, mc.trial_seed(0, r), n_steps)
        times.append(time.perf_counter() - t0)
    return n_steps / statistics.median(times)


def full_table_wall() -> float:
    """Wall time of the full default ``dualadapt table1`` (3,500 trials)."""
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "dualadapt.cli", "table1", "--out", out, "--quiet"],
            check=True,
            stdout=subprocess.DEVNULL,
            env={**os.environ, "MPLBACKEND": "Agg"},
        )
        return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-full", action="store_true")
    parser.add_argument(
        "--problems", action="store_true", help="also a line per benchmark problem"
    )
    args = parser.parse_args()
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(
                line.split(":", 1)[1].strip() for line in fh if "model name" in line
            )
    except (OSError, StopIteration):
        pass
    print(
        f"machine: {cpu}, {len(os.sched_getaffinity(0))} cores; numpy {np.__version__}"
    )
    chunk = mc.montecarlo.CHUNK
    print(
        f"{'estimator':10s} {'batched /s':>12s} {'stock /s':>10s} {'ratio':>7s}"
        f"   us per trial-step: {BATCH}-trial batch, {chunk}-trial (default chunk)"
    )
    with threadpool_limits(1):
        for est in ("ukf", "ekf"):
            fast = batched_rate(est, args.repeats)
            default = batched_rate(est, args.repeats, batch=chunk)
            slow = stock_rate(est, args.repeats)
            print(
                f"{est:10s} {fast:12.0f} {slow:10.0f} {fast / slow:7.1f}"
                f"   {1e6 / fast:6.1f} us, {1e6 / default:6.1f} us"
            )
        sr, ukf = batched_rate("srukf", args.repeats), batched_rate("ukf", args.repeats)
        print(
            f"{'srukf':10s} {sr:12.0f} {'-':>10s}   (square-root UKF: "
            f"{ukf / sr:.1f}x the UKF's time per trial-step)"
        )
        if args.problems:
            problem_rates(args.repeats)
    if not args.skip_full:
        walls = [full_table_wall() for _ in range(args.repeats)]
        runs = ", ".join(f"{w:.1f}" for w in walls)
        print(
            "full default table (3,500 trials): median "
            f"{statistics.median(walls):.1f} s wall over {len(walls)} runs ({runs})"
        )


if __name__ == "__main__":
    main()
