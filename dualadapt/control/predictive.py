"""The receding-horizon dual law: u_k chosen for y_{k+1}, ..., y_{k+H}.

Ours, not the paper's. The IDC law (11) inverts the one-step model, which
fails where u_k barely shows in y_{k+1}: sampled mechanical plants
(relative degree 2, one-step gain about b dt^2 / 2) and non-minimum-phase
plants. The predictive law minimises the expected cost over a horizon of
H samples with M free inputs u^(0), ..., u^(M-1) along it, each held over
its block of samples (move blocking; M = 1, the default, holds the input
over the horizon: control horizon 1, as Clarke et al.'s GPC with
N_u = 1)::

    J(u) = sum_{j=1}^{H} [ ||y_d,j - y_hat_{k+j}(u)||^2_Q1
                           + tr(Q4 P_yy,k+j(u)) ]
           + sum_{m<M} [ u^(m)' Q2 u^(m)
                         + (u^(m) - u^(m-1))' Q_Delta (u^(m) - u^(m-1)) ],

u^(-1) = u_{k-1}: the cost (14) of every step of the horizon, with Q4 =
Q1 + Q3 weighing the predicted spread, as in (6): caution comes from the
predicted variance, and the mode's Q3 discounts it as in the one-step
law. The reference y_d,j is y_d,k+1 held over the horizon, or with a
**preview** (a policy given the reference's next samples, a known
schedule) y_d,k+j, its last sample held past the preview's end. With
H = 1 the cost is (14) and the law is (11) (or its EKF analogue) to the
bit. Block m starts at sample floor(m H / M)
(``move_starts``), and u_k = u^(0) is
applied.

The prediction rolls the learnt model forward, the regressor evolving
along the prediction, y_{k+j} entering x_{k+j} and each move held over
its block:

- **UKF and SR-UKF**: every sigma point Z_i of the weights is rolled
  out (each with its own regressor), and the mean and spread of
  y_{k+j} are the UT sums (8), (10) over the rolled-out points, so the
  weight uncertainty propagates through the regressor;
- **EKF**: the mean is rolled out at z, and the spread of step j is the
  linearisation A_j + sum_l u_l C_j,l of the networks at the predicted
  regressor x_{k+j-1}, with the regressor's own dependence on z left out
  (the EKF's one-step linearisation, made along the predicted path).

The minimisation is Gauss-Newton, warm started from the applied u_{k-1}
(every move): each predicted output is linearised in the M s inputs
(step 1 exactly, y_{k+1} being affine in u_k; later steps by forward
differences, 1 + M s rollouts), and with the EKF so is each step's
output Jacobian H_j(u) along each candidate's own path, which makes J a
quadratic of the form (14) with the H steps stacked as H s outputs; its
minimiser is (11) for the stacked terms (:func:`~dualadapt.idc_solve`;
with M > 1 the same normal equations with Q2 on every move and Q_Delta
on consecutive moves,
``moves_solve``), bounded by u_max. A
step that raises J is halved back towards the best point; the best point
seen is applied. docs/reproduction.md ("The
predictive law") derives it and states what it costs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import dimension_error, parameter_error
from ..estimation.unscented import sigma_points_from_factor, ut_mean
from ..model.affine import affine_output
from .idc import (
    LawTerms,
    idc_solve,
    linearised_law_terms,
    normal_equations,
    ut_law_terms,
)
from .policy import bound_input
from .strategies import SigmaEvaluation

__all__ = [
    "DEFAULT_ITERATIONS",
    "RecedingHorizon",
    "check_horizon",
    "check_moves",
    "check_reference_window",
    "move_starts",
    "moves_solve",
]

#: Gauss-Newton iterations of the predictive law per sample.
DEFAULT_ITERATIONS = 3

#: Forward-difference step of the input, relative to max(1, |u_i|).
_FD_STEP = 1e-6


def check_horizon(horizon, owner: str, name: str = "horizon") -> int:
    """``horizon`` as an int >= 1, or a clear error.

    Parameters
    ----------
    horizon : int
    owner : str
        Name used in error messages.
    name : str
        The parameter's name in the message.

    Returns
    -------
    int
    """
    if (
        isinstance(horizon, bool)
        or not isinstance(horizon, (int, np.integer))
        or horizon < 1
    ):
        raise parameter_error(name, owner, "be an int >= 1", horizon, TypeError)
    return int(horizon)


def check_reference_window(y_d, horizon: int, s: int, owner: str) -> None:
    """Refuse a preview reference that is not (..., H, s), naming the shapes.

    Parameters
    ----------
    y_d : ndarray
        The reference given: y_d,k+1 ... y_d,k+H.
    horizon, s : int
    owner : str
    """
    if y_d.ndim < 2 or y_d.shape[-2:] != (horizon, s):
        raise dimension_error(
            "y_d", owner, f"(..., {horizon}, {s}) with preview", y_d.shape
        )


def check_moves(moves, horizon: int, owner: str, name: str = "moves") -> int:
    """``moves`` as an int in 1 .. ``horizon``, or a clear error.

    Parameters
    ----------
    moves : int
    horizon : int
        H, the most moves a horizon holds (one per sample).
    owner, name : str
        For error messages.

    Returns
    -------
    int
    """
    moves = check_horizon(moves, owner, name)
    if moves > horizon:
        raise parameter_error(
            name, owner, f"be at most the horizon H = {horizon}", moves
        )
    return moves


def move_starts(horizon: int, moves: int) -> np.ndarray:
    """The sample j (of u_{k+j}, j = 0 .. H - 1) at which each move starts.

    Block m starts at floor(m H / M): M blocks of about H / M samples,
    the first at u_k.

    Parameters
    ----------
    horizon, moves : int
        H and M, 1 <= M <= H.

    Returns
    -------
    ndarray of int, shape (M,)
    """
    return (np.arange(moves) * horizon) // moves


def _move_of_step(horizon: int, moves: int) -> np.ndarray:
    """The move that u_{k+j} is, j = 0 .. H - 1: shape (H,)."""
    starts = move_starts(horizon, moves)
    return np.searchsorted(starts, np.arange(horizon), side="right") - 1


def moves_solve(terms: LawTerms, y_ref, q1, q2, q_delta, u_prev, moves: int):
    """The minimiser of the stacked quadratic over M moves, unbounded.

    J = (Y - f - G u)' Q1 (...) + 2 u' kappa + u' N u
    + sum_m u_m' Q2 u_m + sum_m (u_m - u_{m-1})' Q_Delta (u_m - u_{m-1}),
    u_{-1} = u_prev: the normal equations of :func:`~dualadapt.idc_solve`
    (with M = 1 the same minimiser) with Q2 on every move and Q_Delta on
    consecutive moves.

    Parameters
    ----------
    terms : LawTerms
        f_hat (..., H s), G_hat (..., H s, M s), and N_gg (..., M s, M s),
        kappa_gf (..., M s) or None.
    y_ref : ndarray, shape (..., H s)
        The stacked reference.
    q1 : ndarray, shape (H s,)
    q2 : ndarray, shape (s,)
    q_delta : ndarray, shape (s,), or None
    u_prev : ndarray, shape (..., s)
    moves : int

    Returns
    -------
    ndarray, shape (..., M s)
    """
    lhs, rhs = normal_equations(
        terms.f_hat,
        terms.G_hat,
        y_ref,
        q1,
        np.tile(q2, moves),
        terms.N_gg,
        terms.kappa_gf,
    )
    if q_delta is not None and q_delta.any():
        s = q_delta.shape[-1]
        D = np.kron(np.eye(moves) - np.eye(moves, k=-1), np.eye(s))  # u_m - u_m-1
        lhs = lhs + (D.T * np.tile(q_delta, moves)) @ D
        rhs[..., :s] += q_delta * u_prev
    return np.linalg.solve(lhs, rhs[..., None])[..., 0]


def _stepped(u):
    """u and its forward-difference neighbours u + delta_l e_l, (..., s + 1, s),
    with the steps delta (..., s)."""
    delta = _FD_STEP * np.maximum(1.0, np.abs(u))
    steps = u[..., None, :] + delta[..., :, None] * np.eye(u.shape[-1])
    return np.concatenate([u[..., None, :], steps], axis=-2), delta


def _held(u, shape):
    """u (..., C, s) broadcast over the points axis: (..., C, M, s)."""
    return np.broadcast_to(u[..., :, None, :], shape)


def _pad_moves(G, moves: int, axis: int = -1):
    """Step 1's G (its columns the input u_k = u^(0)) with zero columns for
    the later moves along ``axis``: M s columns."""
    if moves == 1:
        return G
    width = [(0, 0)] * G.ndim
    width[axis] = (0, (moves - 1) * G.shape[axis])
    return np.pad(G, width)


class _SigmaHorizon:
    """The horizon through the sigma points of the weights (UKF, SR-UKF)."""

    def __init__(self, core, evaluation, z, x):
        self.core, self.ev, self.x = core, evaluation, x
        weights = core.estimator.weights
        U = evaluation.L.swapaxes(-1, -2)  # rows = sigma directions
        self.Z = sigma_points_from_factor(z, U, weights)  # (..., 2N + 1, N)

    def rollout(self, u, H):
        """Predicted y_{k+j} at every sigma point, j = 1..H.

        Returns a list of H arrays of shape (..., C, 2N + 1, s) (nominal
        model included) for candidate moves u (..., C, M, s), move m held
        over its block (``move_starts``).
        """
        core, ev = self.core, self.ev
        nominal = core.estimator.nominal
        move = _move_of_step(H, u.shape[-2])
        F, G = ev.F[..., None, :, :], ev.G[..., None, :, :, :]
        u0 = u[..., 0, :]
        y = affine_output(F, G, u0[..., None, :])  # y_{k+1} at every point
        if ev.f0 is not None:  # the nominal f0 + G0 u, the same at every point
            y_nominal = affine_output(ev.f0[..., None, :], ev.G0[..., None, :, :], u0)
            y = y + y_nominal[..., None, :]
        outs = [y]
        shape = y.shape[:-1]
        x = np.broadcast_to(self.x[..., None, None, :], (*shape, self.x.shape[-1]))
        Z = np.broadcast_to(self.Z[..., None, :, :], (*shape, self.Z.shape[-1]))
        ub = _held(u0, y.shape)
        for j in range(1, H):
            x = core.layout.regressor.shift(x, y, ub)  # x_{k+j}: y_{k+j}, u_{k+j-1}
            if move[j] != move[j - 1]:
                ub = _held(u[..., move[j], :], y.shape)  # u_{k+j}
            F, G = core.layout.evaluate(Z, x)
            if nominal is not None:
                f0, G0 = nominal.evaluate(x)
                F, G = F + f0, G + G0
            y = affine_output(F, G, ub)
            outs.append(y)
        return outs

    def terms(self, outs, u0, delta, q4, first=0):
        """Stacked law terms of steps first + 1 ... H, linearised in u about u0.

        ``outs`` is :meth:`rollout` at [u0, u0 + delta_l e_l], u0 the M
        moves flattened (..., M s); step 1 is the evaluation's F, G
        themselves (exact: y_{k+1} is affine in u_k, the first move).
        """
        ev = self.ev
        moves = u0.shape[-1] // ev.F.shape[-1]
        F_rows, G_rows = [ev.F], [_pad_moves(ev.G, moves)]
        for y in outs[1:]:
            D = (y[..., 1:, :, :] - y[..., :1, :, :]) / delta[..., :, None, None]
            D = np.moveaxis(D, -3, -1)  # (..., M, s, s_u): dy_{k+j}/du
            G_rows.append(D)
            F_rows.append(y[..., 0, :, :] - affine_output(0.0, D, u0[..., None, :]))
        F = np.concatenate(F_rows[first:], axis=-1)  # (..., M, H s)
        G = np.concatenate(G_rows[first:], axis=-2)  # (..., M, H s, s)
        q4 = np.tile(q4, len(outs) - first)
        terms = ut_law_terms(F, G, q4, self.core.estimator.weights)
        return _with_nominal_first(terms, ev) if first == 0 else terms

    def cost(self, outs, q1, q4, y_d):
        """Each step's (14) less tr(Q4 R), per candidate: (..., C) each.

        ``y_d`` is the reference (..., s), held, or a list of the H steps'
        references (a preview).
        """
        weights = self.core.estimator.weights
        costs = []
        for j, y in enumerate(outs):
            mean, dev, m = ut_mean(y, weights)  # (8), (10)
            e = mean - _reference_of_step(y_d, j)[..., None, :]
            J = (e * e * q1).sum(-1)
            J = J + weights.w * (dev * dev * q4).sum((-1, -2))
            costs.append(J + weights.central_excess * (m * m * q4).sum(-1))
        return costs


class _LinearisedHorizon:
    """The horizon through the mean and the networks' Jacobians (EKF)."""

    def __init__(self, core, evaluation, z, x):
        self.core, self.ev, self.z, self.x = core, evaluation, z, x
        # step 1's Jacobians, at x_k, with a candidate axis
        self.jac = [(evaluation.A[..., None, :, :], evaluation.C[..., None, :, :, :])]
        self.inputs = [None]  # each step's input, set by rollout

    def rollout(self, u, H):
        """Predicted y_{k+j} at z for candidate moves u (..., C, M, s),
        j = 1..H, each (..., C, 1, s), and along each candidate's path the
        Jacobians (A_j, C_j) and the input u_{k+j-1}, kept in ``self.jac``
        and ``self.inputs``."""
        core, ev = self.core, self.ev
        nominal = core.estimator.nominal
        move = _move_of_step(H, u.shape[-2])
        ub = u[..., 0, :]
        y = affine_output(ev.f[..., None, :], ev.G[..., None, :, :], ub)
        if ev.f0 is not None:
            y = y + affine_output(ev.f0[..., None, :], ev.G0[..., None, :, :], ub)
        outs, jac, inputs = [y[..., None, :]], self.jac[:1], [ub]
        x = np.broadcast_to(self.x[..., None, :], (*ub.shape[:-1], self.x.shape[-1]))
        z = np.broadcast_to(self.z[..., None, :], (*ub.shape[:-1], self.z.shape[-1]))
        for j in range(1, H):
            x = core.layout.regressor.shift(x, y, ub)
            ub = u[..., move[j], :]
            f, G, A, C = core.layout.jacobians(z, x)
            if nominal is not None:
                f0, G0 = nominal.evaluate(x)
                f, G = f + f0, G + G0
            y = affine_output(f, G, ub)
            outs.append(y[..., None, :])
            jac.append((A, C))
            inputs.append(ub)
        self.jac, self.inputs = jac, inputs
        return outs

    def terms(self, outs, u0, delta, q4, first=0):
        """Stacked linearised law terms of steps first + 1 ... H about u0.

        ``outs`` is :meth:`rollout` at [u0, u0 + delta_l e_l]: the mean of
        each step is linearised in u, and so is its
        output Jacobian H_j(u) = A_j + sum_l u_l C_j,l, A_j and C_j taken
        along each candidate's own path (step 1 exactly: at x_k they do not
        depend on u), so that the Gauss-Newton model is the cost's.
        """
        ev = self.ev
        moves = u0.shape[-1] // ev.f.shape[-1]
        f_rows, G_rows = [ev.f], [_pad_moves(ev.G, moves)]
        A_rows, C_rows = [ev.A], [_pad_moves(ev.C, moves, axis=-2)]
        steps = zip(outs[1:], self.jac[1:], self.inputs[1:], strict=True)
        for y, (A, C), ub in steps:
            D = (y[..., 1:, 0, :] - y[..., :1, 0, :]) / delta[..., :, None]
            D = D.swapaxes(-1, -2)  # (..., s, s_u)
            G_rows.append(D)
            f_rows.append(y[..., 0, 0, :] - affine_output(0.0, D, u0))
            Hc = A + np.einsum("...ijn,...j->...in", C, ub)  # H_j per candidate
            dH = (Hc[..., 1:, :, :] - Hc[..., :1, :, :]) / delta[..., :, None, None]
            dH = np.moveaxis(dH, -3, -2)  # (..., s, s_u, N): dH_j/du_l
            C_rows.append(dH)
            A_rows.append(Hc[..., 0, :, :] - np.einsum("...iln,...l->...in", dH, u0))
        f = np.concatenate(f_rows[first:], axis=-1)
        G = np.concatenate(G_rows[first:], axis=-2)
        A = np.concatenate(A_rows[first:], axis=-2)
        C = np.concatenate(C_rows[first:], axis=-3)
        q4 = np.tile(q4, len(outs) - first)
        terms = linearised_law_terms(f, G, A, C, ev.P, q4)
        return _with_nominal_first(terms, ev) if first == 0 else terms

    def cost(self, outs, q1, q4, y_d):
        """Each step's (14) less tr(Q4 R) with the linearised spread
        tr(Q4 H_j P H_j'), H_j = A_j + sum_l u_l C_j,l (u the step's input
        on the candidate's path), per candidate: (..., C). ``y_d`` as for
        the sigma points' cost."""
        P = self.ev.P[..., None, :, :]
        costs = []
        steps = zip(outs, self.jac, self.inputs, strict=True)
        for j, (y, (A, C), u) in enumerate(steps):
            e = y[..., 0, :] - _reference_of_step(y_d, j)[..., None, :]
            Hj = A + np.einsum("...ijn,...j->...in", C, u)
            spread = (((Hj @ P) * Hj).sum(-1) * q4).sum(-1)
            costs.append((e * e * q1).sum(-1) + spread)
        return costs


