"""The issue's first example with defaults only: a damped pendulum sampled at
dt = 0.05, 0.1 and 0.2 s.

A continuous pendulum (m = 1 kg, l = 1 m, b = 0.5 1/s: a period of 2 s, so
40, 20 and 10 samples per period), torque in and angle out, noise sigma
0.01 rad, |tau| <= 10 N m, tracking 0.7 sin(2 pi t / 12 s) (rms 0.5) for
30 s. UKF-Dual, RLS-CE and GPC on ``Scenario.for_problem`` (the fitted
defaults); prints the median rms error over the reference's rms (diverged
trials count as inf) and the number diverged.

    python docs/experiments/pendulum_dt.py [--trials 20] [--seed 1000]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import dualadapt as da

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


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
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
