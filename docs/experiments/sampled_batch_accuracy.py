"""Accuracy and cost of stacked sampled-plant batches (docs/performance.md).

``SampledSystem.step_batch`` integrates B trials stacked in one
``solve_ivp`` call per sampling interval. scipy's error test is the RMS
over all B x n components, so with the user's tolerances one hard trial
among easy ones has its error diluted by about sqrt(B). This script runs
B = 200 trials of a nonlinear oscillator, one of them fast, for K sampling
intervals, and compares four designs on the fast trial's error against a
tight reference (one trial alone, DOP853, rtol = 1e-12, atol = 1e-14),
the slow trials' error, the largest ratio of a trial's error to its error
alone (floored at atol), the calls of the right-hand side (one stacked call
evaluates all B trials; a load-independent cost) and the wall time (median
of --repeats runs):

- ``old``: the stack with the user's tolerances (the code before issue 20);
- ``scaled``: the stack with both tolerances / sqrt(B), what
  ``step_batch`` does now;
- ``max-norm``: the stack with scipy's RMS norm replaced by the largest
  per-trial RMS (RK45 only, a patch of scipy's private ``rk.norm`` made
  here for comparison, never in the package);
- ``per-trial``: one ``solve_ivp`` per trial (the path for plants whose
  functions do not broadcast).

It also runs the "all trials alike" case, where the scaled tolerances are
stricter than needed, and puts the fast trial into batches of 1, 10, 50
and 200 to show how much its result depends on the grouping.

``--problems`` adds the cost on the package's sampled benchmark problems
(quadruple tanks, van der Pol; default tolerances 1e-8 / 1e-10): the
batched UKF-Dual rate of a 50-trial unit, as ``benchmarks/bench_table1.py
--problems`` measures it, with the old and the scaled tolerances in
alternate rounds (the old ones by patching ``_stacked_tolerances`` here).

    python docs/experiments/sampled_batch_accuracy.py [--rtol 1e-6] [--repeats 5]
    python docs/experiments/sampled_batch_accuracy.py --problems
"""

from __future__ import annotations

import argparse
import contextlib
import time

import control as ct
import numpy as np
import scipy.integrate._ivp.rk as scipy_rk
from scipy.integrate import solve_ivp

import dualadapt as da
from dualadapt.model import sampled

#: Calls of the right-hand side (a stacked call evaluates all trials).
CALLS = [0]


def duffing(t, x, u, p):
    """A hardening oscillator whose rate w = u[0] is each trial's own."""
    CALLS[0] += 1
    w = u[..., 0]
    return np.stack([w * x[..., 1], -w * (x[..., 0] + x[..., 0] ** 3)], axis=-1)


PLANT = ct.nlsys(duffing, None, inputs=1, states=2, name="duffing")


