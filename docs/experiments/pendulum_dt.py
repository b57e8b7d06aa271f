"""The issue's first example with defaults only: a damped pendulum sampled at
dt = 0.05, 0.1 and 0.2 s.

A continuous pendulum (m = 1 kg, l = 1 m, b = 0.5 1/s: a period of 2 s, so
40, 20 and 10 samples per period), torque in and angle out, noise sigma
0.01 rad, |tau| <= 10 N m, tracking 0.7 sin(2 pi t / 12 s) (rms 0.5) for
30 s. UKF-Dual, RLS-CE and GPC on ``Scenario.for_problem`` (the fitted
defaults); prints the median rms error over the reference's rms (diverged
trials count as inf) and the number diverged.

``--trajectories N`` prints instead, for UKF-Dual at dt = 0.05 s and each
of the first N trials of the seed, the first sample at which |theta|
passes pi (over the top) and the first sample from which the input stays
at +-u_max until then (how the runaways start); ``--p0`` replaces the
defaults' P0 there (1: the preset's, before the defaults took 0.3 where
H > 1).

    python docs/experiments/pendulum_dt.py [--trials 20] [--seed 1000]
    python docs/experiments/pendulum_dt.py --trajectories 12 [--p0 1]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import dualadapt as da
from dualadapt.study.montecarlo import trial_seed

sys.path.insert(0, os.path.dirname(__file__))
from defaults_unseen import pendulum_plant  # noqa: E402

ROWS = ("UKF-Dual", "RLS-CE", "GPC")


def reference(n_samples, dt):
    t = dt * np.arange(n_samples)
    return 0.7 * np.sin(2 * np.pi * t / 12.0)[None, :]


def problem(dt: float) -> da.Problem:
    return da.Problem(
        name=f"pendulum-dt-{dt:g}",
        plant=pendulum_plant,
        reference=reference,
        s=1,
        n=2,
        p=1,
        dt=dt,
        n_steps=int(round(30 / dt)),
        noise_var=0.01**2,
        u_max=10.0,
        source="ours (docs/experiments/pendulum_dt.py)",
        x0=(0.0, 0.0),
    )


def runaway_starts(count: int, seed: int, dt: float = 0.05, p0=None) -> None:
    """Per trial of UKF-Dual: where |theta| passes pi, and since when u sat."""
    changes = {} if p0 is None else {"p0": p0}
    scenario = da.Scenario.for_problem(problem(dt), **changes)
    print(f"UKF-Dual at dt = {dt:g} s, H = {scenario.horizon}, p0 = {scenario.p0:g}")
    for t in range(count):
        trial = da.simulate(scenario, seed=trial_seed(seed, t))
        y, u = trial.y[0], trial.u[0]
        over = np.flatnonzero(np.abs(y) > np.pi)
        if not over.size:
            print(f"trial {t}: stays within +-pi")
            continue
        k = int(over[0])
        free = np.flatnonzero(np.abs(u[:k]) < 0.999 * scenario.u_max)
        sat_from = int(free[-1]) + 1 if free.size else 0
        sign = "+" if u[k - 1] > 0 else "-"
        print(
            f"trial {t}: |theta| > pi from sample {k}; u at {sign}u_max from "
            f"sample {sat_from} on (theta there {y[sat_from]:+.2f} rad, "
            f"reference {trial.y_d[0, sat_from]:+.2f})"
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--trajectories", type=int, default=0)
    parser.add_argument("--p0", type=float, default=None)
    args = parser.parse_args(argv)
    if args.trajectories:
        runaway_starts(args.trajectories, args.seed, p0=args.p0)
        return
    print("| dt (s) | H | " + " | ".join(ROWS) + " |")
    print("|---" * (len(ROWS) + 2) + "|")
    for dt in (0.05, 0.1, 0.2):
        sc = da.Scenario.for_problem(problem(dt))
        res = da.run_study(
            sc,
            list(ROWS),
            trials=args.trials,
            seed=args.seed,
            jobs=args.jobs,
            chunk=max(1, args.trials // args.jobs),
        )
        energy = float(np.sum(sc.reference()[:, :-1] ** 2))
        cells = []
        for r in ROWS:
            n_div = int(res.diverged[r].sum())
            cell = f"{np.sqrt(res.median_diverged_as_inf(r) / energy):.3f}"
            cells.append(cell + (f" ({n_div} div.)" if n_div else ""))
        print(f"| {dt:g} | {sc.horizon} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
