"""Does a user's function broadcast over a leading batch axis? Check, do not trust.

A plant function written for one sample (``lambda x: np.sin(x[0])``) given a
batch of trials does not fail: it silently reads trial 0's state for every
trial. Before a batched run, ``broadcasts`` evaluates the function on a
few distinct samples at once and one by one, and compares.
"""

from __future__ import annotations

import numpy as np

__all__ = ["broadcasts", "distinct_samples"]


def distinct_samples(a: np.ndarray, count: int = 2) -> np.ndarray:
    """``count`` distinct samples built from the first row of a batch.

    Parameters
    ----------
    a : ndarray, shape (B, ...)
    count : int

    Returns
    -------
    ndarray, shape (count, ...)
        Row 0 of ``a``, then row 0 moved by 1, 2, ... small positive relative
        steps (positive, so that a domain such as h > 0 is kept).
    """
    a = np.asarray(a, dtype=float)
    first = a[0]
    step = 1e-3 * (1.0 + np.abs(first))
    return np.stack([first + i * step for i in range(count)])


def _batch_size(batches) -> int:
    """The smallest batch of at least two that no axis of a sample has, so
    that a matrix product over the batch axis (``C @ x`` of a state-space
    plant written for one sample) cannot pass for a row-wise map: with two
    samples of two states and C = I it would."""
    sizes = {n for b in batches for n in np.shape(b)[1:]}
    count = 2
    while count in sizes:
        count += 1
    return count


def broadcasts(fn, *batches, rtol: float = 1e-10) -> bool:
    """Whether ``fn`` maps a batch row by row, as it maps single samples.

    Parameters
    ----------
    fn : callable
        ``fn(*args) -> array_like``.
    *batches : ndarray, shape (B, ...)
        Example arguments with a leading batch axis.
    rtol : float
        Relative tolerance of the comparison.

    Returns
    -------
    bool
        True if ``fn`` on a few distinct samples at once (two, or more where
        a sample has an axis of two: ``_batch_size``) gives, row by row,
        what it gives on each alone; False if the shapes or values differ
        or the batched call raises.
    """
    count = _batch_size(batches)
    samples = [distinct_samples(b, count) for b in batches]
    # an error on single samples is the user's to see; only the batch may fail
    singles = [np.asarray(fn(*(b[i] for b in samples)), float) for i in range(count)]
    try:
        together = np.asarray(fn(*samples), float)
    except (ValueError, TypeError, IndexError):
        return False
    if together.shape != (count, *singles[0].shape):
        return False
    expected = np.stack(singles)
    scale = np.maximum(np.abs(expected), 1.0)
    return bool(np.all(np.abs(together - expected) <= rtol * scale))
