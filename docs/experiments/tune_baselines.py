"""How the baselines' defaults were chosen: a small grid on tuning seeds.

For each baseline (MRAC, STR, MFAC, NN-GD-CE) and each setting of its grid,
runs ``--trials`` trials of every benchmark problem but the
non-minimum-phase tank (where no one-step-ahead law tracks, see
docs/benchmarks.md) with ``--seed`` (default 1000: the reported studies use
seeds 0 and 1, so no reported trial is a tuning trial), and scores the
setting by the mean over problems of log(median C). Prints one Markdown
table per baseline, best first; docs/baselines.md quotes them.

    python docs/experiments/tune_baselines.py [--trials 20] [--seed 1000]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.study import registry

TUNING_PROBLEMS = [n for n in PROBLEMS if n != "quadruple-tank-non-min-phase"]


#: baseline (its registered name) -> grid of its constructor's keyword arguments
GRIDS = {
    "MRAC": {"gamma": [0.1, 0.5, 1.0], "alpha": [0.1, 1.0]},
    "STR": {"lam": [0.95, 0.99, 0.999]},
    "MFAC": {"rho": [0.3, 1.0], "lambda_": [0.1, 0.5, 2.0]},
    "NN-GD-CE": {"eta": [0.1, 0.3, 1.0], "mu": [0.1, 1.0]},
}


def settings(grid: dict):
    keys = list(grid)
    for values in itertools.product(*(grid[k] for k in keys)):
        yield dict(zip(keys, values, strict=True))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--baselines", default=",".join(GRIDS))
    args = parser.parse_args(argv)
    for base in args.baselines.split(","):
        rows = []
        for kw in settings(GRIDS[base]):
            name = f"{base}{kw}"
            registry.register_controller(
                name,
                lambda sc, kw=kw, base=base: registry.build_controller(base, sc, **kw),
                replace=True,
            )
            medians = {}
            for problem in TUNING_PROBLEMS:
                res = da.run_study(
                    PROBLEMS[problem],
                    [name],
                    trials=args.trials,
                    seed=args.seed,
                    jobs=args.jobs,
                )
                # the median over every trial whose cost is finite, runaways
                # past the output bound included (their costs are kept): a
                # setting that runs away must score badly, not lose its worst
                # trials from the statistics as the tables do
                cost = res.costs[name]
                medians[problem] = float(np.median(cost[np.isfinite(cost)]))
            score = float(np.mean(np.log([max(m, 1e-12) for m in medians.values()])))
            rows.append((score, kw, medians))
        rows.sort(key=lambda r: r[0])
        print(f"### {base}\n")
        print("| setting | score | " + " | ".join(TUNING_PROBLEMS) + " |")
        print("|---" * (len(TUNING_PROBLEMS) + 2) + "|")
        for score, kw, medians in rows:
            cells = " | ".join(f"{medians[p]:.3g}" for p in TUNING_PROBLEMS)
            print(f"| {kw} | {score:.3f} | {cells} |")
        print()


if __name__ == "__main__":
    main()
