"""The non-minimum-phase tank: the predictive law with moves, against the rest.

The fitted defaults give a plant whose step response goes the wrong way
(the quadruple tank at P+) the predictive law with M = 4 moves along its
H = 45 samples and q2 = 1 per move (``dualadapt.study.problem_defaults``).
This runs, on the held-out trials of seed 0 (docs/benchmarks.md):

- **defaults**: ``EKF-Predictive`` and the classical rows, each on
  ``Scenario.for_problem`` (RLS-CE takes the same q2);
- **held input**: ``EKF-Predictive`` with ``moves=1`` (what the moves add);
- **one step**: the one-step dual rows with ``horizon=1``, at the fitted
  q2 = 1 and at q2 = 0.003 (the minimum-phase tank's, which the P+ tank
  had before);
- optionally (``--ukf``) ``UKF-Predictive`` on its defaults: its 45-step
  rollouts of 255 sigma points for 9 candidates cost about 4 minutes per
  trial on one core;
- optionally (``--settings FILE --tuned ROWS``) rows tuned by ``dualadapt
  tune`` (their settings file), e.g. MRAC tuned at budget 24 with
  Optuna's ten start-up trials (docs/benchmarks.md, "With Optuna's ten
  start-up trials", and its table at commit 5b5c751).

- optionally (``--also ROWS --also-trials N``) more rows on the defaults,
  on the first N trials (the UKF rows' cost), paired with
  ``EKF-Predictive`` on those trials.

``--out FILE.npz`` keeps every row's per-trial costs.

Prints each row's median cost C, its median rms error over the reference's
rms, its diverged trials, the median cost of doing nothing (u = 0, the
same noise), and the paired test of ``EKF-Predictive`` against each row.

    python docs/experiments/tank_moves.py [--trials 100] [--seed 0] [--ukf]
        [--settings FILE --tuned MRAC] [--also EKF-Dual,UKF-Dual --also-trials 20]
        [--out costs.npz]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.study.montecarlo import trial_seed
from dualadapt.study.simulate import trial_noise, trial_streams
from dualadapt.study.statistics import paired_comparison

PROBLEM = "quadruple-tank-non-min-phase"
ONE_STEP = ("UKF-Dual", "EKF-Dual", "UKF-Probing", "EKF-Probing")
CLASSICAL = ("RLS-CE", "MRAC", "STR", "GPC")


def doing_nothing(problem, scenario, trials, seed) -> np.ndarray:
    """C of u = 0 on the study's trials: y_k = e_k about the rest levels."""
    sizes = (problem.s, problem.n_steps, problem.noise_var)
    y_d = scenario.reference()[:, : problem.n_steps]
    costs = []
    for t in range(trials):
        e = trial_noise(trial_streams(trial_seed(seed, t))[0], *sizes)
        y = np.concatenate([np.zeros((problem.s, 1)), e[:, :-1]], axis=1)
        costs.append(float(((y_d - y) ** 2).sum()))
    return np.asarray(costs)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--ukf", action="store_true", help="also UKF-Predictive")
    parser.add_argument("--settings", help="a settings file of dualadapt tune")
    parser.add_argument("--tuned", default="", help="rows to run on --settings")
    parser.add_argument("--out", help="an .npz file for the per-trial costs")
    parser.add_argument("--also", default="", help="more rows on the defaults")
    parser.add_argument("--also-trials", type=int, help="their trials (first N)")
    args = parser.parse_args(argv)
    problem = PROBLEMS[PROBLEM]
    base = da.Scenario.for_problem(problem)
    print(
        f"fitted: H = {base.horizon}, moves = {base.moves}, q2 = {base.q2}, "
        f"{args.trials} trials, seed {args.seed}"
    )
    runs = [
        ("defaults", base, ["EKF-Predictive", *CLASSICAL]),
        ("held input (moves = 1)", base.with_(moves=1), ["EKF-Predictive"]),
        ("one step, q2 = 1", base.with_(horizon=1, moves=1), list(ONE_STEP)),
        (
            "one step, q2 = 0.003",
            base.with_(horizon=1, moves=1, q2=0.003),
            list(ONE_STEP),
        ),
    ]
    if args.ukf:
        runs.append(("defaults", base, ["UKF-Predictive"]))
    if args.settings and args.tuned:
        runs.append(("tuned", base, args.tuned.split(",")))
    also = args.also_trials or args.trials
    if args.also:
        runs.append((f"defaults, {also} trials", base, args.also.split(",")))
    nothing = doing_nothing(problem, base, args.trials, args.seed)
    energy = float((base.reference()[:, : problem.n_steps] ** 2).sum())
    print(
        f"u = 0: median C = {np.median(nothing):.4g} "
        f"(half: {np.median(nothing) / 2:.4g})\n"
    )
    costs, diverged = {}, {}
    print("| scenario | row | median C | rms error / rms reference | diverged | s |")
    print("|---|---|---|---|---|---|")
    for label, scenario, rows in runs:
        t0 = time.perf_counter()
        trials = also if label.endswith(" trials") else args.trials
        result = da.run_study(
            scenario,
            controllers=rows,
            trials=trials,
            seed=args.seed,
            jobs=args.jobs,
            chunk=max(1, trials // args.jobs),
            settings=args.settings if label == "tuned" else None,
        )
        seconds = time.perf_counter() - t0
        for r in rows:
            key = (label, r)
            costs[key] = np.asarray(result.costs[r], float)
            diverged[key] = np.asarray(result.diverged[r], bool)
            med = float(np.median(costs[key]))
            print(
                f"| {label} | {r} | {med:.4g} | {np.sqrt(med / energy):.3f} | "
                f"{int(diverged[key].sum())} | {seconds:.0f} |",
                flush=True,
            )
    ours = ("defaults", "EKF-Predictive")
    print("\nEKF-Predictive (defaults) paired against each row:\n")
    for key in costs:
        if key == ours:
            continue
        n = costs[key].size  # the first n trials (the --also rows: fewer)
        cmp = paired_comparison(
            costs[ours][:n],
            costs[key],
            diverged_a=diverged[ours][:n],
            diverged_b=diverged[key],
        )
        print(
            f"- {key[1]} ({key[0]}): lower in {100 * cmp['better']:.0f}% of trials, "
            f"Wilcoxon p = {cmp['p_value']:.2g} (n = {cmp['n']})"
        )
    below = float(np.mean(costs[ours] < nothing))
    print(f"- u = 0: lower in {100 * below:.0f}% of trials")
    if args.out:
        arrays = {f"{k[0]}|{k[1]}": v for k, v in costs.items()}
        arrays.update({f"diverged {k[0]}|{k[1]}": v for k, v in diverged.items()})
        np.savez(args.out, nothing=nothing, **arrays)


if __name__ == "__main__":
    main()
