"""Two candidate causes of UKF-Dual's defaults losing to RLS-CE on second-order plants.

On three sampled second-order linear plants of ``defaults_unseen.py`` and
``defaults_fresh.py`` (H = 1) UKF-Dual's median cost is 1.2x to 1.7x
RLS-CE's; on the mass-spring-dampers there it is about half. These seven
diagnosis plants of our own (second-order linear, sampled with a
zero-order hold; seed 3000, used by no other study) keep the diagnosis
off the plants that check the defaults. Per plant: RLS-CE, UKF-Dual on its
defaults, with the gain prior flipped (b_0 = 0 -> 1, any other -> 0), and with a
residual of 2 + 2 hidden units instead of the problem's 6 + 5. Prints the
median rms error over the reference's rms (20 trials give no paired test:
differences of a few per cent are within the trials' spread).

The cause found later was the preset's spread of z_0, which
``initial_spread.py`` measures on these plants (seed 3000) and which the
fitted defaults now narrow wherever H = 1 (docs/reproduction.md).

    python docs/experiments/second_order_diagnosis.py [--trials 20] [--seed 3000]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import dualadapt as da

sys.path.insert(0, os.path.dirname(__file__))
from defaults_unseen import _problem, second_order, two_lags  # noqa: E402
from gain_prior import test_diagonal  # noqa: E402
from predictive_unseen import msd_plant  # noqa: E402

SEED = 3000
_SOURCE = "ours (docs/experiments/second_order_diagnosis.py)"


def ud_a(dt):
    return second_order(2.5, 0.25, 1.5, dt)


def ud_b(dt):
    return second_order(1.2, 0.4, 0.8, dt)


def ud_c(dt):
    return second_order(1.8, 0.15, 2.0, dt)


def od_a(dt):
    return two_lags(4.0, 1.0, 2.0, dt)


def od_b(dt):
    return two_lags(2.0, 0.5, 1.5, dt)


def msd_a(dt):
    return msd_plant(dt, m=1.0, c=1.0, k=2.0)


def msd_b(dt):
    return msd_plant(dt, m=0.5, c=0.6, k=2.0)


def sine_9s(n_samples, dt):
    return 0.6 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 9.0)[None, :]


def sine_12s(n_samples, dt):
    return 0.5 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 12.0)[None, :]


def sine_20s(n_samples, dt):
    return 0.8 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 20.0)[None, :]


def square50(n_samples, dt):
    k = np.arange(n_samples)
    return 0.8 * np.where((k // 25) % 2 == 0, 1.0, -1.0)[None, :]


def _diag(name, plant, reference, dt, n_steps, noise, u_max):
    return _problem(
        name,
        plant,
        reference,
        n=2,
        p=1,
        dt=dt,
        n_steps=n_steps,
        noise_std=noise,
        u_max=u_max,
        x0=(0.0, 0.0),
        source=_SOURCE,
    )


PLANTS = (
    _diag("ud-a", ud_a, sine_9s, 0.18, 300, 0.005, 3.0),
    _diag("od-a", od_a, square50, 0.3, 250, 0.01, 1.0),
    _diag("msd-a", msd_a, sine_12s, 0.25, 250, 0.005, 3.0),
    _diag("ud-b", ud_b, square50, 0.4, 250, 0.01, 2.0),
    _diag("msd-b", msd_b, sine_12s, 0.25, 250, 0.005, 1.5),
    _diag("ud-c", ud_c, sine_20s, 0.25, 300, 0.01, 1.0),
    _diag("od-b", od_b, sine_20s, 0.3, 250, 0.01, 1.5),
)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    columns = ("RLS-CE", "UKF-Dual", "b_0 flipped", "2 + 2 hidden")
    print("| plant | test's diagonal | b_0 | " + " | ".join(columns) + " |")
    print("|---|---|---|---|---|---|---|")
    for problem in PLANTS:
        base = da.Scenario.for_problem(problem)
        energy = float((base.reference()[:, :-1] ** 2).sum())

        def rms(scenario, row, energy=energy):
            res = da.run_study(
                scenario,
                controllers=[row],
                trials=args.trials,
                seed=args.seed,
                jobs=args.jobs,
            )
            return f"{np.sqrt(res.median_diverged_as_inf(row) / energy):.4f}"

        flipped = 0.0 if base.gain_prior else 1.0
        cells = [
            rms(base, "RLS-CE"),
            rms(base, "UKF-Dual"),
            rms(base.with_(gain_prior=flipped), "UKF-Dual"),
            rms(base.with_(hidden_f=2, hidden_g=2), "UKF-Dual"),
        ]
        print(
            f"| {problem.name} | {test_diagonal(base)} | {base.gain_prior:g} | "
            + " | ".join(cells)
            + " |",
            flush=True,
        )


if __name__ == "__main__":
    main()
