"""Narendra and Parthasarathy's neural identification and control plants.

K. S. Narendra and K. Parthasarathy, "Identification and control of
dynamical systems using neural networks", IEEE Transactions on Neural
Networks 1(1), 1990, pp. 4-27. Two of its plants, both input-affine with a
unit input gain, so that they are system (1) of the package exactly:

* Example 2, a second-order SISO plant (s = 1, n = 2, p = 0)::

      y(k+1) = y(k) y(k-1) (y(k) + 2.5) / (1 + y(k)^2 + y(k-1)^2) + u(k)

* the paper's two-input two-output identification example (s = 2, n = 1,
  p = 0)::

      y1(k+1) = y1(k) / (1 + y2(k)^2) + u1(k)
      y2(k+1) = y1(k) y2(k) / (1 + y2(k)^2) + u2(k)

The paper is noise-free and states no input bound; the noise, the bound and
the direct use of its sinusoids as the reference y_d are ours
(docs/benchmarks.md). The example number of the multivariable plant was not
checked against the paper: third-party reproductions call it Example 5.
"""

from __future__ import annotations

import numpy as np

from ..model.plants import AffinePlant, affine_plant
from ..study.problem import Problem

__all__ = [
    "NARENDRA_MIMO",
    "NARENDRA_SISO",
    "PERIOD",
    "PROBLEMS",
    "mimo_G",
    "mimo_f",
    "mimo_plant",
    "mimo_reference",
    "siso_G",
    "siso_f",
    "siso_plant",
    "siso_reference",
]

#: Period (samples) of the paper's sinusoids sin(2 pi k / 25).
PERIOD = 25

_SOURCE = (
    "K. S. Narendra and K. Parthasarathy, 'Identification and control of "
    "dynamical systems using neural networks', IEEE Trans. Neural Networks "
    "1(1), 1990, pp. 4-27"
)


def siso_f(x: np.ndarray) -> np.ndarray:
    """f(x) of Example 2, shape (..., 1) for x of shape (..., 2).

    Narendra and Parthasarathy (IEEE Trans. Neural Networks, 1990),
    Example 2: f = y(k) y(k-1) (y(k) + 2.5) / (1 + y(k)^2 + y(k-1)^2).

    Parameters
    ----------
    x : ndarray, shape (..., 2)
        Regressor x_k = [y(k-1), y(k)] (n = 2, p = 0, oldest first).

    Returns
    -------
    ndarray, shape (..., 1)

    Examples
    --------
    >>> import numpy as np
    >>> from dualadapt.problems.narendra_parthasarathy import siso_f
    >>> siso_f(np.array([1.0, 1.0]))  # 1 * 1 * 3.5 / 3
    array([1.16666667])
    """
    x = np.asarray(x, dtype=float)
    y_prev, y = x[..., 0], x[..., 1]  # y(k-1), y(k)
    f = y * y_prev * (y + 2.5) / (1.0 + y**2 + y_prev**2)  # Example 2
    return f[..., None]


def siso_G(x: np.ndarray) -> np.ndarray:
    """G(x) = 1 of Example 2 (the input enters additively), shape (..., 1, 1).

    Narendra and Parthasarathy (IEEE Trans. Neural Networks, 1990),
    Example 2: "... + u(k)".

    Parameters
    ----------
    x : ndarray, shape (..., 2)
        Regressor x_k = [y(k-1), y(k)].

    Returns
    -------
    ndarray, shape (..., 1, 1)
    """
    return np.ones(np.shape(x)[:-1] + (1, 1))  # Example 2: "+ u(k)"


def siso_plant(dt: float = 1.0, name: str = "plant") -> AffinePlant:
    """Example 2 of Narendra and Parthasarathy (1990) as an AffinePlant.

    y(k+1) = y(k) y(k-1) (y(k) + 2.5) / (1 + y(k)^2 + y(k-1)^2) + u(k)
    + e(k+1) (Example 2, with the package's noise input e); s = 1, n = 2,
    p = 0.

    Parameters
    ----------
    dt : float
        Sampling period; the plant is stated per sample (dt = 1), and dt
        only labels the time axis.
    name : str
        System name used by ``ct.interconnect``.

    Returns
    -------
    AffinePlant
        Inputs ``u[0]``, ``e[0]``, output ``y[0]``, state [y(k-1), y(k)].

    Examples
    --------
    >>> from dualadapt.problems.narendra_parthasarathy import siso_plant
    >>> plant = siso_plant()
    >>> plant.input_labels, plant.nstates
    (['u[0]', 'e[0]'], 2)
    """
    return affine_plant(siso_f, siso_G, s=1, n=2, p=0, dt=dt, name=name)


def siso_reference(n_samples: int, dt: float = 1.0) -> np.ndarray:
    """y_d(k) = sin(2 pi k / 25), shape (1, n_samples).

    The sinusoid of Narendra and Parthasarathy's Example 2 (its
    identification input) and of their control example on the same plant
    (the input of a reference model there); here it is y_d itself.

    Parameters
    ----------
    n_samples : int
        Samples y_d(0) ... y_d(n_samples - 1).
    dt : float
        Sampling period (unused: the reference is stated per sample).

    Returns
    -------
    ndarray, shape (1, n_samples)
    """
    k = np.arange(n_samples)
    return np.sin(2.0 * np.pi * k / PERIOD)[None, :]  # Example 2's sin(2 pi k / 25)


