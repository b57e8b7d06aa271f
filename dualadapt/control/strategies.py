"""Weight estimators as strategies for the IDC controller.

Each strategy does three things for :class:`dualadapt.IDCCore`, batched:
``evaluate`` the networks at the estimate (z, P) for a regressor,
``correct`` the estimate with y_k (the predictive form of Section III-A),
and turn an evaluation into the :class:`~dualadapt.control.idc.LawTerms`
the law (11) needs. The controller never branches on the estimator's name;
:data:`ESTIMATORS` maps the names accepted by ``estimator=`` to the
strategies, once, at construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..estimation.covariance import robust_sigma_factor
from ..estimation.extended import ekf_correct, measurement_jacobian
from ..estimation.predictive import Correction
from ..estimation.square_root import sqrt_ut_correct
from ..estimation.unscented import UTWeights, ut_correct
from ..model.affine import affine_output
from ..model.networks import NetworkLayout
from ..model.nominal import NominalModel
from .idc import LawTerms, linearised_law_terms, ut_law_terms

__all__ = [
    "ESTIMATORS",
    "ExtendedEstimator",
    "LinearisedEvaluation",
    "SigmaEvaluation",
    "SquareRootEstimator",
    "UnscentedEstimator",
    "predicted_output",
]


class SigmaEvaluation(NamedTuple):
    """The networks at the sigma points of (z, P) for one regressor.

    Attributes
    ----------
    L : ndarray, shape (..., N, N)
        Lower Cholesky factor of P (the sigma-point directions).
    F : ndarray, shape (..., 2N + 1, s)
        f~ (2) at every sigma point.
    G : ndarray, shape (..., 2N + 1, s, s)
        G~ (3) at every sigma point.
    f0, G0 : ndarray, shapes (..., s) and (..., s, s), or None
        The nominal model at the regressor (None: no nominal model). Kept
        apart from F, G: added to the UT sums, not to every sigma point, so
        no deviation loses digits to the shift.
    """

    L: np.ndarray
    F: np.ndarray
    G: np.ndarray
    f0: np.ndarray | None = None
    G0: np.ndarray | None = None


class LinearisedEvaluation(NamedTuple):
    """The networks and their Jacobians at z for one regressor (EKF).

    Attributes
    ----------
    P : ndarray, shape (..., N, N)
    f : ndarray, shape (..., s)
    G : ndarray, shape (..., s, s)
    A : ndarray, shape (..., s, N)
        df~/dz.
    C : ndarray, shape (..., s, s, N)
        dG~/dz, ``C[..., :, j, :]`` = C_j.
    f0, G0 : ndarray or None
        The nominal model at the regressor (None: none).
    """

    P: np.ndarray
    f: np.ndarray
    G: np.ndarray
    A: np.ndarray
    C: np.ndarray
    f0: np.ndarray | None = None
    G0: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class UnscentedEstimator:
    """The predictive UKF of Section III-A and the UT law terms (8), (12), (13).

    Parameters
    ----------
    layout : NetworkLayout
    weights : UTWeights
    R : ndarray, shape (s, s)
        Output-noise covariance R_eps.
    Q_rho : ndarray, shape (N, N) or (N,)
        Process-noise covariance, or its diagonal.
    nominal : NominalModel, optional
        Known f0, G0 added to every sigma point's f~, G~.
    """

    layout: NetworkLayout
    weights: UTWeights
    R: np.ndarray
    Q_rho: np.ndarray
    nominal: NominalModel | None = None
    name = "ukf"
    #: Label of the state's covariance field: P itself.
    covariance_label = "P"

    def initial_covariance(self, P0):
        """What the state keeps at k = 0 for P_0: P_0 itself.

        Parameters
        ----------
        P0 : ndarray, shape (N, N)

        Returns
        -------
        ndarray, shape (N, N)
        """
        return P0

    def covariance(self, P):
        """P from what the state keeps (here P itself).

        Parameters
        ----------
        P : ndarray, shape (..., N, N)

        Returns
        -------
        ndarray, shape (..., N, N)
        """
        return P

    def evaluate(self, z, P, x):
        """f~, G~ at the sigma points of (z, P) for regressor x.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        P : ndarray, shape (..., N, N)
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        evaluation : SigmaEvaluation
        P : ndarray, shape (..., N, N)
            P, repaired where it was not positive definite.
        repaired : ndarray of bool, shape (...)
        """
        L, U, P, repaired = robust_sigma_factor(P)  # the step's one Cholesky
        # F, G at the sigma points z, z +- gamma L[:, i] (Sec. III-A propagation)
        F, G = self.layout.evaluate_spread(
            z, U, x, scale=self.weights.gamma, upper=True
        )
        nominal = () if self.nominal is None else self.nominal.evaluate(x)
        return SigmaEvaluation(L, F, G, *nominal), P, repaired

    def correct(self, z, P, evaluation: SigmaEvaluation, u_prev, y):
        """Predictive UKF correction with y_k: ``(z_{k+1|k}, P_{k+1|k}, info)``.

        Parameters
        ----------
        z : ndarray, shape (..., N)
            z_{k|k-1}.
        P : ndarray, shape (..., N, N)
            P_{k|k-1}.
        evaluation : SigmaEvaluation
            :meth:`evaluate` of (z, P) at the regressor x_{k-1}; its L is
            taken as the lower Cholesky factor of P.
        u_prev : ndarray, shape (..., s)
            Applied input u_{k-1}, so that Y_i = F_i + G_i u_{k-1} (5).
        y : ndarray, shape (..., s)
            Measurement y_k; NaN or inf marks a lost sample (no correction).

        Returns
        -------
        z_next : ndarray, shape (..., N)
            z_{k+1|k}.
        P_next : ndarray, shape (..., N, N)
            P_{k+1|k}.
        info : Correction
        """
        Y = affine_output(
            evaluation.F, evaluation.G, u_prev[..., None, :]
        )  # Y_i = F_i + G_i u_{k-1}
        y = _residual(y, evaluation, u_prev)
        return ut_correct(z, P, evaluation.L, Y, y, self.R, self.Q_rho, self.weights)

    def law_terms(self, evaluation: SigmaEvaluation, q4) -> LawTerms:
        """f_hat, G_hat (8) and the caution terms (12), (13) for Q4 = diag(q4).

        Parameters
        ----------
        evaluation : SigmaEvaluation
            :meth:`evaluate` of (z_{k+1|k}, P_{k+1|k}) at the regressor x_k.
        q4 : ndarray, shape (s,)
            Diagonal of Q4 = Q1 + Q3.

        Returns
        -------
        LawTerms
            With ``N_gg = kappa_gf = None`` when Q4 = 0 (HCE).
        """
        terms = ut_law_terms(evaluation.F, evaluation.G, q4, self.weights)
        return _with_nominal(terms, evaluation)


@dataclass(frozen=True, eq=False)
class ExtendedEstimator:
    """The predictive EKF and the linearised law terms (the EKF comparison).

    Parameters
    ----------
    layout : NetworkLayout
    R : ndarray, shape (s, s)
    Q_rho : ndarray, shape (N, N) or (N,)
    nominal : NominalModel, optional
        Known f0, G0 added to f~, G~ (the Jacobians do not change).
    """

    layout: NetworkLayout
    R: np.ndarray
    Q_rho: np.ndarray
    nominal: NominalModel | None = None
    name = "ekf"
    covariance_label = "P"
    initial_covariance = UnscentedEstimator.initial_covariance
    covariance = UnscentedEstimator.covariance

    def evaluate(self, z, P, x):
        """f~, G~ and their Jacobians at z: ``(LinearisedEvaluation, P, repaired)``.

        Parameters
        ----------
        z : ndarray, shape (..., N)
            Weight estimate.
        P : ndarray, shape (..., N, N)
            Its covariance; kept in the evaluation for the caution terms.
        x : ndarray, shape (..., s (n + p))
            Regressor, broadcast against the batch dimensions of ``z``.

        Returns
        -------
        evaluation : LinearisedEvaluation
        P : ndarray, shape (..., N, N)
            P itself: the EKF needs no Cholesky factor, so nothing is
            repaired.
        repaired : ndarray of bool, shape (...)
            All False.
        """
        nominal = () if self.nominal is None else self.nominal.evaluate(x)
        evaluation = LinearisedEvaluation(P, *self.layout.jacobians(z, x), *nominal)
        return evaluation, P, np.zeros(z.shape[:-1], bool)

    def correct(self, z, P, evaluation: LinearisedEvaluation, u_prev, y):
        """Predictive EKF correction with y_k.

        Parameters
        ----------
        z : ndarray, shape (..., N)
            z_{k|k-1}.
        P : ndarray, shape (..., N, N)
            P_{k|k-1}.
        evaluation : LinearisedEvaluation
            :meth:`evaluate` of (z, P) at the regressor x_{k-1}.
        u_prev : ndarray, shape (..., s)
            Applied input u_{k-1}: y_{k|k-1} = f~ + G~ u_{k-1} (5) and
            H = A + sum_j u_j C_j.
        y : ndarray, shape (..., s)
            Measurement y_k; NaN or inf marks a lost sample (no correction).

        Returns
        -------
        z_next : ndarray, shape (..., N)
            z_{k+1|k}.
        P_next : ndarray, shape (..., N, N)
            P_{k+1|k}.
        info : Correction
        """
        ev = evaluation
        y_hat = affine_output(ev.f, ev.G, u_prev)  # h of (5) at z_{k|k-1}
        H = measurement_jacobian(ev.A, ev.C, u_prev)
        y = _residual(y, ev, u_prev)
        return ekf_correct(z, P, y_hat, H, y, self.R, self.Q_rho)

    def law_terms(self, evaluation: LinearisedEvaluation, q4) -> LawTerms:
        """f~, G~ at z_{k+1|k} and the linearised caution terms.

        Parameters
        ----------
        evaluation : LinearisedEvaluation
            :meth:`evaluate` of (z_{k+1|k}, P_{k+1|k}) at the regressor x_k.
        q4 : ndarray, shape (s,)
            Diagonal of Q4 = Q1 + Q3.

        Returns
        -------
        LawTerms
            As :func:`~dualadapt.control.idc.linearised_law_terms`: with
            ``N_gg = kappa_gf = None`` when Q4 = 0 (HCE).
        """
        ev = evaluation
        terms = linearised_law_terms(ev.f, ev.G, ev.A, ev.C, ev.P, q4)
        return _with_nominal(terms, ev)


@dataclass(frozen=True, eq=False)
class SquareRootEstimator(UnscentedEstimator):
    """The square-root predictive UKF (van der Merwe & Wan, ICASSP 2001).

    The state keeps S, the lower Cholesky factor of P, in place of P: the
    sigma points use S directly (no Cholesky per step), and the correction
    returns the new factor (:func:`~dualadapt.estimation.square_root.sqrt_ut_correct`),
    so P stays positive definite by construction. The law terms are the
    UKF's (the same sigma points).

    Parameters
    ----------
    layout, weights, R, Q_rho, nominal
        As :class:`UnscentedEstimator`.
    """

    name = "srukf"
    covariance_label = "S"

    def initial_covariance(self, P0):
        """S_0 = the lower Cholesky factor of P_0.

        Parameters
        ----------
        P0 : ndarray, shape (N, N)

        Returns
        -------
        ndarray, shape (N, N)
        """
        return np.linalg.cholesky(P0)

    def covariance(self, S):
        """P = S S' from the factor the state keeps.

        Parameters
        ----------
        S : ndarray, shape (..., N, N)

        Returns
        -------
        ndarray, shape (..., N, N)
        """
        return S @ S.swapaxes(-1, -2)

    def evaluate(self, z, S, x):
        """f~, G~ at the sigma points z, z +- gamma S[:, i]: no factorisation.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        S : ndarray, shape (..., N, N)
            Lower factor of P.
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        evaluation : SigmaEvaluation
            With L = S.
        S : ndarray, shape (..., N, N)
        repaired : ndarray of bool, shape (...)
            Always False: the factor cannot lose definiteness.
        """
        U = np.ascontiguousarray(S.swapaxes(-1, -2))  # rows = directions
        F, G = self.layout.evaluate_spread(
            z, U, x, scale=self.weights.gamma, upper=True
        )
        nominal = () if self.nominal is None else self.nominal.evaluate(x)
        return SigmaEvaluation(S, F, G, *nominal), S, np.zeros(z.shape[:-1], bool)

    def correct(self, z, S, evaluation: SigmaEvaluation, u_prev, y):
        """Square-root predictive correction with y_k.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        S : ndarray, shape (..., N, N)
            Lower factor of P_{k|k-1}.
        evaluation : SigmaEvaluation
            At (z, S) and x_{k-1}.
        u_prev : ndarray, shape (..., s)
        y : ndarray, shape (..., s)

        Returns
        -------
        z_next : ndarray, shape (..., N)
        S_next : ndarray, shape (..., N, N)
        info : Correction
        """
        Y = affine_output(evaluation.F, evaluation.G, u_prev[..., None, :])
        y = _residual(y, evaluation, u_prev)
        return sqrt_ut_correct(z, S, Y, y, self.R, self.Q_rho, self.weights)


def _residual(y, evaluation, u_prev):
    """y_k less the nominal model's prediction f0 + G0 u_{k-1}: what the
    networks must explain (the innovation is unchanged)."""
    if evaluation.f0 is None:
        return y
    return y - affine_output(evaluation.f0, evaluation.G0, u_prev)


def predicted_output(correction: Correction, evaluation, u_prev) -> np.ndarray:
    """The model's one-step prediction y_{k|k-1} of (5), nominal part included.

    A correction's ``y_hat`` is the networks' share of the prediction (the
    nominal f0 + G0 u_{k-1} is taken out of y_k first, :func:`_residual`);
    this adds it back, for what stands in for a lost y_k.

    Parameters
    ----------
    correction : Correction
        The correction made with y_k (its ``y_hat`` is defined even where
        y_k was lost).
    evaluation : NamedTuple
        The estimator's evaluation at the regressor x_{k-1} that the
        correction used.
    u_prev : ndarray, shape (..., s)
        Applied input u_{k-1}.

    Returns
    -------
    ndarray, shape (..., s)
    """
    if evaluation.f0 is None:
        return correction.y_hat
    return correction.y_hat + affine_output(evaluation.f0, evaluation.G0, u_prev)


def _with_nominal(terms: LawTerms, evaluation) -> LawTerms:
    """The law's f_hat, G_hat with the nominal f0, G0 added (caution terms as
    they are: the nominal model carries no uncertainty)."""
    if evaluation.f0 is None:
        return terms
    return terms._replace(
        f_hat=terms.f_hat + evaluation.f0, G_hat=terms.G_hat + evaluation.G0
    )


def _unscented(layout, weights, R, Q_rho, nominal=None):
    return UnscentedEstimator(layout, weights, R, Q_rho, nominal)


def _extended(layout, weights, R, Q_rho, nominal=None):
    return ExtendedEstimator(layout, R, Q_rho, nominal)


def _square_root(layout, weights, R, Q_rho, nominal=None):
    return SquareRootEstimator(layout, weights, R, Q_rho, nominal)


#: ``estimator=`` name -> factory ``(layout, weights, R, Q_rho, nominal) -> strategy``.
ESTIMATORS = {"ukf": _unscented, "ekf": _extended, "srukf": _square_root}
