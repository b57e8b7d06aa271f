"""The square-root predictive UKF: the Cholesky factor of P is what is kept.

After R. van der Merwe and E. A. Wan, "The square-root unscented Kalman
filter for state and parameter-estimation", Proc. IEEE ICASSP 2001, in the
predictive form of Section III-A. The estimate carries S with P = S S'
(lower triangular), so the sigma points need no Cholesky factorisation, and
P stays positive definite by construction: the new factor is the triangular
factor of a QR decomposition,

    P_{k+1|k} = (I - K H) P (I - K H)' + K R_e K' + Q_rho
              = [S' (I - K H)'; C_e' K'; Q_rho^(1/2)]' [ ... ]       (QR)

where H = P_zy' P^{-1} is the UT's statistical linearisation and
R_e = P_yy - H P H' = C_e C_e' the part of P_yy it does not explain (the
Schur complement of P in the joint covariance of (z, y)). Algebraically
this is P - K P_yy K' + Q_rho, the update of
:func:`~dualadapt.estimation.predictive.predictive_update`
(docs/reproduction.md derives it). A QR of the stacked factors replaces van
der Merwe and Wan's rank-one Cholesky downdates: it needs no loop over
columns and cannot fail on a downdate that would lose definiteness.

Nothing here forms P = S S' or solves with it. H S = A' with A = S^{-1} P_zy,
and for the sigma points z +- gamma S[:, i], P_zy = S (w gamma D) with
D_i = d_i^+ - d_i^- (the deviations of the outputs at the i-th pair), so
A = w gamma D exactly, with no solve at all, and

    R_e = P_yy - A' A = R + (w / 2) sum_i E_i E_i' + (beta - alpha^2) m m'

with E_i = d_i^+ + d_i^-: a sum of positive semidefinite terms (for
beta >= alpha^2) with no cancellation, positive definite whatever the
conditioning of P. The gain is K = P_zy C^{-T} C^{-1}, C the Cholesky factor
of P_yy, by two triangular solves. Where R_e has no Cholesky factor (only
possible for beta < alpha^2, when the UT's joint covariance of (z, y) is
not positive definite, or for non-finite sums), no Bayesian correction can
be built from the UT's moments: the correction is skipped, as where P_yy is
not positive definite, and ``Correction.skipped`` reports it (the
controller's ``n_skipped``). All functions take leading batch dimensions.
"""

from __future__ import annotations

import numpy as np

from .covariance import cholesky_flagged
from .predictive import Correction, Gain, skip_where
from .stacked import cholesky_lower, solve_triangular
from .unscented import UTWeights, ut_cross, ut_mean

__all__ = [
    "factor_update",
    "lower_factor",
    "sqrt_covariance_update",
    "sqrt_kalman_gain",
    "sqrt_ut_correct",
]


def lower_factor(stacked: np.ndarray) -> np.ndarray:
    """S lower triangular with S S' = A' A, from the QR of A, diag(S) >= 0.

    Parameters
    ----------
    stacked : ndarray, shape (..., m, N), m >= N
        A, the stacked square-root factors (rows).

    Returns
    -------
    ndarray, shape (..., N, N)
    """
    r = np.linalg.qr(stacked, mode="r")  # A = Q r, A'A = r' r
    sign = np.where(np.diagonal(r, axis1=-2, axis2=-1) < 0, -1.0, 1.0)
    return (r * sign[..., :, None]).swapaxes(-1, -2)  # rows of r signed, then r'


def _sqrt_process_noise(Q_rho: np.ndarray) -> np.ndarray:
    """A factor Q^(1/2) with (Q^(1/2))' Q^(1/2) = Q_rho (rows to stack)."""
    if Q_rho.ndim == 1:
        return np.diag(np.sqrt(Q_rho))
    lam, V = np.linalg.eigh(Q_rho)  # positive semidefinite
    return (V * np.sqrt(np.clip(lam, 0.0, None))).T


def sqrt_covariance_update(S, K, Pzy, Pyy, Q_rho):
    """S_{k+1|k} from S_{k|k-1}: the square root of P - K P_yy K' + Q_rho.

    For any P_zy, P_yy: A = S^{-1} P_zy by a triangular solve with S (P
    itself is never formed), R_e = P_yy - A' A. :func:`sqrt_ut_correct`
    has A and R_e in closed form and does not call this.

    Parameters
    ----------
    S : ndarray, shape (..., N, N)
        Lower factor of P_{k|k-1}, with a positive diagonal.
    K : ndarray, shape (..., N, s)
        The gain (zero where the correction is skipped).
    Pzy : ndarray, shape (..., N, s)
    Pyy : ndarray, shape (..., s, s)
    Q_rho : ndarray, shape (N, N) or (N,)

    Returns
    -------
    ndarray, shape (..., N, N)
        Lower factor of P_{k+1|k}, diagonal >= 0.

    Raises
    ------
    numpy.linalg.LinAlgError
        Where R_e is not positive definite: the joint covariance of (z, y)
        given by P, P_zy, P_yy is not, so no update can be built from it.
    """
    A = solve_triangular(S, Pzy)  # A = S^{-1} P_zy, so H S = A'
    R_e = Pyy - A.swapaxes(-1, -2) @ A  # P_yy - H P H' (Schur complement)
    C_e, failed = cholesky_lower(0.5 * (R_e + R_e.swapaxes(-1, -2)))
    if failed.any():
        raise np.linalg.LinAlgError(
            "R_e = P_yy - P_zy' P^{-1} P_zy is not positive definite: the joint "
            f"covariance of (z, y) is not, in {int(failed.sum())} of {failed.size}"
        )
    return factor_update(S, K, A, C_e, Q_rho)


