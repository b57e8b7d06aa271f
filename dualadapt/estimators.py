"""Predictive weight estimators of Section III-A.

The weights follow the random walk z*_{k+1} = z*_k + rho_k of (4) and are
observed through y_k = h(x_{k-1}, u_{k-1}, z*_k) + e_k of (5). The filter
is run in *predictive* form: from (z_{k|k-1}, P_{k|k-1}) and y_k it gives
(z_{k+1|k}, P_{k+1|k}) directly, as the control law at step k needs.

Array functions take leading batch dimensions, so :class:`PredictiveUKF`
(one trial, a filterpy subclass) and the batched Monte Carlo simulation
call the same code.

Numerics. With alpha = 1e-3 and N = 65 the central UT weight is about
-2.2e7 and the others +1.7e5, so the textbook weighted sums cancel huge
terms. Every UT sum here is taken about the central sigma point instead:
with d_i = Y_i - Y_0, w = W_m(i) = W_c(i) (i >= 1) and m = w sum_i d_i,

    mean = Y_0 + m
    sum_i W_c(i) (a_i - a_mean)(b_i - b_mean)' = w sum_{i>=1} da_i db_i'
                                               + (beta - alpha^2) m_a m_b'

which is algebraically identical to the paper's sums (it uses
sum_i W_m(i) = 1 and W_c(1) - W_m(1) = 1 - alpha^2 + beta) and involves no
large weight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import (
    ExtendedKalmanFilter,
    MerweScaledSigmaPoints,
    UnscentedKalmanFilter,
)
from scipy.linalg.lapack import dpotrf

from ._validation import check_matrix, check_positive_int, parameter_error
from .affine import affine_output

__all__ = [
    "UTWeights",
    "PredictiveEKF",
    "PredictiveUKF",
    "ekf_correct",
    "measurement_jacobian",
    "predictive_update",
    "repair_covariance",
    "robust_sigma_factor",
    "sigma_factor",
    "sigma_points",
    "ut_mean",
    "ut_cross",
    "ut_correct",
]


@dataclass(frozen=True)
class UTWeights:
    """Unscented-transform weights of Section III-A for N weights.

    Parameters
    ----------
    n : int
        N, the dimension of the estimated vector.
    alpha, beta : float
        Spread and prior-knowledge parameters.
    kappa : float
        Secondary scaling; the paper uses 3 - N.

    Attributes
    ----------
    Wm, Wc : ndarray, shape (2N + 1,)
        Mean and covariance weights. Same formulas as filterpy's
        ``MerweScaledSigmaPoints`` (see :attr:`points`), but N + lambda is
        formed as alpha^2 (N + kappa): at alpha = 1e-3 the textbook
        N + (alpha^2 (N + kappa) - N) cancels 65 against 65 and loses 9
        digits.
    """

    n: int
    alpha: float
    beta: float
    kappa: float

    @classmethod
    def create(cls, n, alpha=1e-3, beta=2.0, kappa=None, owner="UTWeights"):
        """Validated weights; ``kappa=None`` means 3 - N."""
        n = check_positive_int(n, "n", owner)
        if not np.isfinite(alpha) or alpha <= 0:
            raise parameter_error("alpha", owner, "be a real number > 0", alpha)
        if not np.isfinite(beta):
            raise parameter_error("beta", owner, "be a finite real number", beta)
        kappa = 3.0 - n if kappa is None else float(kappa)
        if not np.isfinite(kappa) or alpha**2 * (n + kappa) <= 0:
            raise parameter_error(
                "kappa", owner, f"satisfy alpha^2 (N + kappa) > 0 with N = {n}", kappa
            )
        return cls(n, float(alpha), float(beta), kappa)

    @property
    def points(self) -> MerweScaledSigmaPoints:
        """filterpy's sigma-point object with these parameters."""
        return MerweScaledSigmaPoints(self.n, self.alpha, self.beta, self.kappa)

    @property
    def lam(self) -> float:
        """lambda = alpha^2 (N + kappa) - N."""
        return self.alpha**2 * (self.n + self.kappa) - self.n

    @property
    def gamma(self) -> float:
        """gamma = sqrt(N + lambda)."""
        return float(np.sqrt(self.alpha**2 * (self.n + self.kappa)))

    @property
    def w(self) -> float:
        """W_m(i) = W_c(i) = 1 / (2 (N + lambda)) for i >= 2 (1-based)."""
        return 0.5 / (self.alpha**2 * (self.n + self.kappa))

    @property
    def central_excess(self) -> float:
        """beta - alpha^2 = W_c(1) - W_m(1) - 1, the m m' coefficient."""
        return self.beta - self.alpha**2

    @property
    def Wm(self) -> np.ndarray:
        """W_m(1) = lambda / (N + lambda), W_m(i) = w for i >= 2."""
        Wm = np.full(2 * self.n + 1, self.w)
        Wm[0] = 1.0 - 2 * self.n * self.w  # = lambda / (N + lambda)
        return Wm

    @property
    def Wc(self) -> np.ndarray:
        """W_c(1) = W_m(1) + 1 - alpha^2 + beta, W_c(i) = w for i >= 2."""
        Wc = self.Wm
        Wc[0] += 1.0 + self.central_excess
        return Wc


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
    return np.swapaxes(U, -1, -2), U


