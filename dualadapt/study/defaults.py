"""Controller settings that fit a problem: its scales, its horizon, its model.

The paper's preset was pinned on the paper's plant, whose outputs and
inputs are of order one. On a plant in other units (millimetres and
newtons, a tank at 10 cm) the same P_0 = I, Q2 = 0.01 I and z_0 spread mean
something else, and a user's plant fails silently. :func:`problem_defaults`
derives the scale-dependent settings from what a problem states:

- **signal scales** (:func:`problem_scales`): the outputs' centre and half
  range from the reference, the inputs' scale from u_max. The networks see
  normalised signals (:class:`~dualadapt.model.scaled.ScaledApproximator`),
  and the law's weights are relative to the scales: Q1 = q1 S_y^-2,
  Q2 = q2 S_u^-2, Q_Delta = q_delta S_u^-2
  (:meth:`~dualadapt.study.scenario.Scenario.cost_weights`), so that
  P0, Q_rho, z0_bound, q1, q2 and q_delta are numbers of order one whatever
  the units;
- **the horizon** (:func:`~dualadapt.study.horizon.horizon_for_problem`):
  H > 1 where u_k barely shows in y_{k+1} (relative degree above 1 at this
  dt) or the plant answers the wrong way, with p >= n - 1 past inputs in the
  regressor then (:func:`predictive_regressor`);
- **the model**: the paper's MLPs plus an affine ARX part
  (:func:`~dualadapt.model.composite.linear_residual_approximator`), which
  learns a near-linear plant at the rate of RLS;
- **moves, on a plant that answers the wrong way** (the step test's
  det S_j changes sign: a zero outside the unit circle, the quadruple tank
  at P+): the predictive law chooses ``WRONG_WAY_MOVES`` inputs along its
  horizon instead of holding one, with the input penalty
  q2 = ``WRONG_WAY_Q2`` per move (one normalised unit of a move weighs as
  much as a normalised error of one in one sample). A held input over the
  long horizon such a plant needs is either sluggish or, with a small Q2,
  unstable (docs/reproduction.md, "Moves along the horizon");
- **the initial weights' spread, where the horizon rule gives H = 1**:
  z_0 is drawn from U(-``ONE_STEP_Z0_BOUND``, ``ONE_STEP_Z0_BOUND``)
  instead of the preset's 0.2, so that the ARX + MLP model starts close to
  its linear part and the gain prior, as RLS-CE starts from its prior. A
  random network of the preset's spread adds a residual of the same order
  as the normalised signals, which the first samples' inputs then answer.
  It was first given only where the step test found the plant linear
  (:func:`step_nonlinearity` at most 0.02); on the random sampled
  mechanical plants the small spread also helped the pendulums and the
  hardening springs, up to the largest index drawn, 0.84
  (docs/reproduction.md, "Defaults that fit the problem"). The spread is
  kept where the rule's H is above 1 (neutral or worse on every plant
  tried: docs/reproduction.md; like the gain prior, this reads the rule's
  H, not a horizon the caller states), where the step test could not run
  or moved no output with some input (the priors then rest on a guess),
  and where the model is not the ARX + MLP one
  (:meth:`~dualadapt.study.scenario.Scenario.for_problem`; the Narendra
  plants, whose problems state the paper's MLPs, keep it so: there the
  network is the whole model and must learn the nonlinearity);
- **the weights' prior, where H > 1**: P0 = ``LOOKAHEAD_P0`` I instead of
  the preset's I. There s_u is read at S_H, so one normalised unit of input
  moves the outputs by about one over H samples and by much less in the
  one sample the model predicts (on the 44 such plants of
  docs/experiments/lookahead_prior.py the one-step gain was 0.01 to 0.25
  of a normalised unit, and u_max capped s_u on all but van der Pol),
  while the gain prior is 0: a prior of variance 1 lets the first
  corrections put G~ several times that gain off, of either sign, and
  the law then pushes with u_max the wrong way (the issue's pendulum at
  dt = 0.05 s is pumped over the top). Where H = 1 the preset's I stays:
  one normalised unit is the one-step gain there, and the gain prior
  starts G~ at the measured one;
- **the noise**: R is the problem's noise variance, or where the problem
  states none, (1e-3 s_y)^2.
- **the gain prior** (``gain_prior`` of
  :class:`~dualadapt.study.scenario.Scenario`):
  where H = 1 one normalised unit of input moves the outputs by about one
  in one sample (the choice of s_u), so the model starts from
  G~ = b_0 S_y S_u^-1, the gain of one normalised unit, which RLS-CE
  starts from too: b_0 = +-1, the sign of the step test's one-step gain,
  where its diagonal has one sign. Where u_max caps s_u the diagonal is
  below one unit and b_0 is the test's own gain instead: on a SISO plant
  the one-step gain the test measured; on a MIMO plant, where one b_0
  scales every channel, the diagonal's entry of least size with its sign
  where it is under a third of a unit on a capped channel, and +-1 where
  every entry is at least a third (B_0 then overstates no channel's gain
  more than threefold). Else (a plant whose inputs act mostly across
  channels, so that the diagonal is small under an uncapped scale, one
  whose diagonal's signs differ, or H > 1, where the one-step gain is a
  fraction of S_H) b_0 = 0 and the model starts from the networks' own G~.

A problem that sets a field in its ``settings`` keeps it (the paper's
problem keeps the paper's preset: no scales, H = 1, the MLPs), and so does a
field given to :meth:`~dualadapt.study.scenario.Scenario.for_problem`.
docs/reproduction.md, "Defaults that fit the problem", says how each rule
was chosen.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from functools import lru_cache

import numpy as np

from ..model.scaled import SignalScales
from ..model.stepping import plant_signals
from .gain_check import check_one_step_gain
from .horizon import (
    DEFAULT_WINDOW,
    held_step_response,
    horizon_from_response,
    step_amplitude,
    wrong_way_sample,
)
from .problem import Problem

__all__ = [
    "FITTED_APPROXIMATOR",
    "LOOKAHEAD_P0",
    "ONE_STEP_Z0_BOUND",
    "WRONG_WAY_MOVES",
    "WRONG_WAY_Q2",
    "capped_inputs",
    "normalised_gain_diagonal",
    "predictive_regressor",
    "problem_defaults",
    "problem_horizon",
    "problem_scales",
    "step_nonlinearity",
    "warn_one_step_misfit",
]

_OWNER = "problem_defaults"

#: The model the fitted defaults choose: the MLPs plus an affine ARX part.
FITTED_APPROXIMATOR = "arx-mlp"

#: Where the problem states no noise: R = (NOISE_FLOOR s_y)^2.
NOISE_FLOOR = 1e-3


def problem_scales(
    problem: Problem, dt: float | None = None, horizon: int | None = None
) -> SignalScales:
    """The outputs' centre and half range, and the inputs' scale, of a problem.

    c_y and s_y are the middle and half the range of each output's
    reference over the problem's horizon (where the reference is constant,
    s_y is the larger of 0.1 abs(c_y) and 3 noise sigmas, and 1 where both are
    0). s_u,i is the input that moves the normalised outputs by one over H
    samples, read off the held-step response S_H
    (:func:`~dualadapt.study.held_step_response`): one over the largest
    ``abs(S_H[o, i]) / s_y[o]`` over outputs o, at most u_max. So the
    normalised gain is of order one where the plant needs less than u_max
    to cover the reference's range; it is the order of magnitude of the
    gain that a step test before commissioning gives, not its value (the
    weights start at zero mean; the gain prior of :func:`problem_defaults`
    uses the step test's sign, and its size where u_max caps s_u).

    Parameters
    ----------
    problem : Problem
    dt : float, optional
        Sampling period (default the problem's).
    horizon : int, optional
        H of the step response read (default the horizon rule's,
        :func:`~dualadapt.study.horizon_for_problem`); 0: no step test,
        s_u = u_max.

    Returns
    -------
    SignalScales

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.problems import PROBLEMS
    >>> sc = da.problem_scales(PROBLEMS["integrator-unknown-gain"])
    >>> sc.y_scale.round(3).tolist()  # 3 noise sigmas: the reference is 0
    [0.3]
    """
    dt = problem.dt if dt is None else float(dt)
    if horizon is None:
        return _fitted(problem, dt)[0]
    S = None
    if horizon > 0:  # 0: no step test, u_max alone
        try:
            S = held_step_response(problem, dt, n_samples=horizon)[-1]
        except Exception:  # the horizon rule has warned already
            pass
    return _scales(problem, *_reference_range(problem, dt), S)


def problem_horizon(problem: Problem, dt: float | None = None) -> int:
    """The horizon H the fitted defaults give a problem at dt.

    :func:`~dualadapt.study.horizon_for_problem` with the reference's range
    as ``y_range``, once per problem and dt; 1 where the plant cannot be
    stepped (with a warning) or its signals do not map.

    Parameters
    ----------
    problem : Problem
    dt : float, optional
        Sampling period (default the problem's).

    Returns
    -------
    int
    """
    return _fitted(problem, problem.dt if dt is None else float(dt))[1]


def _reference_range(problem: Problem, dt: float) -> tuple:
    """c_y and s_y of :func:`problem_scales`: from the reference."""
    y_d = problem.make_reference(problem.n_steps + 1, dt)
    high, low = np.max(y_d, axis=1), np.min(y_d, axis=1)
    centre, half = (high + low) / 2.0, (high - low) / 2.0
    flat = half <= 1e-12 * np.maximum(np.abs(centre), 1.0)
    floor = np.maximum(0.1 * np.abs(centre), 3.0 * np.sqrt(problem.noise_var))
    return centre, np.where(flat, np.where(floor > 0, floor, 1.0), half)


def _scales(problem: Problem, centre, half, S_H) -> SignalScales:
    """The scales from the reference's centre and half range and S_H, the
    held-step response at H (None: no step test, s_u = u_max)."""
    u_max = np.inf if problem.u_max is None else float(problem.u_max)
    u_scale = np.full(problem.s, 1.0 if problem.u_max is None else u_max)
    if S_H is not None:
        gain = np.max(np.abs(S_H) / half[:, None], axis=0)  # per input
        with np.errstate(divide="ignore"):
            u_scale = np.where(gain > 0, np.minimum(1.0 / gain, u_max), u_scale)
        u_scale = np.where(np.isfinite(u_scale), u_scale, 1.0)
    return SignalScales(centre, half, u_scale)


#: How much larger the second step of :func:`step_nonlinearity` is.
NONLINEARITY_STEP_FACTOR = 3.0

#: The spread of z_0 where the horizon rule gives H = 1 (chosen on seeds
#: 1000 and 3000 for the linear plants, extended to every plant on the
#: random mechanical plants of seeds 6000 and 6001, checked on 6002 and
#: 6003: docs/reproduction.md, "Defaults that fit the problem").
ONE_STEP_Z0_BOUND = 0.05


def step_nonlinearity(
    problem: Problem,
    dt: float | None = None,
    *,
    response: np.ndarray | None = None,
    scales: SignalScales | None = None,
) -> float:
    """How far the step test's response per unit of input bends with its size.

    Per output o, max abs(S_j(3 a) - S_j(a))[o, i] s_u,i over j and inputs i,
    over max abs(S_j(a))[o, i] s_u,i, and the largest of these over the
    outputs that the test moves: S_j(a) is the held-step response of
    :func:`~dualadapt.study.held_step_response` to the rule's step a
    (``step_amplitude``, a tenth of u_max) over the rule's window (j = 1 ..
    ``DEFAULT_WINDOW``), S_j(3 a) that to a step three times larger, and
    s_u the inputs' scales, so that the index is the same in any units. 0 for a
    linear plant (to rounding), whatever its dynamics; the half-difference
    of the +-a responses that S_j is cancels a plant's even-order terms in
    u, so it measures the odd ones (a cubic input term c u^3 on a unit gain
    gives 8 c a^2 / (1 + c a^2)). Each input is stepped alone from x0, so a
    nonlinearity that the steps do not reach from there (in the outputs'
    past, or across inputs) does not show: the MIMO Narendra plant scores 0.

    Parameters
    ----------
    problem : Problem
    dt : float, optional
        Sampling period (default the problem's).
    response : ndarray, shape (DEFAULT_WINDOW, s, s), optional
        S_j(a) where the caller has it already (trusted, not recomputed).
    scales : SignalScales, optional
        The inputs' scales (default :func:`problem_scales`).

    Returns
    -------
    float
        inf where the small step moves no output or the larger one cannot
        be run.

    Raises
    ------
    ValueError
        Where the plant cannot be stepped by a (that of
        :func:`~dualadapt.study.held_step_response`).

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.problems import PROBLEMS
    >>> da.step_nonlinearity(PROBLEMS["integrator-unknown-gain"]) < 1e-12  # linear
    True
    >>> round(da.step_nonlinearity(PROBLEMS["van-der-pol"]), 1)
    0.9
    """
    dt = problem.dt if dt is None else float(dt)
    if scales is None:
        scales = problem_scales(problem, dt)
    a = step_amplitude(problem)
    small = response
    if small is None:
        small = held_step_response(problem, dt, n_samples=DEFAULT_WINDOW, amplitude=a)
    big = NONLINEARITY_STEP_FACTOR * a  # 0.3 u_max: within the bound
    try:
        large = held_step_response(problem, dt, n_samples=DEFAULT_WINDOW, amplitude=big)
    except Exception:  # the larger step breaks the plant: not linear
        return float("inf")
    u_scale = np.asarray(scales.u_scale, dtype=float)
    size = np.max(np.abs(small * u_scale), axis=(0, 2))  # per output
    bend = np.max(np.abs((large - small) * u_scale), axis=(0, 2))
    moved = size > 0
    if not np.any(moved):
        return float("inf")
    return float(np.max(bend[moved] / size[moved]))


#: P0 = LOOKAHEAD_P0 I where the horizon rule gives H > 1 (chosen on the
#: random mechanical plants of seed 6000, checked on seed 6001 and the plants
#: of docs/experiments/defaults_*.py: docs/reproduction.md, "The weights'
#: prior where H > 1").
LOOKAHEAD_P0 = 0.3

#: Free inputs along the horizon on a plant that answers the wrong way
#: (chosen on seed 1000: docs/reproduction.md, "Moves along the horizon").
WRONG_WAY_MOVES = 4

#: The input penalty q2 per move there (the same study).
WRONG_WAY_Q2 = 1.0

#: The gain prior's test on a MIMO plant: where the step test's normalised
#: one-step gain is at least this on every channel's diagonal, b_0 = +-1
#: (B_0 within a factor of three of it; chosen on seed 1000), below it the
#: measured gain (chosen on the random mechanical plants of seed 6000,
#: checked on seed 6001; on a SISO plant the measured gain wherever u_max
#: caps s_u, chosen on seeds 6000 to 6003, checked on 6004 and 6005:
#: docs/reproduction.md, "The gain prior").
GAIN_PRIOR_MATCH = 1.0 / 3.0


@lru_cache(maxsize=128)
def _fitted(problem: Problem, dt: float) -> tuple:
    """(scales, H, gain prior, wrong way, stepped) of a problem at dt from
    the held-step responses of the plant (stepped: the test ran and moved
    an output with every input); for a plant whose signals do not map (a
    study refuses it with its own message) the reference's scales, 1, 0,
    False and False."""
    try:
        plant_signals(problem.make_plant(dt), problem.s, _OWNER, **problem.signals)
    except (ValueError, TypeError):
        return (
            _scales(problem, *_reference_range(problem, dt), None),
            1,
            0.0,
            False,
            False,
        )
    a = step_amplitude(problem)
    centre, half = _reference_range(problem, dt)
    y_range = float(2.0 * np.max(half))
    try:
        S = held_step_response(problem, dt, n_samples=DEFAULT_WINDOW, amplitude=a)
    except Exception as err:  # a plant the step test cannot run: say so
        warnings.warn(
            f"the horizon rule could not step the '{problem.name}' plant "
            f"({type(err).__name__}: {err}); the defaults use H = 1. Set "
            "Scenario.horizon by hand (check_one_step_gain tells whether "
            "u_k shows in y_{k+1}).",
            stacklevel=4,
        )
        return problem_scales(problem, dt, horizon=1), 1, 0.0, False, False
    H = horizon_from_response(S, a, y_range=y_range)
    scales = _scales(problem, centre, half, S[H - 1])
    dead = np.flatnonzero(~np.any(S != 0.0, axis=(0, 1)))  # inputs that move nothing
    if dead.size:
        warnings.warn(
            f"the step test moved no output of the '{problem.name}' plant with "
            f"input(s) {dead.tolist()} (held at +-{a:g} for {DEFAULT_WINDOW} "
            "samples from x0), so their scale falls back to u_max and the "
            "priors that are relative to it (P0, RLS-CE's initial gain) rest "
            "on a gain the test did not see. Give Scenario.scales from what "
            "you know of the gain, or use Scenario.for_problem(..., fit=False).",
            stacklevel=4,
        )
    wrong_way = wrong_way_sample(S) is not None
    gain_prior = _gain_prior(scales, S[0], problem.u_max) if H == 1 else 0.0
    return scales, H, gain_prior, wrong_way, not dead.size


def normalised_gain_diagonal(scales: SignalScales, S_1: np.ndarray) -> np.ndarray:
    """diag(S_y^-1 S_1 S_u): the step test's one-step gain in normalised units.

    The number the gain prior's rule reads (``GAIN_PRIOR_MATCH``).

    Parameters
    ----------
    scales : SignalScales
    S_1 : ndarray, shape (s, s)
        The held-step response after one sample
        (:func:`~dualadapt.study.held_step_response`).

    Returns
    -------
    ndarray, shape (s,)
    """
    return np.diag(S_1) * scales.u_scale / scales.y_scale


def capped_inputs(scales: SignalScales, u_max) -> np.ndarray:
    """Which inputs' scale s_u the bound u_max caps (:func:`problem_scales`).

    Parameters
    ----------
    scales : SignalScales
    u_max : float or None
        The input bound (None: no bound, nothing capped).

    Returns
    -------
    ndarray of bool, shape (s,)
    """
    u_scale = np.asarray(scales.u_scale, dtype=float)
    if u_max is None:
        return np.zeros(u_scale.shape, bool)
    return u_scale >= float(u_max) * (1.0 - 1e-9)


def _gain_prior(scales: SignalScales, S_1: np.ndarray, u_max) -> float:
    """b_0 from the normalised one-step gain's diagonal d, where it has one
    sign: on a SISO plant whose input scale u_max caps, d itself (the
    test's gain); on a MIMO plant, +-1 where |d| is at least
    GAIN_PRIOR_MATCH on every channel (b_0 S_y S_u^-1 is the test's gain to
    a factor of three on each), and where it is smaller on channels whose
    input scale u_max caps, its entry of least size with the sign (one b_0
    for every channel: the weakest one's gain); else +-1 (an uncapped SISO
    scale makes |d| = 1), or 0 where the signs differ or a small diagonal
    has an uncapped scale (the inputs act mostly across channels). The
    measured gains are rounded to three significant digits."""
    d = normalised_gain_diagonal(scales, S_1)
    capped = capped_inputs(scales, u_max)
    for sign in (1.0, -1.0):
        if np.all(sign * d > 0.0):
            small = sign * d < GAIN_PRIOR_MATCH
            measured = sign * float(f"{np.min(sign * d):.3g}")
            if d.size == 1 and capped[0]:
                return measured
            if not small.any():
                return sign
            if np.all(capped[small]):
                return measured
    return 0.0


def problem_defaults(problem: Problem, dt: float | None = None) -> dict:
    """The Scenario fields that fit ``problem`` (see the module notes).

    Parameters
    ----------
    problem : Problem
    dt : float, optional
        Sampling period (default the problem's).

    Returns
    -------
    dict
        ``scales``, ``horizon``, ``approximator``, ``r`` and ``gain_prior``;
        where H > 1 also ``p0``; on a plant that answers the wrong way also
        ``moves`` and ``q2``; where H = 1 and the step test ran and moved
        an output with every input, also ``z0_bound``.
    """
    dt = problem.dt if dt is None else float(dt)
    scales, H, gain_prior, wrong_way, stepped = _fitted(problem, dt)
    r = problem.noise_var
    if not r > 0:
        r = float(np.min(NOISE_FLOOR * scales.y_scale) ** 2)
    fitted = {
        "scales": scales,
        "horizon": H,
        "approximator": FITTED_APPROXIMATOR,
        "r": r,
        "gain_prior": gain_prior,
    }
    if H > 1:  # the one-step gain is a fraction of one normalised unit
        fitted["p0"] = LOOKAHEAD_P0
    if wrong_way and H > 1:
        fitted["moves"] = min(WRONG_WAY_MOVES, H)
        fitted["q2"] = WRONG_WAY_Q2
    if stepped and H == 1:
        fitted["z0_bound"] = ONE_STEP_Z0_BOUND
    return fitted


@lru_cache(maxsize=128)
def _one_step_report(problem: Problem, dt: float):
    try:
        return check_one_step_gain(problem, dt)
    except Exception:  # a plant the study's own checks refuse, or one that breaks
        return None


def warn_one_step_misfit(scenario, controllers) -> bool:
    """Warn where a one-step law runs on a plant whose u_k does not show in
    y_{k+1} above the noise (:func:`~dualadapt.study.check_one_step_gain`).

    The dual rows run the one-step law where the scenario's horizon is 1 (or
    unset), the predictive rows choose their own; the warning names the fix.

    Parameters
    ----------
    scenario : Scenario
    controllers : sequence of str

    Returns
    -------
    bool
        Whether it warned.
    """
    one_step = [
        c
        for c in controllers
        if c.split("-")[0] in ("UKF", "EKF", "SRUKF") and not c.endswith("Predictive")
    ]
    if not one_step or (scenario.horizon or 1) > 1:
        return False
    report = _one_step_report(scenario.problem, float(scenario.dt))
    if report is None or report.ok:
        return False
    warnings.warn(
        f"{', '.join(one_step)} run the one-step law (horizon 1) on the "
        f"'{scenario.problem.name}' plant, where u_k does not show in y_{{k+1}} "
        f"above the noise: {report.message} Set Scenario.horizon (the "
        "predictive law), or let Scenario.for_problem choose it.",
        stacklevel=4,
    )
    return True


def predictive_regressor(problem: Problem) -> Problem:
    """The problem with p = max(p, n - 1) past inputs in the regressor.

    A linear plant of order n sampled with a zero-order hold has a transfer
    function with n - 1 zeros, so its ARX form needs u_k ... u_{k-n+1}: a
    prediction over several samples needs the inputs' past effect (a sampled
    pendulum's velocity, a tank's upper levels), which a one-step law can
    do without. Only the controller's regressor changes, not the plant.

    Parameters
    ----------
    problem : Problem

    Returns
    -------
    Problem
    """
    p = max(problem.p, problem.n - 1)
    return problem if p == problem.p else replace(problem, p=p)
