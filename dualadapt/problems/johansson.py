"""Johansson's quadruple-tank process, minimum and non-minimum phase.

K. H. Johansson, "The quadruple-tank process: a multivariable laboratory
process with an adjustable zero", IEEE Transactions on Control Systems
Technology 8(3), 2000, pp. 456-465. Four tanks, two pumps; the levels h_i
(cm) obey the mass balances with Bernoulli outflows of eq. (1)::

    dh1/dt = -a1/A1 sqrt(2 g h1) + a3/A1 sqrt(2 g h3) + gamma1 k1/A1 v1
    dh2/dt = -a2/A2 sqrt(2 g h2) + a4/A2 sqrt(2 g h4) + gamma2 k2/A2 v2
    dh3/dt = -a3/A3 sqrt(2 g h3) + (1 - gamma2) k2/A3 v2
    dh4/dt = -a4/A4 sqrt(2 g h4) + (1 - gamma1) k1/A4 v1

With gamma1 + gamma2 > 1 (operating point P-) the linearised plant is
minimum phase; with gamma1 + gamma2 < 1 (P+) it has a multivariable zero in
the right half-plane. The problems here are the continuous equations as a
``ct.nlsys`` sampled with a zero-order hold (:func:`~dualadapt.sampled_system`),
in deviation variables u = v - v0 (V) and y = (h1 - h1*, h2 - h2*) (cm)
around the model's own equilibrium h* at v0 (``equilibrium_levels``),
which differs from the published levels by up to 0.17 cm
(docs/benchmarks.md).
"""

from __future__ import annotations

from typing import NamedTuple

import control as ct
import numpy as np

from .._validation import parameter_error
from ..model.sampled import SampledSystem, sampled_system
from ..model.signals import filtered_square_wave
from ..study.problem import Problem

__all__ = [
    "AREAS",
    "GRAVITY",
    "KC",
    "OPERATING_POINTS",
    "OUTLETS",
    "OperatingPoint",
    "PROBLEMS",
    "QUADRUPLE_TANK_MIN_PHASE",
    "QUADRUPLE_TANK_NON_MIN_PHASE",
    "equilibrium_levels",
    "linear_time_constants",
    "quadruple_tank",
    "quadruple_tank_plant",
    "quadruple_tank_reference",
    "tank_output",
    "tank_rhs",
]

#: Tank cross-sections A1..A4 (cm^2), Johansson (2000), parameter table.
AREAS = (28.0, 32.0, 28.0, 32.0)
#: Outlet cross-sections a1..a4 (cm^2), same table.
OUTLETS = (0.071, 0.057, 0.071, 0.057)
#: Level-sensor gain k_c (V/cm), same table; the outputs here are in cm.
KC = 0.50
#: Gravitational acceleration g (cm/s^2), same table.
GRAVITY = 981.0


class OperatingPoint(NamedTuple):
    """One of Johansson's published operating points.

    Attributes
    ----------
    levels : tuple of float, length 4
        Published levels (h1, h2, h3, h4) in cm.
    voltages : tuple of float, length 2
        Pump voltages (v1, v2) in V.
    pump_gains : tuple of float, length 2
        (k1, k2) in cm^3 / (V s).
    valves : tuple of float, length 2
        Flow splits (gamma1, gamma2).
    time_constants : tuple of float, length 4
        Published T1..T4 (s) of the linearised model,
        T_i = A_i / a_i sqrt(2 h_i / g).
    """

    levels: tuple
    voltages: tuple
    pump_gains: tuple
    valves: tuple
    time_constants: tuple


#: Johansson (2000), table of the operating points P- and P+.
OPERATING_POINTS = {
    "min-phase": OperatingPoint(  # P-
        levels=(12.4, 12.7, 1.8, 1.4),
        voltages=(3.00, 3.00),
        pump_gains=(3.33, 3.35),
        valves=(0.70, 0.60),
        time_constants=(62.0, 90.0, 23.0, 30.0),
    ),
    "non-min-phase": OperatingPoint(  # P+
        levels=(12.6, 13.0, 4.8, 4.9),
        voltages=(3.15, 3.15),
        pump_gains=(3.14, 3.29),
        valves=(0.43, 0.34),
        time_constants=(63.0, 91.0, 39.0, 56.0),
    ),
}

