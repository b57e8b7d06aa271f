"""The gain prior b_0 of the fitted defaults: 0 against 1, problem by problem.

For each problem, runs ``--rows`` on ``Scenario.for_problem(problem)`` with
``gain_prior`` 0 (the model's G~ starts at the networks' own) and 1 (the
nominal G0 = S_y S_u^-1, RLS-CE's initial gain), and prints the median cost
of each (diverged trials count as inf) and which of the two the defaults
took when it was made (1 where the horizon is 1; they now take the
measured gain where u_max caps s_u, ``one_step_defaults.py``). The
problems are the library's (but the paper's preset and the P+ tank, whose
horizon is 45) and, with
``--unseen``, the six plants of docs/experiments/defaults_unseen.py.
docs/reproduction.md, "Defaults that fit the problem", quotes it.

    python docs/experiments/gain_prior.py [--trials 20] [--seed 1000] [--unseen]
"""

from __future__ import annotations

import argparse
import os
import sys

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.study import held_step_response
from dualadapt.study.defaults import normalised_gain_diagonal

sys.path.insert(0, os.path.dirname(__file__))

SKIP = ("paper", "quadruple-tank-non-min-phase")  # the preset; H = 45 (costly)


def median(result, row) -> float:
    """The row's median cost, diverged trials counting as inf."""
    return result.median_diverged_as_inf(row)


def test_diagonal(scenario) -> str:
    """diag(S_y^-1 S_1 S_u): the step test's normalised one-step gain, the
    number the defaults' rule reads (dualadapt.study.defaults)."""
    S_1 = held_step_response(scenario.problem, scenario.dt, n_samples=1)[0]
    d = normalised_gain_diagonal(scenario.scales, S_1)
    return ", ".join(f"{v:.2f}" for v in d)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--rows", default="UKF-Dual,EKF-Dual,UKF-Probing,EKF-Probing")
    parser.add_argument("--unseen", action="store_true")
    args = parser.parse_args(argv)
    rows = args.rows.split(",")
    problems = [p for name, p in PROBLEMS.items() if name not in SKIP]
    if args.unseen:
        from defaults_unseen import PLANTS

        problems = list(PLANTS)
    print(
        "| problem | H | test's diagonal | default b_0 | "
        + " | ".join(rows)
        + " | RLS-CE |"
    )
    print("|---" * (len(rows) + 5) + "|")
    for problem in problems:
        base = da.Scenario.for_problem(problem)
        cells = {r: [] for r in rows}
        for b0 in (0.0, 1.0):
            res = da.run_study(
                base.with_(gain_prior=b0),
                [*rows, "RLS-CE"],
                trials=args.trials,
                seed=args.seed,
                jobs=args.jobs,
                chunk=max(1, args.trials // args.jobs),
            )
            for r in rows:
                cells[r].append(f"{median(res, r):.3g}")
        rls = median(res, "RLS-CE")
        line = " | ".join(" -> ".join(cells[r]) for r in rows)
        print(
            f"| `{problem.name}` | {base.horizon} | {test_diagonal(base)} | "
            f"{base.gain_prior:g} | {line} "
            f"| {rls:.3g} |",
            flush=True,
        )
    print(
        f"\nMedian C, gain_prior 0 -> 1; {args.trials} trials, seed {args.seed} "
        "(RLS-CE's B_0 is S_y S_u^-1 in both)."
    )


if __name__ == "__main__":
    main()
