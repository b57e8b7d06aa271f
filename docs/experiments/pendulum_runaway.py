"""A user's pendulum that spins off: the runaway of docs/reproduction.md.

A study file for ``dualadapt study`` (it defines ``study`` and
``controllers``): a damped pendulum, theta'' = -9.81 sin(theta) - 0.1
theta' + 5 u, sampled at 20 Hz, its angle as the output, |u| <= 4, the
reference a +-0.5 rad square wave of 0.25 Hz, 200 samples. Under the
certainty-equivalence rows it is pumped over the top and spins; the default
output bound, 20 (0.5 + 1) = 30 rad (about five turns), counts those trials
as diverged.

    dualadapt study docs/experiments/pendulum_runaway.py --trials 40 --jobs 2
    dualadapt study docs/experiments/pendulum_runaway.py --trials 40 --jobs 2 \\
        --y-bound none
"""

from __future__ import annotations

import control as ct
import numpy as np

import dualadapt as da


def pendulum_rhs(t, x, u, params):
    """theta'' = -9.81 sin(theta) - 0.1 theta' + 5 u, x = [theta, theta']."""
    return np.array([x[1], -9.81 * np.sin(x[0]) - 0.1 * x[1] + 5.0 * u[0]])


def pendulum_angle(t, x, u, params):
    """The output: the angle theta (rad), unwrapped."""
    return x[:1]


def pendulum_plant(dt):
    """The pendulum under a zero-order hold of period ``dt``."""
    system = ct.nlsys(
        pendulum_rhs, pendulum_angle, inputs=["u[0]"], outputs=["y[0]"], states=2
    )
    return da.sampled_system(system, dt)


def square_reference(n_samples, dt):
    """+-0.5 rad, a 0.25 Hz square wave, shape (1, n_samples)."""
    t = dt * np.arange(n_samples)
    return 0.5 * np.sign(np.sin(2 * np.pi * 0.25 * t))[None, :]


study = da.Problem(
    name="pendulum",
    plant=pendulum_plant,
    reference=square_reference,
    s=1,
    n=2,
    p=0,
    dt=0.05,
    n_steps=200,
    noise_var=1e-4,
    u_max=4.0,
    source="a user's pendulum (docs/experiments/pendulum_runaway.py)",
)
controllers = ["UKF-HCE", "EKF-HCE", "UKF-Dual", "RLS-CE"]
