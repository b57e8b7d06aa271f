"""The gain prior where u_max caps the input's scale: 0, the measured gain, or +-1.

Where H = 1 the fitted defaults start the model from G0 = b_0 S_y S_u^-1.
Until this check, b_0 was +-1 where the step test's normalised one-step
gain d (``normalised_gain_diagonal``) was at least 1/3 and 0 below, where
u_max caps s_u and B_0 = S_y S_u^-1 overstates the gain more than
threefold. On the random sampled mechanical plants of
``horizon_fraction.py`` this compares, on every plant where the rule's
H is 1, UKF-Dual's median cost over RLS-CE's for three rules of b_0:

- ``zero below``: +-1 where |d| >= 1/3, else 0 (the rule before);
- ``measured``: d itself on every plant (the defaults now on a SISO
  plant whose u_max caps s_u, after ``one_step_defaults.py --compare
  gain``; they round d to three significant digits, used unrounded here);
- ``measured below``: +-1 where |d| >= 1/3, else d (the defaults this
  script chose, kept on MIMO plants).

and prints the geometric mean of the ratios over the plants, the number
above 1.2 (the issue's goal) and the largest. Diverged trials count as inf;
a plant where RLS-CE's median is inf (every ratio 0) is left out of the
summary.
``--set earlier`` runs the same on the plants the defaults were checked on
before (each on its own study's seed): the library's pendulum, the
issue's pendulum at dt = 0.2 s (``pendulum_dt.py``) and the plants of
``defaults_unseen.py``, ``defaults_fresh.py`` and ``defaults_fresh_2.py``
whose H is 1 and which are SISO.

    python docs/experiments/gain_prior_small_gain.py [--seed 6000] [--plants 40]
        [--trials 50] [--jobs 2] [--set mechanical|earlier]

(``--seed`` and ``--plants`` draw the mechanical plants; ``--set earlier``
runs each plant on its own study's seed.)
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import dualadapt as da
from dualadapt.study import held_step_response
from dualadapt.study.defaults import GAIN_PRIOR_MATCH, normalised_gain_diagonal

sys.path.insert(0, os.path.dirname(__file__))
import defaults_fresh  # noqa: E402
import defaults_fresh_2  # noqa: E402
import defaults_unseen  # noqa: E402
import pendulum_dt  # noqa: E402
from horizon_fraction import SEED, draw_plants  # noqa: E402

RULES = ("zero below", "measured", "measured below")


def priors(d: float) -> dict:
    """b_0 under each rule, for a SISO plant's normalised one-step gain d."""
    sign = float(np.sign(d))
    above = abs(d) >= GAIN_PRIOR_MATCH
    return {
        "zero below": sign if above else 0.0,
        "measured": d,
        "measured below": sign if above else d,
    }


def earlier_plants() -> list:
    """(problem, seed) of the plants the defaults were checked on before."""
    from dualadapt.problems import PROBLEMS

    plants = [(PROBLEMS["pendulum"], 1000), (pendulum_dt.problem(0.2), 1000)]
    plants += [(p, 1000) for p in defaults_unseen.PLANTS]
    plants += [(p, defaults_fresh.SEED) for p in defaults_fresh.FRESH]
    plants += [(p, defaults_fresh_2.SEED) for p in defaults_fresh_2.FRESH_2]
    return [(p, seed) for p, seed in plants if p.s == 1]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--plants", type=int, default=40)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--set", choices=("mechanical", "earlier"), default="mechanical"
    )
    args = parser.parse_args(argv)
    if args.set == "mechanical":
        plants = [(p, args.seed) for p in draw_plants(args.plants, args.seed)]
    else:
        plants = earlier_plants()
    print("| plant | d | " + " | ".join(RULES) + " |")
    print("|---" * (len(RULES) + 2) + "|")
    ratios = []
    for problem, seed in plants:
        scenario = da.Scenario.for_problem(problem)
        if scenario.horizon != 1:
            continue
        S_1 = held_step_response(problem, problem.dt, n_samples=1)[0]
        d = float(normalised_gain_diagonal(scenario.scales, S_1)[0])
        run = dict(trials=args.trials, seed=seed, jobs=args.jobs)
        run["chunk"] = max(1, args.trials // args.jobs)
        rls = da.run_study(scenario, ["RLS-CE"], **run).median_diverged_as_inf("RLS-CE")
        row = []
        for b0 in priors(d).values():
            settings = {"UKF-Dual": {"scenario": {"gain_prior": b0}}}
            result = da.run_study(scenario, ["UKF-Dual"], settings=settings, **run)
            row.append(result.median_diverged_as_inf("UKF-Dual") / rls)
        if np.isfinite(rls):
            ratios.append(row)
        print(
            f"| {problem.name} | {d:.2f} | "
            + " | ".join(f"{r:.2f}" for r in row)
            + " |",
            flush=True,
        )
    r = np.array(ratios)
    print(
        "| geometric mean | | "
        + " | ".join(f"{g:.3f}" for g in np.exp(np.log(r).mean(axis=0)))
        + " |"
    )
    above = (r > 1.2).sum(axis=0)
    print("| above 1.2 | | " + " | ".join(str(int(n)) for n in above) + " |")
    print("| largest | | " + " | ".join(f"{m:.2f}" for m in r.max(axis=0)) + " |")
    seeds = f"seed {args.seed}" if args.set == "mechanical" else "each plant's seed"
    print(
        f"\nUKF-Dual's median cost over RLS-CE's, {args.trials} trials of {seeds}, "
        "on the plants where the rule's H is 1."
    )


if __name__ == "__main__":
    main()
