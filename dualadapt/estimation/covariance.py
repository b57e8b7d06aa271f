"""Cholesky factors and repairs of the weight covariance P.

The sigma points of Section III-A need the lower Cholesky factor of P once
per step (:func:`sigma_factor`); over long runs rounding can cost P its
positive definiteness, and :func:`robust_sigma_factor` repairs it rather
than stopping the run. All functions take leading batch dimensions.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dpotrf

from .stacked import cholesky_lower

__all__ = [
    "cholesky_flagged",
    "is_positive_definite",
    "repair_covariance",
    "robust_sigma_factor",
    "sigma_factor",
]


def sigma_factor(P: np.ndarray):
    """The matrix square root of Section III-A: lower Cholesky factor of P.

    Parameters
    ----------
    P : ndarray, shape (..., N, N)

    Returns
    -------
    L : ndarray, shape (..., N, N)
        Lower triangular, P = L L'.
    U : ndarray, shape (..., N, N)
        L' (C-contiguous): row i is the sigma-point direction L[:, i], so
        the sigma points are z and z +- gamma U[i].

    Raises
    ------
    numpy.linalg.LinAlgError
        If P is not positive definite.
    """
    U, failed = _potrf_upper(P)
    if failed:
        raise np.linalg.LinAlgError("P is not positive definite (potrf failed)")
    return U.swapaxes(-1, -2), U


def _potrf_upper(P):
    """U = L' (C order) of each matrix of P, and the indices that failed.

    LAPACK's potrf straight on each matrix: numpy's batched cholesky spends
    as long again on copies around the same call. P is symmetric, so its
    C-ordered buffer read as Fortran order is P itself, and the lower factor
    in Fortran order is U = L' in C order.
    """
    # The copy potrf overwrites, with its other triangle zeroed on the way
    # (P times a 0/1 mask: one pass instead of a copy and potrf's clean-up)
    U = np.multiply(P, _upper_mask(P.shape[-1]), dtype=float)
    failed = [
        i
        for i, mat in enumerate(U.reshape(-1, *U.shape[-2:]))
        if dpotrf(mat.T, lower=1, clean=0, overwrite_a=1)[1] != 0
    ]
    return U, failed


@lru_cache(maxsize=16)
def _upper_mask(n: int) -> np.ndarray:
    """1 on and above the diagonal of an n x n matrix, 0 below (read-only)."""
    mask = np.triu(np.ones((n, n)))
    mask.flags.writeable = False
    return mask


def is_positive_definite(P: np.ndarray) -> np.ndarray:
    """Whether each matrix of P is (numerically) positive definite.

    Parameters
    ----------
    P : ndarray, shape (..., N, N)
        Symmetric matrices.

    Returns
    -------
    ndarray of bool, shape (...)
        True where LAPACK's Cholesky factorisation succeeds.
    """
    _, failed = _potrf_upper(P)
    ok = np.ones(np.shape(P)[:-2], dtype=bool)
    ok.reshape(-1)[failed] = False
    return ok


def repair_covariance(P: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    """Nearest-ish SPD matrix: symmetrise and clip eigenvalues at a floor.

    Parameters
    ----------
    P : ndarray, shape (N, N)
        A covariance that lost positive definiteness (finite entries).
    floor : float
        Relative floor: eigenvalues below ``floor * max(1, max |lambda|)``
        are raised to it.

    Returns
    -------
    ndarray, shape (N, N)
    """
    S = 0.5 * (P + P.T)
    lam, V = np.linalg.eigh(S)
    lam = np.maximum(lam, floor * max(1.0, float(np.abs(lam).max())))
    out = (V * lam) @ V.T
    return 0.5 * (out + out.T)


def robust_sigma_factor(P: np.ndarray):
    """:func:`sigma_factor` that repairs, rather than rejects, a bad P.

    A covariance that is not positive definite (rounding over long runs)
    is replaced by :func:`repair_covariance`; one with non-finite entries
    by the identity scaled to its finite diagonal (a last resort that keeps
    NaN out of the estimator). Nothing is raised.

    Parameters
    ----------
    P : ndarray, shape (..., N, N)
        Symmetric matrices; not modified (a repair works on a copy).

    Returns
    -------
    L, U : ndarray, shape (..., N, N)
        As :func:`sigma_factor`, of the (repaired) P.
    P : ndarray, shape (..., N, N)
        P itself where it was fine, else its repair.
    repaired : ndarray of bool, shape (...)
    """
    U, failed = _potrf_upper(P)
    repaired = np.zeros(U.shape[:-2], dtype=bool)
    if not failed:
        return U.swapaxes(-1, -2), U, P, repaired
    P = np.array(P, dtype=float, copy=True)
    P_flat, U_flat = P.reshape(-1, *P.shape[-2:]), U.reshape(-1, *U.shape[-2:])
    for i in failed:
        P_flat[i] = U_flat[i] = _repaired(P_flat[i])
        dpotrf(U_flat[i].T, lower=1, clean=1, overwrite_a=1)
    repaired.reshape(-1)[failed] = True
    return U.swapaxes(-1, -2), U, P, repaired


def _repaired(P: np.ndarray) -> np.ndarray:
    """:func:`repair_covariance`, or a scaled identity if P is not finite."""
    if np.all(np.isfinite(P)):
        return repair_covariance(P)
    d = np.diag(P)
    d = d[np.isfinite(d) & (d > 0)]
    return (float(np.median(d)) if d.size else 1.0) * np.eye(P.shape[0])


def cholesky_flagged(A):
    """Lower Cholesky factors of a stack of small SPD matrices.

    Returns ``(C, bad)``: where the factorisation fails (a non-positive
    pivot, where ``np.linalg.cholesky`` raises) ``bad`` is True and its C is
    the identity. A NaN entry does not fail it; it gives a NaN factor, and
    the gain built from it is caught as non-finite
    (:func:`~dualadapt.estimation.predictive.kalman_gain`).

    Parameters
    ----------
    A : ndarray, shape (..., s, s)
        Symmetric matrices.

    Returns
    -------
    C : ndarray, shape (..., s, s)
    bad : ndarray of bool, shape (...)
    """
    C, bad = cholesky_lower(A)
    if bad.any():
        C[bad] = np.eye(A.shape[-1])
    return C, bad