_SOURCE = (
    "K. H. Johansson, 'The quadruple-tank process: a multivariable "
    "laboratory process with an adjustable zero', IEEE Trans. Control "
    "Systems Technology 8(3), 2000, pp. 456-465; eq. (1) and the parameter "
    "tables, operating point "
)


def _operating_point(phase: str, owner: str) -> OperatingPoint:
    if phase not in OPERATING_POINTS:
        raise parameter_error(
            "phase", owner, f"be one of {list(OPERATING_POINTS)}", phase
        )
    return OPERATING_POINTS[phase]


def equilibrium_levels(phase: str = "min-phase") -> np.ndarray:
    """The levels at which eq. (1) rests with v = v0, in closed form.

    Setting the derivatives of eq. (1) to zero: the upper tanks drain what
    their pump sends them, a3 sqrt(2 g h3) = (1 - gamma2) k2 v2 and
    a4 sqrt(2 g h4) = (1 - gamma1) k1 v1, and the lower tanks what both
    sources send, a1 sqrt(2 g h1) = gamma1 k1 v1 + (1 - gamma2) k2 v2,
    a2 sqrt(2 g h2) = gamma2 k2 v2 + (1 - gamma1) k1 v1.

    Parameters
    ----------
    phase : {"min-phase", "non-min-phase"}
        The operating point P- or P+.

    Returns
    -------
    ndarray, shape (4,)
        h1*, h2*, h3*, h4* in cm.

    Examples
    --------
    >>> from dualadapt.problems.johansson import equilibrium_levels
    >>> equilibrium_levels("min-phase").round(2)
    array([12.26, 12.78,  1.63,  1.41])
    """
    op = _operating_point(phase, "equilibrium_levels")
    (k1, k2), (g1, g2), (v1, v2) = op.pump_gains, op.valves, op.voltages
    inflow = np.array(  # the steady outflow of each tank, cm^3/s
        [
            g1 * k1 * v1 + (1.0 - g2) * k2 * v2,
            g2 * k2 * v2 + (1.0 - g1) * k1 * v1,
            (1.0 - g2) * k2 * v2,
            (1.0 - g1) * k1 * v1,
        ]
    )
    return (inflow / np.asarray(OUTLETS)) ** 2 / (2.0 * GRAVITY)  # eq. (1) = 0


def linear_time_constants(levels) -> np.ndarray:
    """T_i = A_i / a_i sqrt(2 h_i / g) of the model linearised at ``levels``.

    The time constants of Johansson's linearised model (the one that follows
    eq. (1)).

    Parameters
    ----------
    levels : array_like, shape (4,)
        h1..h4 (cm).

    Returns
    -------
    ndarray, shape (4,)
        T1..T4 (s).
    """
    h = np.asarray(levels, dtype=float)
    ratio = np.asarray(AREAS) / np.asarray(OUTLETS)
    return ratio * np.sqrt(2.0 * h / GRAVITY)  # T_i of the linearised eq. (1)


def tank_rhs(t, x, u, params) -> np.ndarray:
    """dh/dt of eq. (1), broadcasting over leading batch axes.

    Johansson (IEEE Trans. Control Syst. Technol. 8(3), 2000), eq. (1).

    Parameters
    ----------
    t : float
        Time (unused: the process is time-invariant).
    x : ndarray, shape (..., 4)
        Absolute levels h1..h4 (cm); clipped at 0 inside the square roots.
    u : ndarray, shape (..., 2)
        Pump-voltage deviations u = v - v0 (V).
    params : dict
        ``gamma``, ``k``, ``v0`` (pairs), as :func:`quadruple_tank` sets.

    Returns
    -------
    ndarray, shape (..., 4)
        dh1/dt .. dh4/dt (cm/s).
    """
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    (g1, g2), (k1, k2), (v01, v02) = params["gamma"], params["k"], params["v0"]
    h = np.maximum(x, 0.0)  # an empty tank has no outflow
    q = [a * np.sqrt(2.0 * GRAVITY * h[..., i]) for i, a in enumerate(OUTLETS)]
    v1, v2 = v01 + u[..., 0], v02 + u[..., 1]
    A1, A2, A3, A4 = AREAS
    return np.stack(
        [
            (-q[0] + q[2] + g1 * k1 * v1) / A1,  # eq. (1), dh1/dt
            (-q[1] + q[3] + g2 * k2 * v2) / A2,  # eq. (1), dh2/dt
            (-q[2] + (1.0 - g2) * k2 * v2) / A3,  # eq. (1), dh3/dt
            (-q[3] + (1.0 - g1) * k1 * v1) / A4,  # eq. (1), dh4/dt
        ],
        axis=-1,
    )