def _potrf_upper(P):
    """U = L' (C order) of each matrix of P, and the indices that failed.

    LAPACK's potrf straight on each matrix: numpy's batched cholesky spends
    as long again on copies around the same call. P is symmetric, so its
    C-ordered buffer read as Fortran order is P itself, and the lower factor
    in Fortran order is U = L' in C order.
    """
    U = np.array(P, dtype=float, order="C", copy=True)
    failed = [
        i
        for i, mat in enumerate(U.reshape(-1, *U.shape[-2:]))
        if dpotrf(mat.T, lower=1, clean=1, overwrite_a=1)[1] != 0
    ]
    return U, failed


def sigma_points(z: np.ndarray, P: np.ndarray, weights: UTWeights):
    """Sigma points Z of Section III-A from the lower Cholesky factor of P.

    Parameters
    ----------
    z : ndarray, shape (..., N)
        Mean z_{k|k-1}.
    P : ndarray, shape (..., N, N)
        Covariance P_{k|k-1}, symmetric positive definite.
    weights : UTWeights

    Returns
    -------
    Z : ndarray, shape (..., 2N + 1, N)
        Row 0 is z, rows 1..N are z + gamma L[:, i], rows N+1..2N are
        z - gamma L[:, i].
    L : ndarray, shape (..., N, N)
        Lower Cholesky factor, P = L L'.

    Raises
    ------
    numpy.linalg.LinAlgError
        If P is not positive definite.
    """
    L, U = sigma_factor(P)
    spread = weights.gamma * U  # row i = gamma L[:, i]
    zc = z[..., None, :]
    return np.concatenate([zc, zc + spread, zc - spread], axis=-2), L


def ut_mean(Y: np.ndarray, weights: UTWeights):
    """UT mean sum_i W_m(i) Y_i, taken about the central point.

    Parameters
    ----------
    Y : ndarray, shape (..., 2N + 1, d)
        Propagated sigma points (any trailing shape ``d`` works if it is a
        single axis; reshape matrices first).

    Returns
    -------
    mean : ndarray, shape (..., d)
    dev : ndarray, shape (..., 2N, d)
        d_i = Y_i - Y_0, i >= 1.
    m : ndarray, shape (..., d)
        w sum_i d_i, so that mean = Y_0 + m.
    """
    dev = Y[..., 1:, :] - Y[..., :1, :]
    # w * sum_i d_i as a matrix product: a BLAS dot per column is ten times
    # faster than numpy's reduction over the short middle axis
    m = weights.w * (np.ones(dev.shape[-2]) @ dev)
    return Y[..., 0, :] + m, dev, m


def ut_cross(dev_a, m_a, dev_b, m_b, weights: UTWeights) -> np.ndarray:
    """sum_i W_c(i) (a_i - a_mean)(b_i - b_mean)', central form.

    Parameters
    ----------
    dev_a, dev_b : ndarray, shape (..., 2N, da) and (..., 2N, db)
    m_a, m_b : ndarray, shape (..., da) and (..., db)
        As returned by :func:`ut_mean`.

    Returns
    -------
    ndarray, shape (..., da, db)
    """
    return weights.w * (np.swapaxes(dev_a, -1, -2) @ dev_b) + weights.central_excess * (
        m_a[..., :, None] * m_b[..., None, :]
    )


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


