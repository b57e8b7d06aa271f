"""Approximators linear in their weights: a user's basis, and Gaussian RBFs.

    f~_i(x) = phi_f(x)' theta_f,i,        G~_il(x) = phi_G(x)' theta_G,il

with fixed basis functions phi_f (M_f of them) and phi_G (M_G), and the
weight vector z = [theta_f,1' ... theta_f,s'  theta_G,11' ... theta_G,ss']'
(the order of Definition 3: the f part, then G row by row), so
N = s M_f + s^2 M_G. :class:`BasisApproximator` satisfies the approximator
protocol of the paper's MLP (:class:`~dualadapt.model.networks.NetworkLayout`):
``n_weights``, ``regressor``, ``evaluate``, ``evaluate_spread``,
``jacobians``, ``summary``. With a model linear in the weights the
predictive UKF is exact (it equals a Kalman filter), and the IDC law with it
is the innovations dual controller of Milito et al. (IEEE TAC 27(1), 1982)
for that model.

:func:`rbf_approximator` builds Gaussian radial basis functions with fixed
centres and width, as in S. G. Fabri and V. Kadirkamanathan, "Dual adaptive
control of nonlinear stochastic systems using neural networks", Automatica
34(2), 1998.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._validation import (
    check_positive_int,
    check_positive_real,
    dimension_error,
    parameter_error,
)
from .affine import RegressorLayout
from .broadcast import broadcasts

__all__ = ["BasisApproximator", "gaussian_rbf", "rbf_approximator"]


@dataclass(frozen=True, eq=False)
class BasisApproximator:
    """f~ and G~ linear in their weights, with fixed basis functions.

    Parameters
    ----------
    phi_f : callable
        ``phi_f(x) -> (..., M_f)`` for regressors x of shape
        ``(..., s (n + p))``, broadcasting over leading axes.
    phi_g : callable
        ``phi_g(x) -> (..., M_G)``.
    s, n, p : int
        Sizes of (1): outputs, past outputs and past inputs in x.
    n_f, n_g : int
        M_f and M_G, the number of basis functions (one may be 0: that
        function is then identically zero, e.g. a gain-only model).
    name : str
        A label for printing.

    Examples
    --------
    >>> import numpy as np, dualadapt as da
    >>> lin = da.BasisApproximator(lambda x: x, lambda x: np.ones((*x.shape[:-1], 1)),
    ...                            s=1, n=1, p=0, n_f=1, n_g=1)
    >>> f, G = lin.evaluate(np.array([2.0, 3.0]), np.array([0.5]))
    >>> float(f[0]), float(G[0, 0])
    (1.0, 3.0)
    """

    phi_f: Callable
    phi_g: Callable
    s: int
    n: int
    p: int
    n_f: int
    n_g: int
    name: str = "basis"

    def __post_init__(self):
        owner = "BasisApproximator"
        for attr in ("phi_f", "phi_g"):
            if not callable(getattr(self, attr)):
                raise parameter_error(
                    attr, owner, "be callable", getattr(self, attr), TypeError
                )
        check_positive_int(self.n_f, "n_f", owner, minimum=0)
        check_positive_int(self.n_g, "n_g", owner, minimum=0)
        if self.n_f + self.n_g == 0:
            raise parameter_error("n_g", owner, "be >= 1 when n_f = 0", self.n_g)
        x = np.zeros((2, self.regressor.dim))
        for attr, size in (("phi_f", self.n_f), ("phi_g", self.n_g)):
            fn = getattr(self, attr)
            shape = np.shape(fn(x[0]))
            if shape != (size,):
                raise dimension_error(attr, owner, (size,), shape)
            if not broadcasts(fn, x):
                raise parameter_error(
                    attr, owner, "broadcast over a leading batch axis", fn
                )

    @cached_property
    def regressor(self) -> RegressorLayout:
        """Layout of the regressor x (built once: the live step reads it)."""
        return RegressorLayout(self.s, self.n, self.p)

    @property
    def n_q(self) -> int:
        """s M_f, the length of the f part of z."""
        return self.s * self.n_f

    @property
    def n_weights(self) -> int:
        """N = s M_f + s^2 M_G."""
        return self.n_q + self.s * self.s * self.n_g

    def summary(self) -> str:
        """One line for printing.

        Returns
        -------
        str
        """
        return (
            f"{self.name}: M_f = {self.n_f}, M_G = {self.n_g} basis functions, "
            f"N = {self.n_weights} (linear in the weights)"
        )

    def _split(self, z):
        s, nq = self.s, self.n_q
        theta_f = z[..., :nq].reshape(*z.shape[:-1], s, self.n_f)
        theta_g = z[..., nq:].reshape(*z.shape[:-1], s * s, self.n_g)
        return theta_f, theta_g

    def evaluate(self, z: np.ndarray, x: np.ndarray):
        """f~ and G~ at weights z for regressor x.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        x : ndarray, shape (..., s (n + p))
            Broadcast against the batch dimensions of ``z``.

        Returns
        -------
        f : ndarray, shape (..., s)
        G : ndarray, shape (..., s, s)
        """
        theta_f, theta_g = self._split(z)
        phi_f, phi_g = self.phi_f(x), self.phi_g(x)
        f = (theta_f @ phi_f[..., :, None])[..., 0]  # f~_i = phi_f' theta_f,i
        G = (theta_g @ phi_g[..., :, None])[..., 0]  # G~_il = phi_G' theta_G,il
        return f, G.reshape(*G.shape[:-1], self.s, self.s)

    def evaluate_spread(self, z, D, x, scale=1.0, *, upper=False):
        """f~ and G~ at z and at z +- scale D_i (the sigma points), exactly.

        Linear in z, so f~(z +- c D_i) = f~(z) +- c f~(D_i) with no
        approximation.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        D : ndarray, shape (..., M, N)
        x : ndarray, shape (..., s (n + p))
        scale : float
        upper : bool
            Accepted for the approximator protocol (the MLP uses it to skip
            work); a linear model needs no such shortcut.

        Returns
        -------
        F : ndarray, shape (..., 2M + 1, s)
        G : ndarray, shape (..., 2M + 1, s, s)
        """
        f0, G0 = self.evaluate(z, x)
        xs = np.asarray(x)[..., None, :]
        df, dG = self.evaluate(D, xs)  # the linear map at each direction
        F = np.concatenate(
            [
                f0[..., None, :],
                f0[..., None, :] + scale * df,
                f0[..., None, :] - scale * df,
            ],
            axis=-2,
        )
        G = np.concatenate(
            [
                G0[..., None, :, :],
                G0[..., None, :, :] + scale * dG,
                G0[..., None, :, :] - scale * dG,
            ],
            axis=-3,
        )
        return F, G

    def jacobians(self, z: np.ndarray, x: np.ndarray):
        """f~, G~ and their Jacobians with respect to z (constant in z).

        Parameters
        ----------
        z : ndarray, shape (..., N)
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        f, G : ndarray, shapes (..., s), (..., s, s)
        A : ndarray, shape (..., s, N)
            df~/dz: A[i, i M_f + j] = phi_f,j(x).
        C : ndarray, shape (..., s, s, N)
            dG~/dz: C[i, l, s M_f + (i s + l) M_G + j] = phi_G,j(x).
        """
        f, G = self.evaluate(z, x)
        s, mf, mg, nq = self.s, self.n_f, self.n_g, self.n_q
        phi_f, phi_g = self.phi_f(x), self.phi_g(x)
        batch = np.broadcast_shapes(np.shape(z)[:-1], np.shape(x)[:-1])
        A = np.zeros((*batch, s, self.n_weights))
        C = np.zeros((*batch, s * s, self.n_weights))
        for i in range(s):
            A[..., i, i * mf : (i + 1) * mf] = phi_f
        for il in range(s * s):
            C[..., il, nq + il * mg : nq + (il + 1) * mg] = phi_g
        return f, G, A, C.reshape(*batch, s, s, self.n_weights)


def gaussian_rbf(centres: np.ndarray, width: float) -> Callable:
    """phi(x) = exp(-||x - c_j||^2 / (2 width^2)) for each centre c_j.

    Parameters
    ----------
    centres : ndarray, shape (M, d)
    width : float

    Returns
    -------
    callable
        ``phi(x) -> (..., M)`` for x of shape (..., d).
    """
    centres = np.asarray(centres, dtype=float)
    inv = 1.0 / (2.0 * width * width)

    def phi(x):
        diff = np.asarray(x, dtype=float)[..., None, :] - centres
        return np.exp(-inv * np.einsum("...md,...md->...m", diff, diff))

    return phi


def rbf_approximator(
    s: int,
    n: int = 1,
    p: int = 0,
    *,
    centres=None,
    width: float | None = None,
    span: float = 1.5,
    per_axis: int = 5,
) -> BasisApproximator:
    """Gaussian RBF networks for f~ and G~ with fixed centres and width.

    After Fabri and Kadirkamanathan (Automatica 34(2), 1998). The default
    centres are a grid of ``per_axis`` points per regressor axis over
    [-span, span] (the paper plant's outputs stay within about +-1.5), and
    the default width is the grid spacing, so neighbouring functions overlap
    at exp(-1/2).

    Parameters
    ----------
    s, n, p : int
        Sizes of (1).
    centres : array_like, shape (M, s (n + p)), optional
        The centres; default the grid above (per_axis ** (s (n + p)) of them).
    width : float, optional
        Common width; default the grid spacing 2 span / (per_axis - 1).
    span : float
        Half-width of the default grid.
    per_axis : int
        Grid points per axis (>= 2).

    Returns
    -------
    BasisApproximator
        The same basis for f~ and G~ (M_f = M_G = M).
    """
    owner = "rbf_approximator"
    dim = RegressorLayout(s, n, p).dim
    span = check_positive_real(span, "span", owner)
    per_axis = check_positive_int(per_axis, "per_axis", owner, minimum=2)
    spacing = 2.0 * span / (per_axis - 1)
    if centres is None:
        axes = [np.linspace(-span, span, per_axis)] * dim
        centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, dim)
    centres = np.asarray(centres, dtype=float)
    if centres.ndim != 2 or centres.shape[1] != dim:
        raise dimension_error("centres", owner, ("M", dim), centres.shape)
    width = spacing if width is None else check_positive_real(width, "width", owner)
    phi = gaussian_rbf(centres, width)
    m = centres.shape[0]
    return BasisApproximator(
        phi, phi, s, n, p, m, m, name=f"Gaussian RBF (width {width:.3g})"
    )