def _reference_of_step(y_d, j: int):
    """The reference of step j + 1: y_d itself (held) or the list's j-th."""
    return y_d[j] if isinstance(y_d, list) else y_d


def _with_nominal_first(terms: LawTerms, ev) -> LawTerms:
    """Step 1's rows with the nominal f0, G0 added (later steps have it in
    their rolled-out outputs already)."""
    if ev.f0 is None:
        return terms
    s = ev.f0.shape[-1]
    f_hat, G_hat = terms.f_hat.copy(), terms.G_hat.copy()
    f_hat[..., :s] += ev.f0
    G_hat[..., :s, :s] += ev.G0  # u_k: the first move's columns
    return terms._replace(f_hat=f_hat, G_hat=G_hat)


@dataclass(frozen=True)
class RecedingHorizon:
    """The predictive law of :mod:`dualadapt.control.predictive`, for an IDCCore.

    Parameters
    ----------
    horizon : int
        H, the samples y_{k+1} ... y_{k+H} the cost weighs (1: the
        one-step law (11)).
    iterations : int
        Gauss-Newton iterations per sample (default
        :data:`DEFAULT_ITERATIONS`).
    moves : int
        M, the free inputs along the horizon, 1 .. H (default 1: the
        input held over it), block m from sample floor(m H / M) on.
    """

    horizon: int = 1
    iterations: int = DEFAULT_ITERATIONS
    moves: int = 1

    def __post_init__(self):
        check_horizon(self.horizon, "RecedingHorizon")
        check_horizon(self.iterations, "RecedingHorizon", "iterations")
        check_moves(self.moves, self.horizon, "RecedingHorizon")

    def horizon_of(self, core, evaluation, z, x):
        """The rollout for this evaluation's estimator.

        Through the sigma points where the evaluation has them (UKF,
        SR-UKF), else through the mean and the Jacobians (EKF).

        Parameters
        ----------
        core : IDCCore
        evaluation : NamedTuple
            The estimator's evaluation at (z_{k+1|k}, P_{k+1|k}) and x_k.
        z : ndarray, shape (..., N)
            z_{k+1|k}.
        x : ndarray, shape (..., s (n + p))
            Regressor x_k.

        Returns
        -------
        object
            With ``rollout(u, H)``, ``terms(...)`` and ``cost(...)``.
        """
        if isinstance(evaluation, SigmaEvaluation):
            return _SigmaHorizon(core, evaluation, z, x)
        return _LinearisedHorizon(core, evaluation, z, x)

    def control(
        self,
        core,
        evaluation,
        z,
        x,
        y_d,
        u_prev,
        u_start,
        tail_from=None,
        preview=None,
    ):
        """u_k of the predictive law, bounded by the core's u_max.

        Parameters
        ----------
        core : IDCCore
            Its estimator, layout, Q1, Q2, Q4, Q_Delta and u_max.
        evaluation : NamedTuple
            The estimator's evaluation at (z_{k+1|k}, P_{k+1|k}) and x_k.
        z : ndarray, shape (..., N)
            z_{k+1|k}.
        x : ndarray, shape (..., s (n + p))
            Regressor x_k.
        y_d : ndarray, shape (..., s)
            y_d,k+1, held over the horizon (without ``preview``).
        u_prev : ndarray, shape (..., s)
            Applied u_{k-1} (for Q_Delta).
        u_start : ndarray, shape (..., s)
            Where Gauss-Newton starts, every move (the applied u_{k-1}: the
            previous solution, warm).
        tail_from : int, optional
            Also return the law terms of steps tail_from + 1 ... H,
            linearised about the u returned (the later moves held at their
            solution, the preview's references folded into f_hat so that
            they read against y_d held): the cost of those steps at inputs
            u_k near it is ``probing.quadratic_cost`` of them, up to a
            constant (what the probing law adds).
        preview : ndarray, shape (..., W, s), optional
            y_d,k+1 ... y_d,k+W, W >= 1: step j weighs y_d,k+j, the last
            sample held past W. None: y_d held.

        Returns
        -------
        u : ndarray, shape (..., s)
        tail : LawTerms
            Only with ``tail_from``: rows (H - tail_from) s, columns s.
        """
        H, M, s = self.horizon, self.moves, core.s
        rollout = self.horizon_of(core, evaluation, z, x)
        u = bound_input(u_start, core.u_max)
        refs = y_d if preview is None else _preview_steps(preview, H)
        if H == 1:  # (14): one step of Gauss-Newton is (11) exactly
            terms = rollout.terms([None], u, None, core.q4)
            return self._solve(core, terms, _stacked(refs, 1), 1, u_prev)
        Y = _stacked(refs, H)
        u = np.broadcast_to(u, (*np.shape(z)[:-1], s))  # the batch's, every trial
        u = np.tile(u, M)  # the M moves, flattened (..., M s)
        best_u, best_J = u, np.full(u.shape[:-1], np.inf)
        for _ in range(self.iterations):
            cands, delta = _stepped(u)
            outs = rollout.rollout(_as_moves(cands, M), H)
            J = self._cost(core, rollout, outs, refs, u, u_prev, M)
            better = J < best_J
            best_u = np.where(better[..., None], u, best_u)
            best_J = np.where(better, J, best_J)
            terms = rollout.terms(outs, u, delta, core.q4)
            u_gn = self._solve(core, terms, Y, H, u_prev, M)
            # a step from a worse point goes half way back to the best one
            u = np.where(better[..., None], u_gn, 0.5 * (best_u + u))
        outs = rollout.rollout(_as_moves(u[..., None, :], M), H)
        J = self._cost(core, rollout, outs, refs, u, u_prev, M)
        u = np.where((J < best_J)[..., None], u, best_u)
        if tail_from is None:
            return u[..., :s]
        cands, delta = _stepped(u)
        outs = rollout.rollout(_as_moves(cands, M), H)
        tail = rollout.terms(outs, u, delta, core.q4, first=tail_from)
        tail = _tail_of_first_move(tail, u, s, core.q_delta)
        if preview is not None:  # the tail's references, read against y_d held
            shift = Y[..., tail_from * s :] - np.tile(y_d, H - tail_from)
            tail = tail._replace(f_hat=tail.f_hat - shift)
        return u[..., :s], tail

    @staticmethod
    def _solve(core, terms, Y, H, u_prev, moves=1):
        """(11) for the stacked terms of H steps (or ``moves_solve``
        for M > 1 moves), bounded; ``Y`` the stacked reference (..., H s)."""
        if moves > 1:
            u = moves_solve(
                terms, Y, np.tile(core.q1, H), core.q2, core.q_delta, u_prev, moves
            )
            return bound_input(u, core.u_max)
        u = idc_solve(
            terms.f_hat,
            terms.G_hat,
            Y,
            np.tile(core.q1, H),
            core.q2,
            terms.N_gg,
            terms.kappa_gf,
            q_delta=core.q_delta,
            u_prev=u_prev,
        )
        return bound_input(u, core.u_max)

    @staticmethod
    def _cost(core, rollout, outs, y_d, u, u_prev, moves=1):
        """J(u) of the module notes, less the constant H tr(Q4 R); ``u`` the
        moves flattened (..., M s)."""
        costs = rollout.cost(outs, core.q1, core.q4, y_d)
        J = sum(c[..., 0] for c in costs)
        um = _as_moves(u, moves)
        J = J + (um * um * core.q2).sum((-1, -2))
        if core.q_delta is not None:
            first = np.broadcast_to(u_prev[..., None, :], um[..., :1, :].shape)
            du = np.diff(um, axis=-2, prepend=first)  # u^(m) - u^(m-1)
            J = J + (du * du * core.q_delta).sum((-1, -2))
        return J


