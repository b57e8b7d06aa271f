"""Cost of the predictive dual law: its trial-step against IDC-dual's.

The issue's budget: a trial-step of the predictive dual row at its default
horizon costs at most 30x one of ``UKF-Dual`` on the paper preset (s = 2).
The default horizon there is :func:`~dualadapt.horizon_for_problem`'s
(1 on the paper plant, where the predictive rows are the probing rows),
so the script also times the predictive rows' controller at fixed
horizons (``--horizons``: the ARX + MLP model, the rollouts and the
Gauss-Newton iterations). Times one 50-trial unit of the native batched
path per row (one BLAS thread), the rows in alternating order each round, and reports
medians over ``--rounds`` and the median of the paired ratios to the
estimator's own dual row.

    python benchmarks/bench_predictive.py [--rounds 5] [--horizons 3,10]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
from functools import partial

from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt.study.registry import predictive_controller

sys.path.insert(0, os.path.dirname(__file__))
from bench_probing import (  # noqa: E402
    BATCH,
    interleaved_times,
    paired_ratio,
    unit_seconds,
)


def _fixed(scenario, estimator, horizon):
    return predictive_controller(scenario, estimator, horizon)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--horizons", default="3,10")
    parser.add_argument("--estimators", default="UKF,EKF,SRUKF")
    args = parser.parse_args(argv)
    steps = BATCH * da.PAPER.n_steps
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, one BLAS thread, paper preset, "
        f"default horizon {da.horizon_for_problem(da.PAPER.problem)}"
    )
    print(f"{'row':24s} {'us/trial-step':>14s} {'vs Dual (paired)':>17s}")
    with threadpool_limits(1):
        for est in args.estimators.split(","):
            dual = f"{est}-Dual"
            rows = [f"{est}-Predictive"]
            for h in args.horizons.split(","):
                name = f"{est}-Predictive-H{h}"
                if name not in da.controller_names():
                    factory = partial(_fixed, estimator=est.lower(), horizon=int(h))
                    da.register_controller(name, factory)
                rows.append(name)
            times = interleaved_times(unit_seconds, (dual, *rows), args.rounds)
            for name in (dual, *rows):
                us = 1e6 * statistics.median(times[name]) / steps
                ratio = ""
                if name != dual:
                    ratio = f"{paired_ratio(times, name, dual):.1f}x"
                print(f"{name:24s} {us:14.1f} {ratio:>17s}", flush=True)


if __name__ == "__main__":
    main()
