"""The predictive EKF: the linearised analogue of Section III-A.

The comparison estimator of Table I: the same predictive form as the UKF,
with the measurement h of (5) linearised at z_{k|k-1} through the analytic
network Jacobians (:meth:`dualadapt.NetworkLayout.jacobians`).
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from .._validation import check_positive_int, parameter_error
from ..model.affine import affine_output
from .predictive import _set_filter_arrays, predictive_update, record_update

__all__ = ["PredictiveEKF", "ekf_correct", "measurement_jacobian"]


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
    Pzy = P @ H.swapaxes(-1, -2)  # P H', the EKF's P_zy
    Pyy = H @ Pzy + R  # P_yy = H P H' + R
    return predictive_update(z, P, Pzy, Pyy, y, y_hat, Q_rho)


class PredictiveEKF(ExtendedKalmanFilter):
    """filterpy's EKF in the same predictive form as :class:`PredictiveUKF`.

    Identity transition, Q_rho added after the correction:
    z_{k+1|k} = z_{k|k-1} + K i_k, P_{k+1|k} = P_{k|k-1} - K P_yy K' + Q_rho,
    with K = P H' P_yy^{-1}, P_yy = H P H' + R and H = dh/dz at z_{k|k-1}.

    What differs from filterpy's ``ExtendedKalmanFilter``: :meth:`predict`
    is the identity of (4) (it only records ``x_prior``, ``P_prior``) and Q
    (= Q_rho) is added in :meth:`update`, so ``x``, ``P`` after an update
    hold z_{k+1|k}, P_{k+1|k}. As in filterpy, every :meth:`update` sets
    ``y``, ``S``, ``SI``, ``K``, ``H``, ``z`` and the lazily computed
    ``log_likelihood``, ``likelihood`` and ``mahalanobis`` (NaN for a lost
    sample). Every public method inherited from filterpy is overridden for
    the predictive form (:meth:`predict_x`, :meth:`predict_update`); ``F``
    and ``B`` must stay I and 0, or the methods that would use them raise
    ``NotImplementedError``.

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

    def _check_transition(self, method: str) -> None:
        """Raise NotImplementedError unless F = I and B = 0 (the transition of (4))."""
        if not (np.array_equal(self.F, np.eye(self.dim_x)) and not np.any(self.B)):
            raise NotImplementedError(
                f"PredictiveEKF.{method} supports only F = I and B = 0: the "
                "transition of (4) is the identity"
            )

    def predict(self, u=0) -> None:
        """Identity transition of (4); Q_rho is added in :meth:`update`.

        Parameters
        ----------
        u : object, optional
            Accepted for filterpy's signature; with B = 0 it moves nothing,
            as in filterpy.

        Raises
        ------
        NotImplementedError
            If ``F`` or ``B`` was changed from I, 0: the transition of (4)
            is the identity, and no other is supported.
        """
        self._check_transition("predict")
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    def predict_x(self, u=0) -> None:
        """The mean's transition of (4), the identity: x stays as it is.

        Parameters
        ----------
        u : object, optional
            Accepted for filterpy's signature; with B = 0 it moves nothing,
            as in filterpy.

        Raises
        ------
        NotImplementedError
            If ``F`` or ``B`` was changed from I, 0.
        """
        self._check_transition("predict_x")

    def predict_update(self, z, HJacobian, Hx, args=(), hx_args=(), u=0) -> None:
        """:meth:`predict` then :meth:`update`: one step of the predictive form.

        filterpy's version adds Q before the correction, as a posterior
        filter does; here Q_rho is added after it, so ``x``, ``P`` hold
        z_{k+1|k}, P_{k+1|k} as after :meth:`update`.

        Parameters
        ----------
        z : ndarray, shape (dim_z,), float or None
            The measurement y_k.
        HJacobian, Hx : callable
            As in :meth:`update`.
        args, hx_args : tuple or object
            Extra arguments of ``HJacobian`` and ``Hx`` (one object means a
            one-element tuple, as in filterpy).
        u : object, optional
            Passed to :meth:`predict`.

        Raises
        ------
        NotImplementedError
            If ``F`` or ``B`` was changed from I, 0.
        """
        self.predict(u)
        self.update(z, HJacobian, Hx, args=args, hx_args=hx_args)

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
        z : ndarray, shape (dim_z,), float or None
            The measurement y_k (a scalar for dim_z = 1); None, NaN or inf
            mark a lost sample (the correction is skipped: x kept, P + Q).
        HJacobian, Hx : callable, optional
            ``HJacobian(x, *args) -> (dim_z, dim_x)`` and
            ``Hx(x, *hx_args) -> (dim_z,)``, as in filterpy. Not needed
            with ``layout``: then h and H come from :meth:`propagate` and
            ``u`` (= u_{k-1}).
        R : ndarray or float, optional
            Overrides ``self.R`` for this call; a scalar means R I.
        args : tuple or object
            Extra positional arguments of ``HJacobian`` (one object: a
            one-element tuple, as in filterpy).
        hx_args : tuple or object
            Extra positional arguments of ``Hx``.
        u : ndarray, shape (dim_z,), optional
            u_{k-1}; with ``layout`` (no ``HJacobian``), h of (5) is
            f~ + G~ u and H = A + sum_j u_j C_j from the values kept by
            :meth:`propagate`.
        """
        R = self.R if R is None else R
        if np.isscalar(R):  # filterpy's convention: R I
            R = R * np.eye(self.dim_z)
        if z is None:  # filterpy's convention for a missing measurement
            z = np.full(self.dim_z, np.nan)
        z = np.atleast_1d(np.asarray(z, float))  # a scalar for dim_z = 1
        args = args if isinstance(args, tuple) else (args,)
        hx_args = hx_args if isinstance(hx_args, tuple) else (hx_args,)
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
        self.H = H
        record_update(self, z, info)
        self.f = self.G = self.A = self.C = None
