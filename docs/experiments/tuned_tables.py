"""Every row tuned on the same budget, then reported on held-out seeds.

For each benchmark problem, ``da.tune`` gives every row of ``--rows`` the
same number of Optuna evaluations (``--budget``), each the median cost of
``--train-trials`` trials on the tuning seed (``TUNING_SEED`` unless
``--tuning-seed`` is given: no reported trial is a tuning trial), the
row's default first. The default and the ``--finalists`` best other
evaluations then run on ``--finalist-trials`` fresh trials of the tuning
seed (default twice ``--train-trials``), and the lowest median there
chooses (``--finalists 0``: the lowest training median, as before). The
chosen settings then run ``--trials`` trials on seed 0, with every row's
default beside it. Prints, per problem, the
held-out median of each row (tuned and default), the best tuned dual row
against the best tuned classical row (paired Wilcoxon test on the same
trials) and the tuning's wall time.

    python docs/experiments/tuned_tables.py [--budget 12] [--train-trials 10]
        [--trials 50] [--out tuned/] [--problems a,b] [--horizon-max H]
        [--tuning-seed S] [--finalists 2] [--finalist-trials N]

``--horizon-max`` caps the horizon that the rows looking ahead tune (their
``search_space``'s 1 .. H becomes 1 .. min(H, cap); the default H is still
the first evaluation, and Optuna warns that it lies outside the range).
``--no-default-rerun`` skips the held-out run of the tuned rows' defaults.
``--tuning-seed`` replicates the tuning on other training trials and
sampler draws (the held-out trials stay those of seed 0).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.study import TUNING_SEED, paired_comparison, search_space

DUAL = ("UKF-Dual", "EKF-Dual", "UKF-Probing", "EKF-Probing")
#: dual rows of the package that apply to some problems only (nothing to tune:
#: the one-weight gain rows take their prior from the problem)
DUAL_EXTRA = ("Gain-Probing", "Gain-IDC-Dual")
CLASSICAL = ("RLS-CE", "STR", "MRAC", "MFAC", "GPC")
SUITE = (
    "paper",
    "narendra-parthasarathy",
    "narendra-parthasarathy-mimo",
    "integrator-unknown-gain",
    "quadruple-tank-min-phase",
    "quadruple-tank-non-min-phase",
    "van-der-pol",
)


def capped_spaces(rows, scenario, horizon_max):
    """The rows' search spaces with the horizon capped; None: uncapped."""
    if horizon_max is None:
        return None
    spaces = {}
    for row in rows:
        space = search_space(row, scenario)
        spaces[row] = tuple(
            dataclasses.replace(t, high=horizon_max)
            if t.name == "horizon" and t.high > horizon_max
            else t
            for t in space
        )
    return spaces


def held_out(problem, rows, args, settings=None):
    """The rows on the held-out trials: ``args.trials`` of seed 0."""
    return da.run_study(
        problem,
        rows,
        trials=args.trials,
        seed=0,
        jobs=args.jobs,
        settings=settings,
        chunk=max(1, args.trials // args.jobs),
    )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=12)
    parser.add_argument("--train-trials", type=int, default=10)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("tuned"))
    parser.add_argument("--problems", default=",".join(SUITE))
    parser.add_argument("--rows", default=",".join(DUAL + CLASSICAL))
    parser.add_argument("--untuned", default="", help="rows run with defaults only")
    parser.add_argument("--horizon-max", type=int, default=None)
    parser.add_argument(
        "--tuning-seed",
        type=int,
        default=TUNING_SEED,
        help="root seed of the training trials and the sampler (a replicate "
        "of the tuning; never 0, the held-out seed)",
    )
    parser.add_argument("--finalists", type=int, default=da.study.FINALISTS)
    parser.add_argument("--finalist-trials", type=int, default=None)
    parser.add_argument(
        "--no-default-rerun",
        action="store_true",
        help="skip the held-out run of the tuned rows' defaults (printed as nan)",
    )
    args = parser.parse_args(argv)
    if args.tuning_seed == 0:
        parser.error("--tuning-seed must not be 0, the held-out trials' seed")
    rows = args.rows.split(",")
    untuned = [r for r in args.untuned.split(",") if r]
    for name in args.problems.split(","):
        problem = PROBLEMS[name]
        scenario = da.Scenario.for_problem(problem)
        applies = [r for r in rows if da.controller_applies(r, scenario)]
        tuned_rows = [r for r in applies if r not in untuned]
        start = time.perf_counter()
        tuning = da.tune(
            problem,
            tuned_rows,
            budget=args.budget,
            trials=args.train_trials,
            seed=args.tuning_seed,
            out=args.out / name,
            resume=(args.out / name).exists(),
            jobs=args.jobs,
            space=capped_spaces(tuned_rows, scenario, args.horizon_max),
            finalists=args.finalists,
            finalist_trials=args.finalist_trials,
        )
        tune_s = time.perf_counter() - start
        held = held_out(problem, applies, args, tuning.settings)
        # the rows left untuned run their default in ``held`` already
        plain = None if args.no_default_rerun else held_out(problem, tuned_rows, args)

        def median(res, r):
            return float("nan") if res is None else res.median_diverged_as_inf(r)

        fresh = tuning.config["finalist_trials"] if args.finalists else 0
        print(
            f"\n### `{name}`: tuned on {args.budget} x {args.train_trials} "
            f"trials of seed {args.tuning_seed}, finalists on {fresh} fresh "
            f"trials, {tune_s:.0f} s; held out: {args.trials} trials of seed 0\n"
        )
        print(
            "| row | tuned median | default median | setting | "
            "chosen evaluation (training, fresh median) |"
        )
        print("|---|---|---|---|---|")
        for r in applies:
            setting = tuning.settings.get(r, {})
            flat = {**setting.get("scenario", {}), **setting.get("controller", {})}
            text = (
                ", ".join(
                    f"{k} = {v:.3g}" if isinstance(v, float) else f"{k} = {v}"
                    for k, v in flat.items()
                )
                or "default"
            )
            if r in untuned:
                text = "not tuned"
            base = median(plain if r in tuned_rows else held, r)
            chose = ""
            if r in tuned_rows:
                k = tuning.chosen[r]
                picked = [f for f in tuning.finalists[r] if f["evaluation"] == k]
                chose = f"{k} ({tuning.best[r]:.4g}"
                chose += f", {picked[0]['fresh_median']:.4g})" if picked else ")"
            print(f"| {r} | {median(held, r):.4g} | {base:.4g} | {text} | {chose} |")
        dual = min(
            (r for r in applies if r in DUAL + DUAL_EXTRA),
            key=lambda r: median(held, r),
        )
        classical = min(
            (r for r in applies if r in CLASSICAL), key=lambda r: median(held, r)
        )
        cmp = paired_comparison(
            held.costs[dual],
            held.costs[classical],
            diverged_a=held.diverged[dual],
            diverged_b=held.diverged[classical],
        )
        print(
            f"\nbest dual {dual} ({median(held, dual):.4g}) against best classical "
            f"{classical} ({median(held, classical):.4g}): {cmp}",
            flush=True,
        )


if __name__ == "__main__":
    main()
