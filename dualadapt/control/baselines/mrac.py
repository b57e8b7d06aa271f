"""Direct model-reference adaptive control (MRAC), discrete time, decentralised.

After K. J. Åström and B. Wittenmark, *Adaptive Control*, 2nd ed.,
Addison-Wesley, 1995, Chapter 5 ("Model-reference adaptive systems"): the
first-order MRAS of Example 5.2 (MIT rule) and Example 5.7 (stability
theory), written for sampled signals. One loop per output i:

    plant            y_i(k+1) ~ a_i y_i(k) + b_i u_i(k),   b_i > 0
    reference model  y_m,i(k+1) = a_m y_m,i(k) + (1 - a_m) r_i(k)
    control          u_i(k) = theta1_i r_i(k) - theta2_i y_i(k) [- theta3_i]

with r(k) = y_d,k+1, the reference sample the controller receives at step k
(docs/design.md), and theta_i adapted from the model-following error
e_i = y_i - y_m,i by the normalised gradient rule or the MIT rule (the
optional bias theta3_i absorbs a constant term of the plant). The
equations and their signs are in :class:`MRACController`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ... import preset
from ..._validation import (
    check_flag,
    check_matrix,
    check_positive_int,
    check_positive_real,
    check_unit_interval,
    dimension_error,
    parameter_error,
    short_form,
)
from ..lost_samples import (
    correction_allowed,
    is_lost,
    regressor_holds_substitute,
    substitute_lost,
)
from ..policy import (
    Diagnostics,
    PolicyIOSystem,
    StateField,
    bound_input,
    check_input_bound,
    with_input_bound,
)

__all__ = [
    "MRAC_RULES",
    "MRAC_TAU_M",
    "MRACController",
    "MRACPolicy",
    "MRACState",
    "mrac_adapt",
    "reference_model_pole",
]

#: Adaptation rules of :class:`MRACController`.
MRAC_RULES = ("normalised", "mit")

#: Default time constant (s) of the first-order reference model: one sample
#: of the preset (dt = 0.02 s, so a_m = exp(-1) = 0.37). The package's y_d
#: already is a smooth desired trajectory (the square wave through
#: 1 / (0.5 s + 1)), so the model is kept fast: its lag adds to the tracking
#: cost C measured against y_d (see :class:`MRACController`, Notes).
MRAC_TAU_M = preset.DT


def reference_model_pole(
    dt: float, tau_m=None, a_m=None, owner: str = "", name: str = "a_m"
) -> float:
    """The pole a_m of the first-order reference model, from tau_m or a_m.

    a_m = exp(-dt / tau_m), the zero-order-hold sample of 1 / (tau_m s + 1),
    or a_m itself; at most one of the two may be given (neither:
    ``tau_m`` = :data:`MRAC_TAU_M`).

    Parameters
    ----------
    dt : float
        Sampling period (s), > 0.
    tau_m : float, optional
        Time constant (s), > 0.
    a_m : float, optional
        The pole itself, 0 <= a_m < 1 (0: the deadbeat model
        y_m(k+1) = r(k)).
    owner : str
        Class name used in error messages.
    name : str
        The name of ``a_m`` in error messages (``"p_m"`` for the
        self-tuning regulator).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If both are given, or a value is out of range.

    Examples
    --------
    >>> from dualadapt.control.baselines.mrac import reference_model_pole
    >>> round(reference_model_pole(0.02, tau_m=0.02), 6)
    0.367879
    """
    owner = owner or "reference_model_pole"
    if tau_m is not None and a_m is not None:
        raise parameter_error(
            name, owner, "be None when tau_m is given (give one of the two)", a_m
        )
    if a_m is not None:
        return check_unit_interval(a_m, name, owner)
    tau_m = MRAC_TAU_M if tau_m is None else tau_m
    tau_m = check_positive_real(tau_m, "tau_m", owner)
    return float(np.exp(-dt / tau_m))


def mrac_adapt(theta, e, regressor, gamma: float, alpha: float, rule: str):
    """One adaptation step of every loop, batched.

    normalised: theta <- theta - gamma e phi / (alpha + phi' phi), with
    ``regressor`` = phi(k-1) = [r(k-1), -y(k-1), (-1)];
    mit: theta <- theta - gamma e psi, with ``regressor`` = psi(k) =
    [y_m(k), -psi_y(k), (-1)], de/dtheta up to the factor b / (1 - a_m)
    (see :class:`MRACController`).

    Parameters
    ----------
    theta : ndarray, shape (..., s, m)
        [theta1_i, theta2_i, (theta3_i)] per loop i, at step k - 1 (m = 2,
        or 3 with the offset).
    e : ndarray, shape (..., s)
        e_i(k) = y_i(k) - y_m,i(k).
    regressor : ndarray, shape (..., s, m)
        phi(k-1) (normalised) or psi(k) (mit), per loop.
    gamma, alpha : float
        Adaptation gain and normalisation (alpha unused by ``"mit"``).
    rule : {"normalised", "mit"}

    Returns
    -------
    ndarray, shape (..., s, m)
        theta at step k.
    """
    step = gamma * e[..., None] * regressor
    if rule == "normalised":
        step = step / (alpha + np.sum(regressor * regressor, axis=-1))[..., None]
    return theta - step


class MRACState(NamedTuple):
    """State of :class:`MRACPolicy` at step k, before y_k (batched).

    Attributes
    ----------
    theta : ndarray, shape (..., s, m)
        [theta1_i, theta2_i, (theta3_i)] of each loop at step k - 1.
    y_m : ndarray, shape (..., s)
        Reference-model output y_m(k) (it depends on r up to k - 1).
    psi_y : ndarray, shape (..., s)
        psi_y(k), y filtered by the reference model (MIT sensitivity).
    y_prev : ndarray, shape (..., s)
        y(k - 1), or y_m(k - 1) where that sample was lost.
    r_prev : ndarray, shape (..., s)
        r(k - 1) = y_d,k.
    k : int
        Samples taken so far.
    substituted : ndarray, shape (..., s)
        Per loop, 1 where y(k - 1) was lost, so that phi(k-1) and psi_y(k)
        hold y_m(k - 1) in its place and loop i is not adapted at k
        (:mod:`dualadapt.control.lost_samples`); else 0.
    """

    theta: np.ndarray
    y_m: np.ndarray
    psi_y: np.ndarray
    y_prev: np.ndarray
    r_prev: np.ndarray
    k: int
    substituted: np.ndarray


@dataclass(frozen=True, eq=False)
class MRACPolicy:
    """One step of the decentralised MRAC, batched (a policy).

    Step k: e(k) = y(k) - y_m(k); if k >= 1 adapt theta by
    :func:`mrac_adapt`; u(k) = theta1 r(k) - theta2 y(k) (- theta3), bounded by
    ``u_max``; then y_m(k+1) = a_m y_m(k) + (1 - a_m) r(k) and
    psi_y(k+1) = a_m psi_y(k) + (1 - a_m) y(k), with r(k) = y_d,k+1. At
    k = 0 the model starts at the plant: y_m(0) = psi_y(0) = y(0). A lost
    y_i(k) follows :mod:`dualadapt.control.lost_samples` loop by loop (see
    :meth:`advance`).

    Parameters
    ----------
    s : int
        Number of loops (plant outputs and inputs).
    a_m : float
        Reference-model pole, 0 <= a_m < 1.
    gamma : float
        Adaptation gain, > 0.
    alpha : float
        Normalisation of the normalised rule, > 0.
    theta0 : ndarray, shape (s, m)
        Initial [theta1_i, theta2_i, (theta3_i)].
    rule : {"normalised", "mit"}
    offset : bool
        Whether the law has the bias term -theta3 (m = 3).
    u_max : float or None
    """

    s: int
    a_m: float
    gamma: float
    alpha: float
    theta0: np.ndarray
    rule: str = "normalised"
    offset: bool = False
    u_max: float | None = None

    state_type = MRACState
    param_names = ("u_max",)

    @property
    def m(self) -> int:
        """Gains per loop: 2, or 3 with the offset."""
        return 3 if self.offset else 2

    @property
    def state_fields(self) -> tuple:
        """The packed state: theta, y_m, psi_y, y(k-1), r(k-1), k and, per
        loop, whether the last sample was substituted."""
        s = self.s
        return (
            StateField("theta", (s, self.m)),
            StateField("y_m", (s,)),
            StateField("psi_y", (s,)),
            StateField("y_prev", (s,)),
            StateField("r_prev", (s,)),
            StateField("k", (), integer=True),
            StateField("substituted", (s,)),
        )

    def with_params(self, u_max=None) -> MRACPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound |u_i| <= u_max, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        MRACPolicy
        """
        return with_input_bound(self, u_max, "MRACController")

    def with_applied_input(self, state: MRACState, u) -> MRACState:
        """The state unchanged: neither the rule nor the law uses u(k-1).

        The gains adapt from the model-following error e(k), r and y alone,
        and u(k) = theta1 r(k) - theta2 y(k) holds no earlier input, so what
        the actuator really did has no place in the state; it is accepted
        so that one live loop serves every controller.

        Parameters
        ----------
        state : MRACState
            The state at step k, before :meth:`advance`.
        u : array_like, shape (..., s)
            The applied u(k-1) (not used).

        Returns
        -------
        MRACState
            ``state`` itself.
        """
        return state

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> MRACState:
        """theta_0 (``z0`` if given) and zero signals, k = 0.

        ``rng`` is unused: the controller draws nothing. y_m and psi_y are
        set to y(0) by the first :meth:`advance`.

        Parameters
        ----------
        batch : tuple of int
            Batch shape, the leading axes of the state's arrays (implied by
            ``z0`` if given).
        rng : object, optional
            Accepted for the policy protocol; unused.
        z0 : array_like, shape (*batch, m s), optional
            Initial gains instead of ``theta0``, loop i's
            [theta1_i, theta2_i, (theta3_i)] at ``z0[..., m i:m (i + 1)]``.

        Returns
        -------
        MRACState

        Raises
        ------
        ct.ControlDimension
            If the last axis of ``z0`` is not m s, or its leading axes
            differ from a non-empty ``batch``.
        """
        s, m = self.s, self.m
        if z0 is None:
            batch = tuple(batch)
            theta = np.broadcast_to(self.theta0, (*batch, s, m)).copy()
        else:
            z0 = np.asarray(z0, dtype=float)
            if z0.shape[-1:] != (m * s,) or (batch and z0.shape[:-1] != tuple(batch)):
                raise dimension_error(
                    "z0", "MRACController.initial_state", (*batch, m * s), z0.shape
                )
            batch = z0.shape[:-1]
            theta = z0.reshape(*batch, s, m).copy()
        zeros = np.zeros((*batch, s))
        return MRACState(
            theta, zeros, zeros.copy(), zeros.copy(), zeros.copy(), 0, zeros.copy()
        )

    def advance(self, state: MRACState, y, y_d):
        """One sample: adapt with e(k), then u(k) from y(k), r(k) = y_d,k+1.

        A loop whose y_i(k) is not finite (a lost sample) follows
        :mod:`dualadapt.control.lost_samples`: the reference model's
        y_m,i(k), what model following makes y_i(k), stands in for it in
        the law, in phi(k) and in the filter psi_y (at k = 0, before the
        model starts, the zero history's y_i(-1)); the loop is not adapted
        at k nor at k + 1, whose phi(k) and psi_y(k+1) hold the stand-in.

        Parameters
        ----------
        state : MRACState
            The state at step k.
        y : ndarray, shape (..., s)
            y(k).
        y_d : ndarray, shape (..., s)
            y_d,k+1, used as r(k).

        Returns
        -------
        u : ndarray, shape (..., s)
            u(k), bounded by ``u_max``.
        state : MRACState
            The state at step k + 1.
        diagnostics : Diagnostics
            trace_P None (no covariance); ``innovation`` the model-following
            error e(k) = y(k) - y_m(k) (None at k = 0).
        """
        y = np.array(y, dtype=float)  # copies: the state keeps y(k), r(k)
        r = np.array(y_d, dtype=float)
        shape = np.broadcast_shapes(y.shape, r.shape, state.y_prev.shape)
        y, r = np.broadcast_to(y, shape), np.broadcast_to(r, shape)
        a_m, theta, innovation = self.a_m, state.theta, None
        lost = is_lost(y[..., None])  # per loop: loop i's sample is y_i(k)
        if state.k == 0:
            # no model yet: a lost y_i(0) takes the zero history's y_i(-1)
            y = substitute_lost(y[..., None], lost, state.y_prev[..., None])[..., 0]
            y_m = psi_y = y  # the model starts at the plant's output
        else:
            y_m, psi_y = state.y_m, state.psi_y
            # the model's expected y(k): with the ideal gains y(k) = y_m(k)
            y = substitute_lost(y[..., None], lost, y_m[..., None])[..., 0]
            e = y - y_m  # e(k), zero where y(k) was lost
            if self.rule == "normalised":  # phi(k-1)
                regressor = _regressor(state.r_prev, state.y_prev, self.offset)
            else:  # MIT: psi(k), r and y filtered by the reference model
                regressor = _regressor(y_m, psi_y, self.offset)
            adapted = mrac_adapt(theta, e, regressor, self.gamma, self.alpha, self.rule)
            # no step with a lost y(k), nor with phi(k-1), psi_y(k) holding y_m
            step = correction_allowed(state.substituted, lost)
            theta = np.where(step[..., None], adapted, theta)
            innovation = np.where(lost, np.nan, e)
        substituted = regressor_holds_substitute(state.substituted, lost, 1)
        phi = _regressor(r, y, self.offset)  # phi(k)
        u = bound_input(np.sum(theta * phi, axis=-1), self.u_max)
        new = MRACState(
            theta,
            a_m * y_m + (1.0 - a_m) * r,  # y_m(k+1)
            a_m * psi_y + (1.0 - a_m) * y,  # psi_y(k+1)
            y,
            r,
            state.k + 1,
            substituted,
        )
        return u, new, Diagnostics(None, innovation)


def _regressor(r, y, offset: bool):
    """[r, -y] or [r, -y, -1], per loop: shape (..., s, m)."""
    parts = [r, -y] + ([np.full_like(y, -1.0)] if offset else [])
    return np.stack(parts, axis=-1)


class MRACController(PolicyIOSystem):
    """Direct model-reference adaptive controller, one first-order loop per output.

    The discrete-time form of the first-order MRAS of Åström & Wittenmark,
    *Adaptive Control*, 2nd ed. (1995), Chapter 5: Example 5.2 (the MIT
    rule) and Example 5.7 (the rule from stability theory), with the
    normalisation of the normalised MIT rule of Section 5.2. Decentralised:
    loop i sees only y_i and drives only u_i, assuming

        y_i(k+1) = a_i y_i(k) + b_i u_i(k) (+ c_i),    b_i > 0 (known sign),

    and ignoring any coupling between the loops.

    Parameters
    ----------
    s : int
        Number of plant outputs and inputs (loops).
    gamma : float
        Adaptation gain gamma > 0 (default 0.5).
    alpha : float
        alpha > 0 of the normalised rule's denominator alpha + phi' phi
        (default 0.1; unused by ``rule="mit"``).
    tau_m : float, optional
        Time constant (s) of the reference model, a_m = exp(-dt / tau_m)
        (default ``MRAC_TAU_M`` = 0.02 s).
    a_m : float, optional
        The reference-model pole itself, 0 <= a_m < 1, instead of
        ``tau_m``.
    theta0 : array_like, shape (m,) or (s, m), optional
        Initial [theta1, theta2, (theta3)], the same for every loop or per
        loop, m = 2 (3 with ``offset``). Default 0, as in Example 5.2:
        u = 0 until the error adapts it.
    offset : bool
        Add the adapted bias -theta3 to the law, for plants with a constant
        term c_i (default False: the two-gain structure of Examples 5.2 and
        5.7).
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max``. Default: no bound.
    rule : {"normalised", "mit"}
        Adaptation rule (default ``"normalised"``).
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    Reference: the controller's input ``r[i]`` at step k is y_d,k+1
    (docs/design.md), used as the model input r_i(k), so that
    y_m(k+1) = a_m y_m(k) + (1 - a_m) y_d,k+1, a model of unit static gain;
    with a_m = 0, y_m = y_d and the MRAC aims y(k+1) at y_d,k+1 like the
    one-step-ahead laws of the package.

    Law and error model. u(k) = theta(k)' phi(k) with
    phi(k) = [r(k), -y(k)], i.e. u = theta1 r - theta2 y (with ``offset``
    phi(k) = [r(k), -y(k), -1], u = theta1 r - theta2 y - theta3). On the
    plant above, y(k+1) = (a - b theta2) y(k) + b theta1 r(k) (+ c - b
    theta3); perfect model following holds at theta1* = (1 - a_m) / b,
    theta2* = (a - a_m) / b (theta3* = c / b), and e = y - y_m obeys

        e(k+1) = a_m e(k) + b phi(k)' (theta(k) - theta*).

    Normalised rule (``rule="normalised"``): the gradient step on e^2 / 2
    through the last term, normalised, taken at step k with the newest
    error e(k) = y(k) - y_m(k) and the regressor phi(k-1) that produced it:

        theta(k) = theta(k-1) - gamma e(k) phi(k-1) / (alpha + phi(k-1)' phi(k-1)).

    The unknown b > 0 is absorbed in gamma: the direction of the step
    needs sign(b) > 0 (a plant with b < 0 must be fed -u). It is the
    discrete counterpart of Example 5.7's dtheta1/dt = -gamma u_c e,
    dtheta2/dt = gamma y e, normalised as the normalised MIT rule of
    Section 5.2. Example 5.7's Lyapunov proof needs b / (p + a_m) to be
    strictly positive real, which the discrete b / (q - a_m) is not near
    the Nyquist frequency, so convergence here rests on gamma b small
    (well below 2) and a reference that varies slowly against a_m.

    MIT rule (``rule="mit"``): theta <- theta - gamma e de/dtheta with the
    sensitivities of Example 5.2 discretised. From y(k+1) = (a - b theta2)
    y(k) + b theta1 r(k): de/dtheta1 = b / (q - a + b theta2) r and
    de/dtheta2 = -b / (q - a + b theta2) y, approximated with
    q - a + b theta2 ~ q - a_m as (b / (1 - a_m)) times the reference
    model (1 - a_m) / (q - a_m) applied to r and y. The factor
    b / (1 - a_m) > 0 is absorbed in gamma:

        theta(k) = theta(k-1) - gamma e(k) [y_m(k), -psi_y(k), (-1)],
        psi_y(k+1) = a_m psi_y(k) + (1 - a_m) y(k),

    where the filtered r is y_m itself (and a filtered constant stays 1).
    The MIT rule is not normalised: its speed scales with the squared
    signal level (Section 5.2), so gamma must suit the signal amplitude.
    With a_m = 0, psi(k) = phi(k-1): the MIT rule is then the normalised
    rule without its denominator.

    Signs: e > 0 (output above the model) with r > 0 lowers theta1, with
    y > 0 raises theta2, and raises theta3. The input bound is applied
    after the law; while it is active the error model does not hold (the
    gains may wind up), so keep u_max above what model following needs.

    At k = 0 there is no adaptation and the model starts at the plant,
    y_m(0) = psi_y(0) = y(0). The zero state is a valid start (theta = 0,
    the default). State ``[theta (s x m, row-major), y_m (s), psi_y (s),
    y_prev (s), r_prev (s), k, substituted (s)]``. python-control
    ``params`` at simulation time: ``u_max``.

    Lost samples (:mod:`dualadapt.control.lost_samples`), loop by loop. The
    adaptation does not use a finite regressor of past outputs but the
    error e(k), phi(k-1) and, for the MIT rule, the IIR filter psi_y. A
    lost y_i(k) is replaced by the reference model's y_m,i(k), the value
    the error model expects (e(k) = 0): the law, phi(k) and psi_y(k+1) use
    it, so that with the ideal gains theta* a loss changes nothing at all.
    Loop i is not adapted at k (no e(k)) nor at k + 1, where phi(k) (the
    normalised rule) and psi_y(k+1) (the MIT rule, weight 1 - a_m) hold
    the stand-in; e(k+1) = y(k+1) - y_m(k+1) is measured again. From
    k + 2 on the MIT filter still remembers the stand-in with the weight
    (1 - a_m) a_m^j, as it remembers every past output: the sensitivity is
    an approximation anyway (see above), and the stand-in is the model's
    own expected output, not a value the plant contradicts.

    Defaults: gamma = 0.5, alpha = 0.1, the best of the grid of
    docs/baselines.md (``docs/experiments/tune_baselines.py``); tau_m =
    0.02 s (``MRAC_TAU_M``), a fast model, since its lag adds to the cost C
    measured against y_d. A smaller gamma adapts more slowly, a larger one
    is noisier; with the normalised rule the effective step is about
    gamma b for an input gain b, so gamma = 1 on a plant with b ~ 2 (the
    paper plant) is at the edge of stability. A plant with a constant term
    (f(0) != 0, the paper plant) needs ``offset=True``: without theta3 the
    law cannot hold the output where f pushes it. The measured costs are in
    docs/baselines.md.

    Examples
    --------
    >>> from dualadapt.control.baselines.mrac import MRACController
    >>> ctrl = MRACController(2, a_m=0.2, u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels, ctrl.nstates
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'], 15)
    """

    def __init__(
        self,
        s: int,
        *,
        gamma: float = 0.5,
        alpha: float = 0.1,
        tau_m: float | None = None,
        a_m: float | None = None,
        theta0=None,
        offset: bool = False,
        u_max: float | None = None,
        rule: str = "normalised",
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
    ):
        owner = "MRACController"
        s = check_positive_int(s, "s", owner)
        dt = check_positive_real(dt, "dt", owner)
        gamma = check_positive_real(gamma, "gamma", owner)
        alpha = check_positive_real(alpha, "alpha", owner)
        a_m = reference_model_pole(dt, tau_m, a_m, owner)
        if rule not in MRAC_RULES:
            raise parameter_error(
                "rule", owner, f"be one of {sorted(MRAC_RULES)}", rule
            )
        check_flag(offset, "offset", owner)
        m = 3 if offset else 2
        if theta0 is None:
            theta0 = np.zeros((s, m))
        else:
            shape = (m,) if np.ndim(theta0) == 1 else (s, m)
            theta0 = check_matrix(theta0, shape, "theta0", owner)
            theta0 = np.broadcast_to(theta0, (s, m)).copy()
        u_max = check_input_bound(u_max, owner)
        super().__init__(
            MRACPolicy(s, a_m, gamma, alpha, theta0, rule, offset, u_max),
            dt=dt,
            name=name,
            inputs=inputs,
            outputs=outputs,
            owner=owner,
        )

    def summary(self) -> list[str]:
        """The model, the rule and the gains in short form.

        Returns
        -------
        list of str
        """
        pol = self.policy
        law = "theta1_i r_i - theta2_i y_i" + (" - theta3_i" if pol.offset else "")
        return [
            f"s = {pol.s} decentralised first-order loops, u_i = {law}; "
            f"reference model a_m = {pol.a_m:.4g}",
            f"rule = {pol.rule}, gamma = {pol.gamma:.4g}, alpha = {pol.alpha:.4g}, "
            f"theta0 = {short_form(pol.theta0)}, u_max = {short_form(pol.u_max)}",
        ]
