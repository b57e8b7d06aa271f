"""Indirect self-tuning regulator (STR): RLS with forgetting + pole placement.

After K. J. Åström and B. Wittenmark, *Adaptive Control*, 2nd ed.,
Addison-Wesley, 1995: Chapter 3 ("Deterministic self-tuning regulators"),
the indirect STR of Algorithm 3.2, whose design step is the minimum-degree
pole placement of Algorithm 3.1 (the Diophantine equation
A R + B S = A_m A_o, the law R u = T u_c - S y), and whose estimator is the
recursive least squares with exponential forgetting of Section 2.2.
Decentralised: one SISO ARX model and one design per output i, from its own
y_i and u_i only,

    y_i(k+1) = -a1 y_i(k) - ... - a_na y_i(k-na+1)
               + b0 u_i(k) + ... + b_(nb-1) u_i(k-nb+1) + c,

for n_a = 1 or 2. The equations and their numbers are in
:class:`STRController`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ... import preset
from ..._validation import (
    check_covariance,
    check_flag,
    check_matrix,
    check_positive_int,
    check_positive_real,
    check_real,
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
    check_initial_covariance,
    check_input_bound,
    with_input_bound,
)
from .mrac import MRAC_TAU_M, reference_model_pole

__all__ = [
    "STR_PRESET",
    "STRController",
    "STRPolicy",
    "STRState",
    "correct_loops",
    "loop_parameters",
    "rls_forgetting",
    "str_design",
    "str_law",
]

#: Defaults of :class:`STRController`: forgetting factor lambda, prior
#: covariance P0 = P0 I, the guard |B(1)| >= b_min (only there to keep the
#: law defined) and the reference-model time constant (s), the same as
#: :class:`MRACController`'s. See the class Notes for the measurements.
STR_PRESET = {"lam": 0.95, "P0": 10.0, "b_min": 0.01, "tau_m": MRAC_TAU_M}

#: Coefficients of one loop's design, in this order, in ``STRState.design``:
#: u(k) = -r1 u(k-1) + t0 r(k) + t1 r(k-1) - s0 y(k) - s1 y(k-1) + v.
DESIGN_FIELDS = ("r1", "s0", "s1", "t0", "t1", "v")


def rls_forgetting(theta, P, phi, y, lam: float):
    """Recursive least squares with exponential forgetting, one step, batched.

    Åström & Wittenmark (1995), Section 2.2 (RLS, Theorem 2.1, with the
    forgetting factor lambda of "time-varying parameters"):

        eps = y - phi' theta
        K = P phi / (lambda + phi' P phi)
        theta <- theta + K eps
        P <- (I - K phi') P / lambda       (then symmetrised)

    Parameters
    ----------
    theta : ndarray, shape (..., d)
        theta(k-1).
    P : ndarray, shape (..., d, d)
        P(k-1).
    phi : ndarray, shape (..., d)
        The regressor phi(k-1) of y(k) = phi(k-1)' theta.
    y : ndarray, shape (...)
        y(k).
    lam : float
        Forgetting factor, 0 < lambda <= 1.

    Returns
    -------
    theta : ndarray, shape (..., d)
    P : ndarray, shape (..., d, d)
    eps : ndarray, shape (...)
        The prediction error y(k) - phi(k-1)' theta(k-1).

    Examples
    --------
    >>> import numpy as np
    >>> from dualadapt.control.baselines.self_tuning import rls_forgetting
    >>> theta, P = np.zeros(2), 1e6 * np.eye(2)
    >>> for phi in ([1.0, 0.0], [0.0, 1.0], [1.0, 1.0]):
    ...     phi = np.array(phi)
    ...     theta, P, _ = rls_forgetting(theta, P, phi, 2 * phi[0] - phi[1], 1.0)
    >>> np.round(theta, 4)
    array([ 2., -1.])
    """
    eps = y - np.sum(phi * theta, axis=-1)
    Pphi = (P @ phi[..., :, None])[..., 0]
    K = Pphi / (lam + np.sum(phi * Pphi, axis=-1))[..., None]
    theta = theta + K * eps[..., None]
    P = (P - K[..., :, None] * Pphi[..., None, :]) / lam  # (I - K phi') P / lambda
    return theta, 0.5 * (P + P.swapaxes(-1, -2)), eps


def loop_parameters(theta0, z0, batch: tuple, s: int, d: int, owner: str):
    """Each loop's initial parameters, ``z0`` if given, else ``theta0``.

    Shared by the per-loop RLS controllers (STR, GPC).

    Parameters
    ----------
    theta0 : ndarray, shape (d,)
        The prior of one loop.
    z0 : array_like, shape (*batch, s d), or None
        Initial parameters, loop i's at ``z0[..., i d:(i + 1) d]``.
    batch : tuple of int
        Batch shape (implied by ``z0`` if given).
    s, d : int
        Loops and parameters per loop.
    owner : str
        Name used in error messages.

    Returns
    -------
    theta : ndarray, shape (*batch, s, d)
    batch : tuple of int

    Raises
    ------
    ct.ControlDimension
        If the last axis of ``z0`` is not s d, or its leading axes differ
        from a non-empty ``batch``.
    """
    if z0 is None:
        batch = tuple(batch)
        return np.broadcast_to(theta0, (*batch, s, d)).copy(), batch
    z0 = np.asarray(z0, dtype=float)
    if z0.shape[-1:] != (s * d,) or (batch and z0.shape[:-1] != tuple(batch)):
        raise dimension_error("z0", owner, (*batch, s * d), z0.shape)
    batch = z0.shape[:-1]
    return z0.reshape(*batch, s, d).copy(), batch


def correct_loops(theta, P, phi, y, *, k: int, substituted, y_start, lam: float):
    """One sample of per-loop RLS under the lost-sample rule (STR, GPC).

    A loop whose y_i(k) is not finite follows
    :mod:`dualadapt.control.lost_samples`: its one-step prediction
    phi_i(k-1)' theta_i(k-1) (at k = 0, ``y_start``, the zero history's
    y_i(-1)) stands in for y_i(k), and no correction pairs y_i(k) with a
    regressor that holds a prediction (``substituted``).

    Parameters
    ----------
    theta, P : ndarray, shapes (..., s, d), (..., s, d, d)
        theta_i(k-1), P_i(k-1).
    phi : ndarray, shape (..., s, d)
        phi_i(k-1).
    y : ndarray, shape (..., s)
        y(k).
    k : int
        The step; at k = 0 nothing is corrected.
    substituted : ndarray, shape (..., s)
        Regressors from phi_i(k-1) on that hold a prediction.
    y_start : ndarray, shape (..., s)
        What stands in for a lost y_i(0).
    lam : float
        Forgetting factor.

    Returns
    -------
    theta, P : ndarray
        theta_i(k), P_i(k) (unchanged where not corrected).
    y : ndarray, shape (..., s)
        y(k) with the predictions in place of lost samples.
    innovation : ndarray, shape (..., s), or None
        eps_i(k), NaN where not corrected; None at k = 0.
    lost : ndarray of bool, shape (..., s, 1)
        The lost samples, per loop.
    """
    lost = is_lost(y[..., None])  # per loop: loop i's sample is y_i(k)
    if k == 0:
        y = substitute_lost(y[..., None], lost, y_start[..., None])[..., 0]
        return theta, P, y, None, lost
    y_hat = np.sum(phi * theta, axis=-1)  # phi_i(k-1)' theta_i(k-1)
    y = substitute_lost(y[..., None], lost, y_hat[..., None])[..., 0]
    # no correction pairs y_i(k) with a predicted y_i in phi_i(k-1)
    good = correction_allowed(substituted, lost)
    new_theta, new_P, eps = rls_forgetting(theta, P, phi, y, lam)
    theta = np.where(good[..., None], new_theta, theta)
    P = np.where(good[..., None, None], new_P, P)
    return theta, P, y, np.where(good, eps, np.nan), lost


def _split(theta, n_a: int, n_b: int):
    """(a1, a2, b0, b1, c) of theta, zeros where the model has none."""
    zero = np.zeros(theta.shape[:-1])
    a1 = theta[..., 0]
    a2 = theta[..., 1] if n_a == 2 else zero
    b0 = theta[..., n_a]
    b1 = theta[..., n_a + 1] if n_b == 2 else zero
    c = theta[..., n_a + n_b] if theta.shape[-1] > n_a + n_b else zero
    return a1, a2, b0, b1, c


def str_design(theta, n_a: int, n_b: int, p_m: float, p_o: float, b_min: float):
    """Minimum-degree pole placement for each loop's ARX estimate, batched.

    A(q) = q + a1 (n_a = 1) or q^2 + a1 q + a2 (n_a = 2),
    B(q) = b0 (n_a = 1) or b0 q + b1 (n_a = 2; b1 = 0 for n_b = 1), the
    operators of y(k+1) = -a1 y(k) - a2 y(k-1) + b0 u(k) + b1 u(k-1) + c,
    i.e. A(q) y(k+1-n_a) = B(q) u(k+1-n_a) + c. No zero is cancelled
    (B+ = 1, B- = B). The closed loop is A_m A_o with

    - n_a = 1: A_m = q - p_m, A_o = 1; R = 1, S = s0, T = t0:
      s0 = -(a1 + p_m) / b0, t0 = (1 - p_m) / b0.
    - n_a = 2: A_m = (q - p_m)^2, A_o = q - p_o; R = q + r1,
      S = s0 q + s1, T = t0 A_o: A R + B S = A_m A_o, i.e. the Sylvester
      system

          [ 1   b0  0  ] [r1]   [c1 - a1]
          [ a1  b1  b0 ] [s0] = [c2 - a2],   A_m A_o = q^3 + c1 q^2 + c2 q + c3,
          [ a2  0   b1 ] [s1]   [c3     ]

      solved by Cramer's rule with D = b1^2 - a1 b0 b1 + a2 b0^2 (the
      resultant of A and B, zero when they share a root), and
      t0 = A_m(1) / B(1).

    T = t0 A_o gives unit static gain, y = t0 B / A_m r. The offset c is
    cancelled by the constant v = -R(1) c / B(1): R A y = B (T r - S y + v)
    + R(1) c makes the constant terms B(1) v + R(1) c vanish.

    Parameters
    ----------
    theta : ndarray, shape (..., d)
        [a1, (a2), b0, (b1), (c)] per loop.
    n_a, n_b : int
        Model orders, n_a in {1, 2}, 1 <= n_b <= n_a.
    p_m : float
        Reference-model pole, 0 <= p_m < 1.
    p_o : float
        Observer pole (n_a = 2), 0 <= p_o < 1.
    b_min : float
        The design is defined where |B(1)| >= b_min and, for n_a = 2,
        |D| >= b_min^2.

    Returns
    -------
    design : ndarray, shape (..., 6)
        [r1, s0, s1, t0, t1, v] (:data:`DESIGN_FIELDS`), t1 = -t0 p_o; NaN
        where not defined.
    defined : ndarray of bool, shape (...)
    """
    a1, a2, b0, b1, c = _split(theta, n_a, n_b)
    zero = np.zeros_like(a1)
    with np.errstate(divide="ignore", invalid="ignore"):
        B1 = b0 + b1  # B(1)
        if n_a == 1:
            defined = np.abs(b0) >= b_min
            r1, s1 = zero, zero
            s0 = -(a1 + p_m) / b0
            t0 = (1.0 - p_m) / b0
            t1 = zero
        else:
            c1 = -2.0 * p_m - p_o  # (q - p_m)^2 (q - p_o)
            c2 = p_m * p_m + 2.0 * p_m * p_o
            c3 = -p_m * p_m * p_o
            g1, g2, g3 = c1 - a1, c2 - a2, c3
            D = b1 * b1 - a1 * b0 * b1 + a2 * b0 * b0
            defined = (np.abs(B1) >= b_min) & (np.abs(D) >= b_min * b_min)
            r1 = (g1 * b1 * b1 - g2 * b0 * b1 + g3 * b0 * b0) / D
            s0 = (g2 * b1 - g3 * b0 - g1 * a1 * b1 + g1 * a2 * b0) / D
            s1 = (g3 * b1 - a1 * b0 * g3 + a2 * b0 * g2 - a2 * b1 * g1) / D
            t0 = (1.0 - p_m) ** 2 / B1
            t1 = -t0 * p_o
        v = -(1.0 + r1) * c / B1  # -R(1) c / B(1)
    design = np.stack([r1, s0, s1, t0, t1, v], axis=-1)
    design = np.where(defined[..., None], design, np.nan)
    return design, defined


def str_law(design, y, y_prev, u_prev, r, r_prev):
    """u(k) of R u = T r - S y + v, per loop, batched.

    u(k) = -r1 u(k-1) + t0 r(k) + t1 r(k-1) - s0 y(k) - s1 y(k-1) + v.

    Parameters
    ----------
    design : ndarray, shape (..., 6)
        [r1, s0, s1, t0, t1, v].
    y, y_prev, u_prev, r, r_prev : ndarray, shape (...)
        y(k), y(k-1), u(k-1), r(k), r(k-1).

    Returns
    -------
    ndarray, shape (...)
    """
    r1, s0, s1, t0, t1, v = np.moveaxis(design, -1, 0)
    return -r1 * u_prev + t0 * r + t1 * r_prev - s0 * y - s1 * y_prev + v


class STRState(NamedTuple):
    """State of :class:`STRPolicy` at step k, before y(k) (batched).

    Attributes
    ----------
    theta : ndarray, shape (..., s, d)
        theta_i(k-1) of each loop's ARX model.
    P : ndarray, shape (..., s, d, d)
        P_i(k-1).
    design : ndarray, shape (..., s, 6)
        The last defined design [r1, s0, s1, t0, t1, v] per loop.
    phi : ndarray, shape (..., s, d)
        phi_i(k-1) = [-y_i(k-1), (-y_i(k-2)), u_i(k-1), (u_i(k-2)), (1)].
    r_prev : ndarray, shape (..., s)
        r(k-1) = y_d,k.
    k : int
        Samples taken so far.
    substituted : ndarray, shape (..., s)
        Per loop, how many regressors from phi_i(k-1) on hold a predicted
        y_i in place of a lost one; loop i is not corrected until it is 0
        (:mod:`dualadapt.control.lost_samples`).
    """

    theta: np.ndarray
    P: np.ndarray
    design: np.ndarray
    phi: np.ndarray
    r_prev: np.ndarray
    k: int
    substituted: np.ndarray


@dataclass(frozen=True, eq=False)
class STRPolicy:
    """One step of the decentralised indirect STR, batched (a policy).

    Step k: if k >= 1, correct each loop's (theta_i, P_i) with y_i(k) and
    phi_i(k-1) (:func:`rls_forgetting`); redesign (:func:`str_design`),
    keeping the last design where the new one is not defined; u(k) by
    :func:`str_law` with r(k) = y_d,k+1, bounded by ``u_max``; shift the
    regressor with y(k) and the applied u(k). A lost y_i(k) follows
    :mod:`dualadapt.control.lost_samples` loop by loop (see
    :meth:`advance`).

    Parameters
    ----------
    s : int
        Number of loops.
    n_a, n_b : int
        Model orders.
    offset : bool
        Whether the model has the constant c.
    lam : float
        Forgetting factor.
    P0 : ndarray, shape (d, d)
        Initial covariance of every loop.
    theta0 : ndarray, shape (s, d)
        Initial parameters.
    p_m, p_o : float
        Reference-model and observer poles.
    b_min : float
        Guard of the design.
    u_max : float or None
    """

    s: int
    n_a: int
    n_b: int
    offset: bool
    lam: float
    P0: np.ndarray
    theta0: np.ndarray
    p_m: float
    p_o: float
    b_min: float
    u_max: float | None = None

    state_type = STRState
    param_names = ("u_max",)

    @property
    def d(self) -> int:
        """Parameters per loop, n_a + n_b (+ 1 with the offset)."""
        return self.n_a + self.n_b + int(self.offset)

    @property
    def state_fields(self) -> tuple:
        """The packed state: theta, P, design, phi(k-1), r(k-1), k and, per
        loop, the regressors still to come that hold a substituted output."""
        s, d = self.s, self.d
        return (
            StateField("theta", (s, d)),
            StateField("P", (s, d, d)),
            StateField("design", (s, len(DESIGN_FIELDS))),
            StateField("phi", (s, d)),
            StateField("r_prev", (s,)),
            StateField("k", (), integer=True),
            StateField("substituted", (s,)),
        )

    def design(self, theta):
        """:func:`str_design` with this policy's orders and poles.

        Parameters
        ----------
        theta : ndarray, shape (..., s, d)

        Returns
        -------
        design : ndarray, shape (..., s, 6)
        defined : ndarray of bool, shape (..., s)
        """
        return str_design(theta, self.n_a, self.n_b, self.p_m, self.p_o, self.b_min)

    def with_params(self, u_max=None) -> STRPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound |u_i| <= u_max, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        STRPolicy
        """
        return with_input_bound(self, u_max, "STRController")

    def with_applied_input(self, state: STRState, u) -> STRState:
        """The state with u(k-1) in phi(k-1) replaced by the applied input.

        The RLS correction with y(k) then pairs it with the input that
        drove the plant, and the law's -r1 u(k-1) term uses it too.

        Parameters
        ----------
        state : STRState
            The state at step k, before :meth:`advance`.
        u : array_like, shape (..., s)
            The applied u(k-1) (at k = 0, the input u(-1) the plant had
            before the loop started; the zero history's is 0).

        Returns
        -------
        STRState
        """
        phi = state.phi.copy()
        phi[..., self.n_a] = u  # phi_i(k-1) = [-y_i(k-1), ..., u_i(k-1), ...]
        return state._replace(phi=phi)

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> STRState:
        """theta_0 (``z0`` if given), P_0, its design and zero history.

        ``rng`` is unused: the controller draws nothing.

        Parameters
        ----------
        batch : tuple of int
            Batch shape, the leading axes of the state's arrays (implied by
            ``z0`` if given).
        rng : object, optional
            Accepted for the policy protocol; unused.
        z0 : array_like, shape (*batch, s d), optional
            Initial parameters instead of ``theta0``, loop i's at
            ``z0[..., i d:(i + 1) d]``.

        Returns
        -------
        STRState

        Raises
        ------
        ct.ControlDimension
            If the last axis of ``z0`` is not s d, or its leading axes
            differ from a non-empty ``batch``.
        ValueError
            If the design of ``z0`` is not defined (|B(1)| < b_min).
        """
        s, d, owner = self.s, self.d, "STRController.initial_state"
        theta, batch = loop_parameters(self.theta0, z0, batch, s, d, owner)
        design, defined = self.design(theta)
        if not np.all(defined):
            raise parameter_error("z0", owner, _DEFINED, z0)
        P = np.broadcast_to(self.P0, (*batch, s, d, d)).copy()
        phi = np.zeros((*batch, s, d))
        if self.offset:
            phi[..., -1] = 1.0
        zeros = np.zeros
        return STRState(
            theta, P, design, phi, zeros((*batch, s)), 0, zeros((*batch, s))
        )

    def advance(self, state: STRState, y, y_d):
        """One sample: correct, redesign, u(k) from y(k) and r(k) = y_d,k+1.

        A loop whose y_i(k) is not finite (a lost sample) follows
        :mod:`dualadapt.control.lost_samples`: its one-step prediction
        phi_i(k-1)' theta_i(k-1) (at k = 0 the zero history's y_i(-1))
        stands in for y_i(k) in the law and the regressor, and the loop is
        not corrected at k nor at the n_a steps after it, whose phi_i(j-1)
        still holds the prediction.

        Parameters
        ----------
        state : STRState
            The state at step k.
        y : ndarray, shape (..., s)
            y(k).
        y_d : ndarray, shape (..., s)
            y_d,k+1, used as r(k).

        Returns
        -------
        u : ndarray, shape (..., s)
            u(k), bounded by ``u_max``.
        state : STRState
            The state at step k + 1.
        diagnostics : Diagnostics
            sum_i tr P_i(k) and the prediction errors eps(k) (None at k = 0).
        """
        y = np.array(y, dtype=float)  # copies: the state keeps y(k), r(k)
        r = np.array(y_d, dtype=float)
        shape = np.broadcast_shapes(y.shape, r.shape, state.r_prev.shape)
        y, r = np.broadcast_to(y, shape), np.broadcast_to(r, shape)
        design, phi = state.design, state.phi
        if state.k == 0:
            check_initial_covariance(state.P, "STRController")
        theta, P, y, innovation, lost = correct_loops(
            state.theta,
            state.P,
            phi,
            y,
            k=state.k,
            substituted=state.substituted,
            y_start=-phi[..., 0],  # no prediction yet: y_i(-1) of the zero history
            lam=self.lam,
        )
        if state.k > 0:
            new_design, defined = self.design(theta)
            design = np.where(defined[..., None], new_design, design)
        substituted = regressor_holds_substitute(state.substituted, lost, self.n_a)
        n_a = self.n_a
        y_prev, u_prev = -phi[..., 0], phi[..., n_a]
        u = str_law(design, y, y_prev, u_prev, r, state.r_prev)
        u = bound_input(u, self.u_max)
        new_phi = _shift(phi, y, u, n_a, self.n_b)
        trace = np.trace(P, axis1=-2, axis2=-1).sum(axis=-1)
        return (
            u,
            STRState(theta, P, design, new_phi, r, state.k + 1, substituted),
            Diagnostics(trace, innovation),
        )


