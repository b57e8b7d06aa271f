"""Comparison controllers for the dual adaptive controller.

:class:`KnownModelController` applies the law (11) with the *true* f and G
and no weight uncertainty (N_GG = 0, kappa_Gf = 0): the lower bound on the
cost C that any adaptive controller of the same structure can reach.
:class:`RLSCEController` is classical certainty-equivalence adaptive
control: a linear ARX model y_k = Theta' [x_{k-1}; u_{k-1}; 1] + e_k,
Theta by recursive least squares (filterpy's Kalman filter with a
random-walk parameter model, :class:`RLSFilter`) and the one-step-ahead CE
law; what the neural dual controller is measured against.

Each controller here is a discrete ``ct.NonlinearIOSystem`` with the
``y[i]``, ``r[i]`` -> ``u[i]`` signals of :class:`DualIDCController` and a
batched ``policy`` for the native simulation (``advance(state, y, y_d)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from filterpy.kalman import KalmanFilter

from ._validation import (
    check_covariance,
    check_matrix,
    check_positive_int,
    check_positive_real,
    parameter_error,
)
from .affine import RegressorLayout
from .controller import PRESET, Diagnostics
from .estimators import ekf_correct
from .idc import idc_solve, validate_weighting
from .iosystem import PolicyIOSystem
from .plants import AffinePlant

__all__ = [
    "KnownModelController",
    "KnownModelState",
    "RLSCEController",
    "RLSCEPolicy",
    "RLSFilter",
    "RLSState",
    "arx_measurement_matrix",
    "arx_regressor",
    "arx_split",
    "rls_ce_law",
    "rls_correct",
]

#: Defaults of :class:`RLSCEController`: P0 = I (the neural controller's
#: prior scale; B_0 = I is O(1) off the paper plant's G) and a random walk
#: Q_theta = 1e-2 I that lets the linear model follow the nonlinear
#: plant's moving operating point (see the class Notes for the measurement).
RLS_PRESET = {"P0": 1.0, "Q_theta": 1e-2}


def _batch_of(z0, batch_shape) -> tuple:
    """Batch shape of a controller without network weights: z0's, if given."""
    batch = batch_shape if z0 is None else np.shape(z0)[:-1]
    return () if batch is None else tuple(batch)


class KnownModelState(NamedTuple):
    """Regressor x_{k-1} (..., s (n + p)) and applied input u_{k-1} (..., s)."""

    x_prev: np.ndarray
    u_prev: np.ndarray


class _KnownModelPolicy:
    def __init__(self, plant: AffinePlant, q1, q2, u_max):
        self.plant, self.q1, self.q2, self.u_max = plant, q1, q2, u_max

    def advance(self, state: KnownModelState, y, y_d):
        x = self.plant.regressor.shift(state.x_prev, y, state.u_prev)  # x_k
        # (11) with f~ = f, G~ = G exactly: no uncertainty terms
        u = idc_solve(self.plant.f(x), self.plant.G(x), y_d, self.q1, self.q2)
        if self.u_max is not None:
            u = np.clip(u, -self.u_max, self.u_max)
        return u, KnownModelState(x, u), Diagnostics(None, None)


