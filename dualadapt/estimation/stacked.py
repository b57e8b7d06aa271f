"""Solves, inverses and Cholesky factors of stacks of small matrices.

``np.linalg.solve``, ``inv`` and ``cholesky`` are Python wrappers (argument
conversion, dtype and shape checks, an ``errstate`` block) around the
gufuncs of ``numpy.linalg._umath_linalg``. At the s x s sizes of the law
(11) and the Kalman gain the wrapper costs more than the work it wraps
(docs/performance.md has the times), and the live loop makes three such
calls a step. The functions
here call the same gufuncs for float64 stacks the package made itself, in
the same ``errstate`` (so results are the same bits and a singular matrix
raises the same ``LinAlgError``), and fall back to ``np.linalg`` where
numpy does not have the module.
"""

from __future__ import annotations

import numpy as np

try:  # numpy's own gufuncs, the ones np.linalg calls
    from numpy.linalg import _umath_linalg as _gufuncs
except ImportError:  # pragma: no cover - depends on the numpy build
    _gufuncs = None

__all__ = ["cholesky_lower", "inverse", "solve", "solve_triangular"]


def _raise_singular(err, flag):
    raise np.linalg.LinAlgError("Singular matrix")


#: np.linalg's errstate for solve and inv: a singular matrix (the gufunc's
#: invalid flag) raises LinAlgError, other floating-point events pass.
_SINGULAR_RAISES = dict(
    call=_raise_singular, invalid="call", over="ignore", divide="ignore", under="ignore"
)


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """X with a X = b, as ``np.linalg.solve`` for a stack of matrices b.

    Parameters
    ----------
    a : ndarray of float64, shape (..., n, n)
    b : ndarray of float64, shape (..., n, k)

    Returns
    -------
    ndarray, shape (..., n, k)

    Raises
    ------
    numpy.linalg.LinAlgError
        If a matrix of ``a`` is singular.
    """
    if _gufuncs is None:  # pragma: no cover
        return np.linalg.solve(a, b)
    with np.errstate(**_SINGULAR_RAISES):
        return _gufuncs.solve(a, b, signature="dd->d")


def inverse(a: np.ndarray) -> np.ndarray:
    """``np.linalg.inv`` of a stack of float64 matrices.

    Parameters
    ----------
    a : ndarray of float64, shape (..., n, n)

    Returns
    -------
    ndarray, shape (..., n, n)

    Raises
    ------
    numpy.linalg.LinAlgError
        If a matrix of ``a`` is singular.
    """
    if _gufuncs is None:  # pragma: no cover
        return np.linalg.inv(a)
    with np.errstate(**_SINGULAR_RAISES):
        return _gufuncs.inv(a, signature="d->d")


def solve_triangular(c: np.ndarray, b: np.ndarray, *, transpose: bool = False):
    """X with c X = b (or c' X = b) for lower triangular c, by substitution.

    One pass over the n rows, each vectorised over the batch and the k
    columns of b: ``scipy.linalg.solve_triangular`` takes one matrix per
    call, and numpy has no triangular solve. Only the lower triangle of c
    is read.

    Parameters
    ----------
    c : ndarray of float64, shape (..., n, n)
        Lower triangular, with a non-zero diagonal.
    b : ndarray of float64, shape (..., n, k)
    transpose : bool
        Solve c' X = b (back substitution) instead of c X = b.

    Returns
    -------
    ndarray, shape (..., n, k)
        Batch axes broadcast. A zero on the diagonal gives inf or NaN,
        with no warning (the callers test the result for finiteness).
    """
    n = c.shape[-1]
    x = np.empty(np.broadcast_shapes(c.shape[:-2], b.shape[:-2]) + b.shape[-2:])
    diag = np.diagonal(c, axis1=-2, axis2=-1)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for i in reversed(range(n)) if transpose else range(n):
            if transpose:  # row i of c' is column i of c; x_j known for j > i
                done = slice(i + 1, n)
                coef = c[..., done, i][..., None, :]
            else:  # x_j known for j < i
                done = slice(0, i)
                coef = c[..., i : i + 1, done]
            r = b[..., i, :]
            if i != (n - 1 if transpose else 0):
                r = r - (coef @ x[..., done, :])[..., 0, :]
            x[..., i, :] = r / diag[..., i, None]
    return x


def cholesky_lower(a: np.ndarray):
    """Lower Cholesky factors, and where the factorisation failed.

    Parameters
    ----------
    a : ndarray of float64, shape (..., n, n)
        Symmetric matrices (only the lower triangle is read).

    Returns
    -------
    C : ndarray, shape (..., n, n)
        ``np.linalg.cholesky(a)`` where it succeeds; NaN where a matrix is
        not positive definite, as numpy's gufunc leaves it.
    failed : ndarray of bool, shape (...)
        Where ``np.linalg.cholesky`` would have raised: LAPACK stopped at a
        non-positive pivot, and numpy filled the whole factor with NaN. So
        a failure is a NaN in C[..., 0, 0] that was not already in
        a[..., 0, 0] (a NaN entry does not stop the factorisation; it
        spreads into the factor, as with ``np.linalg.cholesky``).
    """
    if _gufuncs is None:  # pragma: no cover
        return _cholesky_lower_public(a)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore", under="ignore"):
        C = _gufuncs.cholesky_lo(a, signature="d->d")
    failed = np.isnan(C[..., 0, 0])
    if failed.any():  # rare: tell failures from NaN already in a
        failed &= ~np.isnan(a[..., 0, 0])
    return C, failed


def _cholesky_lower_public(a):  # pragma: no cover - numpy without _umath_linalg
    flat = a.reshape(-1, *a.shape[-2:])
    C = np.full_like(flat, np.nan)
    failed = np.zeros(flat.shape[0], dtype=bool)
    for i, mat in enumerate(flat):
        try:
            C[i] = np.linalg.cholesky(mat)
        except np.linalg.LinAlgError:
            failed[i] = True
    return C.reshape(a.shape), failed.reshape(a.shape[:-2])
