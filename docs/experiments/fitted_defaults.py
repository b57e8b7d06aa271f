"""The fitted defaults against the paper preset's numbers, problem by problem.

For each benchmark problem, runs the rows ``--rows`` on
``Scenario.for_problem(problem, fit=False)`` (the preset's Q2, P0, R and
z_0 spread on the plant's raw signals, the paper's MLPs, the one-step law)
and on ``Scenario.for_problem(problem)`` (signal scales, the horizon, the
ARX + MLP model: dualadapt.study.defaults), and prints the median cost of
each (diverged trials count as inf). docs/reproduction.md, "Defaults that
fit the problem", quotes it.

    python docs/experiments/fitted_defaults.py [--trials 20] [--seed 1000]
"""

from __future__ import annotations

import argparse

import dualadapt as da
from dualadapt.problems import PROBLEMS

SKIP = ("paper", "quadruple-tank-non-min-phase")  # the preset; H = 45 (costly)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--rows", default="UKF-Dual,EKF-Dual,RLS-CE")
    parser.add_argument(
        "--problems", default=",".join(p for p in PROBLEMS if p not in SKIP)
    )
    args = parser.parse_args(argv)
    rows = args.rows.split(",")
    print("| problem | H | " + " | ".join(rows) + " |")
    print("|---" * (len(rows) + 2) + "|")
    for name in args.problems.split(","):
        cells = {r: [] for r in rows}
        for fit in (False, True):
            sc = da.Scenario.for_problem(PROBLEMS[name], fit=fit)
            res = da.run_study(
                sc,
                rows,
                trials=args.trials,
                seed=args.seed,
                jobs=args.jobs,
                chunk=max(1, args.trials // args.jobs),
            )
            for r in rows:
                cells[r].append(f"{res.median_diverged_as_inf(r):.3g}")
        H = da.Scenario.for_problem(PROBLEMS[name]).horizon
        line = " | ".join(" -> ".join(cells[r]) for r in rows)
        print(f"| `{name}` | {H} | {line} |", flush=True)
    print(
        f"\nMedian C, preset numbers -> fitted defaults; {args.trials} trials, "
        f"seed {args.seed}."
    )


if __name__ == "__main__":
    main()