def tank_output(t, x, u, params) -> np.ndarray:
    """y = (h1 - h1*, h2 - h2*) in cm, broadcasting over leading batch axes.

    Johansson (IEEE Trans. Control Syst. Technol., 2000) measures the lower
    levels h1, h2 (as k_c h_i in V; here in cm, as deviations from the rest
    levels h* of :func:`equilibrium_levels`).

    Parameters
    ----------
    t : float
        Time (unused).
    x : ndarray, shape (..., 4)
        Absolute levels h1..h4 (cm).
    u : ndarray, shape (..., 2)
        Inputs (unused: no direct feedthrough).
    params : dict
        ``h_op``: the operating levels h* (4 values).

    Returns
    -------
    ndarray, shape (..., 2)
    """
    x = np.asarray(x, dtype=float)
    return x[..., :2] - np.asarray(params["h_op"][:2])  # lower tanks measured


def quadruple_tank(phase: str = "min-phase", name: str = "tank"):
    """The continuous quadruple-tank process, eq. (1), as a ``ct.nlsys``.

    Johansson (IEEE Trans. Control Syst. Technol. 8(3), 2000), eq. (1) with
    the published parameters of the operating point ``phase``.

    Parameters
    ----------
    phase : {"min-phase", "non-min-phase"}
        Johansson's operating point P- or P+ (pump gains, valve splits and
        nominal voltages).
    name : str
        System name.

    Returns
    -------
    ct.NonlinearIOSystem
        Continuous (dt = 0); states ``h[0..3]`` (absolute levels, cm),
        inputs ``u[0], u[1]`` (V, deviations from v0), outputs ``y[0],
        y[1]`` (cm, deviations of h1, h2 from :func:`equilibrium_levels`).
    """
    op = _operating_point(phase, "quadruple_tank")
    params = {
        "gamma": tuple(op.valves),
        "k": tuple(op.pump_gains),
        "v0": tuple(op.voltages),
        "h_op": tuple(float(h) for h in equilibrium_levels(phase)),
    }
    return ct.nlsys(
        tank_rhs,
        tank_output,
        inputs=["u[0]", "u[1]"],
        outputs=["y[0]", "y[1]"],
        states=[f"h[{i}]" for i in range(4)],
        params=params,
        name=name,
    )


def quadruple_tank_plant(
    dt: float = 2.0, phase: str = "min-phase", name: str = "plant"
) -> SampledSystem:
    """The quadruple tank under a zero-order hold: a discrete I/O system.

    :func:`quadruple_tank` (eq. (1) of Johansson, 2000) sampled with
    :func:`~dualadapt.sampled_system`.

    Parameters
    ----------
    dt : float
        Sampling period (s).
    phase : {"min-phase", "non-min-phase"}
        Operating point P- or P+.
    name : str
        System name used by ``ct.interconnect``.

    Returns
    -------
    SampledSystem
        Inputs ``u[0], u[1]`` (V), outputs ``y[0], y[1]`` (cm), state the
        four absolute levels; start it at :func:`equilibrium_levels`.

    Examples
    --------
    >>> import numpy as np
    >>> from dualadapt.problems.johansson import (
    ...     equilibrium_levels, quadruple_tank_plant)
    >>> plant = quadruple_tank_plant()
    >>> h = equilibrium_levels()
    >>> bool(np.allclose(plant.updfcn(0.0, h, np.zeros(2), {}), h))
    True
    """
    return sampled_system(quadruple_tank(phase), dt, name=name)


