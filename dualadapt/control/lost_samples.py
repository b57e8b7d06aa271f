"""The one rule for a lost sample, shared by every controller that learns.

A lost y_k (NaN or inf) must neither stop the loop nor teach an estimator
something false. Every controller of the package follows the same rule:

1. **The input stays finite.** The law acts on the regressor x_k with the
   lost y_k replaced by the controller's own one-step prediction
   y_hat_{k|k-1} (where it has one; else the last good output). The plant
   moved from x_{k-1} under u_{k-1}; the prediction is the controller's best
   guess of where it went, and holding the old output would act as if it
   had not moved at all.
2. **No correction from a substituted sample.** The correction at k (with
   y_k) is skipped because y_k is lost, and so is every later correction
   whose data still hold the substitute: with n past outputs in the
   regressor, x_k ... x_{k+n-1} hold it, so the corrections at
   k+1 ... k+n (which pair y_{j} with x_{j-1}) are skipped too. Learning
   y_{k+1} against the old x_{k-1} (the earlier behaviour) fits the model
   to a transition the plant never made.

:func:`~dualadapt.control.regressor_holds_substitute` carries the count of
regressors still to come that hold a substitute; a correction at step k is
allowed where y_k is finite and the count after step k-1 is zero
(:func:`~dualadapt.control.correction_allowed`).
The rule costs information (n + 1 corrections per lost sample) but never
bias: with a noise-free plant and a correct prior, a run with lost samples
keeps its estimate exactly where the loss-free run has it.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "correction_allowed",
    "is_lost",
    "regressor_holds_substitute",
    "substitute_lost",
    "withhold_from_correction",
]


def is_lost(y: np.ndarray) -> np.ndarray:
    """Which samples are lost: any non-finite element.

    Parameters
    ----------
    y : ndarray, shape (..., s)
        Measurements y_k.

    Returns
    -------
    ndarray of bool, shape (...)
    """
    return ~np.isfinite(y).all(axis=-1)


def substitute_lost(y: np.ndarray, lost: np.ndarray, prediction) -> np.ndarray:
    """y_k with each lost sample replaced by the prediction (rule 1).

    Parameters
    ----------
    y : ndarray, shape (..., s)
        Measurements y_k (non-finite where lost).
    lost : ndarray of bool, shape (...)
        :func:`is_lost` of ``y``.
    prediction : ndarray, shape (..., s)
        The controller's y_hat_{k|k-1}, or its last good output where it has
        no prediction. Must be finite where ``lost``.

    Returns
    -------
    ndarray, shape (..., s)
        ``y`` itself where nothing is lost (no copy).
    """
    if not np.any(lost):
        return y
    return np.where(np.asarray(lost)[..., None], prediction, y)


def regressor_holds_substitute(count: np.ndarray, lost: np.ndarray, n: int):
    """How many regressors from x_k on hold a substituted output (rule 2).

    Parameters
    ----------
    count : ndarray of int, shape (...)
        The same count after step k-1 (0: x_{k-1} holds measured outputs only).
    lost : ndarray of bool, shape (...)
        y_k was lost.
    n : int
        Number of past outputs in the regressor (x_k ... x_{k+n-1} hold y_k).

    Returns
    -------
    ndarray of int, shape (...)
        n where y_k was lost, else ``count - 1`` floored at 0; ``count``
        itself where nothing is lost and nothing held (the common step).
    """
    if not np.any(lost) and not np.any(count):
        return count
    return np.where(lost, n, np.maximum(np.asarray(count) - 1, 0))


def withhold_from_correction(y: np.ndarray, count_prev) -> np.ndarray:
    """y_k as a predictive correction may see it (rule 2): NaN where x_{k-1}
    holds a substitute, so the filter skips that correction as it skips a
    lost sample.

    Parameters
    ----------
    y : ndarray, shape (..., s)
        Measurements y_k.
    count_prev : ndarray of int, shape (...)
        :func:`regressor_holds_substitute` after step k-1.

    Returns
    -------
    ndarray, shape (..., s)
        ``y`` itself where no regressor holds a substitute (no copy).
    """
    held = np.asarray(count_prev) > 0
    if not held.any():
        return y
    return np.where(held[..., None], np.nan, y)


def correction_allowed(count_prev: np.ndarray, lost: np.ndarray) -> np.ndarray:
    """Whether the correction with y_k against x_{k-1} may run (rule 2).

    Parameters
    ----------
    count_prev : ndarray of int, shape (...)
        :func:`regressor_holds_substitute` after step k-1.
    lost : ndarray of bool, shape (...)
        y_k was lost.

    Returns
    -------
    ndarray of bool, shape (...)
    """
    return ~np.asarray(lost) & (np.asarray(count_prev) == 0)
