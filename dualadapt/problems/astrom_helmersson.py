"""Åström and Helmersson's integrator with an unknown gain.

K. J. Åström and A. Helmersson, "Dual control of an integrator with unknown
gain", Computers & Mathematics with Applications 12(6A), 1986, pp. 653-662;
also K. J. Åström and B. Wittenmark, *Adaptive Control*, 2nd ed.,
Addison-Wesley, 1995, Ch. 7. The problem statement::

    y(k+1) = y(k) + b u(k) + e(k+1),   e ~ N(0, sigma^2),
    b ~ N(b0, P0) unknown,             minimise E sum_k y(k)^2.

A classic small test of dual control: regulation to zero of an integrator
whose gain is learnt from the same data the controller generates, where
certainty-equivalence, cautious and dual laws differ.

In ``integrator-unknown-gain`` (``integrator_problem``) the gain is
fixed: the true b is the prior mean b0, and b0, P0 are recorded in the
problem's ``params`` as the prior of the Bayesian problem the source poses.
The one-weight rows of :mod:`dualadapt.study.registry` (Gain-CE,
Gain-Cautious, Gain-IDC-Dual) read them as their prior, b_hat = b0,
P = P0; the neural rows ignore them and use their own prior on the network
weights. ``integrator-random-gain`` (``random_gain_problem``) draws
b ~ N(b0, P0) per trial, the Bayesian problem itself.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from ..model.plants import AffinePlant, affine_plant
from ..study.problem import Problem

__all__ = [
    "INTEGRATOR",
    "PROBLEMS",
    "RANDOM_GAIN",
    "random_gain_plant",
    "random_gain_problem",
    "random_gain_x0",
    "integrator_G",
    "integrator_f",
    "integrator_plant",
    "integrator_problem",
    "integrator_reference",
]


def integrator_f(x: np.ndarray) -> np.ndarray:
    """f(x) = y(k) of the integrator, shape (..., 1) for x of shape (..., 1).

    Åström and Helmersson (Comput. Math. Appl. 12(6A), 1986), the problem
    statement y(k+1) = y(k) + b u(k) + e(k+1).

    Parameters
    ----------
    x : ndarray, shape (..., 1)
        Regressor x_k = y(k) (n = 1, p = 0).

    Returns
    -------
    ndarray, shape (..., 1)
    """
    return np.array(x, dtype=float)[..., -1:]  # A&H 1986: y(k+1) = y(k) + ...


def integrator_G(x: np.ndarray, b: float = 1.0) -> np.ndarray:
    """G(x) = b of the integrator, shape (..., 1, 1).

    Åström and Helmersson (1986), the problem statement: the gain b of u(k).

    Parameters
    ----------
    x : ndarray, shape (..., 1)
        Regressor x_k = y(k).
    b : float
        The gain.

    Returns
    -------
    ndarray, shape (..., 1, 1)
    """
    return np.full(np.shape(x)[:-1] + (1, 1), float(b))  # A&H 1986: ... + b u(k)


def integrator_plant(
    dt: float = 1.0, b0: float = 1.0, P0: float = 1.0, name: str = "plant"
) -> AffinePlant:
    """y(k+1) = y(k) + b u(k) + e(k+1) with b = b0, as an AffinePlant.

    Åström and Helmersson (Comput. Math. Appl. 12(6A), 1986), the problem
    statement; s = n = 1, p = 0.

    Parameters
    ----------
    dt : float
        Sampling period; the problem is stated per sample (dt = 1).
    b0 : float
        The gain b of the plant (the prior mean of the source).
    P0 : float
        Prior variance of b in the source (recorded, not used by the plant).
    name : str
        System name used by ``ct.interconnect``.

    Returns
    -------
    AffinePlant
        Inputs ``u[0]``, ``e[0]``, output ``y[0]``, state y(k).

    Examples
    --------
    >>> import numpy as np
    >>> from dualadapt.problems.astrom_helmersson import integrator_plant
    >>> plant = integrator_plant(b0=0.5)
    >>> plant.step(np.array([1.0]), np.array([2.0]), np.array([0.1]))
    array([2.1])
    """
    G = partial(integrator_G, b=float(b0))  # picklable, unlike a lambda
    return affine_plant(integrator_f, G, s=1, n=1, p=0, dt=dt, name=name)


def integrator_reference(
    n_samples: int, dt: float = 1.0, b0: float = 1.0, P0: float = 1.0
) -> np.ndarray:
    """y_d = 0 (regulation), shape (1, n_samples).

    Åström and Helmersson (1986) minimise E sum y(k)^2: the package's cost
    sum (y_d - y)^2 with y_d = 0.

    Parameters
    ----------
    n_samples : int
        Samples y_d(0) ... y_d(n_samples - 1).
    dt : float
        Sampling period (unused).
    b0, P0 : float
        The problem's parameters (unused: the reference is zero).

    Returns
    -------
    ndarray, shape (1, n_samples)
    """
    return np.zeros((1, n_samples))  # A&H 1986 loss E sum y^2


def integrator_problem(b0: float = 1.0, P0: float = 1.0) -> Problem:
    """The integrator with unknown gain, true gain b = b0.

    Parameters
    ----------
    b0 : float
        The plant's gain (the source's prior mean of b).
    P0 : float
        The source's prior variance of b (recorded in the problem).

    Returns
    -------
    Problem
        ``integrator-unknown-gain``: s = n = 1, p = 0, dt = 1, 50 samples,
        noise variance sigma^2 = 0.01, |u| <= 5, y(0) = 1.
    """
    return Problem(
        name="integrator-unknown-gain",
        plant=integrator_plant,
        reference=integrator_reference,
        s=1,
        n=1,
        p=0,
        dt=1.0,
        n_steps=50,
        noise_var=0.01,  # sigma = 0.1
        u_max=5.0,
        source=(
            "K. J. Åström and A. Helmersson, 'Dual control of an integrator "
            "with unknown gain', Computers & Mathematics with Applications "
            "12(6A), 1986, pp. 653-662, the problem statement (y(t+1) = y(t) "
            "+ b u(t) + e(t+1), loss E sum y^2); Åström and Wittenmark, "
            "Adaptive Control, 2nd ed., 1995, Ch. 7"
        ),
        x0=(1.0,),
        params=(("b0", float(b0)), ("P0", float(P0))),
        notes=(
            "sigma = 0.1 (variance 0.01) is ours (the source's examples not "
            "checked). The true gain is fixed per problem at b = b0 (one plant per "
            "problem); b ~ N(b0, P0) is the source's prior, recorded as the "
            "params b0 and P0; the one-weight rows (Gain-CE, Gain-Cautious, "
            "Gain-IDC-Dual) start from them (b_hat = b0, P = P0), the neural "
            "rows have their own prior on the network weights. "
            "P0 = 1 (prior std equal to the mean, b0 / sqrt(P0) = 1) is ours, "
            "a prior loose enough for caution and probing to matter. y(0) = 1 "
            "so that there is something to regulate; the cost includes the "
            "fixed y(0)^2 = 1. The source is unbounded: |u| <= 5 (five times "
            "the dead-beat input -y(0) / b0) is ours, as is the horizon of 50 "
            "samples."
        ),
    )


#: The integrator with b0 = 1, P0 = 1.
INTEGRATOR = integrator_problem()


def random_gain_plant(dt: float = 1.0, b0: float = 1.0, P0: float = 1.0, name="plant"):
    """y(k+1) = y(k) + b u(k) + e(k+1) with b a constant plant state.

    The gain is part of the state [y, b], so each Monte Carlo trial draws its
    own b from the prior through the problem's ``x0_draw``
    (:func:`random_gain_x0`). Åström and Helmersson (1986), the problem
    statement.

    Parameters
    ----------
    dt : float
        Nominal sampling period (the problem is stated per sample).
    b0, P0 : float
        The prior, used by :func:`random_gain_x0` (accepted here for the
        problem's parameters).
    name : str

    Returns
    -------
    ct.NonlinearIOSystem
        Discrete; inputs ``u[0]``, ``e[0]``; state ``[y, b]``; output ``y[0]``.
    """
    import control as ct

    def update(t, x, u, params):
        y, b = x[..., 0], x[..., 1]
        # A&H 1986: y(k+1) = y(k) + b u(k) + e(k+1); the gain stays
        return np.stack([y + b * u[..., 0] + u[..., 1], b], axis=-1)

    def output(t, x, u, params):
        return x[..., :1]

    return ct.nlsys(
        update,
        output,
        inputs=["u[0]", "e[0]"],
        outputs=["y[0]"],
        states=["y", "b"],
        dt=dt,
        name=name,
    )


def random_gain_x0(rng, b0: float = 1.0, P0: float = 1.0, y0: float = 1.0):
    """A trial's initial state [y(0), b] with b ~ N(b0, P0), the source's prior.

    Parameters
    ----------
    rng : numpy.random.Generator
        The trial's plant stream.
    b0, P0 : float
        Prior mean and variance of the gain.
    y0 : float
        y(0).

    Returns
    -------
    ndarray, shape (2,)
    """
    return np.array([y0, rng.normal(b0, np.sqrt(P0))])


def random_gain_problem(b0: float = 1.0, P0: float = 1.0) -> Problem:
    """The integrator with unknown gain, the gain drawn per trial from N(b0, P0).

    The Bayesian problem of Åström and Helmersson (1986): each trial's b is
    drawn from the prior the controllers assume, so certainty-equivalence,
    cautious and dual laws are compared on the problem the source poses.

    Parameters
    ----------
    b0, P0 : float
        Prior mean and variance of b.

    Returns
    -------
    Problem
        ``integrator-random-gain``: s = n = 1, p = 0, dt = 1, 50 samples,
        sigma = 0.1, |u| <= 5, y(0) = 1; no known-model row (b differs per
        trial and is a plant state).
    """
    draw = partial(random_gain_x0, b0=float(b0), P0=float(P0))
    return Problem(
        name="integrator-random-gain",
        plant=random_gain_plant,
        reference=integrator_reference,
        s=1,
        n=1,
        p=0,
        dt=1.0,
        n_steps=50,
        noise_var=0.01,
        u_max=5.0,
        source=INTEGRATOR.source,
        x0=(1.0, float(b0)),
        params=(("b0", float(b0)), ("P0", float(P0))),
        x0_draw=draw,
        notes=(
            "As integrator-unknown-gain, but b ~ N(b0, P0) per trial (a plant "
            "state drawn from the trial's plant stream): the Bayesian problem. "
            "The one-weight rows (Gain-CE, Gain-Cautious, Gain-IDC-Dual) start "
            "from the same prior."
        ),
    )


#: The Bayesian version, b ~ N(1, 1) per trial.
RANDOM_GAIN = random_gain_problem()

#: The entries this module adds to :data:`dualadapt.problems.PROBLEMS`.
PROBLEMS = (INTEGRATOR, RANDOM_GAIN)
