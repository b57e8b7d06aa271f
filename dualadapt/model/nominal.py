"""A nominal model: the part of the plant the engineer already knows.

With a nominal model the controller's model of (1) becomes

    y_k = f0(x_{k-1}) + f~(x_{k-1}) + (G0(x_{k-1}) + G~(x_{k-1})) u_{k-1} + e_k

and the networks f~, G~ learn only the residual. f0 = 0, G0 = 0 is the
paper. The nominal terms do not depend on the weights, so they would shift
every sigma point alike: the UT means move by f0 + G0 u and every deviation,
and so every covariance and caution term of (9), (12), (13), is unchanged.
The estimators therefore keep them out of the sigma points (where, at
alpha = 1e-3, the shift would cost the deviations digits): the correction
explains y_k - f0 - G0 u_{k-1} with the networks, and the law adds f0, G0 to
the UT means.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from .._validation import dimension_error, parameter_error
from .broadcast import broadcasts

__all__ = ["NominalModel", "constant_gain"]


@dataclass(frozen=True, eq=False)
class NominalModel:
    """Known functions f0, G0 added to the networks' f~, G~.

    Parameters
    ----------
    f0 : callable or None
        ``f0(x) -> (..., s)`` for regressors x of shape ``(..., s (n + p))``;
        None means zero.
    G0 : callable or None
        ``G0(x) -> (..., s, s)``; None means zero.
    s : int
        Outputs (= inputs).
    dim : int
        Length s (n + p) of the regressor.
    owner : str
        Class name for error messages.

    Raises
    ------
    ct.ControlArgument
        If f0 or G0 is not callable.
    ct.ControlDimension
        If they return the wrong shape at the zero regressor.
    ValueError
        If one of them does not broadcast over a leading batch axis (it
        would silently give every trial the first trial's value).
    """

    f0: Callable | None
    G0: Callable | None
    s: int
    dim: int
    owner: str = "NominalModel"

    def __post_init__(self):
        x = np.zeros((2, self.dim))
        for name, fn, shape in (
            ("f0", self.f0, (self.s,)),
            ("G0", self.G0, (self.s, self.s)),
        ):
            if fn is None:
                continue
            if not callable(fn):
                raise parameter_error(name, self.owner, "be callable", fn, TypeError)
            out = np.shape(fn(x[0]))
            if out != shape:
                raise dimension_error(name, self.owner, shape, out)
            if not broadcasts(fn, x):
                raise parameter_error(
                    name,
                    self.owner,
                    "broadcast over a leading batch axis (write it with x[..., i] "
                    "so that a batch of regressors gives a batch of values)",
                    fn,
                )

    def evaluate(self, x: np.ndarray):
        """f0(x) and G0(x), zeros where not given.

        Parameters
        ----------
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        f0 : ndarray, shape (..., s)
        G0 : ndarray, shape (..., s, s)
        """
        batch = np.shape(x)[:-1]
        f0 = np.zeros((*batch, self.s)) if self.f0 is None else self.f0(x)
        G0 = np.zeros((*batch, self.s, self.s)) if self.G0 is None else self.G0(x)
        return np.asarray(f0, dtype=float), np.asarray(G0, dtype=float)


def constant_gain(B) -> Callable:
    """G0(x) = B for every regressor: a constant nominal input gain.

    A picklable G0 for :class:`NominalModel` (a lambda does not travel to a
    study's worker processes). The studies use it for the gain prior
    (``gain_prior`` of :class:`~dualadapt.study.scenario.Scenario`).

    Parameters
    ----------
    B : array_like, shape (s, s)

    Returns
    -------
    callable
        ``G0(x) -> (*x.shape[:-1], s, s)``, B for each regressor.

    Examples
    --------
    >>> import numpy as np
    >>> G0 = constant_gain(np.diag([2.0, 3.0]))
    >>> G0(np.zeros((4, 6))).shape
    (4, 2, 2)
    """
    B = np.array(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != B.shape[1]:
        raise parameter_error("B", "constant_gain", "be a square (s, s) matrix", B)
    if not np.all(np.isfinite(B)):
        raise parameter_error("B", "constant_gain", "be finite", B)
    return partial(_broadcast_gain, B)


def _broadcast_gain(B: np.ndarray, x) -> np.ndarray:
    return np.broadcast_to(B, (*np.shape(x)[:-1], *B.shape)).copy()