class KnownModelController(PolicyIOSystem):
    """The IDC law with the plant's true f and G (lower bound on C).

    Parameters
    ----------
    plant : AffinePlant
        The plant whose f and G the controller knows.
    Q1, Q2 : array_like, shape (s, s), optional
        Diagonal weights of (6); defaults Q1 = I, Q2 = 0.01 I.
    u_max : float, optional
        Actuator bound |u_i| <= u_max.
    name : str, optional

    Examples
    --------
    >>> import dualadapt as da
    >>> ctrl = da.KnownModelController(da.paper_plant(), u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'])
    """

    def __init__(
        self, plant: AffinePlant, *, Q1=None, Q2=None, u_max=None, name="ctrl"
    ):
        owner = "KnownModelController"
        if not isinstance(plant, AffinePlant):
            raise parameter_error("plant", owner, "be an AffinePlant", plant, TypeError)
        s = plant.s
        Q1 = PRESET["Q1"] * np.eye(s) if Q1 is None else Q1
        Q2 = PRESET["Q2"] * np.eye(s) if Q2 is None else Q2
        q1, q2, _ = validate_weighting(Q1, Q2, -np.asarray(Q1, float), s, owner)
        if u_max is not None:
            u_max = check_positive_real(u_max, "u_max", owner)
        self.regressor: RegressorLayout = plant.regressor
        dx = self.regressor.dim
        super().__init__(
            _KnownModelPolicy(plant, q1, q2, u_max),
            s=s,
            states=[f"x[{i}]" for i in range(dx)] + [f"u_prev[{i}]" for i in range(s)],
            dt=plant.dt,
            name=name,
        )

    def initial_policy_state(self, z0=None, batch_shape=None) -> KnownModelState:
        """Zero history; ``z0`` only fixes the batch shape (it has no weights)."""
        batch = _batch_of(z0, batch_shape)
        s, dx = self.regressor.s, self.regressor.dim
        return KnownModelState(np.zeros((*batch, dx)), np.zeros((*batch, s)))

    def initial_state(self, rng=None) -> np.ndarray:
        """Zero history (``rng`` is accepted for symmetry and unused)."""
        return np.zeros(self.nstates)

    def pack(self, state: KnownModelState) -> np.ndarray:
        """Flatten a :class:`KnownModelState` into the state vector."""
        return np.concatenate([state.x_prev, state.u_prev])

    def unpack(self, vector) -> KnownModelState:
        """Split the state vector into a :class:`KnownModelState`."""
        v = np.asarray(vector, dtype=float)
        return KnownModelState(v[: self.regressor.dim], v[self.regressor.dim :])


# -- classical certainty-equivalence adaptive control (RLS on an ARX model) --


