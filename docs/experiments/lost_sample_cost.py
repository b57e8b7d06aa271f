"""What lost samples cost the paper preset's controllers.

Median C over 40 trials of the paper preset (trial seeds as
``da.scenario_inputs``), with each sample lost at random with probability
0, 0.1 and 0.2 (loss pattern of trial i from ``default_rng([i, 1])``), for
the three UKF modes. docs/reproduction.md ("Lost samples and numerical
faults") quotes it; run at commit e89ab76 (a worktree on PYTHONPATH) it
gives the numbers of the earlier rule.

    python docs/experiments/lost_sample_cost.py [--trials 40]
"""

from __future__ import annotations

import argparse

import numpy as np

import dualadapt as da


def median_cost(mode: str, rate: float, trials: int) -> float:
    """Median C of UKF-``mode`` with a fraction ``rate`` of samples lost."""
    sc = da.PAPER.with_(mode=mode)
    plant, ctrl = sc.plant(), sc.controller()
    costs = []
    for seed in range(trials):
        z0, noise = da.scenario_inputs(sc, seed, 65)
        lost = np.random.default_rng([seed, 1]).random(sc.n_steps) < rate
        trial = da.run_closed_loop(plant, ctrl, sc.reference(), noise, z0, lost=lost)
        costs.append(float(trial.cost))
    return float(np.median(costs))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    args = ap.parse_args(argv)
    rates = (0.0, 0.1, 0.2)
    print("| mode | " + " | ".join(f"{r:.0%} lost" for r in rates) + " |")
    print("|---|" + "---|" * len(rates))
    for mode in ("dual", "cautious", "hce"):
        row = [median_cost(mode, r, args.trials) for r in rates]
        print(f"| UKF-{mode} | " + " | ".join(f"{c:.2f}" for c in row) + " |")


if __name__ == "__main__":
    main()