def factor_update(S, K, A, C_e, Q_rho):
    """The QR step: S_{k+1|k} from S, K, A = S^{-1} P_zy and R_e = C_e C_e'.

    Parameters
    ----------
    S : ndarray, shape (..., N, N)
        Lower factor of P_{k|k-1}.
    K : ndarray, shape (..., N, s)
    A : ndarray, shape (..., N, s)
        S^{-1} P_zy, so that (I - K H) S = S - K A'.
    C_e : ndarray, shape (..., s, s)
        A factor of R_e = P_yy - A' A.
    Q_rho : ndarray, shape (N, N) or (N,)

    Returns
    -------
    ndarray, shape (..., N, N)
        Lower factor of (S - K A')(S - K A')' + K R_e K' + Q_rho, diagonal
        >= 0.
    """
    n = S.shape[-1]
    q = np.broadcast_to(_sqrt_process_noise(Q_rho), (*S.shape[:-2], n, n))
    rows = [
        S.swapaxes(-1, -2) - A @ K.swapaxes(-1, -2),  # S' (I - K H)' = S' - A K'
        (K @ C_e).swapaxes(-1, -2),  # C_e' K'
        q,  # Q_rho^(1/2)
    ]
    return lower_factor(np.concatenate(rows, axis=-2))


def sqrt_kalman_gain(Pzy, Pyy, y, y_hat, skipped) -> Gain:
    """K = P_zy C^{-T} C^{-1} by triangular solves, C C' = P_yy, with the skip rules.

    The rules of :func:`~dualadapt.estimation.predictive.kalman_gain`: no
    correction (K = 0, i = 0) where y_k was lost, P_yy is not positive
    definite, K is not finite or ``skipped`` says so.

    Parameters
    ----------
    Pzy : ndarray, shape (..., N, s)
    Pyy : ndarray, shape (..., s, s)
    y, y_hat : ndarray, shape (..., s)
        y_k and y_{k|k-1}.
    skipped : ndarray of bool, shape (...)
        Corrections ruled out already (R_e not positive definite).

    Returns
    -------
    Gain
    """
    lost = ~np.isfinite(y).all(axis=-1)
    C, singular = cholesky_flagged(Pyy)  # P_yy = C C' (identity where it failed)
    # K' = C^{-T} (C^{-1} P_zy'): two triangular solves with the s x s factor
    Kt = solve_triangular(C, solve_triangular(C, Pzy.swapaxes(-1, -2)), transpose=True)
    innovation = y - y_hat  # i_k = y_k - y_{k|k-1}
    skipped = lost | singular | skipped
    return skip_where(Kt.swapaxes(-1, -2), innovation, C, lost, skipped)


def sqrt_ut_correct(z, S, Y, y, R, Q_rho, weights: UTWeights):
    """Predictive square-root UKF correction with y_k (the factor S kept).

    The sums of :func:`~dualadapt.estimation.unscented.ut_correct` with
    L = S; A = S^{-1} P_zy and R_e in closed form (module notes), the gain
    by :func:`sqrt_kalman_gain` and the new factor by one QR
    (:func:`factor_update`).

    Parameters
    ----------
    z : ndarray, shape (..., N)
        z_{k|k-1}.
    S : ndarray, shape (..., N, N)
        Lower factor of P_{k|k-1}, the sigma-point directions.
    Y : ndarray, shape (..., 2N + 1, s)
        Sigma points through h of (5).
    y : ndarray, shape (..., s)
        Measurement y_k.
    R : ndarray, shape (s, s)
    Q_rho : ndarray, shape (N, N) or (N,)
    weights : UTWeights

    Returns
    -------
    z_next : ndarray, shape (..., N)
    S_next : ndarray, shape (..., N, N)
        Lower factor of P_{k+1|k}.
    info : Correction
        ``skipped`` also where R_e has no Cholesky factor.
    """
    n, w = weights.n, weights.w
    y_hat, dev, m = ut_mean(Y, weights)  # y_{k|k-1} = sum W_m Y_i
    Pyy = ut_cross(dev, m, dev, m, weights) + R  # P_yy = sum W_c (.)(.)' + R
    plus, minus = dev[..., :n, :], dev[..., n:, :]
    # P_zy = sum W_c (Z_i - z)(Y_i - y)'; Z_i - z = +-gamma S[:, i], so
    # P_zy = S A with A = w gamma (d^+ - d^-) = S^{-1} P_zy, no solve needed
    A = (w * weights.gamma) * (plus - minus)
    Pzy = S @ A
    # R_e = P_yy - A'A = R + (w/2) sum E_i E_i' + (beta - alpha^2) m m'
    E = plus + minus
    R_e = (0.5 * w) * (E.swapaxes(-1, -2) @ E) + R
    R_e = R_e + weights.central_excess * (m[..., :, None] * m[..., None, :])
    C_e, no_factor = cholesky_lower(R_e)
    gain = sqrt_kalman_gain(Pzy, Pyy, y, y_hat, no_factor)
    z_next = z + (gain.K @ gain.innovation[..., :, None])[..., 0]  # z + K i_k
    if gain.skipped.any():  # K = 0 there: keep NaN in A or C_e out of S
        A = np.where(gain.skipped[..., None, None], 0.0, A)
        C_e = np.where(gain.skipped[..., None, None], 0.0, C_e)
    S_next = factor_update(S, gain.K, A, C_e, Q_rho)
    info: Correction = gain.correction(y_hat, Pyy)
    return z_next, S_next, info
