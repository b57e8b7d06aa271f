"""The one-step defaults' spread of z_0 and gain prior, on random mechanical plants.

Two of the fitted defaults where the horizon rule gives H = 1
(``dualadapt.study.defaults``) were revised on the random sampled
mechanical plants of ``horizon_fraction.py`` (``draw_plants``; seeds 6000
and 6001 served earlier rules, 6002 and 6003 were drawn for this one, and
6004 and 6005 checked the gain prior's revision):

- ``--compare spread``: z_0 from U(-0.2, 0.2), the preset's (the defaults
  before on every plant whose step test bends, ``step_nonlinearity``
  above 0.02: the pendulums and the hardening springs), against
  U(-0.05, 0.05), the defaults now on every plant at H = 1
  (``ONE_STEP_Z0_BOUND``); on the plants where they differ, H = 1 and an
  index above 0.02.
- ``--compare gain``: b_0 = +-1 (the defaults before, where the step test's
  normalised one-step gain d is at least 1/3) against b_0 = d, the gain
  the test measured (the defaults now on a SISO plant whose input scale
  u_max caps); on the plants where they differ, H = 1 and 1/3 <= |d| < 1.

Each prints, per plant, UKF-Dual's median cost over RLS-CE's under the
old setting and under the defaults (50 trials of the plant's seed;
diverged trials count as inf), and over the plants of the run the
geometric mean of the ratios, how many are above 1.2 (the drop-in issue's
goal) and the largest; a plant where RLS-CE's median is inf is printed
but left out of that summary. ``--set named`` runs the same on the SISO
plants the defaults were checked on before
(``gain_prior_small_gain.earlier_plants``, each on its own study's seed).

    python docs/experiments/one_step_defaults.py --compare spread|gain
        [--seeds 6000,6001,6002,6003] [--plants 40] [--trials 50]
        [--jobs 2] [--set mechanical|named]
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
from gain_prior_small_gain import earlier_plants  # noqa: E402
from horizon_fraction import draw_plants  # noqa: E402

PRESET_SPREAD = 0.2

#: The index at or below which the defaults before took the small spread.
OLD_TOLERANCE = 0.02


def _old_setting(compare: str, scenario: da.Scenario, problem: da.Problem):
    """The scenario changes that restore the old default, or None where the
    old and the new defaults agree on this plant."""
    if compare == "spread":
        if da.step_nonlinearity(problem) <= OLD_TOLERANCE:
            return None
        return {"z0_bound": PRESET_SPREAD}
    if scenario.s != 1:
        return None
    S_1 = held_step_response(problem, problem.dt, n_samples=1)[0]
    d = float(normalised_gain_diagonal(scenario.scales, S_1)[0])
    if not GAIN_PRIOR_MATCH <= abs(d) < 0.999:
        return None
    return {"gain_prior": float(np.sign(d))}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", choices=("spread", "gain"), required=True)
    parser.add_argument("--seeds", default="6000,6001,6002,6003")
    parser.add_argument("--plants", type=int, default=40)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--set", choices=("mechanical", "named"), default="mechanical")
    args = parser.parse_args(argv)
    if args.set == "mechanical":
        seeds = [int(s) for s in args.seeds.split(",")]
        plants = [(p, seed) for seed in seeds for p in draw_plants(args.plants, seed)]
    else:
        plants = earlier_plants()
    print("| seed | plant | old | defaults |")
    print("|---|---|---|---|")
    ratios = []
    for problem, seed in plants:
        scenario = da.Scenario.for_problem(problem)
        if scenario.horizon != 1:
            continue
        old = _old_setting(args.compare, scenario, problem)
        if old is None:
            continue
        run = dict(trials=args.trials, seed=seed, jobs=args.jobs)
        run["chunk"] = max(1, args.trials // args.jobs)
        rls = da.run_study(scenario, ["RLS-CE"], **run).median_diverged_as_inf("RLS-CE")
        row = []
        for settings in ({"UKF-Dual": {"scenario": old}}, None):
            result = da.run_study(scenario, ["UKF-Dual"], settings=settings, **run)
            row.append(result.median_diverged_as_inf("UKF-Dual") / rls)
        if np.isfinite(rls):
            ratios.append(row)
        print(f"| {seed} | {problem.name} | {row[0]:.3f} | {row[1]:.3f} |", flush=True)
    r = np.array(ratios)
    print(
        f"\n{len(r)} plants; geometric mean "
        + " / ".join(f"{g:.3f}" for g in np.exp(np.log(r).mean(axis=0)))
        + ", above 1.2: "
        + " / ".join(str(int(n)) for n in (r > 1.2).sum(axis=0))
        + ", largest "
        + " / ".join(f"{m:.2f}" for m in r.max(axis=0))
        + " (old / defaults)"
    )
    print(
        f"UKF-Dual's median cost over RLS-CE's, {args.trials} trials, "
        f"--compare {args.compare}, --set {args.set}."
    )


if __name__ == "__main__":
    main()
