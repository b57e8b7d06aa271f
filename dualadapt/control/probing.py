"""The probing dual law: u_k chosen for what the next measurement will teach.

Ours, not the paper's. The IDC law (11) weighs caution (Q4 = Q1 + Q3) but
never excites the plant in order to learn: where the estimate says "no
gain" it applies u = 0 for ever, the classical turn-off. The probing law
looks one measurement ahead, in the style of a scenario tree (Arcari et
al., "Dual stochastic MPC for systems with parametric and structural
uncertainty", L4DC 2020) truncated after one branching:

    J(u) = J_1(u) + sum_j w_j [c*_2(z'_j, P'(u), x'_j)
                               + (H - 1) m_2(z'_j, P'(u), x'_j)]

- J_1(u) is the expected cost of y_{k+1} under the current estimate, the
  cautious cost (6) with Q3 = 0 (plus the Q_Delta penalty), from the
  estimator's own law terms (the UT sums (12), (13), or the EKF's
  linearisation);
- for candidate u the estimator's own correction gives the gain K(u) and
  the posterior covariance P'(u) that the measurement y_{k+1} would leave
  (P' does not depend on y_{k+1}); the innovation's 2s + 1 sigma points
  nu_j of P_yy(u), weights w_j, give the posterior means
  z'_j = z + K nu_j and the regressors x'_j = x_{k+1} with
  y_{k+1} = y_hat(u) + nu_j;
- c*_2 is the minimum over u_{k+1} of the next step's cautious cost at
  (z'_j, P'): what is learnt pays at once;
- m_2 is that minimum for a tracking error drawn from the output noise R,
  less tr(Q1 R) and f's own spread: what regulating noise costs for want
  of knowing G, counted for the H - 1 steps after (the knowledge horizon
  H, ``probe_horizon``).

With a prediction horizon H_p > 2 (the core's ``horizon``,
:mod:`dualadapt.control.predictive`) the two compose: the search starts
from the predictive law's u, and J(u) also counts steps 3 ... H_p of the
predictive law's cost with u held, as the quadratic (14) of its stacked
terms linearised about that u (exact for y_{k+1}, a Gauss-Newton model
for later steps near it, at no further rollout). Steps 1 and 2 are the probing law's
own (step 2 after learning from y_{k+1}, re-optimised), so H_p = 1 and
H_p = 2 both give the probing law as it is.

The next step is seen through the models' Jacobians at (z'_j, x'_j): its
caution terms are those of the EKF's linearised law with P'. For models
linear in their weights (the one-weight gain, RBF and user bases) that is
exact; for the MLP it is the linearisation the EKF makes. The minimisation
over u is a search: the cautious u, then along each input axis offsets of
{+-0.5, +-1, +-2} probing scales, where the probing scale of input i is
sqrt(tr(Q1 R) / N_ii) (the input whose parameter-induced output spread
equals the noise: nu = 1 in Åström & Helmersson's normalised variables),
bounded by u_max; the best point is refined by one parabolic step along
its axis. docs/reproduction.md ("The probing law") derives the terms and
places the law against the Bellman optimum of the integrator with unknown
gain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import parameter_error
from ..estimation.stacked import solve
from ..model.affine import affine_output
from .idc import LawTerms, linearised_law_terms
from .policy import bound_input
from .strategies import predicted_output

__all__ = [
    "DEFAULT_PROBE_HORIZON",
    "ProbingLookahead",
    "check_probe_horizon",
    "quadratic_cost",
]

#: H of the probing law: what the next measurement teaches is worth the next
#: step and H - 1 more steps of regulating noise. 1 for the networks, whose
#: G(x) learnt at x_{k+1} serves only while the regressor stays near
#: (chosen on seed 1000 of the benchmark problems; the one-weight gain row,
#: whose gain is the same at every x, uses 10: docs/reproduction.md).
DEFAULT_PROBE_HORIZON = 1

#: Offsets of the search, in probing scales, along each input axis.
_OFFSETS = (-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0)


def check_probe_horizon(probe_horizon, owner: str) -> int:
    """``probe_horizon`` as an int >= 1, or a clear error.

    Parameters
    ----------
    probe_horizon : int
    owner : str
        Name used in error messages.

    Returns
    -------
    int
    """
    if (
        isinstance(probe_horizon, bool)
        or not isinstance(probe_horizon, (int, np.integer))
        or probe_horizon < 1
    ):
        raise parameter_error(
            "probe_horizon", owner, "be an int >= 1", probe_horizon, TypeError
        )
    return int(probe_horizon)


def quadratic_cost(terms: LawTerms, u, y_d, q1, q2):
    """The IDC cost (6), less its constant, at inputs u.

    (f + G u - y_d)' Q1 (f + G u - y_d) + 2 u' kappa + u' N u + u' Q2 u
    (14) with tr(Q4 P_yy(u)) = c + 2 u' kappa_Gf + u' N_GG u.

    Parameters
    ----------
    terms : LawTerms
        Batch shape (...); broadcast against u's (..., C). Its outputs may
        be a horizon's stacked (p rows, :mod:`dualadapt.control.predictive`).
    u : ndarray, shape (..., C, s)
    y_d : ndarray, shape (..., p)
    q1 : ndarray, shape (p,)
    q2 : ndarray, shape (s,)

    Returns
    -------
    ndarray, shape (..., C)
    """
    e = affine_output(terms.f_hat[..., None, :], terms.G_hat[..., None, :, :], u)
    e = e - y_d[..., None, :]  # y_hat - y_d (7)
    J = (e * e * q1).sum(-1) + (u * u * q2).sum(-1)
    if terms.N_gg is not None:  # (12), (13)
        Nu = (terms.N_gg[..., None, :, :] @ u[..., :, None])[..., 0]
        J = J + 2.0 * (u * terms.kappa_gf[..., None, :]).sum(-1) + (u * Nu).sum(-1)
    return J


def _innovation_points(Pyy):
    """The 2s + 1 sigma points of N(0, P_yy) and their weights.

    kappa = max(3 - s, 0), so that for s = 1 they are Gauss-Hermite's three
    nodes (exact for polynomials of degree 5).

    Parameters
    ----------
    Pyy : ndarray, shape (..., s, s)

    Returns
    -------
    nu : ndarray, shape (..., 2s + 1, s)
    w : ndarray, shape (2s + 1,)
    """
    s = Pyy.shape[-1]
    kappa = max(3.0 - s, 0.0)
    L = np.linalg.cholesky(Pyy) * np.sqrt(s + kappa)
    cols = L.swapaxes(-1, -2)  # rows = the columns of L
    nu = np.concatenate([np.zeros_like(cols[..., :1, :]), cols, -cols], axis=-2)
    w = np.full(2 * s + 1, 0.5 / (s + kappa))
    w[0] = kappa / (s + kappa)
    return nu, w


def _broadcast_fields(evaluation, batch: tuple, C: int):
    """The evaluation with a candidate axis after the batch axes (views)."""
    nb = len(batch)

    def expand(a):
        if not isinstance(a, np.ndarray):
            return a
        a = np.expand_dims(a, nb)
        return np.broadcast_to(a, (*batch, C, *a.shape[nb + 1 :]))

    return type(evaluation)(*(expand(a) for a in evaluation))


@dataclass(frozen=True)
class ProbingLookahead:
    """The probing law of :mod:`dualadapt.control.probing`, for one IDCCore.

    Parameters
    ----------
    horizon : int
        H: the next measurement's knowledge counts for the next step and
        H - 1 more (default :data:`DEFAULT_PROBE_HORIZON`, 1).
    """

    horizon: int = DEFAULT_PROBE_HORIZON

    def control(
        self,
        core,
        evaluation,
        terms,
        spread,
        z,
        P,
        x,
        y_d,
        u_prev,
        u_base,
        tail=None,
        y_d_next=None,
    ):
        """u_k of the probing law, batched.

        Parameters
        ----------
        core : IDCCore
            Its estimator, layout, Q1, Q2, Q_Delta and u_max.
        evaluation : NamedTuple
            The estimator's evaluation at (z, P) and x (the law's).
        terms : LawTerms
            The law terms of that evaluation with the core's Q4 = Q1 + Q3:
            J_1 is the IDC cost (6) of y_{k+1}.
        spread : LawTerms
            Law terms with a nonzero Q4 (``terms`` itself unless Q4 = 0):
            their N_GG sets the probing scales.
        z : ndarray, shape (..., N)
            z_{k+1|k}.
        P : ndarray, shape (..., N, N)
            P_{k+1|k}, or its factor S (what the estimator keeps).
        x : ndarray, shape (..., s (n + p))
            Regressor x_k.
        y_d : ndarray, shape (..., s)
            y_d,k+1, also the target of the step after.
        u_prev : ndarray, shape (..., s)
            Applied u_{k-1} (for Q_Delta).
        u_base : ndarray, shape (..., s)
            The IDC law's bounded u_k with the core's Q3 (the cautious law
            for ``mode="probing"``): the search starts there (at the
            predictive law's u with a horizon > 2).
        tail : LawTerms, optional
            With a horizon H > 2: the predictive law's terms of steps
            3 ... H, linearised about ``u_base``; their quadratic cost
            (``quadratic_cost``) is added to J.
        y_d_next : ndarray, shape (..., s), optional
            The target of the step after, y_d,k+2, where a preview gives
            it; default ``y_d``.

        Returns
        -------
        ndarray, shape (..., s)
        """
        s = u_base.shape[-1]
        # scale_i = sqrt(tr(Q4 R) / N_ii): the same for any Q4 proportional to Q1
        q4 = core.q4 if core.q4.any() else core.q1
        r_trace = float((q4 * np.diag(core.estimator.R)).sum())
        n_ii = np.diagonal(spread.N_gg, axis1=-2, axis2=-1)
        with np.errstate(divide="ignore"):
            scale = np.sqrt(r_trace / np.where(n_ii > 0, n_ii, np.inf))
        if core.u_max is not None:
            scale = np.minimum(scale, core.u_max)
        offsets = np.asarray(_OFFSETS)
        n_off = offsets.size
        # candidates u_base + o scale_i e_i (axis i, offset o): (..., s, n_off, s)
        steps = offsets[:, None] * np.eye(s)[:, None, :]  # (s, n_off, s)
        cand = u_base[..., None, None, :] + steps * scale[..., :, None, None]
        cand = bound_input(cand, core.u_max)
        batch = u_base.shape[:-1]
        flat = cand.reshape(*batch, s * n_off, s)
        J = self.cost(
            core, evaluation, terms, z, P, x, y_d, u_prev, flat, tail, y_d_next
        )
        J = J.reshape(*batch, s, n_off)
        best = J.reshape(*batch, s * n_off).argmin(-1)
        axis, m = np.divmod(best, n_off)
        # one parabolic step along the best axis, through m - 1, m, m + 1
        mm = np.clip(m, 1, n_off - 2)
        take = np.take_along_axis
        Ja = take(J, axis[..., None, None], -2)[..., 0, :]  # (..., n_off)
        o_l, o_c, o_r = offsets[mm - 1], offsets[mm], offsets[mm + 1]
        j_l = take(Ja, (mm - 1)[..., None], -1)[..., 0]
        j_c = take(Ja, mm[..., None], -1)[..., 0]
        j_r = take(Ja, (mm + 1)[..., None], -1)[..., 0]
        den = (o_l - o_c) * (j_r - j_c) - (o_r - o_c) * (j_l - j_c)
        num = (o_l - o_c) ** 2 * (j_r - j_c) - (o_r - o_c) ** 2 * (j_l - j_c)
        ok = den < 0  # a parabola with a minimum (den < 0 for convex J)
        vertex = o_c + 0.5 * num / np.where(ok, den, 1.0)
        vertex = np.clip(vertex, offsets[0], offsets[-1])
        a_scale = take(scale, axis[..., None], -1)[..., 0]
        u_best = take(flat, best[..., None, None], -2)[..., 0, :]
        u_ref = u_base + (vertex * a_scale)[..., None] * np.eye(s)[axis]
        u_ref = bound_input(u_ref, core.u_max)
        J_ref = self.cost(
            core,
            evaluation,
            terms,
            z,
            P,
            x,
            y_d,
            u_prev,
            u_ref[..., None, :],
            tail,
            y_d_next,
        )
        J_best = take(J.reshape(*batch, s * n_off), best[..., None], -1)[..., 0]
        better = ok & (J_ref[..., 0] < J_best)
        return np.where(better[..., None], u_ref, u_best)

    def cost(
        self, core, evaluation, terms, z, P, x, y_d, u_prev, u, tail=None, y_d_next=None
    ):
        """J(u) of the probing law at candidate inputs.

        Parameters
        ----------
        core, evaluation, terms, z, P, x, y_d, u_prev
            As :meth:`control`.
        u : ndarray, shape (..., C, s)
            Candidate inputs u_k.
        tail, y_d_next : LawTerms, ndarray, optional
            As :meth:`control`.

        Returns
        -------
        ndarray, shape (..., C)
        """
        q1, q2, q_delta = core.q1, core.q2, core.q_delta
        batch, C = u.shape[:-2], u.shape[-2]
        J = quadratic_cost(terms, u, y_d, q1, q2)  # J_1: (6) for y_{k+1}
        if q_delta is not None:
            du = u - u_prev[..., None, :]
            J = J + (du * du * q_delta).sum(-1)
        # the estimator's own correction with y_{k+1}: gain and posterior
        ev = _broadcast_fields(evaluation, batch, C)
        zc = np.broadcast_to(z[..., None, :], (*batch, C, z.shape[-1]))
        Pc = np.broadcast_to(P[..., None, :, :], (*batch, C, *P.shape[-2:]))
        _, P_next, info = core.correct(zc, Pc, ev, u, np.zeros_like(u))
        P_post = core.estimator.covariance(P_next)  # P'(u), any y_{k+1}
        nu, w = _innovation_points(info.Pyy)  # (..., C, M, s)
        y_next = predicted_output(info, ev, u)[..., None, :] + nu
        Knu = (info.K[..., None, :, :] @ nu[..., None])[..., 0]
        z_post = z[..., None, None, :] + Knu  # z'_j = z + K nu_j
        M = nu.shape[-2]
        x_b = np.broadcast_to(x[..., None, None, :], (*batch, C, M, x.shape[-1]))
        u_b = np.broadcast_to(u[..., None, :], y_next.shape)
        x_next = core.layout.regressor.shift(x_b, y_next, u_b)  # x_{k+1}
        with_m = self.horizon > 1  # H = 1: the next step only, no m_2
        target = y_d if y_d_next is None else y_d_next  # y_d,k+2, or y_d,k+1
        c_next, m_next = _next_step_costs(
            core, z_post, P_post, x_next, target, u, with_m
        )
        look = c_next if m_next is None else c_next + (self.horizon - 1) * m_next
        J = J + (look * w).sum(-1)
        if tail is not None:  # the predictive law's steps 3 ... H, u held
            reps = tail.f_hat.shape[-1] // y_d.shape[-1]
            y_tail, q_tail = np.tile(y_d, reps), np.tile(q1, reps)
            J = J + quadratic_cost(tail, u, y_tail, q_tail, np.zeros_like(q2))
        return J


def _next_step_costs(core, z, P, x, y_d, u, with_m=True):
    """c*_2 and m_2 of the module notes at the posterior scenarios.

    The means f, G are evaluated at every scenario (z'_j, x'_j); the spread
    (the Jacobians that carry P' into N_GG, kappa_Gf and f's variance) at
    the central one, j = 0, shared by the 2s + 1 scenarios of a candidate.
    For models linear in their weights the Jacobians do not depend on z,
    and differ between scenarios only through x'_j.

    Parameters
    ----------
    core : IDCCore
    z : ndarray, shape (..., C, M, N)
        Posterior means z'_j, the central one first.
    P : ndarray, shape (..., C, N, N)
        Posterior covariance P'(u).
    x : ndarray, shape (..., C, M, s (n + p))
        Regressors x'_j.
    y_d : ndarray, shape (..., s)
    u : ndarray, shape (..., C, s)
        The candidate u_k (the Q_Delta penalty of u_{k+1} measures from it).
    with_m : bool
        Compute m_2 (None otherwise: with H = 1 it has no weight).

    Returns
    -------
    c, m : ndarray, shape (..., C, M)
    """
    q1, q2, q_delta = core.q1, core.q2, core.q_delta
    f, G = core.layout.evaluate(z, x)  # the means at every scenario
    nominal = core.estimator.nominal
    if nominal is not None:
        f0, G0 = nominal.evaluate(x)
        f, G = f + f0, G + G0
    _, G_c, A, Cj = core.layout.jacobians(z[..., 0, :], x[..., 0, :])
    if nominal is not None:
        G_c = G_c + G0[..., 0, :, :]
    spread = linearised_law_terms(f[..., 0, :], G_c, A, Cj, P, q1)  # at P'
    N_gg = spread.N_gg[..., None, :, :]
    kappa = spread.kappa_gf[..., None, :]
    c_f = (((A @ P) * A).sum(-1) * q1).sum(-1)[..., None]  # tr(Q1 A P' A')
    GtQ1 = G.swapaxes(-1, -2) * q1
    H0 = GtQ1 @ G + N_gg
    s = H0.shape[-1]
    H0.reshape(*H0.shape[:-2], s * s)[..., :: s + 1] += q2
    d = y_d[..., None, None, :] - f  # y_d - f_hat
    g = (GtQ1 @ d[..., None])[..., 0] - kappa
    H = H0
    const = (d * d * q1).sum(-1) + c_f
    if q_delta is not None:
        H = H0.copy()
        H.reshape(*H.shape[:-2], s * s)[..., :: s + 1] += q_delta
        g = g + q_delta * u[..., None, :]
        const = const + (u * u * q_delta).sum(-1)[..., None]
    c = const - (g * solve(H, g[..., None])[..., 0]).sum(-1)
    if not with_m:
        return c, None
    # m: E over d ~ N(0, R) of the same minimum (no Q_Delta), less tr(Q1 R)
    # and less f's spread c_f: what the input can buy. f's spread is learnt
    # from any input, and counted H - 1 times it outweighed the rest
    # (docs/reproduction.md, "The probing law")
    R = core.estimator.R
    B = GtQ1 @ (R * q1)  # G' Q1 R Q1
    tr = np.trace(solve(H0, B @ G), axis1=-2, axis2=-1)
    kappa_b = np.broadcast_to(kappa, g.shape)
    m = -tr - (kappa_b * solve(H0, kappa_b[..., None])[..., 0]).sum(-1)
    return c, m