def mimo_f(x: np.ndarray) -> np.ndarray:
    """f(x) of the two-input two-output plant, shape (..., 2) for x (..., 2).

    Narendra and Parthasarathy (1990), multivariable identification example:
    f = [y1 / (1 + y2^2), y1 y2 / (1 + y2^2)].

    Parameters
    ----------
    x : ndarray, shape (..., 2)
        Regressor x_k = y(k) = [y1(k), y2(k)] (n = 1, p = 0).

    Returns
    -------
    ndarray, shape (..., 2)

    Examples
    --------
    >>> import numpy as np
    >>> from dualadapt.problems.narendra_parthasarathy import mimo_f
    >>> mimo_f(np.array([2.0, 1.0]))
    array([1., 1.])
    """
    x = np.asarray(x, dtype=float)
    y1, y2 = x[..., 0], x[..., 1]
    den = 1.0 + y2**2
    return np.stack([y1 / den, y1 * y2 / den], axis=-1)  # MIMO identification ex.


def mimo_G(x: np.ndarray) -> np.ndarray:
    """G(x) = I of the two-input two-output plant, shape (..., 2, 2).

    Narendra and Parthasarathy (1990), multivariable identification example:
    the inputs enter additively, "+ u1(k)", "+ u2(k)".

    Parameters
    ----------
    x : ndarray, shape (..., 2)
        Regressor x_k = y(k).

    Returns
    -------
    ndarray, shape (..., 2, 2)
    """
    return np.broadcast_to(np.eye(2), np.shape(x)[:-1] + (2, 2)).copy()


def mimo_plant(dt: float = 1.0, name: str = "plant") -> AffinePlant:
    """The two-input two-output plant of Narendra and Parthasarathy (1990).

    y1(k+1) = y1(k) / (1 + y2(k)^2) + u1(k) + e1(k+1),
    y2(k+1) = y1(k) y2(k) / (1 + y2(k)^2) + u2(k) + e2(k+1)
    (the paper's multivariable identification example, with the package's
    noise inputs e); s = 2, n = 1, p = 0, G = I.

    Parameters
    ----------
    dt : float
        Sampling period; the plant is stated per sample.
    name : str
        System name used by ``ct.interconnect``.

    Returns
    -------
    AffinePlant
        Inputs ``u[0], u[1], e[0], e[1]``, outputs ``y[0], y[1]``.
    """
    return affine_plant(mimo_f, mimo_G, s=2, n=1, p=0, dt=dt, name=name)


def mimo_reference(n_samples: int, dt: float = 1.0) -> np.ndarray:
    """y_d(k) = [sin(2 pi k / 25), cos(2 pi k / 25)], shape (2, n_samples).

    The sinusoids Narendra and Parthasarathy feed, as r(k), to the reference
    model of their multivariable control example; here they are y_d itself.

    Parameters
    ----------
    n_samples : int
        Samples y_d(0) ... y_d(n_samples - 1).
    dt : float
        Sampling period (unused: the reference is stated per sample).

    Returns
    -------
    ndarray, shape (2, n_samples)
    """
    phase = 2.0 * np.pi * np.arange(n_samples) / PERIOD
    return np.stack([np.sin(phase), np.cos(phase)])  # r(k) of the MIMO control ex.


#: Example 2, SISO: 250 samples (10 periods of the reference).
NARENDRA_SISO = Problem(
    name="narendra-parthasarathy",
    plant=siso_plant,
    reference=siso_reference,
    s=1,
    n=2,
    p=0,
    dt=1.0,
    n_steps=250,
    noise_var=0.01,
    u_max=5.0,
    # the MLPs alone: the ARX part slows EKF-Dual on this plant, whose f is
    # far from linear (docs/reproduction.md, "Defaults that fit the problem")
    settings=(("approximator", "mlp"),),
    source=f"{_SOURCE}; Example 2 (plant and the sinusoid sin(2 pi k / 25))",
    notes=(
        "The paper is noise-free: e(k) ~ N(0, 0.01) is ours, 1/50 of the "
        "reference's power 0.5 (std 0.1, SNR 17 dB), small enough to keep "
        "tracking meaningful and large enough for the estimators to matter. "
        "The paper feeds sin(2 pi k / 25) to a reference model in its "
        "control example; here it is y_d itself (one-step-ahead tracking). "
        "|u| <= 5 is ours: the input that tracks y_d exactly with the true "
        "f stays within 1.5, so 5 leaves room for the learning "
        "transient while stopping a bad early estimate from throwing y far "
        "out. The plant is stated per sample: dt = 1."
    ),
)

#: The multivariable plant, s = 2: 250 samples.
NARENDRA_MIMO = Problem(
    name="narendra-parthasarathy-mimo",
    plant=mimo_plant,
    reference=mimo_reference,
    s=2,
    n=1,
    p=0,
    dt=1.0,
    n_steps=250,
    noise_var=0.01,
    u_max=5.0,
    # the MLPs alone: the ARX part slows EKF-Dual on this plant, whose f is
    # far from linear (docs/reproduction.md, "Defaults that fit the problem")
    settings=(("approximator", "mlp"),),
    source=(
        f"{_SOURCE}; the two-input two-output identification example "
        "(example number not verified against the paper; third-party "
        "reproductions call it Example 5), reference sinusoids of its "
        "multivariable control example"
    ),
    notes=(
        "The paper is noise-free: e(k) ~ N(0, 0.01 I) is ours (std 0.1 on "
        "each output, 1/50 of each reference's power 0.5). y_d = [sin, cos]"
        "(2 pi k / 25) is the paper's r(k) used directly as the reference "
        "(the paper filters it through a linear reference model). |u_i| <= 5 "
        "is ours: exact tracking with the true f needs |u_1| <= 0.42 and "
        "|u_2| <= 1.21. The plant is stated per sample: dt = 1."
    ),
)

#: The entries this module adds to :data:`dualadapt.problems.PROBLEMS`.
PROBLEMS = (NARENDRA_SISO, NARENDRA_MIMO)
