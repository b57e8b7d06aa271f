"""The horizon rule's thresholds, checked on sampled mechanical plants drawn at random.

The horizon rule (``dualadapt.study.horizon.horizon_from_response``) takes
H = 1 where u_k moves y_{k+1} by at least a fraction (0.3) of the best gain
per sample, r_j / j, of the held-step response, and else H > 1. That
fraction was set on ten-trial runs of six plants (docs/reproduction.md,
"The horizon from the problem"), and with one threshold for both the
rule took the first j at which r_j / j reaches 0.3 as H; the reach, 0.2,
now sets H where H > 1. Here the question is asked of plants that no rule
had seen: ``--plants`` SISO relative-degree-2 plants, x'' + 2 zeta w_n x' +
w_n^2 f(x) = u with the position measured, drawn from the seed (6000, the
choice of the reach, and 6001, its check; ``gain_prior_small_gain.py``,
``lookahead_prior.py`` and ``one_step_defaults.py`` draw the same plants,
the last also from seeds 6002 to 6005, and ``defaults_random.py`` from
6006):

- f linear, a pendulum's sin, or a hardening spring x + c3 x^3, c3 in
  [1, 5];
- natural frequency w_n in [0.5, 4] rad/s (log-uniform), damping ratio in
  [0.05, 1.2], and 6 to 80 samples per natural period (log-uniform);
- a sine reference of amplitude 0.3 to 0.8 and period 1.5 to 4 natural
  periods, over three of its periods, clipped to 150 to 400 samples;
- u_max 2 to 6 times the static force the reference's peak needs; output
  noise sigma 0.5% to 2% of the amplitude; x0 = 0.

Each plant runs UKF-Dual on the fitted defaults that the rule would give at
H = 1, 2 and 3 and at the H of the rule with one threshold and of the
rule as it is (the rule's H replaced, everything that follows from it
kept: the scales read at S_H, the gain prior, the spread of z_0, the
regressor's past inputs), and RLS-CE on the defaults. It prints the
numbers the rule reads (r_j / j over its largest value, j = 1, 2, 3), both
rules' H, the median rms error over the reference's rms at each H
(diverged trials count as inf), and the H with the lowest median.

    python docs/experiments/horizon_fraction.py [--plants 40] [--trials 50]
        [--seed 6000] [--ratio-below R]
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys

import control as ct
import numpy as np

import dualadapt as da
from dualadapt.study.horizon import (
    DEFAULT_WINDOW,
    gain_per_sample,
    held_step_response,
    step_amplitude,
)

sys.path.insert(0, os.path.dirname(__file__))
from predictive_unseen import _position  # noqa: E402

SEED = 6000
HORIZONS = (1, 2, 3)
KINDS = ("linear", "pendulum", "hardening")
_defaults = importlib.import_module("dualadapt.study.defaults")


def _rhs(t, x, u, params):
    """x'' = (u - 2 zeta w_n x' - w_n^2 f(x)) for a unit mass."""
    x = np.asarray(x, float)
    u = np.asarray(u, float)
    pos, vel = x[..., 0], x[..., 1]
    wn, zeta, c3 = params["wn"], params["zeta"], params["c3"]
    kind = KINDS[int(params["kind"])]
    if kind == "pendulum":
        spring = np.sin(pos)
    elif kind == "hardening":
        spring = pos + c3 * pos**3
    else:
        spring = pos
    acc = u[..., 0] - 2.0 * zeta * wn * vel - wn**2 * spring
    return np.stack([vel, acc], axis=-1)


def plant(dt, wn=1.0, zeta=0.5, c3=0.0, kind=0, amp=0.5, period=10.0):
    sys = ct.nlsys(
        _rhs,
        _position,
        inputs=1,
        outputs=1,
        states=2,
        params={"wn": wn, "zeta": zeta, "c3": c3, "kind": kind},
    )
    return da.sampled_system(sys, dt, name="plant")


def reference(n_samples, dt, wn=1.0, zeta=0.5, c3=0.0, kind=0, amp=0.5, period=10.0):
    t = dt * np.arange(n_samples)
    return amp * np.sin(2.0 * np.pi * t / period)[None, :]


def draw_plants(count: int, seed: int = SEED) -> list[da.Problem]:
    """``count`` problems of the family above, from ``seed``."""
    rng = np.random.default_rng(seed)
    problems = []
    for index in range(count):
        kind = int(rng.integers(len(KINDS)))
        wn = float(np.exp(rng.uniform(np.log(0.5), np.log(4.0))))
        zeta = float(rng.uniform(0.05, 1.2))
        c3 = float(rng.uniform(1.0, 5.0)) if KINDS[kind] == "hardening" else 0.0
        per_period = float(np.exp(rng.uniform(np.log(6.0), np.log(80.0))))
        amp = float(rng.uniform(0.3, 0.8))
        periods = float(rng.uniform(1.5, 4.0))
        spring = np.sin(amp) if KINDS[kind] == "pendulum" else amp + c3 * amp**3
        static = wn**2 * spring
        u_max = float(rng.uniform(2.0, 6.0)) * static
        noise = float(rng.uniform(0.005, 0.02)) * amp
        t_n = 2.0 * np.pi / wn
        dt, period = t_n / per_period, periods * t_n
        n_steps = int(np.clip(round(3.0 * period / dt), 150, 400))
        problems.append(
            da.Problem(
                name=f"mech-{index}-{KINDS[kind]}",
                plant=plant,
                reference=reference,
                s=1,
                n=2,
                p=1,
                dt=dt,
                n_steps=n_steps,
                noise_var=noise**2,
                u_max=u_max,
                source="ours (docs/experiments/horizon_fraction.py)",
                x0=(0.0, 0.0),
                params=(
                    ("wn", wn),
                    ("zeta", zeta),
                    ("c3", c3),
                    ("kind", kind),
                    ("amp", amp),
                    ("period", period),
                ),
            )
        )
    return problems


def _y_range(problem: da.Problem) -> float:
    """The working range the fitted defaults read the step test in: twice
    the reference's half range."""
    _, half = _defaults._reference_range(problem, problem.dt)
    return 2.0 * float(np.max(half))


def per_sample_gains(problem: da.Problem) -> np.ndarray:
    """(r_j / j) / max_j (r_j / j), j = 1, 2, ...: the numbers the rule
    compares with its fraction, read in range as the fitted defaults read
    them."""
    a = step_amplitude(problem)
    S = held_step_response(problem, problem.dt, n_samples=DEFAULT_WINDOW, amplitude=a)
    per_sample = gain_per_sample(S, a, y_range=_y_range(problem))
    return per_sample / per_sample.max()


def one_threshold_horizon(problem: da.Problem) -> int:
    """The rule's H with one threshold, 0.3, for whether and how far to look
    ahead (``reach=fraction``), as it was before the reach."""
    return da.horizon_for_problem(problem, reach=0.3, y_range=_y_range(problem))


def scenario_at(problem: da.Problem, horizon: int) -> da.Scenario:
    """The fitted defaults as they would be had the rule returned ``horizon``."""
    original = _defaults.horizon_from_response
    _defaults.horizon_from_response = lambda S, a, **kw: horizon
    _defaults._fitted.cache_clear()
    try:
        return da.Scenario.for_problem(problem)
    finally:
        _defaults.horizon_from_response = original
        _defaults._fitted.cache_clear()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plants", type=int, default=40)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--ratio-below",
        type=float,
        default=float("inf"),
        help="run only the plants whose ratio is below this",
    )
    args = parser.parse_args(argv)
    columns = [f"H = {h}" for h in HORIZONS]
    print(
        "| plant | samples per period | r_1, r_2 / 2, r_3 / 3 | H (one threshold) | "
        "H (the rule) | "
        + " | ".join(columns)
        + " | at H (one threshold) | at H (the rule) | best H | RLS-CE |"
    )
    print("|---" * (len(columns) + 9) + "|")
    for problem in draw_plants(args.plants, args.seed):
        gains = per_sample_gains(problem)
        if not gains[0] < args.ratio_below:
            continue
        rule_h = da.Scenario.for_problem(problem).horizon
        single_h = one_threshold_horizon(problem)
        medians = {}
        for h in sorted({*HORIZONS, rule_h, single_h}):
            scenario = scenario_at(problem, h)
            result = da.run_study(
                scenario,
                ["UKF-Dual"],
                trials=args.trials,
                seed=args.seed,
                jobs=args.jobs,
                chunk=max(1, args.trials // args.jobs),
            )
            energy = float((scenario.reference()[:, :-1] ** 2).sum())
            medians[h] = math.sqrt(result.median_diverged_as_inf("UKF-Dual") / energy)
        classical = da.run_study(
            da.Scenario.for_problem(problem),
            ["RLS-CE"],
            trials=args.trials,
            seed=args.seed,
            jobs=args.jobs,
            chunk=max(1, args.trials // args.jobs),
        )
        rls = math.sqrt(classical.median_diverged_as_inf("RLS-CE") / energy)
        best = min(medians, key=medians.get)
        per_period = 2.0 * np.pi / dict(problem.params)["wn"] / problem.dt
        print(
            f"| {problem.name} | {per_period:.1f} | "
            + ", ".join(f"{g:.3f}" for g in gains[:3])
            + f" | {single_h} | {rule_h} | "
            + " | ".join(f"{medians[h]:.3f}" for h in HORIZONS)
            + f" | {medians[single_h]:.3f} | {medians[rule_h]:.3f}"
            + f" | {best} | {rls:.3f} |",
            flush=True,
        )
    print(
        f"\nMedian rms error / rms reference, {args.trials} trials of seed "
        f"{args.seed}; UKF-Dual at each H, RLS-CE at the rule's."
    )


if __name__ == "__main__":
    main()
