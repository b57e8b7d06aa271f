"""UKF-Dual with defaults only, on four more plants that no rule has seen.

``defaults_fresh.py``'s seven served as the check of the near-linear
spread of z_0 beside its choice (docs/reproduction.md), so they are no
longer unseen for it. These four were written down (and committed) before
any controller ran on them, with a seed (4000) that no other study uses: a
third-order lag, a hardening (Duffing) spring, a coupled linear MIMO pair,
and a first-order lag with a slow reference at coarse sampling. The same
table as ``defaults_unseen.py``: every row's defaults, the median rms error
over the reference's rms and UKF-Dual's median cost over the best
classical row's (the goal: at most 0.3 and 1.2).

    python docs/experiments/defaults_fresh_2.py [--trials 100] [--seed 4000]
"""

from __future__ import annotations

import os
import sys

import control as ct
import numpy as np

import dualadapt as da

sys.path.insert(0, os.path.dirname(__file__))
from defaults_unseen import _problem  # noqa: E402
from defaults_unseen import main as unseen_main  # noqa: E402
from predictive_unseen import _position  # noqa: E402

SEED = 4000
_SOURCE = "ours (docs/experiments/defaults_fresh_2.py)"


def third_order(dt):
    """2 / ((s + 1)(0.5 s + 1)(0.3 s + 1)), sampled with a zero-order hold."""
    den = np.polymul(np.polymul([1.0, 1.0], [0.5, 1.0]), [0.3, 1.0])
    sys = ct.tf2ss(ct.tf([2.0], den))
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def _duffing(t, x, u, params):
    """m x'' + c x' + k x + k3 x^3 = u (m = 1, c = 0.8, k = 2, k3 = 5)."""
    x = np.asarray(x, float)
    u = np.asarray(u, float)
    pos, vel = x[..., 0], x[..., 1]
    acc = u[..., 0] - 0.8 * vel - 2.0 * pos - 5.0 * pos**3
    return np.stack([vel, acc], axis=-1)


def duffing(dt):
    sys = ct.nlsys(_duffing, _position, inputs=1, outputs=1, states=2)
    return da.sampled_system(sys, dt, name="plant")


def coupled_pair(dt):
    """x+ = A x + B u, y = x: two coupled first-order channels (dt = 1)."""
    A = [[0.8, 0.1], [0.05, 0.7]]
    B = [[0.4, 0.1], [0.1, 0.5]]
    return ct.ss(A, B, np.eye(2), np.zeros((2, 2)), dt, name="plant")


def coarse_lag(dt):
    """2 / (3 s + 1), sampled with a zero-order hold."""
    sys = ct.ss([[-1 / 3]], [[2 / 3]], [[1.0]], [[0.0]])
    return ct.sample_system(sys, dt, method="zoh", name="plant")


def sine_15s(n_samples, dt):
    return 0.6 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 15.0)[None, :]


def sine_10s(n_samples, dt):
    return 0.4 * np.sin(2 * np.pi * dt * np.arange(n_samples) / 10.0)[None, :]


def sines_pair(n_samples, dt):
    t = dt * np.arange(n_samples)
    return np.stack(
        [0.8 * np.sin(2 * np.pi * t / 40), 0.5 * np.cos(2 * np.pi * t / 60)]
    )


def sine_60s(n_samples, dt):
    return np.sin(2 * np.pi * dt * np.arange(n_samples) / 60.0)[None, :]


def _fresh(name, plant, reference, **kw):
    return _problem(name, plant, reference, source=_SOURCE, **kw)


FRESH_2 = (
    _fresh(
        "third-order",
        third_order,
        sine_15s,
        n=3,
        p=2,
        dt=0.3,
        n_steps=250,
        noise_std=0.01,
        u_max=2.0,
        x0=(0.0, 0.0, 0.0),
    ),
    _fresh(
        "duffing",
        duffing,
        sine_10s,
        n=2,
        p=1,
        dt=0.2,
        n_steps=250,
        noise_std=0.005,
        u_max=4.0,
        x0=(0.0, 0.0),
    ),
    _fresh(
        "coupled-pair",
        coupled_pair,
        sines_pair,
        s=2,
        dt=1.0,
        n_steps=240,
        noise_std=0.01,
        u_max=2.0,
        x0=(0.0, 0.0),
    ),
    _fresh(
        "coarse-lag",
        coarse_lag,
        sine_60s,
        dt=2.0,
        n_steps=120,
        noise_std=0.02,
        u_max=2.0,
        x0=(0.0,),
    ),
)


def main(argv=None) -> None:
    unseen_main(argv, plants=FRESH_2, seed=SEED, description=__doc__.splitlines()[0])


if __name__ == "__main__":
    main()
