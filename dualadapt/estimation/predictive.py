"""The predictive Kalman update of Section III-A, shared by UKF, EKF and RLS.

The weights follow the random walk z*_{k+1} = z*_k + rho_k of (4) and are
observed through y_k = h(x_{k-1}, u_{k-1}, z*_k) + e_k of (5). The filters
run in *predictive* form: from (z_{k|k-1}, P_{k|k-1}) and y_k they give
(z_{k+1|k}, P_{k+1|k}) directly, as the control law at step k needs. Each
filter only forms its own P_zy, P_yy and y_{k|k-1}; :func:`predictive_update`
does the rest, batched over leading axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validation import check_matrix, parameter_error
from .covariance import cholesky_flagged
from .stacked import inverse

__all__ = [
    "Correction",
    "Gain",
    "kalman_gain",
    "predictive_update",
    "record_update",
    "skip_where",
]


@dataclass
class Correction:
    """Diagnostics of one predictive correction (all batched).

    Attributes
    ----------
    y_hat : ndarray, shape (..., s)
        Predicted output y_{k|k-1}.
    innovation : ndarray, shape (..., s)
        i_k = y_k - y_{k|k-1}.
    Pyy : ndarray, shape (..., s, s)
        Innovation covariance.
    K : ndarray, shape (..., N, s)
        Kalman gain (zero where the correction was skipped).
    lost : ndarray of bool, shape (...)
        y_k was lost (NaN or inf): no correction.
    skipped : ndarray of bool, shape (...)
        No correction was made: y_k lost, P_yy not positive definite, or a
        non-finite gain. There z_{k+1|k} = z_{k|k-1} and
        P_{k+1|k} = P_{k|k-1} + Q_rho.
    """

    y_hat: np.ndarray
    innovation: np.ndarray
    Pyy: np.ndarray
    K: np.ndarray
    lost: np.ndarray
    skipped: np.ndarray


class Gain(NamedTuple):
    """The gain of a predictive update and what it was computed from (batched).

    Attributes
    ----------
    K : ndarray, shape (..., N, s)
        K = P_zy P_yy^{-1}; zero where the correction is skipped.
    innovation : ndarray, shape (..., s)
        i_k = y_k - y_{k|k-1}; zero where skipped.
    C : ndarray, shape (..., s, s)
        Lower Cholesky factor of P_yy; zero where skipped.
    lost, skipped : ndarray of bool, shape (...)
        As in :class:`Correction`.
    """

    K: np.ndarray
    innovation: np.ndarray
    C: np.ndarray
    lost: np.ndarray
    skipped: np.ndarray

    def correction(self, y_hat, Pyy) -> Correction:
        """The :class:`Correction` diagnostics of this gain.

        Parameters
        ----------
        y_hat : ndarray, shape (..., s)
        Pyy : ndarray, shape (..., s, s)

        Returns
        -------
        Correction
        """
        return Correction(y_hat, self.innovation, Pyy, self.K, self.lost, self.skipped)


def kalman_gain(Pzy, Pyy, y, y_hat) -> Gain:
    """K = P_zy P_yy^{-1} and i_k = y_k - y_{k|k-1}, with the skip rules.

    A correction is skipped (K = 0, i = 0) where y_k was lost (NaN or inf),
    P_yy is not positive definite, or K is not finite; then the update
    leaves z and adds only Q_rho.

    Parameters
    ----------
    Pzy : ndarray, shape (..., N, s)
    Pyy : ndarray, shape (..., s, s)
    y, y_hat : ndarray, shape (..., s)

    Returns
    -------
    Gain
    """
    lost = ~np.isfinite(y).all(axis=-1)
    C, singular = cholesky_flagged(Pyy)  # P_yy = C C'
    if singular.any():
        Pyy = np.where(singular[..., None, None], np.eye(Pyy.shape[-1]), Pyy)
    K = Pzy @ inverse(Pyy)  # K = P_zy P_yy^{-1} (P_yy is s x s)
    innovation = y - y_hat  # i_k = y_k - y_{k|k-1}
    return skip_where(K, innovation, C, lost, lost | singular)


def skip_where(K, innovation, C, lost, skipped) -> Gain:
    """The :class:`Gain`, with no correction where ``skipped`` or K is not finite.

    Parameters
    ----------
    K : ndarray, shape (..., N, s)
        The gain as computed.
    innovation : ndarray, shape (..., s)
    C : ndarray, shape (..., s, s)
        Lower Cholesky factor of P_yy.
    lost : ndarray of bool, shape (...)
        y_k was lost.
    skipped : ndarray of bool, shape (...)
        Corrections already ruled out (lost samples included).

    Returns
    -------
    Gain
        K, i and C zero where skipped, the skips of a non-finite K added.
    """
    skipped = skipped | ~np.isfinite(K).all(axis=(-2, -1))
    if skipped.any():
        # K = 0, i = 0 gives z_{k+1|k} = z and P_{k+1|k} = P + Q_rho
        K = np.where(skipped[..., None, None], 0.0, K)
        innovation = np.where(skipped[..., None], 0.0, innovation)
        C = np.where(skipped[..., None, None], 0.0, C)
    return Gain(K, innovation, C, lost, skipped)


def predictive_update(z, P, Pzy, Pyy, y, y_hat, Q_rho):
    """The predictive Kalman update of Section III-A, shared by UKF and EKF.

    K = P_zy P_yy^{-1}, z_{k+1|k} = z + K i_k,
    P_{k+1|k} = P - K P_yy K' + Q_rho.

    Parameters
    ----------
    z : ndarray, shape (..., N)
    P : ndarray, shape (..., N, N)
    Pzy : ndarray, shape (..., N, s)
    Pyy : ndarray, shape (..., s, s)
    y, y_hat : ndarray, shape (..., s)
        Measurement y_k and its prediction y_{k|k-1}.
    Q_rho : ndarray, shape (N, N) or (N,)
        Process-noise covariance, or its diagonal.

    Returns
    -------
    z_next, P_next, info : as :func:`ut_correct`
    """
    gain = kalman_gain(Pzy, Pyy, y, y_hat)
    K, innovation, C = gain.K, gain.innovation, gain.C
    z_next = z + (K @ innovation[..., :, None])[..., 0]  # z_{k+1|k} = z + K i_k
    # P_{k+1|k} = P - K P_yy K' + Q_rho, with K P_yy K' = (K C)(K C)', whose
    # product is symmetric to the last bit, so P stays exactly symmetric.
    # (K C)' is copied so that numpy calls gemm: for the same operand twice
    # it calls syrk and mirrors the triangle, twice as slow, same bits.
    KC = K @ C
    P_next = KC @ np.ascontiguousarray(KC.swapaxes(-1, -2))
    np.subtract(P, P_next, out=P_next)
    if Q_rho.ndim == 1:
        n = Q_rho.shape[0]
        P_next.reshape(*P_next.shape[:-2], n * n)[..., :: n + 1] += Q_rho
    else:
        P_next += Q_rho
    return z_next, P_next, gain.correction(y_hat, Pyy)


def record_update(filt, z, info: Correction) -> None:
    """Set the attributes filterpy's filters set in ``update``, with its meaning.

    ``y`` the residual i_k (zero for a lost sample, as filterpy does for
    ``z=None``), ``S`` the innovation covariance P_yy, ``SI`` its inverse,
    ``K`` the gain, ``z`` the measurement, ``x_post``, ``P_post`` the filter's
    output (here z_{k+1|k}, P_{k+1|k}), and fresh ``log_likelihood``,
    ``likelihood``, ``mahalanobis``: filterpy computes them lazily from ``y``
    and ``S``; for a lost sample, which has no likelihood, they are NaN.

    Parameters
    ----------
    filt : filterpy filter
        A single-trial filter (no batch axes).
    z : ndarray, shape (dim_z,)
        The measurement given to ``update`` (NaN for a lost sample).
    info : Correction
        What :func:`predictive_update` returned.
    """
    filt.y, filt.S, filt.K = info.innovation, info.Pyy, info.K
    try:
        filt.SI = np.linalg.inv(info.Pyy)
    except np.linalg.LinAlgError:
        filt.SI = np.full_like(info.Pyy, np.nan)
    filt.z = np.array(z, dtype=float, copy=True)
    filt.x_post, filt.P_post = filt.x.copy(), filt.P.copy()
    if np.any(info.lost):
        filt._log_likelihood = filt._likelihood = filt._mahalanobis = np.nan
    else:  # filterpy's properties recompute them from y and S
        filt._log_likelihood = filt._likelihood = filt._mahalanobis = None


def _identity(x, dt=None, **kwargs):
    return x


def _set_filter_arrays(filt, owner, dim_x, dim_z, layout, x, P, R, Q) -> None:
    """Check and set a predictive filter's layout, x, P, R and Q."""
    if layout is not None and (layout.n_weights, layout.s) != (dim_x, dim_z):
        raise parameter_error(
            "layout",
            owner,
            f"have N = dim_x = {dim_x} weights and s = dim_z = {dim_z}",
            layout,
        )
    filt.layout = layout
    filt.x = check_matrix(x, (dim_x,), "x", owner)
    filt.P = check_matrix(P, (dim_x, dim_x), "P", owner)
    filt.R = check_matrix(R, (dim_z, dim_z), "R", owner)
    filt.Q = check_matrix(Q, (dim_x, dim_x), "Q", owner)
