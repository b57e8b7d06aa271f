"""A prediction horizon from the plant: its held-step response, sampled.

The predictive law (:mod:`dualadapt.control.predictive`) needs a horizon H
long enough for u_k to show in the predicted outputs, and not so long that
the held input makes it sluggish. :func:`horizon_for_problem` steps the
problem's plant from its x0 with each input held at +-a (noise zero) for
up to ``max_horizon`` samples and reads two time scales off the response
``r_j = |y_{k+j}(+a e_i) - y_{k+j}(-a e_i)| / 2`` (the largest over outputs):

- the **gain per sample** r_j / j: a plant of relative degree 1 (an
  integrator, a lag) gains most at j = 1, one of relative degree 2 (a
  sampled mass or pendulum) only after a fraction of its period. H is 1
  where r_1 reaches ``fraction`` of the largest r_j / j (u_k shows in
  y_{k+1} well enough for the one-step law); else the first j >= 2 at
  which r_j / j reaches ``reach`` of it (a held input over more samples
  than that is sluggish);
- a **wrong-way response**: where the step-response matrix S_j (s x s,
  dy_{k+j}/du held) changes the sign of its determinant between j = 1 and
  the end of the window (for s = 1, the response changes sign), the plant
  has an odd number of zeros outside the unit circle, and a law that
  looks at fewer samples than the sign change inverts the wrong way
  (the quadruple tank at P+). H then reaches past that sample: the first
  j at which det S_j has its final sign.

H is the larger of the two (the first per input, the largest over
inputs), capped at ``max_horizon``. A long horizon with the input held is
sluggish, so the rule keeps H short unless the plant needs it; on the
minimum-phase tank the one-step law does better than any H > 1
(docs/reproduction.md, "The predictive law", gives the values on the
problem library).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive_int, check_positive_real, parameter_error
from ..model.stepping import batch_plant
from .problem import Problem

__all__ = [
    "DEFAULT_MAX_HORIZON",
    "DEFAULT_WINDOW",
    "gain_per_sample",
    "held_step_response",
    "horizon_for_problem",
    "horizon_from_response",
    "step_amplitude",
    "wrong_way_sample",
]

_OWNER = "horizon_for_problem"

#: The longest horizon the rule picks (samples).
DEFAULT_MAX_HORIZON = 60

#: Share of the largest gain per sample that r_1 must reach for H = 1
#: (chosen on the plants of docs/experiments/defaults_unseen.py).
_FRACTION = 0.3

#: Share of it that sets H where H > 1 (chosen on the random mechanical
#: plants of seed 6000, checked on seed 6001:
#: docs/experiments/horizon_fraction.py, docs/reproduction.md).
_REACH = 0.2

#: Samples of the held-step response the rule reads (window).
DEFAULT_WINDOW = 100


def step_amplitude(problem: Problem) -> float:
    """The held step a of the rule: u_max / 10, or 0.1 without a bound.

    Small, so that a nonlinear plant shows its time scales near x0.

    Parameters
    ----------
    problem : Problem

    Returns
    -------
    float
    """
    return 0.1 if problem.u_max is None else 0.1 * float(problem.u_max)


def held_step_response(problem: Problem, dt=None, *, n_samples: int, amplitude=None):
    """S_j, the step-response matrix whose entries give r_j of the module notes.

    Parameters
    ----------
    problem : Problem
    dt : float, optional
        Sampling period to build the plant at (default the problem's).
    n_samples : int
        Samples j = 1 ... n_samples.
    amplitude : float, optional
        The step a (default u_max / 10, or 0.1 without a bound: small, so
        that a nonlinear plant shows its time scales near x0).

    Returns
    -------
    ndarray, shape (n_samples, s, s)
        S_j: column i is the half-difference of the responses to +-a e_i
        held, per unit of a (the step-response matrix dy_{k+j}/du).
    """
    if not isinstance(problem, Problem):
        raise parameter_error(
            "problem", _OWNER, "be a dualadapt Problem", problem, TypeError
        )
    n_samples = check_positive_int(n_samples, "n_samples", _OWNER)
    if amplitude is None:
        amplitude = step_amplitude(problem)
    a = check_positive_real(amplitude, "amplitude", _OWNER)
    plant = problem.make_plant(None if dt is None else dt)
    bp = batch_plant(plant, owner=_OWNER, u=problem.u, y=problem.y, e=problem.e)
    s = bp.s
    steps = np.concatenate([a * np.eye(s), -a * np.eye(s)])
    x = bp.initial((2 * s,), problem.x0)
    zero = np.zeros((2 * s, s))
    S = np.empty((n_samples, s, s))
    for j in range(n_samples):
        x = bp.step(j, x, steps, zero)
        y = bp.output(j + 1, x, zero)
        S[j] = (y[:s] - y[s:]).T / (2 * a)
    if not np.all(np.isfinite(S)):
        raise parameter_error(
            "problem", _OWNER, "give finite outputs for a held step of +-a", problem
        )
    return S


def horizon_for_problem(
    problem: Problem,
    dt=None,
    *,
    max_horizon: int = DEFAULT_MAX_HORIZON,
    fraction: float = _FRACTION,
    reach: float | None = None,
    window: int = DEFAULT_WINDOW,
    amplitude=None,
    y_range: float | None = None,
) -> int:
    """The predictive law's horizon H for a problem (module notes).

    Parameters
    ----------
    problem : Problem
    dt : float, optional
        Sampling period (default the problem's).
    max_horizon : int
        The longest H (default :data:`~dualadapt.study.DEFAULT_MAX_HORIZON`).
    fraction : float
        Share of the largest gain per sample that r_1 must reach for H = 1
        (0 < fraction <= 1; default 0.3).
    reach : float, optional
        Where H > 1, the share of it that sets H: the first j >= 2 with
        r_j / j >= reach max_j r_j / j (0 < reach <= fraction; default
        min(0.2, fraction); ``reach=fraction``: one threshold for both).
    window : int
        Samples of the held-step response read (default 100).
    amplitude : float, optional
        The held step a (default u_max / 10, or 0.1 without a bound).
    y_range : float, optional
        The outputs' working range (the reference's, for
        :func:`~dualadapt.study.problem_defaults`). The gain per sample of
        input i is read only up to the first j at which a r_j passes it:
        beyond it the plant has left the region the controller works in,
        and an unstable plant's response, which grows without bound, would
        read as a long time scale. None (default): the whole window.

    Returns
    -------
    int
        1 <= H <= max_horizon.

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.problems import PROBLEMS
    >>> da.horizon_for_problem(PROBLEMS["integrator-unknown-gain"])
    1
    """
    max_horizon = check_positive_int(max_horizon, "max_horizon", _OWNER)
    window = check_positive_int(window, "window", _OWNER)
    fraction = check_positive_real(fraction, "fraction", _OWNER)
    if fraction > 1:
        raise parameter_error("fraction", _OWNER, "be <= 1", fraction)
    reach = check_positive_real(_resolved_reach(reach, fraction), "reach", _OWNER)
    if reach > fraction:
        raise parameter_error("reach", _OWNER, f"be <= fraction = {fraction:g}", reach)
    if not isinstance(problem, Problem):
        raise parameter_error(
            "problem", _OWNER, "be a dualadapt Problem", problem, TypeError
        )
    if amplitude is None:
        amplitude = step_amplitude(problem)
    a = check_positive_real(amplitude, "amplitude", _OWNER)
    if y_range is not None:
        y_range = check_positive_real(y_range, "y_range", _OWNER)
    S = held_step_response(problem, dt, n_samples=window, amplitude=a)
    return horizon_from_response(
        S, a, max_horizon=max_horizon, fraction=fraction, reach=reach, y_range=y_range
    )


def horizon_from_response(
    S: np.ndarray,
    amplitude: float,
    *,
    max_horizon: int = DEFAULT_MAX_HORIZON,
    fraction: float = _FRACTION,
    reach: float | None = None,
    y_range: float | None = None,
) -> int:
    """The rule of :func:`horizon_for_problem` on a held-step response.

    For a caller that has S already (:func:`~dualadapt.study.problem_defaults`
    reads the scales off the same response), so the plant is stepped once.

    Parameters
    ----------
    S : ndarray, shape (window, s, s)
        :func:`held_step_response` at the step ``amplitude``.
    amplitude : float
        The held step a that S was made with.
    max_horizon, fraction, reach, y_range
        As for :func:`horizon_for_problem` (checked there).

    Returns
    -------
    int
        1 <= H <= max_horizon.
    """
    reach = _resolved_reach(reach, fraction)
    horizons = [1]
    for i in range(S.shape[-1]):
        per_sample = gain_per_sample(S, amplitude, i, y_range=y_range)
        best = per_sample.max()
        if best > 0:  # an input that moves nothing has no time scale
            if per_sample[0] < fraction * best:  # u_k barely shows in y_{k+1}
                first = np.argmax(per_sample[1:] >= reach * best)
                horizons.append(int(first) + 2)
    settled = wrong_way_sample(S)
    if settled is not None:
        horizons.append(settled)
    return int(min(max(horizons), max_horizon))


def _resolved_reach(reach: float | None, fraction: float) -> float:
    """``reach``, or its default where None: min(0.2, fraction)."""
    return min(_REACH, fraction) if reach is None else reach


def gain_per_sample(
    S: np.ndarray, amplitude: float, i: int = 0, *, y_range: float | None = None
) -> np.ndarray:
    """r_j / j of input i: the numbers the rule's fraction and reach read.

    r_j is the largest abs(S_j[o, i]) over outputs o; with ``y_range`` the
    response is read only up to the first j at which amplitude r_j passes
    it (as :func:`horizon_for_problem` reads it).

    Parameters
    ----------
    S : ndarray, shape (window, s, s)
        :func:`held_step_response` at the step ``amplitude``.
    amplitude : float
        The held step a that S was made with.
    i : int
        The input.
    y_range : float, optional
        The outputs' working range (None: the whole window).

    Returns
    -------
    ndarray, shape (J,)
        r_j / j for j = 1 ... J, J the window or the first sample out of
        range.
    """
    r_i = np.abs(S[:, :, i]).max(axis=-1)  # the largest over outputs
    if y_range is not None:  # the response while it stays in range
        out = np.flatnonzero(amplitude * r_i > y_range)
        r_i = r_i[: out[0] + 1] if out.size else r_i
    return r_i / np.arange(1, r_i.size + 1)


def wrong_way_sample(S: np.ndarray) -> int | None:
    """The first j at which det S_j has its final sign, on a plant whose
    held-step response goes the wrong way first (module notes); else None.

    Parameters
    ----------
    S : ndarray, shape (window, s, s)
        :func:`held_step_response`.

    Returns
    -------
    int or None
        1 <= j <= window where det S_1 and det S_window differ in sign.
    """
    sign = np.sign(np.linalg.det(S))  # for s = 1, the response itself
    if sign[0] != 0 and sign[-1] != 0 and sign[0] != sign[-1]:  # wrong way
        return int(np.argmax(sign == sign[-1])) + 1
    return None
