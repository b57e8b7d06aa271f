"""How far each benchmark problem's trials reach: the default output bound.

For every problem of ``dualadapt problems`` and every row of the benchmark
tables (docs/benchmarks.md, docs/baselines.md) that applies to it, runs the
trials as ``dualadapt.run_study`` does (the same seeds, in units of 100
trials) and prints one Markdown table: the problem's default output bound
(``Scenario.output_bound()``, 20 (max |y_d| + 1)), and per row the largest
and the 99th percentile of the trials' peak output max_{k,i} |y_i,k|, the
largest cost, and how many trials pass the bound (those ``run_study``
counts as diverged, with their costs kept). Quoted in docs/reproduction.md,
"Runaways".

    python docs/experiments/output_peaks.py [--trials 500] [--jobs 2]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.report.tables import short_number
from dualadapt.study import montecarlo
from dualadapt.study.registry import build_controller
from dualadapt.study.simulate import plant_stream

#: The baselines' rows of docs/baselines.md, beside each problem's defaults.
BASELINES = ["MRAC", "STR", "MFAC", "NN-GD-CE"]


def _scenario(problem: str) -> da.Scenario:
    if problem == "paper":
        return da.PAPER
    return da.Scenario.for_problem(PROBLEMS[problem])


def _rows(scenario) -> list[str]:
    rows = montecarlo.default_controllers(scenario)
    return rows + [b for b in BASELINES if da.controller_applies(b, scenario)]


def _unit(args):
    """Costs and peak outputs of one unit, as montecarlo.run_unit runs it."""
    from threadpoolctl import threadpool_limits

    problem, name, trials = args
    sc = _scenario(problem)
    seeds = [montecarlo.trial_seed(0, t) for t in trials]
    streams = [da.trial_streams(q) for q in seeds]
    noise = np.array(
        [da.trial_noise(q, sc.s, sc.n_steps, sc.noise_var) for q, _ in streams]
    )
    x0 = sc.initial_plant_state([plant_stream(q) for q in seeds])
    with threadpool_limits(1), np.errstate(all="ignore"):
        trial = da.run_closed_loop(
            sc.plant(),
            build_controller(name, sc),
            sc.reference(),
            noise,
            x0=x0,
            rng=[d for _, d in streams],
            **sc.problem.signals,
        )
    return problem, name, trial.cost, np.max(np.abs(trial.y), axis=(-2, -1))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--problems", default=",".join(PROBLEMS))
    args = parser.parse_args(argv)
    problems = args.problems.split(",")
    units = [
        (p, name, list(range(start, min(start + montecarlo.CHUNK, args.trials))))
        for p in problems
        for name in _rows(_scenario(p))
        for start in range(0, args.trials, montecarlo.CHUNK)
    ]
    t0 = time.perf_counter()
    found: dict = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for p, name, cost, peak in pool.map(_unit, units):
            old = found.setdefault((p, name), (np.empty(0), np.empty(0)))
            found[p, name] = (np.r_[old[0], cost], np.r_[old[1], peak])
    n = short_number
    print(f"{args.trials} trials per row, seed 0 ({time.perf_counter() - t0:.0f} s)")
    print()
    print(
        "| Problem | Bound | Row | Largest peak | 99% of peaks below "
        "| Largest C | Trials past the bound |"
    )
    print("|---|---|---|---|---|---|---|")
    for p in problems:
        bound = _scenario(p).output_bound()
        for name in _rows(_scenario(p)):
            cost, peak = found[p, name]
            past = int(np.sum(peak > bound))
            print(
                f"| {p} | {n(bound)} | {name} | {n(np.nanmax(peak))} "
                f"| {n(np.nanquantile(peak, 0.99))} | {n(np.nanmax(cost))} | {past} |"
            )


if __name__ == "__main__":
    main()
