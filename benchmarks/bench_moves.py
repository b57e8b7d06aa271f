"""Cost of the predictive law with moves on the P+ tank, per trial-step.

On the quadruple tank at P+ the fitted defaults give the dual rows H = 45
and 4 moves (9 candidates rolled out per Gauss-Newton iteration, against 3
with the input held). This times, per estimator, one unit of the native
batched path (``--batch`` trials, the first ``--steps`` samples, one BLAS
thread) of:

- ``{EST}-Predictive`` on the defaults (H = 45, 4 moves);
- the same with ``moves=1`` (the input held);
- the one-step dual row, ``{EST}-Dual`` with ``horizon=1``;

the rows in alternating order each round, and reports medians over
``--rounds`` and the median of the paired ratios to the one-step row.

    python benchmarks/bench_moves.py [--rounds 3] [--batch 10] [--steps 40]
        [--estimators EKF,UKF]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys

from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt.problems import PROBLEMS

sys.path.insert(0, os.path.dirname(__file__))
from bench_probing import interleaved_times, paired_ratio, unit_seconds  # noqa: E402

PROBLEM = "quadruple-tank-non-min-phase"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batch", type=int, default=10)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--estimators", default="EKF,UKF")
    args = parser.parse_args(argv)
    base = da.Scenario.for_problem(PROBLEMS[PROBLEM]).with_(n_steps=args.steps)
    print(
        f"machine: {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, one BLAS thread, {PROBLEM}, H = "
        f"{base.horizon}, moves = {base.moves}, {args.batch} trials x "
        f"{args.steps} samples"
    )
    print(f"{'row':36s} {'ms/trial-step':>14s} {'vs one-step (paired)':>21s}")
    steps = args.batch * args.steps
    with threadpool_limits(1):
        for est in args.estimators.split(","):
            cases = {
                f"{est}-Dual, horizon = 1": (f"{est}-Dual", base.with_(horizon=1)),
                f"{est}-Predictive, moves = 1": (
                    f"{est}-Predictive",
                    base.with_(moves=1),
                ),
                f"{est}-Predictive (4 moves)": (f"{est}-Predictive", base),
            }
            names = list(cases)
            times = interleaved_times(
                lambda name, cases=cases: unit_seconds(*cases[name], batch=args.batch),
                names,
                args.rounds,
                warm_up=lambda name, cases=cases: unit_seconds(*cases[name], batch=1),
            )
            one = names[0]
            for name in names:
                ms = 1e3 * statistics.median(times[name]) / steps
                ratio = ""
                if name != one:
                    ratio = f"{paired_ratio(times, name, one):.0f}x"
                print(f"{name:36s} {ms:14.2f} {ratio:>21s}", flush=True)


if __name__ == "__main__":
    main()