def quadruple_tank_reference(
    n_samples: int, dt: float = 2.0, phase: str = "min-phase"
) -> np.ndarray:
    """Level steps of +-1 cm in opposite directions, shape (2, n_samples).

    Ours, for the quadruple tank of Johansson (2000).

    y_d = (r, -r) cm with r a unit square wave of period 200 s (a switch
    every 100 s) through the lag 1 / (10 s + 1)
    (:func:`~dualadapt.filtered_square_wave`). Not from the source, which
    shows step responses and decentralised PI control only.

    Parameters
    ----------
    n_samples : int
        Samples y_d,0 ... y_d,{n_samples - 1}.
    dt : float
        Sampling period (s).
    phase : str
        The operating point (unused: the same reference for both).

    Returns
    -------
    ndarray, shape (2, n_samples)
    """
    r = filtered_square_wave(n_samples, dt=dt, freq=1.0 / 200.0, tau=10.0)
    return np.stack([r, -r])  # ours (not in the source)


def _tank_problem(phase: str, name: str, label: str, notes: str) -> Problem:
    # tuned in notebook 05 on seeds the reported studies do not use:
    # Q2 = 0.01 I leaves a tracking offset at the +-0.4 V needed to hold
    # +-1 cm; P0 = I makes the learning transient 3-4x costlier. At P+ the
    # fitted defaults' q2 for a wrong-way plant applies instead (its law
    # moves along the horizon: dualadapt.study.problem_defaults)
    settings = (("q2", 0.003), ("p0", 0.1)) if phase == "min-phase" else (("p0", 0.1),)
    return Problem(
        name=name,
        plant=quadruple_tank_plant,
        reference=quadruple_tank_reference,
        s=2,
        n=2,
        p=0,
        dt=2.0,
        n_steps=400,
        noise_var=0.0025,  # std 0.05 cm
        u_max=3.0,
        source=_SOURCE + label,
        x0=tuple(float(h) for h in equilibrium_levels(phase)),
        params=(("phase", phase),),
        settings=settings,
        notes=notes,
    )


_COMMON_NOTES = (
    "Operating point: the model's own equilibrium at v0 (x0), not the "
    "published levels, which eq. (1) with the published parameters does not "
    "hold exactly (up to 0.17 cm off, h3 at P-); so u = 0 rests at y = 0. "
    "Outputs in cm (the paper's sensors give k_c h_i in V). dt = 2 s: about "
    "11 samples per fastest time constant (23 s) and a one-step input gain "
    "(about gamma_i k_i / A_i dt) well above the noise. Noise std 0.05 cm "
    "(variance 0.0025) and |u_i| <= 3 V (pumps between 0 and 6 V) are ours, "
    "as is the reference: +-1 cm steps in opposite directions every 100 s "
    "through a 10 s lag, 800 s (400 samples). Regressor n = 2, p = 0: the "
    "plant has 4 states and only h1, h2 are measured, so the two latest "
    "levels stand in for the unmeasured upper tanks; n = 2, p = 1 would "
    "determine the linearised plant exactly but has more weights to learn "
    "(notebook 05 compares them). Tank overflow (20 cm) is not modelled."
)

#: Operating point P- (minimum phase).
QUADRUPLE_TANK_MIN_PHASE = _tank_problem(
    "min-phase",
    "quadruple-tank-min-phase",
    "P- (minimum phase)",
    _COMMON_NOTES,
)

#: Operating point P+ (non-minimum phase).
QUADRUPLE_TANK_NON_MIN_PHASE = _tank_problem(
    "non-min-phase",
    "quadruple-tank-non-min-phase",
    "P+ (non-minimum phase)",
    _COMMON_NOTES
    + " At P+ the linearised plant has a zero at +0.013 rad/s (1.026 after "
    "sampling at 2 s): a one-step-ahead law that inverts G cancels it, so "
    "only the input penalty Q2 and the bound keep the inputs from drifting; "
    "expect this entry to be hard for every controller of the package.",
)

#: The entries this module adds to :data:`dualadapt.problems.PROBLEMS`.
PROBLEMS = (QUADRUPLE_TANK_MIN_PHASE, QUADRUPLE_TANK_NON_MIN_PHASE)