def ut_correct(z, P, L, Y, y, R, Q_rho, weights: UTWeights):
    """Predictive UKF correction of Section III-A.

    Parameters
    ----------
    z : ndarray, shape (..., N)
        z_{k|k-1}.
    P : ndarray, shape (..., N, N)
        P_{k|k-1}.
    L : ndarray, shape (..., N, N)
        Lower Cholesky factor of P used to form the sigma points.
    Y : ndarray, shape (..., 2N + 1, s)
        Sigma points through h of (5): Y_i = F_i + G_i u_{k-1}.
    y : ndarray, shape (..., s)
        Measurement y_k.
    R : ndarray, shape (s, s)
        Output-noise covariance R_eps.
    Q_rho : ndarray, shape (N, N) or (N,)
        Process-noise covariance, or its diagonal.
    weights : UTWeights

    Returns
    -------
    z_next : ndarray, shape (..., N)
        z_{k+1|k}.
    P_next : ndarray, shape (..., N, N)
        P_{k+1|k}, exactly symmetric when P is.
    info : Correction
    """
    n = weights.n
    y_hat, dev, m = ut_mean(Y, weights)  # y_{k|k-1} = sum W_m Y_i
    Pyy = ut_cross(dev, m, dev, m, weights) + R  # P_yy = sum W_c (.)(.)' + R
    # P_zy = sum W_c (Z_i - z)(Y_i - y)'; Z_i - z = +-gamma L[:, i], Z_0 - z = 0
    Pzy = (weights.w * weights.gamma) * (L @ (dev[..., :n, :] - dev[..., n:, :]))
    return predictive_update(z, P, Pzy, Pyy, y, y_hat, Q_rho)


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
    lost = ~np.all(np.isfinite(y), axis=-1)
    C, singular = _cholesky_flagged(Pyy)  # P_yy = C C'
    Pyy_safe = np.where(singular[..., None, None], np.eye(Pyy.shape[-1]), Pyy)
    K = Pzy @ np.linalg.inv(Pyy_safe)  # K = P_zy P_yy^{-1} (P_yy is s x s)
    innovation = y - y_hat  # i_k = y_k - y_{k|k-1}
    skipped = lost | singular | ~np.all(np.isfinite(K), axis=(-2, -1))
    if np.any(skipped):
        # K = 0, i = 0 gives z_{k+1|k} = z and P_{k+1|k} = P + Q_rho below
        K = np.where(skipped[..., None, None], 0.0, K)
        innovation = np.where(skipped[..., None], 0.0, innovation)
        C = np.where(skipped[..., None, None], 0.0, C)
    z_next = z + (K @ innovation[..., :, None])[..., 0]  # z_{k+1|k} = z + K i_k
    # P_{k+1|k} = P - K P_yy K' + Q_rho, with K P_yy K' = (K C)(K C)', whose
    # product is symmetric to the last bit, so P stays exactly symmetric.
    KC = K @ C
    P_next = KC @ np.swapaxes(KC, -1, -2)
    np.subtract(P, P_next, out=P_next)
    if Q_rho.ndim == 1:
        n = Q_rho.shape[0]
        P_next.reshape(*P_next.shape[:-2], n * n)[..., :: n + 1] += Q_rho
    else:
        P_next += Q_rho
    return z_next, P_next, Correction(y_hat, innovation, Pyy, K, lost, skipped)


def _cholesky_flagged(A):
    """Lower Cholesky factors of a stack of small SPD matrices.

    Returns ``(C, bad)``: where a matrix is not positive definite (or not
    finite) ``bad`` is True and its C is the identity.
    """
    eye = np.eye(A.shape[-1])
    try:
        return np.linalg.cholesky(A), np.zeros(A.shape[:-2], dtype=bool)
    except np.linalg.LinAlgError:
        pass
    flat = A.reshape(-1, *A.shape[-2:])
    C = np.empty_like(flat)
    bad = np.zeros(flat.shape[0], dtype=bool)
    for i, mat in enumerate(flat):
        try:
            C[i] = np.linalg.cholesky(mat)
        except np.linalg.LinAlgError:
            C[i], bad[i] = eye, True
    return C.reshape(A.shape), bad.reshape(A.shape[:-2])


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
        return np.swapaxes(U, -1, -2), U, P, repaired
    P = np.array(P, dtype=float, copy=True)
    P_flat, U_flat = P.reshape(-1, *P.shape[-2:]), U.reshape(-1, *U.shape[-2:])
    for i in failed:
        P_flat[i] = U_flat[i] = _repaired(P_flat[i])
        dpotrf(U_flat[i].T, lower=1, clean=1, overwrite_a=1)
    repaired.reshape(-1)[failed] = True
    return np.swapaxes(U, -1, -2), U, P, repaired


