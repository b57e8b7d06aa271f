"""The drop-in issue's second goal on random sampled mechanical plants, defaults only.

The goal: with defaults only, on plants it has never seen, UKF-Dual's
median cost is within 1.2x of the best classical row's, and it tracks
(median rms error at most 0.3 of the reference's rms). This draws
``--plants`` plants of the family of ``horizon_fraction.py``
(``draw_plants``; seed 6006 was drawn for this check and served no rule)
and runs UKF-Dual and the classical rows (RLS-CE, STR, MRAC, MFAC, GPC) on
every row's defaults. Per plant it prints the rule's H, the median rms
error over the reference's rms of UKF-Dual and of the best classical row
(diverged trials count as inf), which row that is, and UKF-Dual's median
cost over that row's (0 where every classical row diverged and UKF-Dual
did not: a plant it is within the goal on); then how many plants meet
each half of the goal.

    python docs/experiments/defaults_random.py [--seed 6006] [--plants 40]
        [--trials 50] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import dualadapt as da

sys.path.insert(0, os.path.dirname(__file__))
from horizon_fraction import draw_plants  # noqa: E402

CLASSICAL = ("RLS-CE", "STR", "MRAC", "MFAC", "GPC")
GOAL_RATIO, GOAL_TRACKING = 1.2, 0.3


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=6006)
    parser.add_argument("--plants", type=int, default=40)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    print("| plant | H | UKF-Dual | best classical | UKF-Dual / best (cost) |")
    print("|---|---|---|---|---|")
    within, tracks, count = [], [], 0
    for problem in draw_plants(args.plants, args.seed):
        scenario = da.Scenario.for_problem(problem)
        run = dict(trials=args.trials, seed=args.seed, jobs=args.jobs)
        run["chunk"] = max(1, args.trials // args.jobs)
        result = da.run_study(scenario, ["UKF-Dual", *CLASSICAL], **run)
        energy = float((scenario.reference()[:, :-1] ** 2).sum())
        median = {row: result.median_diverged_as_inf(row) for row in result.costs}
        best = min(CLASSICAL, key=lambda row: median[row])
        ratio = median["UKF-Dual"] / median[best]
        rms = {row: np.sqrt(median[row] / energy) for row in ("UKF-Dual", best)}
        count += 1
        within.append(ratio <= GOAL_RATIO)
        tracks.append(rms["UKF-Dual"] <= GOAL_TRACKING)
        print(
            f"| {problem.name} | {scenario.horizon} | {rms['UKF-Dual']:.3f} | "
            f"{best} {rms[best]:.3f} | {ratio:.2f} |",
            flush=True,
        )
    ratios_ok, tracking_ok = int(np.sum(within)), int(np.sum(tracks))
    both = int(np.sum(np.logical_and(within, tracks)))
    print(
        f"\n{count} plants of seed {args.seed}, {args.trials} trials: UKF-Dual within "
        f"{GOAL_RATIO}x of the best classical row's median cost on {ratios_ok}, "
        f"tracks (rms ratio <= {GOAL_TRACKING}) on {tracking_ok}, both on {both}."
    )


if __name__ == "__main__":
    main()
