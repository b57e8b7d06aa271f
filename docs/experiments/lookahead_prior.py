"""The weights' prior P0 = p0 I of the fitted defaults, at H = 1 and H > 1.

The fitted defaults put the networks on normalised signals, with s_u read
off the held-step response at the rule's H (``problem_scales``). Where H = 1
one normalised unit of input moves the outputs by about one in one sample;
where H > 1 by about one over H samples and by much less in the one sample
the model predicts. This script runs UKF-Dual on the fitted defaults with
P0 = p0 I for each p0 of ``--p0`` (a settings row, so every other default
is the rule's), and RLS-CE beside it, and prints per plant the rule's H,
the step test's normalised one-step gain d (the smallest diagonal entry in
size), whether u_max caps the input's scale s_u (on every input),
RLS-CE's and UKF-Dual's median rms error over the reference's rms at
each p0 (diverged trials count as inf; their number in brackets), and
at the end, per group of plants (H = 1, H > 1), how often each p0 beat the
preset's p0 = 1 and the geometric mean of its ratio to it.

``--set`` picks the plants: ``random`` the sampled mechanical plants of
``horizon_fraction.py`` drawn from ``--seed`` (6000 chose
``LOOKAHEAD_P0``, 6001 checked it), ``named`` the plants of
``defaults_unseen.py``, ``defaults_fresh.py`` and ``defaults_fresh_2.py``,
van der Pol and the issue's pendulum at dt = 0.05 and 0.1 s (seed 1000).
``--only-lookahead`` skips the plants whose H is 1.

    python docs/experiments/lookahead_prior.py --set random --seed 6000 \\
        --trials 40 --p0 0.03,0.1,0.3,1
    python docs/experiments/lookahead_prior.py --set random --seed 6001 \\
        --trials 40 --p0 0.1,0.3,1 --only-lookahead
    python docs/experiments/lookahead_prior.py --set named --trials 50 \\
        --p0 0.1,0.3,1 --only-lookahead
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys

import numpy as np

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.study.defaults import capped_inputs, normalised_gain_diagonal
from dualadapt.study.horizon import DEFAULT_WINDOW, held_step_response, step_amplitude

sys.path.insert(0, os.path.dirname(__file__))
import horizon_fraction  # noqa: E402
import pendulum_dt  # noqa: E402

NAMED_SEED = 1000


def named_plants() -> list[da.Problem]:
    plants = []
    for module, attr in (
        ("defaults_unseen", "PLANTS"),
        ("defaults_fresh", "FRESH"),
        ("defaults_fresh_2", "FRESH_2"),
    ):
        plants += list(getattr(importlib.import_module(module), attr))
    return [*plants, PROBLEMS["van-der-pol"], *map(pendulum_dt.problem, (0.05, 0.1))]


def one_step_gain(problem: da.Problem, scenario: da.Scenario) -> float:
    """d: the step test's one-step gain in normalised units (smallest in size)."""
    a = step_amplitude(problem)
    S = held_step_response(problem, problem.dt, n_samples=DEFAULT_WINDOW, amplitude=a)
    return float(np.min(np.abs(normalised_gain_diagonal(scenario.scales, S[0]))))


def rms(result, row, energy) -> tuple[str, float]:
    n_div = int(result.diverged[row].sum())
    value = math.sqrt(result.median_diverged_as_inf(row) / energy)
    return f"{value:.3f}" + (f"({n_div})" if n_div else ""), value


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=("random", "named"), default="random")
    parser.add_argument("--seed", type=int, default=horizon_fraction.SEED)
    parser.add_argument("--plants", type=int, default=40)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--p0", default="0.1,0.3,1")
    parser.add_argument("--only-lookahead", action="store_true")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    p0s = [float(v) for v in args.p0.split(",")]
    if args.set == "random":
        plants, seed = horizon_fraction.draw_plants(args.plants, args.seed), args.seed
    else:
        plants, seed = named_plants(), NAMED_SEED
    run = dict(trials=args.trials, seed=seed, jobs=args.jobs)
    run["chunk"] = max(1, args.trials // args.jobs)
    head = "| plant | H | d | s_u capped | RLS-CE | "
    print(head + " | ".join(f"p0 = {v:g}" for v in p0s) + " |")
    print("|---" * (len(p0s) + 5) + "|")
    groups = {"H = 1": [], "H > 1": []}
    for problem in plants:
        scenario = da.Scenario.for_problem(problem)
        H = scenario.horizon or 1
        if args.only_lookahead and H == 1:
            continue
        energy = float(np.sum(scenario.reference()[:, :-1] ** 2))
        rls = da.run_study(scenario, ["RLS-CE"], **run)
        cells, values = [rms(rls, "RLS-CE", energy)[0]], {}
        for v in p0s:
            settings = {"UKF-Dual": {"scenario": {"p0": v}}}
            res = da.run_study(scenario, ["UKF-Dual"], settings=settings, **run)
            text, values[v] = rms(res, "UKF-Dual", energy)
            cells.append(text)
        groups["H = 1" if H == 1 else "H > 1"].append(values)
        d = one_step_gain(problem, scenario)
        capped = capped_inputs(scenario.scales, problem.u_max).all()
        capped = "yes" if capped else "no"
        row = (
            f"| {problem.name} | {H} | {d:.3f} | {capped} | " + " | ".join(cells) + " |"
        )
        print(row, flush=True)
    if 1.0 not in p0s:
        return
    print()
    for name, rows in groups.items():
        for v in (v for v in p0s if v != 1.0):
            ratio = np.array([r[v] / r[1.0] for r in rows])
            if ratio.size:
                geomean = np.exp(np.mean(np.log(ratio)))
                print(
                    f"{name}, p0 = {v:g} against 1: lower on {int(np.sum(ratio < 1))}"
                    f" of {ratio.size}, geometric mean {geomean:.3f},"
                    f" largest {ratio.max():.3f}"
                )


if __name__ == "__main__":
    main()
