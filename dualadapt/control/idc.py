"""The Innovations Dual Control law of Theorem 1, (11)-(13).

Minimising the IDC cost (6), rewritten as (14),

    J = (y_hat - y_d)' Q1 (y_hat - y_d) + tr(Q4 P_yy(u)) + u' Q2 u,

with y_hat = f_hat + G_hat u (7) and P_yy(u) from (9) gives

    u = (G' Q1 G + Q2 + N_GG)^{-1} (G' Q1 (y_d - f) - kappa_Gf)     (11)

where kappa_Gf (12) and N_GG (13) are UT sums over the sigma points and
Q4 = Q1 + Q3. An optional penalty on the input change (ours, not the
paper's), J + (u - u_{k-1})' Q_Delta (u - u_{k-1}), adds Q_Delta to the
matrix and Q_Delta u_{k-1} to the right-hand side (:func:`idc_solve`
derives it); with Q_Delta = 0 or None the law is (11) exactly. The EKF
analogue replaces the sigma-point sums by the linearised covariance
P_yy(u) = R + H(u) P H(u)', H(u) = A + sum_j u_j C_j
(docs/reproduction.md derives it). Every estimator hands the law the same
:class:`LawTerms`, and both end in :func:`idc_solve`. The
weighting matrices are diagonal, so they are carried as
their diagonals (shape (s,)). All functions take leading batch dimensions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import preset
from .._validation import check_diagonal, parameter_error
from ..estimation.stacked import solve
from ..estimation.unscented import UTWeights, _rowwise, ut_mean

__all__ = [
    "MODES",
    "LawTerms",
    "ce_weighting",
    "check_input_change",
    "check_integral_gain",
    "idc_solve",
    "linearised_control_law",
    "linearised_law_terms",
    "q3_for_mode",
    "solve_law",
    "ut_control_law",
    "ut_law_terms",
    "validate_weighting",
]

#: Q3 = -fraction * Q1 for each named mode (Section III-B, Section IV). The
#: probing law (ours, :mod:`dualadapt.control.probing`) weighs the next
#: step as the cautious law does (Q3 = 0) and adds the lookahead.
MODES = {"hce": 1.0, "cautious": 0.0, "dual": 0.7, "probing": 0.0}


def q3_for_mode(mode: str, Q1: np.ndarray, owner: str = "q3_for_mode") -> np.ndarray:
    """Q3 of a named mode: HCE -Q1, cautious 0, dual -0.7 Q1, probing 0.

    Parameters
    ----------
    mode : {"hce", "cautious", "dual", "probing"}
    Q1 : ndarray, shape (s, s)
    owner : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (s, s)
    """
    if not isinstance(mode, str) or mode not in MODES:
        raise parameter_error("mode", owner, f"be one of {sorted(MODES)}", mode)
    return -MODES[mode] * np.asarray(Q1, float)


def validate_weighting(Q1, Q2, Q3, s: int, owner: str, *, q_delta=None):
    """Check Q1, Q2, Q3 as Section III requires and return their diagonals.

    Q1, Q2 diagonal with real positive elements; Q3 diagonal with
    -Q1 <= Q3 <= 0 element-wise. With an input-change penalty ``q_delta``
    (:func:`check_input_change`), Q2 may be 0 where Q_Delta is positive: the
    law's matrix G' Q1 G + Q2 + Q_Delta + N_GG stays positive definite.

    Parameters
    ----------
    Q1, Q2, Q3 : array_like, shape (s, s)
    s : int
    owner : str
        Class name for error messages.
    q_delta : ndarray, shape (s,), optional
        Diagonal of Q_Delta (None: no input-change penalty).

    Returns
    -------
    q1, q2, q3 : ndarray, shape (s,)
    """
    Q1 = check_diagonal(Q1, s, "Q1", owner)
    if q_delta is None:
        Q2 = check_diagonal(Q2, s, "Q2", owner)
    else:
        Q2 = check_diagonal(Q2, s, "Q2", owner, sign="nonnegative")
        if np.any(np.diag(Q2) + q_delta <= 0):
            raise parameter_error(
                "Q2", owner, "be positive where Q_delta is 0 (Q2 + Q_delta > 0)", Q2
            )
    Q3 = check_diagonal(Q3, s, "Q3", owner, sign="any")
    q1, q3 = np.diag(Q1), np.diag(Q3)
    if np.any(q3 > 0) or np.any(q3 < -q1):
        raise parameter_error("Q3", owner, "satisfy -Q1 <= Q3 <= 0 element-wise", Q3)
    return q1, np.diag(Q2), q3


def check_input_change(Q_delta, s: int, owner: str) -> np.ndarray | None:
    """Diagonal of the input-change weight Q_Delta, or None for no penalty.

    Parameters
    ----------
    Q_delta : float or array_like, shape (s, s), or None
        Diagonal with elements >= 0 (a real number c: c I); None or zero: no
        penalty, and the law is (11) exactly.
    s : int
    owner : str
        Class name for error messages.

    Returns
    -------
    q_delta : ndarray, shape (s,), or None
    """
    if Q_delta is None:
        return None
    q_delta = np.diag(check_diagonal(Q_delta, s, "Q_delta", owner, sign="nonnegative"))
    return q_delta if q_delta.any() else None


def check_integral_gain(Ki, s: int, owner: str) -> np.ndarray | None:
    """Diagonal of the integral gain K_i, or None for no integral action.

    Parameters
    ----------
    Ki : float or array_like, shape (s, s), or None
        Diagonal with elements in [0, 2) (a real number c: c I); the
        integrated error converges for 0 < K_i < 2 (see
        :meth:`~dualadapt.IDCCore.advance`). None or zero: no integral
        action.
    s : int
    owner : str
        Class name for error messages.

    Returns
    -------
    ki : ndarray, shape (s,), or None
    """
    if Ki is None:
        return None
    ki = np.diag(check_diagonal(Ki, s, "Ki", owner, sign="nonnegative"))
    if np.any(ki >= 2.0):
        raise parameter_error("Ki", owner, "have diagonal elements in [0, 2)", Ki)
    return ki if ki.any() else None


def ce_weighting(Q1, Q2, s: int, owner: str, *, q_delta=None):
    """q1, q2 of a certainty-equivalence law; defaults Q1 = I, Q2 = 0.01 I.

    Parameters
    ----------
    Q1, Q2 : array_like, shape (s, s), or None
        Diagonal weights; None gives the paper preset's.
    s : int
    owner : str
        Class name for error messages.
    q_delta : ndarray, shape (s,), optional
        Diagonal of the input-change weight (:func:`check_input_change`):
        where it is positive, Q2 may be 0.

    Returns
    -------
    q1, q2 : ndarray, shape (s,)
    """
    Q1 = preset.Q1 * np.eye(s) if Q1 is None else Q1
    Q2 = preset.Q2 * np.eye(s) if Q2 is None else Q2
    Q1 = check_diagonal(Q1, s, "Q1", owner)
    q1, q2, _ = validate_weighting(Q1, Q2, -Q1, s, owner, q_delta=q_delta)
    return q1, q2


class LawTerms(NamedTuple):
    """What an estimator hands the IDC law (11) (all batched).

    Attributes
    ----------
    f_hat : ndarray, shape (..., s)
        Predicted mean of f~ at x_k, (8) (or f~ at z_{k+1|k} for the EKF).
    G_hat : ndarray, shape (..., s, s)
        Predicted mean of G~ at x_k, (8).
    N_gg : ndarray, shape (..., s, s) or None
        The caution term (13); None when Q4 = 0 (HCE), where it vanishes.
    kappa_gf : ndarray, shape (..., s) or None
        The caution term (12); None when Q4 = 0.
    """

    f_hat: np.ndarray
    G_hat: np.ndarray
    N_gg: np.ndarray | None = None
    kappa_gf: np.ndarray | None = None


def solve_law(terms: LawTerms, y_d, q1, q2, q_delta=None, u_prev=None) -> np.ndarray:
    """u_k of (11) from an estimator's :class:`LawTerms`.

    Parameters
    ----------
    terms : LawTerms
    y_d : ndarray, shape (..., s)
        y_d,k+1.
    q1, q2 : ndarray, shape (s,)
        Diagonals of Q1, Q2.
    q_delta : ndarray, shape (s,), optional
        Diagonal of the input-change weight Q_Delta (:func:`idc_solve`);
        None or 0: (11) exactly.
    u_prev : ndarray, shape (..., s), optional
        The applied input u_{k-1}; needed with a nonzero ``q_delta``.

    Returns
    -------
    u : ndarray, shape (..., s)
    """
    return idc_solve(
        terms.f_hat,
        terms.G_hat,
        y_d,
        q1,
        q2,
        terms.N_gg,
        terms.kappa_gf,
        q_delta=q_delta,
        u_prev=u_prev,
    )


def normal_equations(f_hat, G_hat, y_d, q1, q2, N_gg=None, kappa_gf=None):
    """The matrix and right-hand side of (11): (G' Q1 G + Q2 + N_GG) u =
    G' Q1 (y_d - f) - kappa_Gf.

    Parameters
    ----------
    f_hat : ndarray, shape (..., p)
    G_hat : ndarray, shape (..., p, m)
        p outputs (s, or a horizon's stacked H s) and m inputs.
    y_d : ndarray, shape (..., p)
    q1 : ndarray, shape (p,)
    q2 : ndarray, shape (m,)
    N_gg : ndarray, shape (..., m, m), optional
    kappa_gf : ndarray, shape (..., m), optional

    Returns
    -------
    lhs : ndarray, shape (..., m, m)
    rhs : ndarray, shape (..., m)
    """
    GtQ1 = G_hat.swapaxes(-1, -2) * q1  # G' Q1
    lhs = GtQ1 @ G_hat  # G' Q1 G + Q2, Q2 added to the diagonal in place
    m = lhs.shape[-1]
    lhs.reshape(*lhs.shape[:-2], m * m)[..., :: m + 1] += q2
    rhs = (GtQ1 @ (y_d - f_hat)[..., :, None])[..., 0]  # G' Q1 (y_d - f)
    if N_gg is not None:
        lhs += N_gg
        rhs -= kappa_gf
    return lhs, rhs


def idc_solve(
    f_hat, G_hat, y_d, q1, q2, N_gg=None, kappa_gf=None, *, q_delta=None, u_prev=None
) -> np.ndarray:
    r"""Solve (11) for u given its terms, with an optional input-change penalty.

    Parameters
    ----------
    f_hat : ndarray, shape (..., s)
    G_hat : ndarray, shape (..., s, s)
    y_d : ndarray, shape (..., s)
        The reference y_d,k+1.
    q1, q2 : ndarray, shape (s,)
        Diagonals of Q1 and Q2.
    N_gg : ndarray, shape (..., s, s), optional
        (13); None for the HCE law (Q4 = 0).
    kappa_gf : ndarray, shape (..., s), optional
        (12); None for the HCE law.
    q_delta : ndarray, shape (s,), optional
        Diagonal of Q_Delta >= 0, the weight of the input change (ours, not
        the paper's); None or all zero: the law is (11), bit for bit.
    u_prev : ndarray, shape (..., s), optional
        The applied (bounded) input u_{k-1}; required with a nonzero
        ``q_delta``.

    Returns
    -------
    u : ndarray, shape (..., s)

    Raises
    ------
    ct.ControlArgument
        If ``q_delta`` is nonzero and ``u_prev`` is not given.

    Notes
    -----
    The one-step cost (14) plus a penalty on the input change,

    .. math::

        J_\Delta = (\hat y - y_d)^T Q_1 (\hat y - y_d)
            + \mathrm{tr}(Q_4 P_{yy}(u)) + u^T Q_2 u
            + (u - u_{k-1})^T Q_\Delta (u - u_{k-1}),

    with :math:`\hat y = \hat f + \hat G u` (7) and, from (9) and (10),
    :math:`\mathrm{tr}(Q_4 P_{yy}(u)) = \mathrm{tr}(Q_4 R)
    + \sum_i W_{c(i)} (D_F(i) + D_G(i) u)^T Q_4 (D_F(i) + D_G(i) u)
    = c + 2 u^T \kappa_{Gf} + u^T N_{GG} u` by (12), (13), has the gradient

    .. math::

        \frac{\partial J_\Delta}{\partial u}
            = 2 \hat G^T Q_1 (\hat f + \hat G u - y_d) + 2 \kappa_{Gf}
            + 2 N_{GG} u + 2 Q_2 u + 2 Q_\Delta (u - u_{k-1}),

    zero at

    .. math::

        u_k = (\hat G^T Q_1 \hat G + Q_2 + Q_\Delta + N_{GG})^{-1}
            (\hat G^T Q_1 (y_d - \hat f) - \kappa_{Gf} + Q_\Delta u_{k-1}),

    (11) with Q_Delta added to the matrix and Q_Delta u_{k-1} to the
    right-hand side. The Hessian is twice the matrix, positive definite when
    Q2 + Q_Delta > 0 (N_GG is positive semidefinite): Q2 = 0 is allowed
    where Q_Delta > 0. At a steady input u = u_{k-1} the Q_Delta terms
    cancel, so the steady state is that of (11) with the same Q2: the
    penalty smooths the input, and it is Q2 = 0 that removes Q2's offset.
    The EKF's linearised law and the certainty-equivalence laws (N_GG =
    kappa_Gf = 0) take the same two terms.
    """
    lhs, rhs = normal_equations(f_hat, G_hat, y_d, q1, q2, N_gg, kappa_gf)
    s = lhs.shape[-1]
    if q_delta is not None and q_delta.any():  # Q_Delta = 0 leaves (11) as it is
        if u_prev is None:
            raise parameter_error(
                "u_prev",
                "idc_solve",
                "be given with a nonzero q_delta",
                u_prev,
                TypeError,
            )
        lhs.reshape(*lhs.shape[:-2], s * s)[..., :: s + 1] += q_delta  # + Q_Delta
        rhs = rhs + q_delta * u_prev  # + Q_Delta u_{k-1}
    return solve(lhs, rhs[..., :, None])[..., 0]  # (11)


def _sigma_means(F, G, weights: UTWeights):
    """f_hat, G_hat of (8) with the central deviations of (10)."""
    p, m = G.shape[-2:]
    f_hat, dF, mF = ut_mean(F, weights)  # f_hat = sum_i W_m(i) F_i   (8)
    G_hat, dG, mG = ut_mean(G.reshape(*G.shape[:-2], p * m), weights)  # (8)
    return f_hat, dF, mF, G_hat.reshape(*G_hat.shape[:-1], p, m), dG, mG


def _rows_weighted(dG, q4, m):
    """Q4 D_G(i) for every i: row l of each p x m deviation times q4[l].

    ``dG`` holds the D_G(i) flattened, shape (..., 2N, p m); the result has
    shape (..., 2N, p, m).
    """
    weighted = _rowwise(np.multiply, dG, q4.repeat(m))  # q4[l] at (l, j)
    return weighted.reshape(*dG.shape[:-1], q4.shape[0], m)


def ut_law_terms(F, G, q4, weights: UTWeights) -> LawTerms:
    """f_hat, G_hat of (8) and kappa_Gf (12), N_GG (13) from sigma points.

    Parameters
    ----------
    F : ndarray, shape (..., 2N + 1, s)
        f~ at each sigma point.
    G : ndarray, shape (..., 2N + 1, s, m)
        G~ at each sigma point (m = s; the predictive law stacks the
        outputs of a horizon, s = H s_y rows of m = s_y inputs).
    q4 : ndarray, shape (s,)
        Diagonal of Q4 = Q1 + Q3.
    weights : UTWeights

    Returns
    -------
    LawTerms
        With ``N_gg = kappa_gf = None`` when Q4 = 0 (HCE).
    """
    s, n_dev, m = F.shape[-1], F.shape[-2] - 1, G.shape[-1]
    f_hat, dF, mF, G_hat, dG, mG = _sigma_means(F, G, weights)
    if not q4.any():  # HCE: kappa_Gf and N_GG vanish
        return LawTerms(f_hat, G_hat)
    # Stack (sigma point i, row l) so the sums over i and l in (12), (13)
    # are one matmul each; columns are the input index j.
    dG_rows = dG.reshape(*dG.shape[:-2], n_dev * s, m)
    dG_q4 = _rows_weighted(dG, q4, m)  # Q4 D_G(i)
    dGqT = dG_q4.reshape(dG_rows.shape).swapaxes(-1, -2)  # D_G' Q4
    dF_rows = dF.reshape(*dF.shape[:-2], n_dev * s)
    mG = mG.reshape(*mG.shape[:-1], s, m)
    mGqT = mG.swapaxes(-1, -2) * q4  # m_G' Q4
    c, w = weights.central_excess, weights.w
    # kappa_Gf = sum_i W_c(i) D_G(i)' Q4 D_F(i)                            (12)
    kappa_gf = (
        w * (dGqT @ dF_rows[..., :, None])[..., 0]
        + c * (mGqT @ mF[..., :, None])[..., 0]
    )
    # N_GG = sum_i W_c(i) D_G(i)' Q4 D_G(i)                                (13)
    N_gg = w * (dGqT @ dG_rows) + c * (mGqT @ mG)
    return LawTerms(f_hat, G_hat, N_gg, kappa_gf)


def ut_control_law(
    F, G, y_d, q1, q2, q3, weights: UTWeights, q_delta=None, u_prev=None
) -> np.ndarray:
    """The IDC law of Theorem 1 from sigma-point network outputs.

    Parameters
    ----------
    F : ndarray, shape (..., 2N + 1, s)
    G : ndarray, shape (..., 2N + 1, s, s)
    y_d : ndarray, shape (..., s)
        y_d,k+1.
    q1, q2, q3 : ndarray, shape (s,)
        Diagonals of Q1, Q2, Q3.
    weights : UTWeights
    q_delta : ndarray, shape (s,), optional
        Diagonal of the input-change weight Q_Delta (:func:`idc_solve`);
        None or 0: (11) exactly.
    u_prev : ndarray, shape (..., s), optional
        The applied input u_{k-1}; needed with a nonzero ``q_delta``.

    Returns
    -------
    u : ndarray, shape (..., s)
        u_k of (11) (with Q_Delta: the minimiser of (14) plus
        (u - u_{k-1})' Q_Delta (u - u_{k-1})).
    """
    q4 = q1 + q3  # Q4 = Q1 + Q3
    terms = ut_law_terms(F, G, q4, weights)  # (8), (12), (13)
    return solve_law(terms, y_d, q1, q2, q_delta, u_prev)  # (11)


def linearised_law_terms(f, G, A, C, P, q4) -> LawTerms:
    """Terms of the linearised IDC law (the EKF analogue of (8), (12), (13)).

    With P_yy(u) = R + H(u) P H(u)', H(u) = A + sum_j u_j C_j,
    tr(Q4 P_yy(u)) = const + 2 u' kappa + u' N u with

        kappa_j = tr(Q4 C_j P A'),   N_jl = tr(Q4 C_j P C_l').

    Parameters
    ----------
    f : ndarray, shape (..., s)
        f~ at z_{k+1|k} and x_k (the EKF's f_hat).
    G : ndarray, shape (..., s, s)
        G~ at z_{k+1|k} and x_k.
    A : ndarray, shape (..., s, N)
        df~/dz at z_{k+1|k}.
    C : ndarray, shape (..., s, s, N)
        dG~/dz, ``C[..., :, j, :]`` = C_j.
    P : ndarray, shape (..., N, N)
        P_{k+1|k}.
    q4 : ndarray, shape (s,)
        Diagonal of Q4.

    Returns
    -------
    LawTerms
        f_hat = f, G_hat = G, and N, kappa (None when Q4 = 0).
    """
    if not q4.any():  # HCE: no caution terms
        return LawTerms(f, G)
    CP = C @ P[..., None, :, :]  # C_j P, shape (..., s_i, s_j, N)
    CPq = CP * q4[:, None, None]  # rows i weighted by Q4
    kappa_gf = np.einsum("...ijn,...in->...j", CPq, A)  # tr(Q4 C_j P A')
    N_gg = np.einsum("...ijn,...iln->...jl", CPq, C)  # tr(Q4 C_j P C_l')
    return LawTerms(f, G, 0.5 * (N_gg + N_gg.swapaxes(-1, -2)), kappa_gf)


def linearised_control_law(
    f, G, A, C, P, y_d, q1, q2, q3, q_delta=None, u_prev=None
) -> np.ndarray:
    """The IDC law with the EKF's linearised output covariance.

    u = (G' Q1 G + Q2 + N)^{-1} (G' Q1 (y_d - f) - kappa), with N, kappa
    from :func:`linearised_law_terms`; the same solve as (11). With an
    input-change weight, u = (G' Q1 G + Q2 + Q_Delta + N)^{-1} (G' Q1 (y_d -
    f) - kappa + Q_Delta u_{k-1}) (:func:`idc_solve` derives it).

    Parameters
    ----------
    f : ndarray, shape (..., s)
    G : ndarray, shape (..., s, s)
        Network outputs at z_{k+1|k} and x_k.
    A, C, P :
        As in :func:`linearised_law_terms`.
    y_d : ndarray, shape (..., s)
    q1, q2, q3 : ndarray, shape (s,)
    q_delta : ndarray, shape (s,), optional
        Diagonal of Q_Delta; None or 0: no input-change penalty.
    u_prev : ndarray, shape (..., s), optional
        The applied input u_{k-1}; needed with a nonzero ``q_delta``.

    Returns
    -------
    u : ndarray, shape (..., s)
    """
    q4 = q1 + q3  # Q4 = Q1 + Q3
    terms = linearised_law_terms(f, G, A, C, P, q4)
    return solve_law(terms, y_d, q1, q2, q_delta, u_prev)
