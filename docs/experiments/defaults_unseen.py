"""UKF-Dual with defaults only, on six plants of our own outside the library.

When first written no default had been chosen on them; since then they
served in choosing the gain prior's threshold (gain_prior.py --unseen) and
the horizon rule's fraction (docs/reproduction.md), so they are no longer
an unseen check: defaults_fresh.py holds one. Six plants outside the
problem library, of the kinds the fitted defaults
(dualadapt.study.defaults) are built for: a first-order and a second-order
linear plant given as discrete ``ct.ss`` systems, a damped pendulum sampled
at 20 samples per period, mass-spring-dampers in metres and in millimetres,
and a two-input two-output pair of coupled tanks. Each runs UKF-Dual and
EKF-Dual beside the classical rows with every row's defaults, and prints
the median rms error over the reference's rms and UKF-Dual's median cost
over the best classical row's (the issue's goal: at most 0.3 and 1.2).
For the first-order plants it also prints a reference point: the rms
ratio of the exact model's one-step inverse clipped to u_max, without
noise, where the input bound and the one-sample delay, not the learning,
limit the tracking.

    python docs/experiments/defaults_unseen.py [--trials 20] [--seed 1000]
"""

from __future__ import annotations

import argparse
import os
import sys

import control as ct
import numpy as np

import dualadapt as da

sys.path.insert(0, os.path.dirname(__file__))
from predictive_unseen import MSD, MSD_STIFF, pend_plant  # noqa: E402

DUAL = ("UKF-Dual", "EKF-Dual")
CLASSICAL = ("RLS-CE", "STR", "MRAC", "MFAC", "GPC")


