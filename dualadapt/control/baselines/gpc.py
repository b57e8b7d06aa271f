"""Generalized predictive control (GPC) on an RLS-identified ARX model.

After D. W. Clarke, C. Mohtadi and P. S. Tuffs, "Generalized predictive
control -- Part I. The basic algorithm", *Automatica* 23(2), 137-148, 1987
(Part I, Sec. 2-3): the CARIMA model with integrated noise, the Diophantine
identity 1 = E_j A Delta + q^-j F_j, the j-step predictions
y(k+j) = G_j Delta u(k+j-1) + F_j y(k), and the receding-horizon
least-squares increment Delta u = (G'G + lam I)^-1 G'(w - f), of which the
first element is applied. The model of each loop is identified by the
recursive least squares with exponential forgetting of the STR
(``rls_forgetting`` of :mod:`dualadapt.control.baselines.self_tuning`).
Decentralised as :class:`~dualadapt.control.baselines.self_tuning.STRController`:
one SISO model and one GPC per output i, from its own y_i and u_i.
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
    parameter_error,
    short_form,
)
from ..lost_samples import (
    regressor_holds_substitute,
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
from .self_tuning import STR_PRESET, correct_loops, loop_parameters

__all__ = [
    "GPC_PRESET",
    "GPCController",
    "GPCPolicy",
    "GPCState",
    "gpc_increment",
]

#: Defaults of :class:`GPCController`: the horizons N1, N2, Nu and the
#: control weighting lam of the law (Clarke et al.'s recommendations, see
#: the class Notes), and the RLS front end, forgetting factor and prior
#: covariance P0 I, taken over from :data:`STR_PRESET` unchanged.
GPC_PRESET = {
    "N1": 1,
    "N2": 10,
    "Nu": 1,
    "lam": 0.01,
    "forgetting": STR_PRESET["lam"],
    "P0": STR_PRESET["P0"],
}


def _conv(p, q):
    """Coefficients of the product of two polynomials in q^-1, batched."""
    n, m = p.shape[-1], q.shape[-1]
    out = np.zeros(np.broadcast_shapes(p.shape[:-1], q.shape[:-1]) + (n + m - 1,))
    for i in range(n):
        out[..., i : i + m] += p[..., i : i + 1] * q
    return out


def gpc_increment(a, b, y_past, du_past, w, N1: int, N2: int, Nu: int, lam: float):
    """The GPC control increments for a known CARIMA model, batched.

    The model (Clarke et al. 1987, Part I, Sec. 2) is
    A(q^-1) y(t) = B(q^-1) u(t-1) + e(t) / Delta, Delta = 1 - q^-1, with
    A = 1 + a1 q^-1 + ... + a_na q^-na and
    B = b0 + b1 q^-1 + ... + b_(nb-1) q^-(nb-1). With A~ = Delta A, the
    Diophantine identity 1 = E_j A~ + q^-j F_j (deg E_j = j - 1,
    deg F_j = na) is solved by the recursion E_1 = 1, F_1 = q (1 - A~),
    E_(j+1) = E_j + f_(j,0) q^-j, f_(j+1,i) = f_(j,i+1) - f_(j,0) a~_(i+1)
    (Part I, Sec. 2). Then

        y(k+j) = G_j Delta u(k+j-1) + F_j y(k),   G_j = E_j B,

    whose first j coefficients g_0 ... g_(j-1) are the step response of
    B / A and do not depend on j. Splitting the future increments off,
    y = G Delta u~ + f for j = N1 ... N2, with G[j - N1, l] = g_(j-1-l)
    (zero for l > j - 1) and the free response
    f_j = F_j y(k) + sum_(i >= j) (E_j B)_i Delta u(k+j-1-i) (the past
    increments only). The increments over Nu moves, Delta u(k+l) = 0 for
    l >= Nu, minimise ||w - y||^2 + lam ||Delta u~||^2:

        Delta u~ = (G'G + lam I)^-1 G'(w - f)       (Part I, Sec. 3).

    Parameters
    ----------
    a : ndarray, shape (..., na)
        [a1, ..., a_na].
    b : ndarray, shape (..., nb)
        [b0, ..., b_(nb-1)].
    y_past : ndarray, shape (..., na + 1)
        [y(k), y(k-1), ..., y(k-na)].
    du_past : ndarray, shape (..., nb - 1)
        [Delta u(k-1), ..., Delta u(k-nb+1)].
    w : ndarray, shape (...)
        The reference, held constant over the horizon.
    N1, N2 : int
        Prediction horizon, 1 <= N1 <= N2.
    Nu : int
        Control horizon, 1 <= Nu <= N2.
    lam : float
        Control weighting, lam >= 0.

    Returns
    -------
    du : ndarray, shape (..., Nu)
        Delta u(k), ..., Delta u(k+Nu-1); the law applies the first.
    G : ndarray, shape (..., N2 - N1 + 1, Nu)
    f : ndarray, shape (..., N2 - N1 + 1)

    Examples
    --------
    y(t) = 0.8 y(t-1) + 0.5 u(t-1) at rest at y = 0, aiming at w = 1 with
    N1 = N2 = Nu = 1 and lam = 0: the deadbeat increment 1 / 0.5.

    >>> import numpy as np
    >>> from dualadapt.control.baselines.gpc import gpc_increment
    >>> du, G, f = gpc_increment(np.array([-0.8]), np.array([0.5]),
    ...                          np.zeros(2), np.zeros(0), 1.0, 1, 1, 1, 0.0)
    >>> du
    array([2.])
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    y_past, du_past = np.asarray(y_past, float), np.asarray(du_past, float)
    na, nb = a.shape[-1], b.shape[-1]
    batch = np.broadcast_shapes(
        a.shape[:-1], b.shape[:-1], y_past.shape[:-1], du_past.shape[:-1], np.shape(w)
    )
    one = np.ones(batch + (1,))
    A = np.concatenate([one, np.broadcast_to(a, batch + (na,))], axis=-1)
    A_t = A - np.concatenate([np.zeros_like(one), A], axis=-1)[..., :-1]
    A_t = np.concatenate([A_t, -A[..., -1:]], axis=-1)  # Delta A, length na + 2
    F = -A_t[..., 1:]  # F_1 = q (1 - A~), length na + 1
    E = one.copy()
    n_rows = N2 - N1 + 1
    f = np.zeros(batch + (n_rows,))
    for j in range(1, N2 + 1):
        if j >= N1:
            EB = _conv(E, np.broadcast_to(b, batch + (nb,)))  # length j + nb - 1
            past = np.sum(EB[..., j:] * du_past, axis=-1)  # Delta u(k-1), ...
            f[..., j - N1] = np.sum(F * y_past, axis=-1) + past
        if j < N2:  # E_(j+1), F_(j+1)
            f0 = F[..., :1]
            E = np.concatenate([E, f0], axis=-1)
            F = (
                np.concatenate([F[..., 1:], np.zeros_like(f0)], axis=-1)
                - f0 * A_t[..., 1:]
            )
    g = _conv(E, np.broadcast_to(b, batch + (nb,)))[..., :N2]  # g_0 ... g_(N2-1)
    G = np.zeros(batch + (n_rows, Nu))
    for r, j in enumerate(range(N1, N2 + 1)):
        for col in range(min(Nu, j)):
            G[..., r, col] = g[..., j - 1 - col]
    Gt = np.swapaxes(G, -1, -2)
    H = Gt @ G + lam * np.eye(Nu)
    rhs = (Gt @ (np.asarray(w, float)[..., None] - f)[..., None])[..., 0]
    du = (np.linalg.pinv(H) @ rhs[..., None])[..., 0]
    return du, G, f


class GPCState(NamedTuple):
    """State of :class:`GPCPolicy` at step k, before y(k) (batched).

    Attributes
    ----------
    theta : ndarray, shape (..., s, d)
        theta_i(k-1) = [a1, ..., a_na, b0, ..., b_(nb-1), (c)] per loop.
    P : ndarray, shape (..., s, d, d)
        P_i(k-1).
    y_hist : ndarray, shape (..., s, na + 1)
        y_i(k-1), ..., y_i(k-na-1).
    u_hist : ndarray, shape (..., s, nb + 1)
        u_i(k-1), ..., u_i(k-nb-1).
    k : int
        Samples taken so far.
    substituted : ndarray, shape (..., s)
        Per loop, how many regressors from phi_i(k-1) on hold a predicted
        y_i in place of a lost one (:mod:`dualadapt.control.lost_samples`).
    """

    theta: np.ndarray
    P: np.ndarray
    y_hist: np.ndarray
    u_hist: np.ndarray
    k: int
    substituted: np.ndarray


@dataclass(frozen=True, eq=False)
class GPCPolicy:
    """One step of the decentralised adaptive GPC, batched (a policy).

    Step k: if k >= 1, correct each loop's (theta_i, P_i) with y_i(k) and
    phi_i(k-1) = [-y_i(k-1), ..., -y_i(k-na), u_i(k-1), ..., u_i(k-nb), (1)]
    (``rls_forgetting`` of :mod:`dualadapt.control.baselines.self_tuning`); the
    GPC increment of the estimate (:func:`gpc_increment`) with w = y_d,k+1;
    u(k) = u(k-1) + Delta u(k), bounded by ``u_max``. A lost y_i(k) follows
    :mod:`dualadapt.control.lost_samples` loop by loop (see :meth:`advance`).

    Parameters
    ----------
    s : int
        Number of loops.
    na, nb : int
        Model orders.
    offset : bool
        Whether the estimated model has the constant c.
    N1, N2, Nu : int
        Horizons.
    lam : float
        Control weighting.
    forgetting : float
        Forgetting factor of the RLS.
    P0 : ndarray, shape (d, d)
        Initial covariance of every loop.
    theta0 : ndarray, shape (s, d)
        Initial parameters.
    u_max : float or None
    """

    s: int
    na: int
    nb: int
    offset: bool
    N1: int
    N2: int
    Nu: int
    lam: float
    forgetting: float
    P0: np.ndarray
    theta0: np.ndarray
    u_max: float | None = None

    state_type = GPCState
    param_names = ("u_max",)

    @property
    def d(self) -> int:
        """Parameters per loop, na + nb (+ 1 with the offset)."""
        return self.na + self.nb + int(self.offset)

    @property
    def state_fields(self) -> tuple:
        """The packed state: theta, P, the output and input histories, k and,
        per loop, the regressors still to come that hold a substituted output."""
        s, d = self.s, self.d
        return (
            StateField("theta", (s, d)),
            StateField("P", (s, d, d)),
            StateField("y_hist", (s, self.na + 1)),
            StateField("u_hist", (s, self.nb + 1)),
            StateField("k", (), integer=True),
            StateField("substituted", (s,)),
        )

    def regressor(self, state: GPCState):
        """phi_i(k-1) of each loop, from the histories.

        Parameters
        ----------
        state : GPCState

        Returns
        -------
        ndarray, shape (..., s, d)
        """
        parts = [-state.y_hist[..., : self.na], state.u_hist[..., : self.nb]]
        if self.offset:
            parts.append(np.ones_like(state.y_hist[..., :1]))
        return np.concatenate(parts, axis=-1)

    def with_params(self, u_max=None) -> GPCPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound |u_i| <= u_max, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        GPCPolicy
        """
        return with_input_bound(self, u_max, "GPCController")

    def with_applied_input(self, state: GPCState, u) -> GPCState:
        """The state with u(k-1) replaced by the applied input.

        The RLS correction with y(k) then pairs it with the input that drove
        the plant, and the law's increment starts from it.

        Parameters
        ----------
        state : GPCState
            The state at step k, before :meth:`advance`.
        u : array_like, shape (..., s)
            The applied u(k-1).

        Returns
        -------
        GPCState
        """
        u_hist = state.u_hist.copy()
        u_hist[..., 0] = u
        return state._replace(u_hist=u_hist)

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> GPCState:
        """theta_0 (``z0`` if given), P_0 and zero history.

        ``rng`` is unused: the controller draws nothing.

        Parameters
        ----------
        batch : tuple of int
            Batch shape (implied by ``z0`` if given).
        rng : object, optional
            Accepted for the policy protocol; unused.
        z0 : array_like, shape (*batch, s d), optional
            Initial parameters instead of ``theta0``, loop i's at
            ``z0[..., i d:(i + 1) d]``.

        Returns
        -------
        GPCState

        Raises
        ------
        ct.ControlDimension
            If the last axis of ``z0`` is not s d, or its leading axes
            differ from a non-empty ``batch``.
        """
        s, d, owner = self.s, self.d, "GPCController.initial_state"
        theta, batch = loop_parameters(self.theta0, z0, batch, s, d, owner)
        P = np.broadcast_to(self.P0, (*batch, s, d, d)).copy()
        zeros = np.zeros
        return GPCState(
            theta,
            P,
            zeros((*batch, s, self.na + 1)),
            zeros((*batch, s, self.nb + 1)),
            0,
            zeros((*batch, s)),
        )

    def increment(self, theta, y, y_hist, u_hist, w):
        """The GPC increment Delta u(k) of each loop's estimate.

        Parameters
        ----------
        theta : ndarray, shape (..., s, d)
        y : ndarray, shape (..., s)
            y(k).
        y_hist, u_hist : ndarray
            As in :class:`GPCState`, before step k.
        w : ndarray, shape (..., s)
            The reference y_d,k+1.

        Returns
        -------
        ndarray, shape (..., s)
        """
        na, nb = self.na, self.nb
        y_past = np.concatenate([y[..., None], y_hist[..., :na]], axis=-1)
        du_past = u_hist[..., : nb - 1] - u_hist[..., 1:nb]
        du, _, _ = gpc_increment(
            theta[..., :na],
            theta[..., na : na + nb],
            y_past,
            du_past,
            w,
            self.N1,
            self.N2,
            self.Nu,
            self.lam,
        )
        return du[..., 0]

    def advance(self, state: GPCState, y, y_d):
        """One sample: correct, then u(k) = u(k-1) + Delta u(k), w = y_d,k+1.

        A loop whose y_i(k) is not finite (a lost sample) follows
        :mod:`dualadapt.control.lost_samples`: its one-step prediction
        phi_i(k-1)' theta_i(k-1) (at k = 0 the zero history's y_i(-1))
        stands in for y_i(k) in the law and the histories, and the loop is
        not corrected at k nor at the na steps after it, whose phi_i(j-1)
        still holds the prediction.

        Parameters
        ----------
        state : GPCState
            The state at step k.
        y : ndarray, shape (..., s)
            y(k).
        y_d : ndarray, shape (..., s)
            y_d,k+1, the reference w held over the horizon.

        Returns
        -------
        u : ndarray, shape (..., s)
            u(k), bounded by ``u_max``.
        state : GPCState
            The state at step k + 1.
        diagnostics : Diagnostics
            sum_i tr P_i(k) and the prediction errors eps(k) (None at k = 0).
        """
        y = np.array(y, dtype=float)
        w = np.array(y_d, dtype=float)
        shape = np.broadcast_shapes(y.shape, w.shape, state.substituted.shape)
        y, w = np.broadcast_to(y, shape), np.broadcast_to(w, shape)
        if state.k == 0:
            check_initial_covariance(state.P, "GPCController")
        theta, P, y, innovation, lost = correct_loops(
            state.theta,
            state.P,
            self.regressor(state),
            y,
            k=state.k,
            substituted=state.substituted,
            y_start=state.y_hist[..., 0],  # y_i(-1) of the zero history
            lam=self.forgetting,
        )
        substituted = regressor_holds_substitute(state.substituted, lost, self.na)
        du = self.increment(theta, y, state.y_hist, state.u_hist, w)
        u = bound_input(state.u_hist[..., 0] + du, self.u_max)
        y_hist = np.concatenate([y[..., None], state.y_hist[..., :-1]], axis=-1)
        u_hist = np.concatenate([u[..., None], state.u_hist[..., :-1]], axis=-1)
        trace = np.trace(P, axis1=-2, axis2=-1).sum(axis=-1)
        return (
            u,
            GPCState(theta, P, y_hist, u_hist, state.k + 1, substituted),
            Diagnostics(trace, innovation),
        )


class GPCController(PolicyIOSystem):
    """Adaptive generalized predictive control (Clarke, Mohtadi & Tuffs 1987).

    Part I, Sec. 2-3 of D. W. Clarke, C. Mohtadi and P. S. Tuffs,
    "Generalized predictive control", *Automatica* 23(2), 1987: the CARIMA
    model A y(t) = B u(t-1) + e(t) / Delta, the j-step predictor from the
    Diophantine identity 1 = E_j A Delta + q^-j F_j and the increments
    Delta u = (G'G + lam I)^-1 G'(w - f) over the control horizon, the
    first of which is applied (:func:`gpc_increment`). Each loop's
    A = 1 + a1 q^-1 + ... + a_na q^-na and B = b0 + ... + b_(nb-1) q^-(nb-1)
    are estimated by RLS with forgetting on the ARX model

        y_i(k+1) = -a1 y_i(k) - ... - a_na y_i(k-na+1)
                   + b0 u_i(k) + ... + b_(nb-1) u_i(k-nb+1) [+ c],

    decentralised as :class:`STRController` (the coupling between loops
    acts on each loop as a disturbance).

    Parameters
    ----------
    s : int
        Number of plant outputs and inputs (loops).
    na : int
        Order of A (default 2).
    nb : int
        Number of b coefficients (default 2).
    N1, N2 : int
        Prediction horizon, 1 <= N1 <= N2 (default 1 and 10 samples).
    Nu : int
        Control horizon, 1 <= Nu <= N2 (default 1).
    lam : float
        Control weighting lam >= 0 on the increments (default 0.01).
    forgetting : float
        Forgetting factor of the RLS, 0 < forgetting <= 1 (default 0.95,
        the STR's).
    offset : bool
        Estimate a constant c in the ARX model (default True). The law does
        not use it: the CARIMA predictor works with increments, in which a
        constant drops out; c only keeps the estimates of A and B free of it.
    P0 : float or array_like, shape (d, d), optional
        Initial covariance of every loop, d = na + nb + offset (default
        10 I, the STR's).
    theta0 : array_like, shape (d,) or (s, d), optional
        Initial [a1, ..., a_na, b0, ..., b_(nb-1), (c)] per loop or for all.
        Default: A = 1, B = 1 (b0 = 1, the rest 0), the usual guess of a
        positive input gain.
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max`` applied after the law; the
        estimator and the next increment use the bounded u. Default: none.
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    Reference: the input ``r[i]`` at step k is y_d,k+1, and the law holds
    w(k+j) = y_d,k+1 over the whole horizon j = N1 ... N2 (the controller
    sees one step ahead, as every controller of the package).

    Defaults, after the recommendations of Part I (Sec. 3-5 as far as they
    could be reconstructed; not tuned on any study's seeds): N1 = 1, the
    delay of the ARX model; N2 = 10 samples, of the order of the rise time
    of a plant sampled a few times per time constant, and larger than the
    degree of B so that a non-minimum-phase zero is not inverted; Nu = 1,
    Clarke et al.'s choice for simple (stable, possibly non-minimum-phase)
    plants, which with a long N2 tends to the mean-level controller; lam
    small (0.01), only to keep G'G + lam I regular while the estimate of B
    is near zero. The RLS front end is the STR's unchanged (forgetting
    0.95, P0 = 10 I), so that STR and GPC differ only in the design. With
    forgetting < 1 and no excitation, P grows in the unexcited directions
    (estimator windup), as for the STR.

    A lost sample (non-finite y_i) follows :mod:`dualadapt.control.lost_samples`
    loop by loop: the one-step prediction phi_i(k-1)' theta_i(k-1) stands in
    for y_i(k) in the law and the histories, and loop i is not corrected at k
    nor at the na steps after it. State ``[theta (s x d), P (s x d x d),
    y_hist (s x (na + 1)), u_hist (s x (nb + 1)), k, substituted (s)]``;
    start from :meth:`initial_state`. python-control ``params`` at
    simulation time: ``u_max``.

    Examples
    --------
    >>> from dualadapt.control.baselines.gpc import GPCController
    >>> ctrl = GPCController(2, u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels, ctrl.nstates
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'], 75)
    """

    def __init__(
        self,
        s: int,
        *,
        na: int = 2,
        nb: int = 2,
        N1: int = GPC_PRESET["N1"],
        N2: int = GPC_PRESET["N2"],
        Nu: int = GPC_PRESET["Nu"],
        lam: float = GPC_PRESET["lam"],
        forgetting: float = GPC_PRESET["forgetting"],
        offset: bool = True,
        P0=None,
        theta0=None,
        u_max: float | None = None,
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
    ):
        owner = "GPCController"
        s = check_positive_int(s, "s", owner)
        na = check_positive_int(na, "na", owner)
        nb = check_positive_int(nb, "nb", owner)
        N1 = check_positive_int(N1, "N1", owner)
        N2 = check_positive_int(N2, "N2", owner)
        if N2 < N1:
            raise parameter_error("N2", owner, f"satisfy N2 >= N1 = {N1}", N2)
        Nu = check_positive_int(Nu, "Nu", owner)
        if Nu > N2:
            raise parameter_error("Nu", owner, f"satisfy 1 <= Nu <= N2 = {N2}", Nu)
        lam = check_real(lam, "lam", owner, "be a real number >= 0", lambda v: v >= 0.0)
        forgetting = check_real(
            forgetting,
            "forgetting",
            owner,
            "be a real number in (0, 1]",
            lambda v: 0.0 < v <= 1.0,
        )
        check_flag(offset, "offset", owner)
        dt = check_positive_real(dt, "dt", owner)
        d = na + nb + int(offset)
        P0 = GPC_PRESET["P0"] if P0 is None else P0
        P0 = check_covariance(P0, d, "P0", owner)
        if theta0 is None:
            theta0 = np.zeros((s, d))
            theta0[:, na] = 1.0  # b0 = 1
        else:
            shape = (d,) if np.ndim(theta0) == 1 else (s, d)
            theta0 = check_matrix(theta0, shape, "theta0", owner)
            theta0 = np.broadcast_to(theta0, (s, d)).copy()
        u_max = check_input_bound(u_max, owner)
        policy = GPCPolicy(
            s,
            na,
            nb,
            offset,
            N1,
            N2,
            Nu,
            float(lam),
            float(forgetting),
            P0,
            theta0,
            u_max,
        )
        super().__init__(
            policy, dt=dt, name=name, inputs=inputs, outputs=outputs, owner=owner
        )

    def summary(self) -> list[str]:
        """The model, the horizons and the estimator in short form.

        Returns
        -------
        list of str
        """
        pol = self.policy
        return [
            f"s = {pol.s} decentralised CARIMA loops (na = {pol.na}, nb = {pol.nb}"
            f"{', offset' if pol.offset else ''}), GPC N1 = {pol.N1}, "
            f"N2 = {pol.N2}, Nu = {pol.Nu}, lam = {pol.lam:.4g}",
            f"forgetting = {pol.forgetting:.4g}, P0 = {short_form(pol.P0)}, "
            f"u_max = {short_form(pol.u_max)}",
        ]