def _repaired(P: np.ndarray) -> np.ndarray:
    """:func:`repair_covariance`, or a scaled identity if P is not finite."""
    if np.all(np.isfinite(P)):
        return repair_covariance(P)
    d = np.diag(P)
    d = d[np.isfinite(d) & (d > 0)]
    return (float(np.median(d)) if d.size else 1.0) * np.eye(P.shape[0])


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


class PredictiveUKF(UnscentedKalmanFilter):
    """filterpy's UKF in the predictive form of Section III-A.

    The transition of (4) is the identity, so prediction and correction
    fold into one :meth:`update`: z_{k+1|k} = z_{k|k-1} + K_k i_k and
    P_{k+1|k} = P_{k|k-1} - K_k P_yy K_k' + Q_rho. Sigma points are formed
    once per step (one Cholesky) after each update; the measurement
    function is evaluated for all of them in one vectorised call.

    Parameters
    ----------
    dim_x : int
        N, the number of estimated weights.
    dim_z : int
        s, the number of outputs.
    hx : callable, optional
        Vectorised measurement ``hx(sigmas, **hx_args) -> (2N + 1, dim_z)``
        for ``sigmas`` of shape (2N + 1, dim_x). Not needed with ``layout``.
    layout : NetworkLayout, optional
        With it, h is (5) for the two MLPs: call :meth:`propagate` with the
        regressor to evaluate f~ and G~ at every sigma point (kept as
        ``sigma_F``, ``sigma_G`` for the control law), then
        ``update(y, u=u)``.
    x : ndarray, shape (dim_x,)
        Initial estimate z_0.
    P : ndarray, shape (dim_x, dim_x)
        Initial covariance P_0.
    R : ndarray, shape (dim_z, dim_z)
        Output-noise covariance R_eps.
    Q : ndarray, shape (dim_x, dim_x)
        Process-noise covariance Q_rho.
    alpha, beta, kappa : float
        UT parameters; ``kappa=None`` means 3 - N.

    Examples
    --------
    A linear measurement y = H z + e, for which the UKF is exact:

    >>> import numpy as np, dualadapt as da
    >>> H = np.array([[1.0, 2.0]])
    >>> ukf = da.PredictiveUKF(2, 1, hx=lambda Z: Z @ H.T, x=np.zeros(2),
    ...                        P=np.eye(2), R=np.eye(1), Q=np.zeros((2, 2)))
    >>> ukf.update(np.array([5.0]))
    >>> np.round(ukf.x, 6)
    array([0.833333, 1.666667])
    """

    def __init__(
        self,
        dim_x: int,
        dim_z: int,
        hx=None,
        *,
        layout=None,
        x,
        P,
        R,
        Q,
        alpha: float = 1e-3,
        beta: float = 2.0,
        kappa: float | None = None,
    ):
        owner = "PredictiveUKF"
        self.weights = UTWeights.create(dim_x, alpha, beta, kappa, owner)
        super().__init__(
            dim_x=dim_x,
            dim_z=dim_z,
            dt=1.0,
            hx=hx,
            fx=_identity,
            points=self.weights.points,
        )
        if hx is None and layout is None:
            raise parameter_error(
                "hx", owner, "be given when layout is None", hx, TypeError
            )
        _set_filter_arrays(self, owner, dim_x, dim_z, layout, x, P, R, Q)
        self.sigma_F = self.sigma_G = None
        self.compute_sigma_points()

    def compute_sigma_points(self) -> None:
        """Form the 2N + 1 sigma points of (x, P): the step's one Cholesky."""
        self.sigmas_f, self.chol = sigma_points(self.x, self.P, self.weights)
        self.sigma_F = self.sigma_G = None

    def predict(self, dt=None, UT=None, fx=None, **fx_args) -> None:
        """Identity transition of (4): nothing to do but keep the sigma points.

        Q_rho is added in :meth:`update`, as the predictive form requires.
        """
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    def propagate(self, regressor: np.ndarray):
        """Evaluate f~ (2) and G~ (3) at every sigma point.

        Parameters
        ----------
        regressor : ndarray, shape (s (n + p),)
            The regressor x_k.

        Returns
        -------
        F : ndarray, shape (2N + 1, s)
        G : ndarray, shape (2N + 1, s, s)
        """
        if self.layout is None:
            raise parameter_error(
                "layout", "PredictiveUKF", "be given to use propagate()", None
            )
        U = np.ascontiguousarray(self.chol.T)
        self.sigma_F, self.sigma_G = self.layout.evaluate_spread(
            self.x,
            U,
            np.asarray(regressor, float),
            scale=self.weights.gamma,
            upper=True,
        )
        return self.sigma_F, self.sigma_G

    def update(self, z, R=None, UT=None, hx=None, u=None, **hx_args) -> None:
        """Predictive correction with measurement ``z`` (= y_k).

        Parameters
        ----------
        z : ndarray, shape (dim_z,) or None
            The measurement y_k. None, NaN or inf: the sample was lost, so
            the correction is skipped (x kept, P + Q).
        R : ndarray, optional
            Overrides ``self.R`` for this call.
        UT : None
            Not supported (the central-form UT of this module is used).
        hx : callable, optional
            Overrides the measurement function for this call.
        u : ndarray, shape (dim_z,), optional
            u_{k-1}; with ``layout``, Y_i = F_i + G_i u of Section III-A
            from the values kept by :meth:`propagate`.
        **hx_args
            Passed to ``hx``.
        """
        if UT is not None:
            raise parameter_error("UT", "PredictiveUKF.update", "be None", UT)
        if z is None:  # filterpy's convention for a missing measurement
            z = np.full(self._dim_z, np.nan)
        R = self.R if R is None else R
        if hx is None and self.layout is not None and self.hx is None:
            if self.sigma_F is None or u is None:
                raise parameter_error(
                    "u",
                    "PredictiveUKF.update",
                    "be given after propagate() when the filter has a layout",
                    u,
                )
            sigmas_h = affine_output(self.sigma_F, self.sigma_G, np.asarray(u, float))
        else:
            sigmas_h = (hx or self.hx)(self.sigmas_f, **hx_args)
        self.sigmas_h = np.atleast_2d(sigmas_h)
        self.x, self.P, info = ut_correct(
            self.x, self.P, self.chol, self.sigmas_h, z, R, self.Q, self.weights
        )
        self.y, self.S, self.K = info.innovation, info.Pyy, info.K
        self.z = np.array(z, copy=True)
        self.x_post, self.P_post = self.x.copy(), self.P.copy()
        self.compute_sigma_points()