def _as_moves(u, moves: int):
    """Flattened moves (..., M s) as (..., M, s)."""
    return u.reshape(*u.shape[:-1], moves, u.shape[-1] // moves)


def _preview_steps(preview, H: int) -> list:
    """The H steps' references from a preview (..., W, s), the last held."""
    W = preview.shape[-2]
    return [preview[..., min(j, W - 1), :] for j in range(H)]


def _stacked(refs, H: int):
    """The stacked reference (..., H s) of a held y_d or a list of H."""
    if isinstance(refs, list):
        return np.concatenate(np.broadcast_arrays(*refs[:H]), axis=-1)
    return np.tile(refs, H)


def _tail_of_first_move(tail: LawTerms, u, s: int, q_delta=None) -> LawTerms:
    """Terms in u_k alone: the later moves r of ``u`` folded in at their
    values (f + G_r r, kappa + N_kr r, N_kk), the constants dropped, and
    with Q_Delta the change to the second move, (u^(1) - u_k)' Q_Delta
    (u^(1) - u_k) (N_kk + Q_Delta, kappa - Q_Delta u^(1)), which the
    probing law's own cost does not hold."""
    if u.shape[-1] == s:
        return tail
    rest = u[..., s:]
    f_hat = tail.f_hat + affine_output(0.0, tail.G_hat[..., :, s:], rest)
    G_hat = tail.G_hat[..., :, :s]
    batch = G_hat.shape[:-2]
    if tail.N_gg is None:
        N = np.zeros((*batch, s, s))
        kappa = np.zeros((*batch, s))
    else:
        N = tail.N_gg[..., :s, :s]
        kappa = tail.kappa_gf[..., :s] + affine_output(
            0.0, tail.N_gg[..., :s, s:], rest
        )
    if q_delta is not None and q_delta.any():
        N = N + np.diag(q_delta)
        kappa = kappa - q_delta * rest[..., :s]
    elif tail.N_gg is None:
        return LawTerms(f_hat, G_hat)
    return LawTerms(f_hat, G_hat, N, kappa)
