"""The spread of z_0 on plants that the step test finds linear.

When this script chose it, the fitted defaults drew z_0 from U(-b, b) with
b = 0.05 where ``step_nonlinearity`` was at most 0.02, else the preset's
0.2; they now take b = ``ONE_STEP_Z0_BOUND`` (0.05) on every plant at
H = 1 (dualadapt/study/defaults.py, ``one_step_defaults.py``). This
script prints, per plant, the step test's index and the median cost of
``--rows`` at each spread of ``--spreads`` over RLS-CE's (diverged trials
count as inf), with RLS-CE's median rms error over the reference's rms.

``--set`` picks the plants: ``unseen`` (the six of defaults_unseen.py, seed
1000) and ``diagnosis`` (the seven of second_order_diagnosis.py, seed 3000),
on which the spread was chosen; ``fresh`` (defaults_fresh.py's seven, seed
2000), the check; ``library`` (the library's problems but the paper's
preset and the P+ tank, seed 1000).

    python docs/experiments/initial_spread.py --set unseen,diagnosis --trials 100
    python docs/experiments/initial_spread.py --set fresh --trials 100
    python docs/experiments/initial_spread.py --set library --trials 30 \\
        --rows UKF-Dual,EKF-Dual,UKF-Probing,EKF-Probing --spreads 0.2,0.05
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import numpy as np

import dualadapt as da
from dualadapt.problems import PROBLEMS

sys.path.insert(0, os.path.dirname(__file__))
import defaults_fresh  # noqa: E402
import defaults_unseen  # noqa: E402
import second_order_diagnosis  # noqa: E402

SKIP = ("paper", "quadruple-tank-non-min-phase")  # the preset; H = 45 (costly)


def plant_sets() -> dict:
    """Each set's problems and seed."""
    library = tuple(p for name, p in PROBLEMS.items() if name not in SKIP)
    return {
        "unseen": (defaults_unseen.PLANTS, 1000),
        "diagnosis": (second_order_diagnosis.PLANTS, second_order_diagnosis.SEED),
        "fresh": (defaults_fresh.FRESH, defaults_fresh.SEED),
        "library": (library, 1000),
    }


def median_at(base, row, spread, median) -> float:
    """``median`` of ``row`` with z_0 from U(-spread, spread): the scenario's
    field for the dual rows, the row's own setting for NN-GD-CE (which keeps
    its own spread, dualadapt.study.registry)."""
    if row == "NN-GD-CE":
        return median(base, row, settings={row: {"controller": {"z0_bound": spread}}})
    return median(base.with_(z0_bound=spread), row)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="unseen,diagnosis")
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--rows", default="UKF-Dual")
    parser.add_argument("--spreads", default="0.2,0.1,0.05,0.02")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    rows = args.rows.split(",")
    spreads = [float(v) for v in args.spreads.split(",")]
    sets = plant_sets()
    heads = [f"{r} {b:g}" for r in rows for b in spreads]
    print("| plant | index | fitted b | RLS-CE rms | " + " | ".join(heads) + " |")
    print("|---" * (len(heads) + 4) + "|")
    for name in args.set.split(","):
        problems, seed = sets[name]
        for problem in problems:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the horizon rule's notes
                base = da.Scenario.for_problem(problem)
                index = da.step_nonlinearity(problem)

            def median(scenario, row, seed=seed, settings=None):
                res = da.run_study(
                    scenario,
                    [row],
                    trials=args.trials,
                    seed=seed,
                    jobs=args.jobs,
                    settings=settings,
                )
                return res.median_diverged_as_inf(row)

            rls = median(base, "RLS-CE")
            energy = float((base.reference()[:, :-1] ** 2).sum())
            cells = [
                f"{median_at(base, row, b, median) / rls:.2f}"
                for row in rows
                for b in spreads
            ]
            print(
                f"| `{problem.name}` | {index:.2g} | {base.z0_bound:g} "
                f"| {np.sqrt(rls / energy):.3f} | " + " | ".join(cells) + " |",
                flush=True,
            )
    print(
        f"\nMedian C over RLS-CE's, {args.trials} trials; 'index' is "
        "step_nonlinearity, 'fitted b' the defaults' spread."
    )


if __name__ == "__main__":
    main()
