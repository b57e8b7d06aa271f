"""How Table I moves with what the paper leaves open, and why EKF-Cautious wins.

Writes the Markdown tables quoted in docs/reproduction.md:

1. the six Table I controllers under changes of the preset (square-wave
   frequency, input bound, Q2, the z_0 distribution);
2. cautious mode with the estimator and the law exchanged (UKF estimator
   with the linearised law and the reverse), and UKF variants, to locate
   the difference between UKF-Cautious and EKF-Cautious.

    python docs/experiments/table1_sensitivity.py [--trials 500] [--jobs 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import dualadapt as da
from dualadapt import study as mc

TABLE = [n for n in mc.CONTROLLERS if n != "Known-model"]


def _stats_row(label, cost):
    # over every finite cost: a runaway past the output bound keeps its cost
    # and weighs in here (the numbers quoted before the bound came in);
    # Diverged counts the numerical breakdowns only
    finite = cost[np.isfinite(cost)]
    return (
        f"| {label} | {np.median(finite):.2f} | {np.mean(finite):.2f} "
        f"| {np.var(finite, ddof=1):.3g} | {cost.size - finite.size} |"
    )


def sensitivity(trials, jobs):
    variants = {
        "preset (0.5 Hz, |u| <= 4, Q2 = 0.01 I, z0 ~ U(-0.2, 0.2))": {},
        "5 Hz square wave": {"problem": da.study.scenario.paper_problem(5.0)},
        "no input bound": {"u_max": None},
        "Q2 = 0.001 I": {"q2": 0.001},
        "Q2 = 0.1 I": {"q2": 0.1},
        "z0 ~ U(-0.05, 0.05)": {"z0_bound": 0.05},
        "z0 ~ U(-0.5, 0.5)": {"z0_bound": 0.5},
    }
    lines = []
    for label, changes in variants.items():
        t0 = time.perf_counter()
        res = mc.run_table1(
            trials, 0, jobs=jobs, controllers=TABLE, scenario=da.PAPER.with_(**changes)
        )
        lines += [
            "",
            f"**{label}** ({time.perf_counter() - t0:.0f} s)",
            "",
            "| Controller | Median | Mean | Variance | Diverged |",
            "|---|---|---|---|---|",
        ]
        lines += [_stats_row(n, res.costs[n]) for n in TABLE]
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True, eq=False)
class MixedEstimator:
    """Corrects the weights with one estimator, hands the law the other's terms."""

    correct_with: object
    law_from: object
    name = "mixed"

    def evaluate(self, z, P, x):
        own, P, repaired = self.correct_with.evaluate(z, P, x)
        other, _, _ = self.law_from.evaluate(z, P, x)
        return (own, other), P, repaired

    def correct(self, z, P, evaluation, u_prev, y):
        return self.correct_with.correct(z, P, evaluation[0], u_prev, y)

    def law_terms(self, evaluation, q4):
        return self.law_from.law_terms(evaluation[1], q4)


def _mixed_chunk(args):
    estimator, law_from, changes, trials = args
    from threadpoolctl import threadpool_limits

    sc = da.PAPER.with_(estimator=estimator, mode="cautious", **changes)
    core = sc.controller().core
    other = sc.with_(estimator=law_from).controller().core.estimator
    mixed = dataclasses.replace(core, estimator=MixedEstimator(core.estimator, other))
    ctrl = da.PolicyIOSystem(mixed, dt=sc.dt)
    streams = [mc.trial_streams(mc.trial_seed(0, t)) for t in trials]
    sizes = (sc.s, sc.n_steps, sc.noise_var)
    noise = np.array([mc.trial_noise(q, *sizes) for q, _ in streams])
    draws = [d for _, d in streams]
    with threadpool_limits(1), np.errstate(all="ignore"):
        return da.run_closed_loop(
            sc.plant(), ctrl, sc.reference(), noise, rng=draws
        ).cost


def cautious_study(trials, jobs):
    cases = {
        "UKF estimator, UT law (= UKF-Cautious)": ("ukf", "ukf", {}),
        "EKF estimator, linearised law (= EKF-Cautious)": ("ekf", "ekf", {}),
        "UKF estimator, linearised law": ("ukf", "ekf", {}),
        "EKF estimator, UT law": ("ekf", "ukf", {}),
        "UKF-Cautious with beta = 0": ("ukf", "ukf", {"beta": 0.0}),
        "UKF-Cautious with alpha = 1": ("ukf", "ukf", {"alpha": 1.0}),
        "EKF-Cautious with P0 = 0.5 I": ("ekf", "ekf", {"p0": 0.5}),
    }
    chunks = [list(range(i, min(i + 50, trials))) for i in range(0, trials, 50)]
    lines = [
        "",
        "| Cautious variant | Median | Mean | Variance | Diverged |",
        "|---|---|---|---|---|",
    ]
    with ProcessPoolExecutor(jobs) as pool:
        for label, (est, law, changes) in cases.items():
            parts = pool.map(_mixed_chunk, [(est, law, changes, c) for c in chunks])
            lines.append(_stats_row(label, np.concatenate(list(parts))))
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    print("## Sensitivity of Table I", sensitivity(args.trials, args.jobs), sep="\n")
    print("\n## Cautious mode: estimator and law exchanged")
    print(cautious_study(args.trials, args.jobs))


if __name__ == "__main__":
    main()