def arx_regressor(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """phi = [x; u; 1], the ARX regressor of y_{k+1} = Theta' phi_k + e_{k+1}.

    Parameters
    ----------
    x : ndarray, shape (..., s (n + p))
        Regressor x_k of (1) (for n = 1, p = 0: y_k).
    u : ndarray, shape (..., s)
        Input u_k.

    Returns
    -------
    ndarray, shape (..., s (n + p) + s + 1)
    """
    one = np.ones((*np.shape(x)[:-1], 1))
    return np.concatenate([x, u, one], axis=-1)


def arx_measurement_matrix(phi: np.ndarray, s: int) -> np.ndarray:
    """H = I_s (x) phi', so that y_hat = H theta for theta = vec of Theta's columns.

    theta[i d + j] = Theta[j, i]: output i's d parameters are contiguous.

    Parameters
    ----------
    phi : ndarray, shape (..., d)
    s : int

    Returns
    -------
    ndarray, shape (..., s, s d)
    """
    d = phi.shape[-1]
    H = np.einsum("ij,...k->...ijk", np.eye(s), phi)
    return H.reshape(*phi.shape[:-1], s, s * d)


def rls_correct(theta, P, phi, y, R, Q_theta):
    """One recursive-least-squares step: the Kalman filter of a random walk.

    theta_{k+1|k} = theta + K i_k, P_{k+1|k} = P - K S K' + Q_theta with
    i_k = y_k - H theta, S = H P H' + R, K = P H' S^{-1}, H = I_s (x) phi';
    the same predictive correction as the EKF comparison
    (:func:`dualadapt.ekf_correct`), here exact since y is linear in theta.

    Parameters
    ----------
    theta : ndarray, shape (..., s d)
        theta_{k|k-1}.
    P : ndarray, shape (..., s d, s d)
        P_{k|k-1}.
    phi : ndarray, shape (..., d)
        phi_{k-1} = [x_{k-1}; u_{k-1}; 1].
    y : ndarray, shape (..., s)
        Measurement y_k.
    R : ndarray, shape (s, s)
        Output-noise covariance.
    Q_theta : ndarray, shape (s d, s d)
        Random-walk covariance of the parameters.

    Returns
    -------
    theta_next : ndarray, shape (..., s d)
    P_next : ndarray, shape (..., s d, s d)
        Symmetrised.
    info : Correction
        ``innovation`` is i_k.
    """
    H = arx_measurement_matrix(phi, y.shape[-1])
    y_hat = (H @ theta[..., :, None])[..., 0]  # y_{k|k-1} = Theta' phi_{k-1}
    return ekf_correct(theta, P, y_hat, H, y, R, Q_theta)


def arx_split(theta: np.ndarray, s: int, dx: int):
    """A, B, c of y_{k+1} = A x_k + B u_k + c from theta.

    Parameters
    ----------
    theta : ndarray, shape (..., s d), d = dx + s + 1
    s, dx : int
        Outputs and regressor length s (n + p).

    Returns
    -------
    A : ndarray, shape (..., s, dx)
    B : ndarray, shape (..., s, s)
    c : ndarray, shape (..., s)
    """
    Theta_t = theta.reshape(*theta.shape[:-1], s, dx + s + 1)  # row i = output i
    return Theta_t[..., :dx], Theta_t[..., dx : dx + s], Theta_t[..., -1]


def rls_ce_law(theta, x, y_d, q1, q2) -> np.ndarray:
    """Certainty-equivalence one-step-ahead law on the ARX estimate.

    u_k = argmin (y_hat - y_d)' Q1 (y_hat - y_d) + u' Q2 u with
    y_hat = A x_k + B u + c: (11) with N_GG = 0, kappa_Gf = 0,
    f_hat = A x_k + c and G_hat = B.

    Parameters
    ----------
    theta : ndarray, shape (..., s d)
        theta_{k+1|k}.
    x : ndarray, shape (..., dx)
        Regressor x_k.
    y_d : ndarray, shape (..., s)
        y_d,k+1.
    q1, q2 : ndarray, shape (s,)
        Diagonals of Q1, Q2.

    Returns
    -------
    ndarray, shape (..., s)
    """
    s = np.shape(y_d)[-1]
    A, B, c = arx_split(theta, s, x.shape[-1])
    f_hat = (A @ x[..., :, None])[..., 0] + c  # the part of y_hat not times u_k
    return idc_solve(f_hat, B, y_d, q1, q2)  # (11), HCE form


class RLSFilter(KalmanFilter):
    """filterpy's Kalman filter as recursive least squares on an ARX model.

    The parameters follow a random walk theta_{k+1} = theta_k + w_k,
    w_k ~ N(0, Q) (F = I), and are observed through
    y_k = H_k theta_k + e_k with H_k = I_s (x) phi_{k-1}'. As in
    :class:`dualadapt.PredictiveUKF`, the filter runs in predictive form:
    :meth:`update` gives theta_{k+1|k}, P_{k+1|k} (Q added) and
    :meth:`predict` has nothing left to do. The update calls
    :func:`rls_correct`, the function the batched controller uses.

    Parameters
    ----------
    s : int
        Number of outputs.
    d : int
        Regressor length (s (n + p) + s + 1 for :func:`arx_regressor`).
    x : ndarray, shape (s d,)
        theta_0.
    P : ndarray, shape (s d, s d)
    R : ndarray, shape (s, s)
    Q : ndarray, shape (s d, s d)
        Random-walk covariance Q_theta (zero: ordinary least squares with
        the prior (x, P)).

    Examples
    --------
    Estimate y = 2 phi_0 - phi_1 from exact data:

    >>> import numpy as np, dualadapt as da
    >>> rls = da.RLSFilter(1, 2, x=np.zeros(2), P=1e6 * np.eye(2),
    ...                    R=1e-6 * np.eye(1), Q=np.zeros((2, 2)))
    >>> for phi in ([1.0, 0.0], [0.0, 1.0], [1.0, 1.0]):
    ...     rls.update(np.array([2 * phi[0] - phi[1]]), phi=np.array(phi))
    >>> np.round(rls.x, 6)
    array([ 2., -1.])
    """

    def __init__(self, s: int, d: int, *, x, P, R, Q):
        owner = "RLSFilter"
        s = check_positive_int(s, "s", owner)
        d = check_positive_int(d, "d", owner)
        super().__init__(dim_x=s * d, dim_z=s)
        self.d = d
        self.x = check_matrix(x, (s * d,), "x", owner)
        self.P = check_matrix(P, (s * d, s * d), "P", owner)
        self.R = check_matrix(R, (s, s), "R", owner)
        self.Q = check_matrix(Q, (s * d, s * d), "Q", owner)

    def predict(self, u=None, B=None, F=None, Q=None) -> None:
        """Identity transition; Q was already added by :meth:`update`."""
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    def update(self, z, R=None, H=None, *, phi=None) -> None:
        """Predictive correction with y_k = ``z`` and regressor ``phi``.

        Parameters
        ----------
        z : ndarray, shape (s,)
            y_k.
        R : ndarray, shape (s, s), optional
            Overrides ``self.R`` for this call.
        H : None
            Not supported: H follows from ``phi``.
        phi : ndarray, shape (d,)
            phi_{k-1}.
        """
        if H is not None:
            raise parameter_error("H", "RLSFilter.update", "be None", H)
        if phi is None:
            raise parameter_error("phi", "RLSFilter.update", "be given", phi)
        phi = check_matrix(phi, (self.d,), "phi", "RLSFilter.update")
        R = self.R if R is None else R
        z = np.asarray(z, float)
        self.x, self.P, info = rls_correct(self.x, self.P, phi, z, R, self.Q)
        self.H = arx_measurement_matrix(phi, self.dim_z)
        self.y, self.S, self.K = info.innovation, info.Pyy, info.K
        self.z = z.copy()
        self.x_post, self.P_post = self.x.copy(), self.P.copy()


class RLSState(NamedTuple):
    """State of :class:`RLSCEPolicy` between samples (batched).

    Attributes
    ----------
    theta : ndarray, shape (..., s d)
        theta_{k|k-1}.
    P : ndarray, shape (..., s d, s d)
        P_{k|k-1}.
    x_prev : ndarray, shape (..., s (n + p))
        Regressor x_{k-1}.
    u_prev : ndarray, shape (..., s)
        Applied input u_{k-1}.
    k : int
        Samples taken so far.
    """

    theta: np.ndarray
    P: np.ndarray
    x_prev: np.ndarray
    u_prev: np.ndarray
    k: int


@dataclass(frozen=True, eq=False)
class RLSCEPolicy:
    """One step of the RLS certainty-equivalence controller, batched.

    Step k: if k >= 1, correct (theta, P) with y_k and
    phi_{k-1} = [x_{k-1}; u_{k-1}; 1] (:func:`rls_correct`); form x_k; then
    u_k by :func:`rls_ce_law` with y_d,k+1, bounded by ``u_max``. The same
    timing as :class:`dualadapt.IDCCore`.

    Parameters
    ----------
    regressor : RegressorLayout
    q1, q2 : ndarray, shape (s,)
    R : ndarray, shape (s, s)
    Q_theta, P0 : ndarray, shape (s d, s d)
    theta0 : ndarray, shape (s d,)
    u_max : float or None
    """

    regressor: RegressorLayout
    q1: np.ndarray
    q2: np.ndarray
    R: np.ndarray
    Q_theta: np.ndarray
    P0: np.ndarray
    theta0: np.ndarray
    u_max: float | None = None

    def initial_policy_state(self, z0=None, batch_shape=None) -> RLSState:
        """theta_0, P_0 and zero history; ``z0`` only fixes the batch shape."""
        batch = _batch_of(z0, batch_shape)
        s, dx = self.regressor.s, self.regressor.dim
        theta = np.broadcast_to(self.theta0, (*batch, *self.theta0.shape)).copy()
        P = np.broadcast_to(self.P0, (*batch, *self.P0.shape)).copy()
        return RLSState(theta, P, np.zeros((*batch, dx)), np.zeros((*batch, s)), 0)

    def advance(self, state: RLSState, y, y_d):
        """One sample.

        Parameters
        ----------
        state : RLSState
        y : ndarray, shape (..., s)
            y_k.
        y_d : ndarray, shape (..., s)
            y_d,k+1.

        Returns
        -------
        u : ndarray, shape (..., s)
        state : RLSState
        diagnostics : Diagnostics
            tr P_{k+1|k} and i_k (None at k = 0).
        """
        theta, P, innovation = state.theta, state.P, None
        y = np.asarray(y, float)
        if state.k >= 1:
            phi = arx_regressor(state.x_prev, state.u_prev)  # phi_{k-1}
            theta, P, info = rls_correct(theta, P, phi, y, self.R, self.Q_theta)
            innovation = info.innovation
        x = self.regressor.shift(state.x_prev, y, state.u_prev)  # x_k
        u = rls_ce_law(theta, x, y_d, self.q1, self.q2)
        if self.u_max is not None:
            u = np.clip(u, -self.u_max, self.u_max)
        new = RLSState(theta, P, x, u, state.k + 1)
        return u, new, Diagnostics(np.trace(P, axis1=-2, axis2=-1), innovation)


class RLSCEController(PolicyIOSystem):
    """Classical certainty-equivalence adaptive controller (RLS on ARX).

    The plant is modelled as the linear ARX system

        y_k = Theta' [x_{k-1}; u_{k-1}; 1] + e_k,

    i.e. y_k = A y_{k-1} + B u_{k-1} + c for n = 1, p = 0. Theta is
    estimated by recursive least squares (:class:`RLSFilter`, filterpy's
    Kalman filter with a random-walk parameter model) and u_k minimises the
    certainty-equivalence cost (y_hat - y_d)' Q1 (y_hat - y_d) + u' Q2 u of
    the one-step prediction y_hat = A x_k + B u_k + c: the HCE law (11) with
    f_hat = A x_k + c and G_hat = B. It ignores the estimate's uncertainty
    and does not probe; it is the classical baseline the neural dual
    controller is compared with.

    Parameters
    ----------
    s : int
        Number of plant inputs and outputs.
    n, p : int
        Past outputs and inputs in the regressor x, 0 <= p <= n.
    Q1, Q2 : array_like, shape (s, s), optional
        Diagonal weights of the cost; defaults Q1 = I, Q2 = 0.01 I (as for
        :class:`DualIDCController`).
    P0 : array_like, shape (s d, s d), optional
        Initial parameter covariance, d = s (n + p) + s + 1 (default I).
    Q_theta : array_like, shape (s d, s d), optional
        Random-walk covariance of the parameters (default 1e-2 I). It lets
        the estimate follow the local linearisation of a nonlinear plant
        as the operating point moves; zero gives (regularised) least
        squares.
    theta0 : array_like, shape (s d,), optional
        Initial parameters, output i's [A_i, B_i, c_i] at
        ``theta0[i d:(i + 1) d]``. Default A = 0, B = I, c = 0: with B = 0
        the CE law would give u = 0 and never excite the plant, so the
        classical assumption of a known sign of the input gain is encoded
        as B_0 = I.
    R : array_like, shape (s, s), optional
        Output-noise covariance (default 0.0015 I).
    u_max : float, optional
        Actuator bound |u_i| <= u_max; the estimator learns from the
        clipped input. Default: no bound.
    dt : float
        Sampling period (s).
    name : str, optional
        System name for ``ct.interconnect``.

    Notes
    -----
    Inputs ``y[i]`` (y_k) and ``r[i]`` (y_d,k+1), outputs ``u[i]``, as for
    :class:`DualIDCController`. The state is
    ``[theta (s d), P (s d * s d, row-major), x (s (n + p)), u_prev (s), k]``.
    Steps are memoised per (state, input), so the estimator update runs
    once per step inside ``ct.interconnect``.

    The defaults were chosen on the paper scenario (u_max = 4, 200 trials
    from ``SeedSequence(1)``, common random numbers). Median / mean C with
    P0 = I and Q_theta = 0, 1e-4 I, 1e-2 I, 1e-1 I: 21.2 / 72.6,
    13.8 / 47.3, 10.9 / 11.5, 9.8 / 10.2; with P0 = 100 I (a vague prior):
    24.5 / 86.4, 14.6 / 68.6, 13.9 / 61.7, 13.3 / 42.2, since early
    estimates from few samples are wild and the CE law trusts them. The
    UKF controller on the same trials: HCE 71.9 / 126.7, cautious
    15.3 / 17.8, dual 10.1 / 12.4.

    Examples
    --------
    >>> import dualadapt as da
    >>> ctrl = da.RLSCEController(2, u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels, ctrl.nstates
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'], 115)
    """

    def __init__(
        self,
        s: int,
        n: int = 1,
        p: int = 0,
        *,
        Q1=None,
        Q2=None,
        P0=None,
        Q_theta=None,
        theta0=None,
        R=None,
        u_max: float | None = None,
        dt: float = 0.02,
        name: str | None = "ctrl",
    ):
        owner = "RLSCEController"
        self.regressor = RegressorLayout(s, n, p)
        dx = self.regressor.dim
        d = dx + s + 1
        self.n_params = s * d
        Q1 = PRESET["Q1"] * np.eye(s) if Q1 is None else Q1
        Q2 = PRESET["Q2"] * np.eye(s) if Q2 is None else Q2
        q1, q2, _ = validate_weighting(Q1, Q2, -np.asarray(Q1, float), s, owner)
        R = PRESET["R"] * np.eye(s) if R is None else R
        R = check_covariance(R, s, "R", owner)
        nd = self.n_params
        P0 = check_covariance(
            RLS_PRESET["P0"] * np.eye(nd) if P0 is None else P0, nd, "P0", owner
        )
        Q_theta = RLS_PRESET["Q_theta"] * np.eye(nd) if Q_theta is None else Q_theta
        Q_theta = check_covariance(Q_theta, nd, "Q_theta", owner, definite=False)
        if theta0 is None:
            theta0 = np.zeros((s, d))
            theta0[:, dx : dx + s] = np.eye(s)  # B_0 = I
        theta0 = check_matrix(np.ravel(theta0), (nd,), "theta0", owner)
        if u_max is not None:
            u_max = check_positive_real(u_max, "u_max", owner)
        states = (
            [f"theta[{i}]" for i in range(nd)]
            + [f"P[{i},{j}]" for i in range(nd) for j in range(nd)]
            + [f"x[{i}]" for i in range(dx)]
            + [f"u_prev[{i}]" for i in range(s)]
            + ["k"]
        )
        super().__init__(
            RLSCEPolicy(self.regressor, q1, q2, R, Q_theta, P0, theta0, u_max),
            s=s,
            states=states,
            dt=check_positive_real(dt, "dt", owner),
            name=name,
        )

    def initial_policy_state(self, z0=None, batch_shape=None) -> RLSState:
        """Batched :class:`RLSState` at k = 0.

        ``z0`` (network weights of the neural controllers) is ignored but
        for its batch shape; ``batch_shape`` gives the batch otherwise.
        """
        return self._policy.initial_policy_state(z0, batch_shape)

    def initial_state(self, rng=None) -> np.ndarray:
        """State vector at k = 0 (``rng`` accepted for symmetry, unused)."""
        return self.pack(self._policy.initial_policy_state())

    def estimator(self) -> RLSFilter:
        """A fresh :class:`RLSFilter` (filterpy) with this controller's prior."""
        pol, s = self._policy, self.regressor.s
        return RLSFilter(
            s, self.n_params // s, x=pol.theta0, P=pol.P0, R=pol.R, Q=pol.Q_theta
        )

    def pack(self, state: RLSState) -> np.ndarray:
        """Flatten an (unbatched) :class:`RLSState` into the state vector."""
        return np.concatenate(
            [state.theta, state.P.reshape(-1), state.x_prev, state.u_prev, [state.k]]
        )

    def unpack(self, state) -> RLSState:
        """Split the state vector into an :class:`RLSState`."""
        nd, s, dx = self.n_params, self.regressor.s, self.regressor.dim
        state = np.asarray(state, dtype=float)
        i = np.cumsum([nd, nd * nd, dx, s])
        return RLSState(
            state[: i[0]],
            state[i[0] : i[1]].reshape(nd, nd),
            state[i[1] : i[2]],
            state[i[2] : i[3]],
            int(state[i[3]]),
        )