def _shift(phi, y, u, n_a: int, n_b: int):
    """phi(k) from phi(k-1), y(k) and u(k)."""
    new = phi.copy()
    new[..., 1:n_a] = phi[..., : n_a - 1]
    new[..., 0] = -y
    new[..., n_a + 1 : n_a + n_b] = phi[..., n_a : n_a + n_b - 1]
    new[..., n_a] = u
    return new


_DEFINED = (
    "give a model whose pole-placement design is defined (|B(1)| >= b_min and, "
    "for n_a = 2, |b1^2 - a1 b0 b1 + a2 b0^2| >= b_min^2) in every loop"
)


class STRController(PolicyIOSystem):
    """Indirect self-tuning regulator: RLS with forgetting + pole placement.

    Åström & Wittenmark, *Adaptive Control*, 2nd ed. (1995), Chapter 3:
    Algorithm 3.2 (indirect STR) with the minimum-degree pole placement of
    Algorithm 3.1 and the RLS with exponential forgetting of Section 2.2.
    Decentralised: output i is modelled from its own y_i and u_i,

        y_i(k+1) = -a1 y_i(k) [- a2 y_i(k-1)] + b0 u_i(k) [+ b1 u_i(k-1)] + c,

    and each loop gets its own SISO design; the coupling between loops is
    ignored (it acts on each loop as an unmodelled disturbance, which the
    forgetting and the offset c partly absorb).

    Parameters
    ----------
    s : int
        Number of plant outputs and inputs (loops).
    n_a : {1, 2}
        Order of A (default 1).
    n_b : int, optional
        Number of b coefficients, 1 <= n_b <= n_a (default n_a).
    offset : bool
        Estimate the constant c and cancel it (default True).
    lam : float
        Forgetting factor lambda, 0 < lambda <= 1 (default 0.95).
    P0 : float or array_like, shape (d, d), optional
        Initial covariance of every loop, d = n_a + n_b + offset: a number
        p (p I) or a symmetric positive definite matrix (default 10 I).
    theta0 : array_like, shape (d,) or (s, d), optional
        Initial [a1, (a2), b0, (b1), (c)], the same for every loop or per
        loop. Default: A = q (n_a = 1) or (q - 0.5)^2 (n_a = 2), B = 1
        (n_a = 1) or q (n_a = 2), c = 0, i.e. b0 = 1: a model whose design
        is defined, with the usual guess of a positive input gain (for
        n_a = 2, A = q^2 would share the root 0 with B = q).
    tau_m : float, optional
        Time constant (s) of the reference model, p_m = exp(-dt / tau_m)
        (default 0.02 s, the same as :class:`MRACController`).
    p_m : float, optional
        The reference-model pole itself, 0 <= p_m < 1, instead of
        ``tau_m``.
    p_o : float
        Observer pole, A_o = q - p_o, for n_a = 2 (default 0: A_o = q);
        n_a = 1 has A_o = 1 and ignores it.
    b_min : float
        Guard: a loop's design is recomputed only where ``|B(1)| >= b_min``
        (and, for n_a = 2, ``|D| >= b_min^2``, D the resultant of A and B);
        elsewhere the last defined design is kept (default 0.01).
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max``; the estimator learns from the
        bounded u. Default: no bound.
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    Estimation (Section 2.2, RLS with forgetting), per loop, at step k with
    phi(k-1) = [-y(k-1), (-y(k-2)), u(k-1), (u(k-2)), (1)]:

        eps(k) = y(k) - phi(k-1)' theta(k-1),
        K(k) = P(k-1) phi(k-1) / (lambda + phi(k-1)' P(k-1) phi(k-1)),
        theta(k) = theta(k-1) + K(k) eps(k),
        P(k) = (I - K(k) phi(k-1)') P(k-1) / lambda.

    Design (Algorithm 3.1 with B+ = 1, no cancelled zeros;
    ``str_design``): A R + B S = A_m A_o, T = t0 A_o,
    t0 = A_m(1) / B(1), with

    - n_a = 1: A_m = q - p_m, A_o = 1, so R = 1 and

          u(k) = [(1 - p_m) r(k) + (a1 + p_m) y(k) - c] / b0,

      which makes y(k+1) = p_m y(k) + (1 - p_m) r(k) exactly for the true
      model;
    - n_a = 2: A_m = (q - p_m)^2, A_o = q - p_o, the Sylvester system of
      ``str_design``, and
      u(k) = -r1 u(k-1) + t0 (r(k) - p_o r(k-1)) - s0 y(k) - s1 y(k-1) + v.

    The constant v = -R(1) c / B(1) cancels the offset. Reference: the
    input ``r[i]`` at step k is y_d,k+1, used as the command r(k) = u_c(k)
    of A&W, so y(k+1) follows p_m y(k) + (1 - p_m) y_d,k+1 (n_a = 1; with
    p_m = 0 the one-step-ahead aim of the package's other laws).

    Guard: the law divides by B(1) (b0 for n_a = 1) and by D. A redesign is
    used only where ``|B(1)| >= b_min`` (and ``|D| >= b_min^2``); elsewhere the
    loop keeps its last defined design, so the law is always defined.
    theta0 (or ``z0``) must give a defined design. No sign of b is assumed
    by the design (the estimate's sign is used); b0 = 1 at the start
    encodes the usual guess of a positive input gain.

    With lambda < 1 and no excitation (a constant reference and little
    noise) P grows as lambda^-k in the unexcited directions (estimator
    windup); lambda = 1 avoids it for a time-invariant plant.

    n_a = 2 needs a plant that is really of second order: on a first-order
    plant the model has a common factor of A and B, D -> 0, and the guard
    holds the design. A lost sample (non-finite y_i) follows
    :mod:`dualadapt.control.lost_samples` loop by loop: loop i's one-step
    prediction phi_i(k-1)' theta_i(k-1) stands in for y_i(k) in the law
    and in phi_i(k), and loop i is not corrected at k nor at the n_a steps
    after it, whose phi_i(j-1) still holds the prediction (``substituted``
    counts them down); a skipped step keeps theta_i and P_i as they were.
    State ``[theta (s x d), P (s x d x d), design (s x 6), phi (s x d),
    r_prev (s), k, substituted (s)]``; start from :meth:`initial_state` (a
    zero state has P = 0 and is refused). python-control ``params`` at
    simulation time: ``u_max``.

    lambda = 0.95 was chosen on the benchmark suite with tuning seeds the
    reported studies do not use (docs/baselines.md,
    docs/experiments/tune_baselines.py): it scored best of 0.95, 0.99 and
    0.999 over six problems. P0 = 10 I trades speed against trust: a
    smaller P0 adapts more slowly, a larger one lets the wild estimates of
    the first few samples drive the certainty-equivalence design. Part of
    the gap to the Known-model reference is the reference model's lag
    (tau_m = 0.02 s, p_m = 0.37); ``tests/test_self_tuning.py`` records the
    ratios with p_m = 0.37 and p_m = 0. A plant with a constant term (the
    paper plant) needs ``offset``.

    Examples
    --------
    >>> from dualadapt.control.baselines.self_tuning import STRController
    >>> ctrl = STRController(2, u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels, ctrl.nstates
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'], 47)
    """

    def __init__(
        self,
        s: int,
        n_a: int = 1,
        n_b: int | None = None,
        *,
        offset: bool = True,
        lam: float = STR_PRESET["lam"],
        P0=None,
        theta0=None,
        tau_m: float | None = None,
        p_m: float | None = None,
        p_o: float = 0.0,
        b_min: float = STR_PRESET["b_min"],
        u_max: float | None = None,
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
    ):
        owner = "STRController"
        s = check_positive_int(s, "s", owner)
        n_a = check_positive_int(n_a, "n_a", owner)
        if n_a > 2:
            raise parameter_error("n_a", owner, "be 1 or 2", n_a)
        n_b = n_a if n_b is None else check_positive_int(n_b, "n_b", owner)
        if n_b > n_a:
            raise parameter_error("n_b", owner, f"satisfy 1 <= n_b <= n_a = {n_a}", n_b)
        check_flag(offset, "offset", owner)
        lam = check_real(
            lam, "lam", owner, "be a real number in (0, 1]", lambda v: 0.0 < v <= 1.0
        )
        dt = check_positive_real(dt, "dt", owner)
        p_m = reference_model_pole(dt, tau_m, p_m, owner, name="p_m")
        p_o = check_unit_interval(p_o, "p_o", owner)
        b_min = check_positive_real(b_min, "b_min", owner)
        d = n_a + n_b + int(offset)
        P0 = STR_PRESET["P0"] if P0 is None else P0
        P0 = check_covariance(P0, d, "P0", owner)  # a number p: p I
        if theta0 is None:
            theta0 = np.zeros((s, d))
            theta0[:, n_a] = 1.0  # b0 = 1
            if n_a == 2:  # A = (q - 0.5)^2: A = q^2 and B = q would share q
                theta0[:, :2] = [-1.0, 0.25]
        else:
            shape = (d,) if np.ndim(theta0) == 1 else (s, d)
            theta0 = check_matrix(theta0, shape, "theta0", owner)
            theta0 = np.broadcast_to(theta0, (s, d)).copy()
        u_max = check_input_bound(u_max, owner)
        policy = STRPolicy(
            s, n_a, n_b, offset, float(lam), P0, theta0, p_m, p_o, b_min, u_max
        )
        if not np.all(policy.design(theta0)[1]):
            raise parameter_error("theta0", owner, _DEFINED, theta0)
        super().__init__(
            policy, dt=dt, name=name, inputs=inputs, outputs=outputs, owner=owner
        )

    def summary(self) -> list[str]:
        """The model, the design and the estimator in short form.

        Returns
        -------
        list of str
        """
        pol = self.policy
        names = ["a1", "a2"][: pol.n_a] + ["b0", "b1"][: pol.n_b]
        terms = ", ".join(names + (["c"] if pol.offset else []))
        observer = f", A_o = q - {pol.p_o:.4g}" if pol.n_a == 2 else ""
        return [
            f"s = {pol.s} decentralised ARX loops (n_a = {pol.n_a}, n_b = {pol.n_b}: "
            f"{terms}), pole placement p_m = {pol.p_m:.4g}{observer}",
            f"lambda = {pol.lam:.4g}, P0 = {short_form(pol.P0)}, "
            f"b_min = {pol.b_min:.4g}, u_max = {short_form(pol.u_max)}",
        ]