def reference(x0, u, dt, steps):
    """Each trial alone at rtol = 1e-12: the 'exact' states after `steps`."""
    out = np.empty_like(x0)
    for i, (xi, ui) in enumerate(zip(x0, u, strict=True)):
        sol = solve_ivp(
            lambda t, x, ui=ui: duffing(t, x, ui, {}),
            (0.0, dt * steps),
            xi,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        out[i] = sol.y[:, -1]
    return out


@contextlib.contextmanager
def per_trial_max_norm(n):
    """scipy's RK error norm as the largest RMS of any one trial (n states)."""
    saved = scipy_rk.norm

    def norm(x):
        if x.size % n:
            return saved(x)
        return float(np.sqrt(np.mean(x.reshape(-1, n) ** 2, axis=1)).max())

    scipy_rk.norm = norm
    try:
        yield
    finally:
        scipy_rk.norm = saved


def run(design, x0, u, dt, steps, rtol, atol):
    """States after `steps` intervals of one design, wall time, rhs calls."""
    d = da.sampled_system(PLANT, dt, rtol=rtol, atol=atol)
    x = x0.copy()
    shape = x.shape

    def stacked(t, x, rtol, atol):  # the old SampledSystem._integrate
        def fun(tau, flat):
            return duffing(tau, flat.reshape(shape), u, {}).reshape(-1)

        sol = solve_ivp(
            fun, (t, t + dt), x.reshape(-1), method="RK45", rtol=rtol, atol=atol
        )
        return sol.y[:, -1].reshape(shape)

    CALLS[0] = 0
    start = time.perf_counter()
    for k in range(steps):
        t = k * dt
        if design == "old":
            x = stacked(t, x, rtol, atol)
        elif design == "scaled":
            x = d.step_batch(t, x, u)
        elif design == "max-norm":
            with per_trial_max_norm(shape[1]):
                x = stacked(t, x, rtol, atol)
        elif design == "per-trial":
            x = np.stack([d.updfcn(t, xi, ui, {}) for xi, ui in zip(x, u, strict=True)])
        else:
            raise ValueError(design)
    return x, time.perf_counter() - start, CALLS[0]


def batch(size, fast, rng):
    """`size` trials with random states; trial 0 at rate `fast`, others ~1."""
    x0 = rng.normal(scale=0.7, size=(size, 2))
    u = rng.uniform(0.8, 1.2, size=(size, 1))
    u[0] = fast
    return x0, u


@contextlib.contextmanager
def old_tolerances():
    """The stack integrated with the user's tolerances, as before issue 20."""
    saved = sampled._stacked_tolerances
    sampled._stacked_tolerances = lambda method, rtol, atol, batch: (rtol, atol)
    try:
        yield
    finally:
        sampled._stacked_tolerances = saved


def problem_rates(repeats: int, batch: int = 50) -> None:
    """Batched UKF-Dual trial-steps per second, old and scaled tolerances."""
    from dualadapt import study
    from dualadapt.problems import PROBLEMS

    print(f"batched UKF-Dual, {batch} trials, trial-steps/s (median of {repeats})")
    print("| problem | old | scaled | scaled / old |")
    print("|---|---|---|---|")
    for problem in PROBLEMS.values():
        if not isinstance(problem.make_plant(), sampled.SampledSystem):
            continue
        sc = da.Scenario.for_problem(problem)
        times = {"old": [], "scaled": []}
        study.run_unit("UKF-Dual", sc, 0, [0, 1])  # warm caches and imports
        for _ in range(repeats):
            for design in times:
                with old_tolerances() if design == "old" else contextlib.nullcontext():
                    start = time.perf_counter()
                    study.run_unit("UKF-Dual", sc, 0, list(range(batch)))
                    times[design].append(time.perf_counter() - start)
        rate = {d: batch * sc.n_steps / np.median(t) for d, t in times.items()}
        print(
            f"| {problem.name} | {rate['old']:.0f} | {rate['scaled']:.0f} | "
            f"{rate['scaled'] / rate['old']:.2f} |"
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--fast", type=float, default=60.0)
    parser.add_argument("--dt", type=float, default=0.1)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--atol", type=float, default=None, help="rtol / 100")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--problems", action="store_true", help="the benchmark problems' rates only"
    )
    args = parser.parse_args(argv)
    if args.problems:
        problem_rates(args.repeats)
        return
    atol = args.atol if args.atol is not None else args.rtol / 100
    tol = dict(rtol=args.rtol, atol=atol)
    B, dt, K = args.trials, args.dt, args.steps
    print(f"B = {B}, dt = {dt}, K = {K}, rtol = {args.rtol:g}, atol = {atol:g}")

    for case, fast in (("one fast trial", args.fast), ("all alike", 1.0)):
        x0, u = batch(B, fast, np.random.default_rng(0))
        ref = reference(x0, u, dt, K)
        alone, _, _ = run("per-trial", x0[:1], u[:1], dt, K, **tol)
        print(f"\n{case} (trial 0 at w = {fast:g}, others in [0.8, 1.2]):")
        print(f"  trial 0 alone: error {np.abs(alone[0] - ref[0]).max():.2g}")
        print(
            "  | design | trial 0 error | other trials' max error "
            "| worst trial / alone | rhs calls | time (s) |"
        )
        print("  |---|---|---|---|---|---|")
        results = {}
        for design in ("per-trial", "old", "scaled", "max-norm"):
            times = []
            for _ in range(args.repeats):
                x, seconds, calls = run(design, x0, u, dt, K, **tol)
                times.append(seconds)
            results[design] = np.abs(x - ref).max(axis=1), np.median(times), calls
        # Each trial's error against its own error alone (floored at atol,
        # below which errors are round-off): > 1 where the stack is worse.
        alone_errors = np.maximum(results["per-trial"][0], atol)
        for design in ("old", "scaled", "max-norm", "per-trial"):
            errors, seconds, calls = results[design]
            worst = (errors / alone_errors).max()
            print(
                f"  | {design} | {errors[0]:.2g} | {errors[1:].max():.2g} "
                f"| {worst:.2g} | {calls} | {seconds:.3f} |"
            )

    print(f"\ngrouping: trial 0 (w = {args.fast:g}) with the first G - 1 others")
    x0, u = batch(B, args.fast, np.random.default_rng(0))
    ref = reference(x0[:1], u[:1], dt, K)
    print("  | G | old: trial 0 error | scaled: trial 0 error |")
    print("  |---|---|---|")
    for size in (1, 10, 50, B):
        errors = [
            np.abs(run(d, x0[:size], u[:size], dt, K, **tol)[0][0] - ref[0]).max()
            for d in ("old", "scaled")
        ]
        print(f"  | {size} | {errors[0]:.2g} | {errors[1]:.2g} |")


if __name__ == "__main__":
    main()