def square(n_samples, dt, period=60):
    k = np.arange(n_samples)
    return np.where((k // (period // 2)) % 2 == 0, 1.0, -1.0)[None, :]


def sine(n_samples, dt, period_s=12.0, amplitude=0.5):
    t = dt * np.arange(n_samples)
    return amplitude * np.sin(2 * np.pi * t / period_s)[None, :]


def sines2(n_samples, dt):
    t = dt * np.arange(n_samples)
    return np.stack(
        [1.5 * np.sin(2 * np.pi * t / 300), 1.0 * np.cos(2 * np.pi * t / 400)]
    )


def lag_plant(dt):
    """x+ = 0.92 x + 0.3 u, y = x: a first-order lag as a discrete ct.ss."""
    return ct.ss([[0.92]], [[0.3]], [[1.0]], [[0.0]], dt, name="plant")


def second_order(w, z, gain, dt):
    """gain w^2 / (s^2 + 2 z w s + w^2), sampled with a zero-order hold."""
    sys = ct.ss([[0, 1], [-(w**2), -2 * z * w]], [[0], [gain * w**2]], [[1, 0]], [[0]])
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def two_lags(gain, t1, t2, dt):
    """gain / ((t1 s + 1)(t2 s + 1)), sampled with a zero-order hold."""
    sys = ct.tf2ss(ct.tf([gain], np.polymul([t1, 1], [t2, 1])))
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def second_order_plant(dt):
    """omega = 1.5 rad/s, zeta = 0.5, static gain 2, sampled (ZOH): relative
    degree 2 in continuous time, a zero near -1 after sampling."""
    return second_order(1.5, 0.5, 2.0, dt)


def pendulum_plant(dt):
    return pend_plant(dt, m=1.0, l=1.0, b=0.5)


def _tanks(t, x, u, params):
    """Two coupled tanks: pump i fills tank i (70%) and tank j (30%)."""
    h = np.maximum(np.asarray(x, float), 0.0)
    u = np.asarray(u, float)
    a, A = 0.05, 1.0
    q1 = 0.7 * u[..., 0] + 0.3 * u[..., 1]
    q2 = 0.3 * u[..., 0] + 0.7 * u[..., 1]
    return np.stack(
        [
            (q1 - a * np.sqrt(2 * 9.81 * h[..., 0])) / A,
            (q2 - a * np.sqrt(2 * 9.81 * h[..., 1])) / A,
        ],
        axis=-1,
    )


#: the operating point: h = 5, with q = a sqrt(2 g h) = 0.495 in each tank
_H0, _Q0 = 5.0, 0.05 * np.sqrt(2 * 9.81 * 5.0)


def _levels(t, x, u, params):
    return np.asarray(x, float) - _H0  # deviation from the operating point


def _tanks_dev(t, x, u, params):
    return _tanks(t, x, np.asarray(u, float) + _Q0, params)


def tanks_plant(dt):
    sys = ct.nlsys(_tanks_dev, _levels, inputs=2, outputs=2, states=2)
    return da.sampled_system(sys, dt, name="plant")


def _problem(
    name,
    plant,
    reference,
    *,
    s=1,
    n=1,
    p=0,
    dt,
    n_steps,
    noise_std,
    u_max,
    x0,
    source="ours (docs/experiments/defaults_unseen.py)",
):
    """A Problem of ours, with the noise given by its standard deviation."""
    return da.Problem(
        name=name,
        plant=plant,
        reference=reference,
        s=s,
        n=n,
        p=p,
        dt=dt,
        n_steps=n_steps,
        noise_var=noise_std**2,
        u_max=u_max,
        source=source,
        x0=x0,
    )


PLANTS = (
    _problem(
        "lag-ss",
        lag_plant,
        square,
        dt=0.1,
        n_steps=240,
        noise_std=0.02,
        u_max=2.0,
        x0=(0.0,),
    ),
    _problem(
        "second-order-ss",
        second_order_plant,
        sine,
        n=2,
        p=1,
        dt=0.25,
        n_steps=240,
        noise_std=0.01,
        u_max=2.0,
        x0=(0.0, 0.0),
    ),
    _problem(
        "pendulum-1m",
        pendulum_plant,
        sine,
        n=2,
        p=1,
        dt=0.1,
        n_steps=300,
        noise_std=0.005,
        u_max=10.0,
        x0=(0.0, 0.0),
    ),
    MSD,
    MSD_STIFF,
    _problem(
        "coupled-tanks",
        tanks_plant,
        sines2,
        s=2,
        dt=5.0,
        n_steps=240,
        noise_std=0.02,
        u_max=0.4,
        x0=(_H0, _H0),
    ),
)


def clipped_inverse_floor(problem) -> float | None:
    """The rms ratio of u_k = clip((y_d,k+1 - c a x_k) / (c b), +-u_max) on a
    first-order discrete ct.ss plant, noise-free (None for other plants):
    the exact model's one-step inverse, as the study counts the cost."""
    plant = problem.make_plant(problem.dt)
    if not isinstance(plant, ct.StateSpace) or plant.nstates != 1:
        return None
    a, b, c = (float(M[0, 0]) for M in (plant.A, plant.B, plant.C))
    y_d = problem.make_reference(problem.n_steps + 1, problem.dt)[0]
    x, cost = float(problem.x0[0]), 0.0
    for k in range(problem.n_steps):
        cost += (y_d[k] - c * x) ** 2
        u = np.clip((y_d[k + 1] / c - a * x) / b, -problem.u_max, problem.u_max)
        x = a * x + b * u
    return float(np.sqrt(cost / np.sum(y_d[:-1] ** 2)))


def main(argv=None, plants=PLANTS, seed=1000, description=None) -> None:
    """The table for ``plants`` (default: this module's six) on ``seed``
    (the default of ``--seed``); ``description`` is the ``--help`` line."""
    parser = argparse.ArgumentParser(description=description or __doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=seed)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--plants", default=",".join(p.name for p in plants))
    args = parser.parse_args(argv)
    rows = [*DUAL, *CLASSICAL]
    print("| plant | H | " + " | ".join(rows) + " | UKF-Dual / best classical |")
    print("|---" * (len(rows) + 3) + "|")
    for problem in plants:
        if problem.name not in args.plants.split(","):
            continue
        scenario = da.Scenario.for_problem(problem)
        result = da.run_study(
            scenario,
            controllers=rows,
            trials=args.trials,
            seed=args.seed,
            jobs=args.jobs,
            chunk=max(1, args.trials // args.jobs),
        )
        energy = float((scenario.reference()[:, :-1] ** 2).sum())
        cells, medians = [], {}
        for r in rows:
            medians[r] = result.median_diverged_as_inf(r)
            n_div = int(np.sum(result.diverged[r]))
            cell = f"{np.sqrt(medians[r] / energy):.3f}"
            cells.append(cell + (f" ({n_div} div.)" if n_div else ""))
        best = min(medians[r] for r in CLASSICAL)
        ratio = medians["UKF-Dual"] / best
        print(
            f"| {problem.name} | {scenario.horizon} | "
            + " | ".join(cells)
            + f" | {ratio:.2f} |",
            flush=True,
        )
    print(
        f"\nMedian rms error / rms reference (diverged trials count as inf), "
        f"{args.trials} trials, seed {args.seed}; the last column is UKF-Dual's "
        "median cost over the best classical row's."
    )
    for problem in plants:
        floor = clipped_inverse_floor(problem)
        if floor is not None and problem.name in args.plants.split(","):
            print(f"{problem.name}: the clipped exact inverse's rms ratio {floor:.3f}")


if __name__ == "__main__":
    main()
