"""UKF-Dual with defaults only, on seven fresh plants that no rule has seen.

``defaults_unseen.py``'s six plants served in choosing the gain prior's
threshold, and ``predictive_unseen.py``'s in checking the horizon rule, so
neither set is unseen any more. These seven were written down (and
committed) before any controller ran on them, with a seed (2000) that no
other study uses, of the kinds issue 24 names: first-order and
second-order linear plants, sampled mechanical systems and a MIMO pair of
tanks. The same table as ``defaults_unseen.py``: every row's defaults, the
median rms error over the reference's rms and UKF-Dual's median cost over
the best classical row's (the goal: at most 0.3 and 1.2).

    python docs/experiments/defaults_fresh.py [--trials 20] [--seed 2000]
"""

from __future__ import annotations

import os
import sys

import control as ct
import numpy as np

import dualadapt as da

sys.path.insert(0, os.path.dirname(__file__))
from defaults_unseen import _problem, second_order, square, two_lags  # noqa: E402
from defaults_unseen import main as unseen_main  # noqa: E402
from predictive_unseen import msd_plant, pend_plant  # noqa: E402

SEED = 2000


def square40(n_samples, dt):
    """+-1, switching every 20 samples."""
    return square(n_samples, dt, period=40)


def square60(n_samples, dt):
    """+-1, switching every 30 samples."""
    return square(n_samples, dt, period=60)


def sine_30s(n_samples, dt):
    return np.sin(2 * np.pi * dt * np.arange(n_samples) / 30.0)[None, :]


def sine_8s(n_samples, dt):
    return 0.5 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 8.0)[None, :]


def sine_10s(n_samples, dt):
    return 0.5 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 10.0)[None, :]


def sine_15s(n_samples, dt):
    return 0.4 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 15.0)[None, :]


def sines_tanks(n_samples, dt):
    t = dt * np.arange(n_samples)
    return np.stack(
        [1.0 * np.sin(2 * np.pi * t / 250), 0.7 * np.cos(2 * np.pi * t / 350)]
    )


def fast_lag(dt):
    """x+ = 0.6 x + 2 u: a fast first-order lag of high gain, discrete ct.ss."""
    return ct.ss([[0.6]], [[2.0]], [[1.0]], [[0.0]], dt, name="plant")


def slow_lag(dt):
    """3 / (8 s + 1), sampled with a zero-order hold."""
    sys = ct.ss([[-1 / 8]], [[3 / 8]], [[1.0]], [[0.0]])
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def overdamped(dt):
    """1.5 / ((s + 1)(4 s + 1)), sampled with a zero-order hold."""
    return two_lags(1.5, 1.0, 4.0, dt)


def underdamped(dt):
    """omega = 3 rad/s, zeta = 0.3, static gain 1, sampled (ZOH)."""
    return second_order(3.0, 0.3, 1.0, dt)


def cart(dt):
    """A 2 kg cart with viscous friction 1.5 N s/m: force in, position out
    (a mass-spring-damper without the spring)."""
    return msd_plant(dt, m=2.0, c=1.5, k=0.0)


def long_pendulum(dt):
    """A 2 m, 0.5 kg pendulum with friction 0.3 /s (omega = 2.2 rad/s)."""
    return pend_plant(dt, m=0.5, l=2.0, b=0.3)


#: two tanks of areas 1.5 and 0.8 m^2, outflow a sqrt(2 g h) with a = 0.04;
#: pump i fills tank i (80%) and tank j (20%); operating point h = 3 m
_AREA, _A, _H0 = np.array([1.5, 0.8]), 0.04, 3.0
_Q0 = _A * np.sqrt(2 * 9.81 * _H0)


def _tanks(t, x, u, params):
    h = np.maximum(np.asarray(x, float), 0.0)
    u = np.asarray(u, float) + _Q0
    q1 = 0.8 * u[..., 0] + 0.2 * u[..., 1]
    q2 = 0.2 * u[..., 0] + 0.8 * u[..., 1]
    out = _A * np.sqrt(2 * 9.81 * h)
    return np.stack([(q1 - out[..., 0]), (q2 - out[..., 1])], axis=-1) / _AREA


def _levels(t, x, u, params):
    return np.asarray(x, float) - _H0


def tanks(dt):
    sys = ct.nlsys(_tanks, _levels, inputs=2, outputs=2, states=2)
    return da.sampled_system(sys, dt, name="plant")


_SOURCE = "ours (docs/experiments/defaults_fresh.py)"


def _fresh(name, plant, reference, **kw):
    return _problem(name, plant, reference, source=_SOURCE, **kw)


FRESH = (
    _fresh(
        "fast-lag",
        fast_lag,
        square40,
        dt=0.1,
        n_steps=240,
        noise_std=0.02,
        u_max=1.5,
        x0=(0.0,),
    ),
    _fresh(
        "slow-lag",
        slow_lag,
        square60,
        dt=1.0,
        n_steps=240,
        noise_std=0.01,
        u_max=1.0,
        x0=(0.0,),
    ),
    _fresh(
        "overdamped",
        overdamped,
        sine_30s,
        n=2,
        p=1,
        dt=0.5,
        n_steps=240,
        noise_std=0.01,
        u_max=3.0,
        x0=(0.0, 0.0),
    ),
    _fresh(
        "underdamped",
        underdamped,
        sine_8s,
        n=2,
        p=1,
        dt=0.15,
        n_steps=300,
        noise_std=0.005,
        u_max=3.0,
        x0=(0.0, 0.0),
    ),
    _fresh(
        "cart",
        cart,
        sine_10s,
        n=2,
        p=1,
        dt=0.1,
        n_steps=300,
        noise_std=0.002,
        u_max=10.0,
        x0=(0.0, 0.0),
    ),
    _fresh(
        "pendulum-2m",
        long_pendulum,
        sine_15s,
        n=2,
        p=1,
        dt=0.2,
        n_steps=300,
        noise_std=0.005,
        u_max=8.0,
        x0=(0.0, 0.0),
    ),
    _fresh(
        "tanks-80-20",
        tanks,
        sines_tanks,
        s=2,
        dt=4.0,
        n_steps=240,
        noise_std=0.02,
        u_max=0.3,
        x0=(_H0, _H0),
    ),
)


def main(argv=None) -> None:
    unseen_main(argv, plants=FRESH, seed=SEED, description=__doc__.splitlines()[0])


if __name__ == "__main__":
    main()
