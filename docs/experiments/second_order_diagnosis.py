"""Why RLS-CE beats UKF-Dual's defaults on second-order linear plants.

On the sampled second-order plants of ``defaults_unseen.py`` and
``defaults_fresh.py`` (H = 1) RLS-CE's median cost is 1.2x to 1.7x
UKF-Dual's. These seven diagnosis plants of our own (second-order linear,
sampled with a zero-order hold; seed 3000, used by no other study) keep the
diagnosis off the plants that check the defaults. Per plant: RLS-CE,
UKF-Dual on its defaults, with the gain prior b_0 flipped (0 <-> 1), and
with a residual of 2 + 2 hidden units instead of the problem's 6 + 5.
Prints the median rms error over the reference's rms.

    python docs/experiments/second_order_diagnosis.py [--trials 20]
"""

from __future__ import annotations

import argparse
import os
import sys

import control as ct
import numpy as np

import dualadapt as da
from dualadapt.study.defaults import normalised_gain_diagonal
from dualadapt.study.horizon import DEFAULT_WINDOW, held_step_response, step_amplitude

sys.path.insert(0, os.path.dirname(__file__))
from predictive_unseen import msd_plant  # noqa: E402

SEED = 3000


def _second_order(w, z, gain, dt):
    """gain w^2 / (s^2 + 2 z w s + w^2), sampled (ZOH)."""
    sys = ct.ss([[0, 1], [-(w**2), -2 * z * w]], [[0], [gain * w**2]], [[1, 0]], [[0]])
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def _two_lags(gain, t1, t2, dt):
    """gain / ((t1 s + 1)(t2 s + 1)), sampled (ZOH)."""
    sys = ct.tf2ss(ct.tf([gain], np.polymul([t1, 1], [t2, 1])))
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def ud_a(dt):
    return _second_order(2.5, 0.25, 1.5, dt)


def ud_b(dt):
    return _second_order(1.2, 0.4, 0.8, dt)


def ud_c(dt):
    return _second_order(1.8, 0.15, 2.0, dt)


def od_a(dt):
    return _two_lags(4.0, 1.0, 2.0, dt)


def od_b(dt):
    return _two_lags(2.0, 0.5, 1.5, dt)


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


def _problem(name, plant, reference, dt, n_steps, noise, u_max):
    return da.Problem(
        name=name,
        plant=plant,
        reference=reference,
        s=1,
        n=2,
        p=1,
        dt=dt,
        n_steps=n_steps,
        noise_var=noise**2,
        u_max=u_max,
        source="ours (docs/experiments/second_order_diagnosis.py)",
        x0=(0.0, 0.0),
    )


PLANTS = (
    _problem("ud-a", ud_a, sine_9s, 0.18, 300, 0.005, 3.0),
    _problem("od-a", od_a, square50, 0.3, 250, 0.01, 1.0),
    _problem("msd-a", msd_a, sine_12s, 0.25, 250, 0.005, 3.0),
    _problem("ud-b", ud_b, square50, 0.4, 250, 0.01, 2.0),
    _problem("msd-b", msd_b, sine_12s, 0.25, 250, 0.005, 1.5),
    _problem("ud-c", ud_c, sine_20s, 0.25, 300, 0.01, 1.0),
    _problem("od-b", od_b, sine_20s, 0.3, 250, 0.01, 1.5),
)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args(argv)
    columns = ("RLS-CE", "UKF-Dual", "b_0 flipped", "2 + 2 hidden")
    print("| plant | test's diagonal | b_0 | " + " | ".join(columns) + " |")
    print("|---|---|---|---|---|---|---|")
    for problem in PLANTS:
        base = da.Scenario.for_problem(problem)
        energy = float((base.reference()[:, :-1] ** 2).sum())
        S = held_step_response(
            problem,
            problem.dt,
            n_samples=DEFAULT_WINDOW,
            amplitude=step_amplitude(problem),
        )
        diag = normalised_gain_diagonal(base.scales, S[0])

        def rms(scenario, row, energy=energy):
            res = da.run_study(
                scenario, controllers=[row], trials=args.trials, seed=SEED
            )
            return f"{np.sqrt(res.median_diverged_as_inf(row) / energy):.4f}"

        cells = [
            rms(base, "RLS-CE"),
            rms(base, "UKF-Dual"),
            rms(base.with_(gain_prior=1.0 - base.gain_prior), "UKF-Dual"),
            rms(base.with_(hidden_f=2, hidden_g=2), "UKF-Dual"),
        ]
        print(
            f"| {problem.name} | {diag[0]:.3f} | {base.gain_prior:g} | "
            + " | ".join(cells)
            + " |",
            flush=True,
        )


if __name__ == "__main__":
    main()