def measurement_jacobian(A: np.ndarray, C: np.ndarray, u: np.ndarray) -> np.ndarray:
    """H = dh/dz of (5) at input u: H = A + sum_j u_j C_j.

    Parameters
    ----------
    A : ndarray, shape (..., s, N)
        df~/dz.
    C : ndarray, shape (..., s, s, N)
        dG~/dz, ``C[..., :, j, :]`` = C_j.
    u : ndarray, shape (..., s)

    Returns
    -------
    ndarray, shape (..., s, N)
    """
    return A + np.einsum("...ijn,...j->...in", C, u)


def ekf_correct(z, P, y_hat, H, y, R, Q_rho):
    """Predictive EKF correction, the linearised analogue of Section III-A.

    Parameters
    ----------
    z : ndarray, shape (..., N)
        z_{k|k-1}.
    P : ndarray, shape (..., N, N)
        P_{k|k-1}.
    y_hat : ndarray, shape (..., s)
        h(x_{k-1}, u_{k-1}, z_{k|k-1}) of (5).
    H : ndarray, shape (..., s, N)
        dh/dz at z_{k|k-1}.
    y : ndarray, shape (..., s)
        Measurement y_k.
    R : ndarray, shape (s, s)
    Q_rho : ndarray, shape (N, N) or (N,)

    Returns
    -------
    z_next, P_next : ndarray
        z_{k+1|k}, P_{k+1|k}.
    info : Correction
    """
    Pzy = P @ np.swapaxes(H, -1, -2)  # P H', the EKF's P_zy
    Pyy = H @ Pzy + R  # P_yy = H P H' + R
    return predictive_update(z, P, Pzy, Pyy, y, y_hat, Q_rho)


