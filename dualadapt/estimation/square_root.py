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
R_e = P_yy - H P H' >= R the part of P_yy it does not explain (a Schur
complement, positive definite). Algebraically this is P - K P_yy K' + Q_rho,
the update of :func:`~dualadapt.estimation.predictive.predictive_update`
(docs/reproduction.md derives it), with the same gain and skip rules
(``kalman_gain`` of :mod:`dualadapt.estimation.predictive`). A QR of the stacked
factors replaces van der Merwe and Wan's rank-one Cholesky downdates: it
needs no loop over columns and cannot fail on a downdate that would lose
definiteness. All functions take leading batch dimensions.
"""

from __future__ import annotations

import numpy as np

from .covariance import cholesky_flagged
from .predictive import Correction, kalman_gain
from .unscented import UTWeights, ut_cross, ut_mean

__all__ = ["lower_factor", "sqrt_covariance_update", "sqrt_ut_correct"]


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

    Parameters
    ----------
    S : ndarray, shape (..., N, N)
        Lower factor of P_{k|k-1}.
    K : ndarray, shape (..., N, s)
        The gain (zero where the correction is skipped).
    Pzy : ndarray, shape (..., N, s)
    Pyy : ndarray, shape (..., s, s)
    Q_rho : ndarray, shape (N, N) or (N,)

    Returns
    -------
    ndarray, shape (..., N, N)
        Lower factor of P_{k+1|k}, diagonal >= 0.
    """
    n = S.shape[-1]
    P = S @ S.swapaxes(-1, -2)
    Ht = np.linalg.solve(P, Pzy)  # H' = P^{-1} P_zy, the UT's linearisation
    R_e = Pyy - Pzy.swapaxes(-1, -2) @ Ht  # P_yy - H P H' (Schur complement)
    R_e = 0.5 * (R_e + R_e.swapaxes(-1, -2))
    C_e, _ = cholesky_flagged(R_e)  # where it fails the gain is zero anyway
    M = np.eye(n) - K @ Ht.swapaxes(-1, -2)  # I - K H
    q = np.broadcast_to(_sqrt_process_noise(Q_rho), (*S.shape[:-2], n, n))
    rows = [
        (M @ S).swapaxes(-1, -2),  # S' (I - K H)'
        (K @ C_e).swapaxes(-1, -2),  # C_e' K'
        q,  # Q_rho^(1/2)
    ]
    return lower_factor(np.concatenate(rows, axis=-2))


def sqrt_ut_correct(z, S, Y, y, R, Q_rho, weights: UTWeights):
    """Predictive square-root UKF correction with y_k (the factor S kept).

    The same sums as :func:`~dualadapt.estimation.unscented.ut_correct`
    with L = S, and :func:`sqrt_covariance_update` for the new factor.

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
    """
    n = weights.n
    y_hat, dev, m = ut_mean(Y, weights)  # y_{k|k-1} = sum W_m Y_i
    Pyy = ut_cross(dev, m, dev, m, weights) + R  # P_yy = sum W_c (.)(.)' + R
    # P_zy = sum W_c (Z_i - z)(Y_i - y)'; Z_i - z = +-gamma S[:, i]
    Pzy = (weights.w * weights.gamma) * (S @ (dev[..., :n, :] - dev[..., n:, :]))
    gain = kalman_gain(Pzy, Pyy, y, y_hat)
    z_next = z + (gain.K @ gain.innovation[..., :, None])[..., 0]
    S_next = sqrt_covariance_update(S, gain.K, Pzy, Pyy, Q_rho)
    info: Correction = gain.correction(y_hat, Pyy)
    return z_next, S_next, info