class PredictiveEKF(ExtendedKalmanFilter):
    """filterpy's EKF in the same predictive form as :class:`PredictiveUKF`.

    Identity transition, Q_rho added after the correction:
    z_{k+1|k} = z_{k|k-1} + K i_k, P_{k+1|k} = P_{k|k-1} - K P_yy K' + Q_rho,
    with K = P H' P_yy^{-1}, P_yy = H P H' + R and H = dh/dz at z_{k|k-1}.

    Parameters
    ----------
    dim_x, dim_z : int
        N and s.
    layout : NetworkLayout, optional
        With it, h is (5) for the two MLPs: call :meth:`propagate` with the
        regressor (f~, G~ and their analytic Jacobians at ``x``, kept as
        ``f``, ``G``, ``A``, ``C``), then ``update(y, u=u)``.
    x, P, R, Q : ndarray
        z_0 (dim_x,), P_0 (dim_x, dim_x), R_eps (dim_z, dim_z),
        Q_rho (dim_x, dim_x).

    Examples
    --------
    >>> import numpy as np, dualadapt as da
    >>> H = np.array([[1.0, 2.0]])
    >>> ekf = da.PredictiveEKF(2, 1, x=np.zeros(2), P=np.eye(2), R=np.eye(1),
    ...                        Q=np.zeros((2, 2)))
    >>> ekf.update(np.array([5.0]), lambda z: H, lambda z: H @ z)
    >>> np.round(ekf.x, 6)
    array([0.833333, 1.666667])
    """

    def __init__(self, dim_x: int, dim_z: int, *, layout=None, x, P, R, Q):
        owner = "PredictiveEKF"
        check_positive_int(dim_x, "dim_x", owner)
        check_positive_int(dim_z, "dim_z", owner)
        super().__init__(dim_x, dim_z)
        _set_filter_arrays(self, owner, dim_x, dim_z, layout, x, P, R, Q)
        self.f = self.G = self.A = self.C = None

    def predict(self, u=0) -> None:
        """Identity transition of (4); Q_rho is added in :meth:`update`."""
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    def propagate(self, regressor: np.ndarray):
        """f~, G~ and their Jacobians A, C at the current estimate.

        Parameters
        ----------
        regressor : ndarray, shape (s (n + p),)

        Returns
        -------
        f, G, A, C : ndarray
            Shapes (s,), (s, s), (s, N), (s, s, N).
        """
        if self.layout is None:
            raise parameter_error(
                "layout", "PredictiveEKF", "be given to use propagate()", None
            )
        self.f, self.G, self.A, self.C = self.layout.jacobians(
            self.x, np.asarray(regressor, float)
        )
        return self.f, self.G, self.A, self.C

    def update(
        self, z, HJacobian=None, Hx=None, R=None, args=(), hx_args=(), u=None
    ) -> None:
        """Predictive correction with measurement ``z`` (= y_k).

        Parameters
        ----------
        z : ndarray, shape (dim_z,) or None
            The measurement y_k; None, NaN or inf mark a lost sample (the
            correction is skipped: x kept, P + Q).
        HJacobian, Hx : callable, optional
            ``HJacobian(x, *args) -> (dim_z, dim_x)`` and
            ``Hx(x, *hx_args) -> (dim_z,)``, as in filterpy. Not needed
            with ``layout``: then h and H come from :meth:`propagate` and
            ``u`` (= u_{k-1}).
        R : ndarray, optional
            Overrides ``self.R`` for this call.
        u : ndarray, shape (dim_z,), optional
        """
        R = self.R if R is None else R
        if z is None:  # filterpy's convention for a missing measurement
            z = np.full(self.dim_z, np.nan)
        if HJacobian is None:
            if self.f is None or u is None:
                raise parameter_error(
                    "u",
                    "PredictiveEKF.update",
                    "be given after propagate() when no HJacobian is given",
                    u,
                )
            u = np.asarray(u, float)
            y_hat = affine_output(self.f, self.G, u)  # h of (5)
            H = measurement_jacobian(self.A, self.C, u)
        else:
            y_hat, H = np.atleast_1d(Hx(self.x, *hx_args)), HJacobian(self.x, *args)
        self.x, self.P, info = ekf_correct(self.x, self.P, y_hat, H, z, R, self.Q)
        self.y, self.S, self.K, self.H = info.innovation, info.Pyy, info.K, H
        self.z = np.array(z, copy=True)
        self.x_post, self.P_post = self.x.copy(), self.P.copy()
        self.f = self.G = self.A = self.C = None
