"""The dual adaptive IDC controller as a python-control I/O system.

:class:`IDCCore` is the pure, batched step (estimator correction, sigma
points, law); :class:`DualIDCController` wraps it as a discrete-time
``ct.NonlinearIOSystem`` and the native simulation in ``simulate`` calls the
same :meth:`IDCCore.step`, so both paths run the same operations.

Timing of step k (DESIGN.md): if k >= 1, correct (z_{k|k-1}, P_{k|k-1})
with y_k, regressor x_{k-1} and applied input u_{k-1}; then form x_k, the
sigma points of (z_{k+1|k}, P_{k+1|k}), and u_k by (11) with y_d,k+1.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._validation import (
    check_covariance,
    check_diagonal,
    check_matrix,
    check_positive_real,
    parameter_error,
)
from .affine import affine_output
from .estimators import (
    Correction,
    UTWeights,
    ekf_correct,
    measurement_jacobian,
    robust_sigma_factor,
    ut_correct,
)
from .idc import (
    linearised_control_law,
    q3_for_mode,
    ut_control_law,
    validate_weighting,
)
from .iosystem import PolicyIOSystem, _remember
from .networks import NetworkLayout

__all__ = ["Diagnostics", "DualIDCController", "IDCCore", "IDCState", "StepResult"]

ESTIMATORS = ("ukf", "ekf")

#: Paper preset (DESIGN.md): Q1 = I, Q2 = 0.01 I, R = 0.0015 I,
#: Q_rho = 1e-8 I, P0 = I, z_0 ~ U(-0.2, 0.2).
PRESET = {"Q1": 1.0, "Q2": 0.01, "R": 0.0015, "Q_rho": 1e-8, "P0": 1.0}
INITIAL_WEIGHT_BOUND = 0.2


class StepResult(NamedTuple):
    """Outcome of one controller step (all arrays batched).

    Attributes
    ----------
    u : ndarray, shape (..., s)
        Applied (bounded) control u_k.
    z : ndarray, shape (..., N)
        z_{k+1|k}.
    P : ndarray, shape (..., N, N)
        P_{k+1|k}.
    x : ndarray, shape (..., s (n + p))
        Regressor x_k.
    evaluation : tuple
        Networks at the sigma points of (z_{k+1|k}, P_{k+1|k}) and x_k: what
        the next step's correction needs.
    correction : Correction or None
        Diagnostics of this step's correction (None at k = 0).
    lost : ndarray of bool, shape (...)
        y_k was lost (NaN or inf).
    repaired : ndarray of bool, shape (...)
        P_{k+1|k} was not positive definite and was repaired.
    """

    u: np.ndarray
    z: np.ndarray
    P: np.ndarray
    x: np.ndarray
    evaluation: tuple
    correction: Correction | None
    lost: np.ndarray
    repaired: np.ndarray


class IDCState(NamedTuple):
    """Controller state between samples (batched), for :meth:`IDCCore.advance`.

    Attributes
    ----------
    z, P : ndarray, shapes (..., N), (..., N, N)
        z_{k|k-1}, P_{k|k-1}.
    x_prev : ndarray, shape (..., s (n + p))
        Regressor x_{k-1}.
    u_prev : ndarray, shape (..., s)
        Applied input u_{k-1}.
    k : int
        Samples taken so far.
    counts : ndarray, shape (..., 3)
        Lost samples, skipped corrections (lost samples included) and
        repaired covariances so far.
    evaluation : tuple or None
        ``IDCCore.evaluate(z, P, x_prev)`` if known.
    """

    z: np.ndarray
    P: np.ndarray
    x_prev: np.ndarray
    u_prev: np.ndarray
    k: int
    counts: np.ndarray
    evaluation: tuple | None = None


class Diagnostics(NamedTuple):
    """Per-step quantities a simulation may record (None when not defined).

    Attributes
    ----------
    trace_P : ndarray, shape (...) or None
        tr P_{k+1|k}.
    innovation : ndarray, shape (..., s) or None
        i_k (None at k = 0).
    """

    trace_P: np.ndarray | None
    innovation: np.ndarray | None


@dataclass(frozen=True, eq=False)
class IDCCore:
    """One step of the IDC controller: estimator + law, batched.

    Parameters
    ----------
    layout : NetworkLayout
    estimator : {"ukf", "ekf"}
        Unscented (Section III) or linearised (the EKF comparison).
    q1, q2, q3 : ndarray, shape (s,)
        Diagonals of Q1, Q2, Q3.
    R : ndarray, shape (s, s)
    Q_rho : ndarray, shape (N, N) or (N,)
        Process-noise covariance, or its diagonal when it is diagonal.
    weights : UTWeights
    u_max : float or None
        Actuator bound |u_i| <= u_max applied after the law.
    """

    layout: NetworkLayout
    estimator: str
    q1: np.ndarray
    q2: np.ndarray
    q3: np.ndarray
    R: np.ndarray
    Q_rho: np.ndarray
    weights: UTWeights
    u_max: float | None = None

    def evaluate(self, z, P, x) -> tuple:
        """The networks at (z, P) for regressor x, as the estimator needs.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        P : ndarray, shape (..., N, N)
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        evaluation : tuple of ndarray
            UKF: ``(L, F, G)``, the Cholesky factor (..., N, N), f~
            (..., 2N + 1, s) and G~ (..., 2N + 1, s, s) at every sigma
            point. EKF: ``(P, f, G, A, C)``, f~, G~ and their Jacobians
            at z.
        P : ndarray, shape (..., N, N)
            P, repaired where it was not positive definite (UKF).
        repaired : ndarray of bool, shape (...)
        """
        if self.estimator == "ekf":
            return (P, *self.layout.jacobians(z, x)), P, np.zeros(z.shape[:-1], bool)
        L, U, P, repaired = robust_sigma_factor(P)  # the step's one Cholesky
        # F, G at the sigma points z, z +- gamma L[:, i] (Sec. III-A propagation)
        F, G = self.layout.evaluate_spread(
            z, U, x, scale=self.weights.gamma, upper=True
        )
        return (L, F, G), P, repaired

    def correct(self, z, P, evaluation, u_prev, y):
        """Predictive correction with y_k (Sec. III-A, or its EKF analogue).

        Returns ``(z_{k+1|k}, P_{k+1|k}, Correction)``.
        """
        if self.estimator == "ekf":
            _, f, G, A, C = evaluation
            y_hat = affine_output(f, G, u_prev)  # h of (5) at z_{k|k-1}
            H = measurement_jacobian(A, C, u_prev)
            return ekf_correct(z, P, y_hat, H, y, self.R, self.Q_rho)
        L, F, G = evaluation
        Y = affine_output(F, G, u_prev[..., None, :])  # Y_i = F_i + G_i u_{k-1}
        return ut_correct(z, P, L, Y, y, self.R, self.Q_rho, self.weights)

    def law(self, evaluation, y_d) -> np.ndarray:
        """u_k of (11) (or its linearised analogue), bounded by ``u_max``."""
        q = (self.q1, self.q2, self.q3)
        if self.estimator == "ekf":
            P, f, G, A, C = evaluation
            u = linearised_control_law(f, G, A, C, P, y_d, *q)
        else:
            _, F, G = evaluation
            u = ut_control_law(F, G, y_d, *q, self.weights)
        if self.u_max is not None:
            u = np.clip(u, -self.u_max, self.u_max)
        return u

    def step(self, z, P, x_prev, u_prev, y, y_d, *, correct=True, evaluation=None):
        """Advance the controller by one sample.

        Parameters
        ----------
        z, P : ndarray, shapes (..., N), (..., N, N)
            z_{k|k-1}, P_{k|k-1}.
        x_prev : ndarray, shape (..., s (n + p))
            Regressor x_{k-1}.
        u_prev : ndarray, shape (..., s)
            Applied input u_{k-1}.
        y : ndarray, shape (..., s)
            Measurement y_k.
        y_d : ndarray, shape (..., s)
            Reference y_d,k+1.
        correct : bool
            False at k = 0, when there is no earlier input to learn from.
        evaluation : tuple, optional
            ``evaluate(z, P, x_prev)`` if already known (the previous step's
            ``StepResult.evaluation``); recomputed when None.

        Returns
        -------
        StepResult
        """
        info = None
        if correct:
            if evaluation is None:
                evaluation = self.evaluate(z, P, x_prev)[0]
            z, P, info = self.correct(z, P, evaluation, u_prev, y)
        x = self.layout.regressor.shift(x_prev, y, u_prev)  # x_k
        lost = ~np.all(np.isfinite(y), axis=-1)
        if np.any(lost):
            # a lost y_k cannot enter x_k: the law acts on the last good one
            x = np.where(lost[..., None], x_prev, x)
        evaluation, P, repaired = self.evaluate(z, P, x)
        u = self.law(evaluation, y_d)
        return StepResult(u, z, P, x, evaluation, info, lost, repaired)

    def initial_state(self, z0: np.ndarray, P0: np.ndarray) -> IDCState:
        """State at k = 0 for weight estimates ``z0`` of shape (..., N)."""
        batch = z0.shape[:-1]
        s, dx = self.layout.s, self.layout.regressor.dim
        P = np.broadcast_to(P0, (*batch, *P0.shape)).copy()
        zeros = np.zeros
        return IDCState(
            z0.copy(), P, zeros((*batch, dx)), zeros((*batch, s)), 0, zeros((*batch, 3))
        )

    def advance(self, state: IDCState, y, y_d):
        """One sample: :meth:`step` on an :class:`IDCState`.

        Returns
        -------
        u : ndarray, shape (..., s)
        state : IDCState
        diagnostics : Diagnostics
        """
        res = self.step(
            state.z,
            state.P,
            state.x_prev,
            state.u_prev,
            y,
            y_d,
            correct=state.k >= 1,
            evaluation=state.evaluation,
        )
        counts = state.counts.copy()
        counts[..., 0] += res.lost
        if res.correction is not None:
            counts[..., 1] += res.correction.skipped
        counts[..., 2] += res.repaired
        new = IDCState(res.z, res.P, res.x, res.u, state.k + 1, counts, res.evaluation)
        innovation = None if res.correction is None else res.correction.innovation
        trace_P = np.trace(res.P, axis1=-2, axis2=-1)
        return res.u, new, Diagnostics(trace_P, innovation)


class DualIDCController(PolicyIOSystem):
    """Dual adaptive neuro-controller (Theorem 1) as a discrete I/O system.

    Parameters
    ----------
    s : int
        Number of plant inputs and outputs.
    n, p : int
        Past outputs and inputs in the regressor, 0 <= p <= n.
    hidden_f, hidden_g : int
        Hidden units L_f of f~ (2) and L_G of G~ (3).
    estimator : {"ukf", "ekf"}
        Weight estimator: the UKF of Section III-A, or the EKF comparison
        of Table I (with the linearised IDC law).
    mode : {"hce", "cautious", "dual"}
        Sets Q3 = -Q1, 0 or -0.7 Q1 unless ``Q3`` is given.
    Q1, Q2, Q3 : array_like, shape (s, s), optional
        Diagonal weighting matrices of (6); defaults Q1 = I, Q2 = 0.01 I.
    R : array_like, shape (s, s), optional
        Output-noise covariance R_eps (default 0.0015 I).
    Q_rho : array_like, shape (N, N), optional
        Weight process-noise covariance (default 1e-8 I).
    P0 : array_like, shape (N, N), optional
        Initial weight covariance (default I).
    alpha, beta : float
        UT parameters.
    kappa : float, optional
        UT secondary scaling (default 3 - N).
    u_max : float, optional
        Actuator bound: the law's output is clipped to |u_i| <= u_max and
        the estimator learns from the clipped input. Default: no bound.
    valid_input : bool
        Add an input ``valid``: 1 when y_k is good, 0 when the sample was
        lost (inside ``ct.interconnect`` a NaN cannot mark it: the
        fixed-point search never settles on NaN). On a lost sample the
        correction is skipped (z_hat keeps its prediction, P grows by
        Q_rho), the law acts on the last good regressor, and ``n_lost``
        counts it. Natively, NaN or inf in y_k means the same.
    dt : float
        Sampling period (s).
    name : str, optional
        System name for ``ct.interconnect``.

    Notes
    -----
    Inputs are ``y[i]`` (the plant output y_k) and ``r[i]`` (the reference
    one step ahead, y_d,k+1); outputs ``u[i]``. The state is
    ``[z_hat (N), P (N*N, row-major), x (s (n + p)), u_prev (s), k,
    n_lost, n_skipped, n_repaired]``: the weight estimate z_{k|k-1}, its
    covariance, the regressor x_{k-1}, the applied input u_{k-1}, the
    number of steps taken, and counters of lost samples, skipped
    corrections (lost samples or a singular P_yy) and repaired covariances
    (P no longer positive definite: symmetrised, eigenvalues clipped).

    python-control evaluates output functions several times per step (its
    fixed-point search over the interconnection); results are memoised per
    (state, input), so each step's estimator update runs once.

    Examples
    --------
    >>> import control as ct, numpy as np, dualadapt as da
    >>> plant = da.paper_plant()
    >>> ctrl = da.DualIDCController(2, 1, 0, mode="dual", dt=0.02)
    >>> loop = ct.interconnect(
    ...     [plant, ctrl], inplist=["ctrl.r[0]", "ctrl.r[1]", "plant.e[0]",
    ...     "plant.e[1]"], outlist=["plant.y[0]", "plant.y[1]"])
    >>> T = np.arange(3) * 0.02
    >>> x0 = np.concatenate([np.zeros(2), ctrl.initial_state(rng=0)])
    >>> resp = ct.input_output_response(loop, T, np.zeros((4, 3)), x0)
    >>> resp.outputs.shape
    (2, 3)
    """

    def __init__(
        self,
        s: int,
        n: int,
        p: int,
        *,
        hidden_f: int = 6,
        hidden_g: int = 5,
        estimator: str = "ukf",
        mode: str = "dual",
        Q1=None,
        Q2=None,
        Q3=None,
        R=None,
        Q_rho=None,
        P0=None,
        alpha: float = 1e-3,
        beta: float = 2.0,
        kappa: float | None = None,
        u_max: float | None = None,
        valid_input: bool = False,
        dt: float = 0.02,
        name: str | None = "ctrl",
    ):
        owner = "DualIDCController"
        self.layout = NetworkLayout(s, n, p, hidden_f, hidden_g)
        N = self.layout.n_weights
        if not isinstance(estimator, str) or estimator not in ESTIMATORS:
            raise parameter_error(
                "estimator", owner, f"be one of {list(ESTIMATORS)}", estimator
            )
        Q1 = PRESET["Q1"] * np.eye(s) if Q1 is None else Q1
        Q1 = check_diagonal(Q1, s, "Q1", owner)
        Q3m = q3_for_mode(mode, Q1, owner)
        self.mode = mode
        Q2 = PRESET["Q2"] * np.eye(s) if Q2 is None else Q2
        Q3 = Q3m if Q3 is None else Q3
        q1, q2, q3 = validate_weighting(Q1, Q2, Q3, s, owner)
        R = check_covariance(PRESET["R"] * np.eye(s) if R is None else R, s, "R", owner)
        Q_rho = PRESET["Q_rho"] * np.eye(N) if Q_rho is None else Q_rho
        Q_rho = check_covariance(Q_rho, N, "Q_rho", owner, definite=False)
        if not np.any(Q_rho - np.diag(np.diag(Q_rho))):
            Q_rho = np.diag(Q_rho).copy()  # diagonal: add it to diag(P) only
        self.P0 = check_covariance(
            PRESET["P0"] * np.eye(N) if P0 is None else P0, N, "P0", owner
        )
        if u_max is not None:
            u_max = check_positive_real(u_max, "u_max", owner)
        weights = UTWeights.create(N, alpha, beta, kappa, owner)
        self.core = IDCCore(
            self.layout, estimator, q1, q2, q3, R, Q_rho, weights, u_max
        )
        self._evaluations: OrderedDict = OrderedDict()

        dx = self.layout.regressor.dim
        states = (
            [f"z_hat[{i}]" for i in range(N)]
            + [f"P[{i},{j}]" for i in range(N) for j in range(N)]
            + [f"x[{i}]" for i in range(dx)]
            + [f"u_prev[{i}]" for i in range(s)]
            + ["k", "n_lost", "n_skipped", "n_repaired"]
        )
        if not isinstance(valid_input, bool):
            raise parameter_error(
                "valid_input", owner, "be True or False", valid_input, TypeError
            )
        self.valid_input = valid_input
        super().__init__(
            self.core,
            s=s,
            states=states,
            dt=check_positive_real(dt, "dt", owner),
            name=name,
            extra_inputs=["valid"] if valid_input else [],
        )

    @staticmethod
    def n_weights_for(s, n, p, hidden_f=6, hidden_g=5) -> int:
        """N of Definition 3 for these sizes (65 for the paper preset)."""
        return NetworkLayout(s, n, p, hidden_f, hidden_g).n_weights

    # -- state vector -----------------------------------------------------
    def pack(self, state: IDCState) -> np.ndarray:
        """Flatten an (unbatched) :class:`IDCState` into the state vector."""
        return np.concatenate(
            [
                state.z,
                state.P.reshape(-1),
                state.x_prev,
                state.u_prev,
                [float(state.k)],
                state.counts,
            ]
        )

    def unpack(self, vector) -> IDCState:
        """Split the state vector into an :class:`IDCState` (views)."""
        N, s, dx = self.layout.n_weights, self.layout.s, self.layout.regressor.dim
        v = np.asarray(vector, dtype=float)
        i = np.cumsum([N, N * N, dx, s, 1])
        return IDCState(
            v[: i[0]],
            v[i[0] : i[1]].reshape(N, N),
            v[i[1] : i[2]],
            v[i[2] : i[3]],
            int(v[i[3]]),
            v[i[4] :],
        )

    def initial_weights(self, rng=None) -> np.ndarray:
        """Draw z_0 with i.i.d. U(-0.2, 0.2) elements (paper preset).

        Parameters
        ----------
        rng : int, numpy.random.Generator or None

        Returns
        -------
        ndarray, shape (N,)
        """
        rng = np.random.default_rng(rng)
        b = INITIAL_WEIGHT_BOUND
        return rng.uniform(-b, b, self.layout.n_weights)

    def initial_state(self, rng=None, z0=None) -> np.ndarray:
        """State vector at k = 0: z_0 (drawn from ``rng`` unless given), P_0.

        Parameters
        ----------
        rng : int, numpy.random.Generator or None
        z0 : array_like, shape (N,), optional

        Returns
        -------
        ndarray, shape (nstates,)
        """
        N = self.layout.n_weights
        if z0 is None:
            z0 = self.initial_weights(rng)
        z0 = check_matrix(z0, (N,), "z0", "DualIDCController.initial_state")
        return self.pack(self.core.initial_state(z0, self.P0))

    # -- I/O system callbacks ---------------------------------------------
    def initial_policy_state(self, z0: np.ndarray, batch_shape=None) -> IDCState:
        """Batched :class:`IDCState` at k = 0 for z0 of shape (..., N).

        ``batch_shape`` is implied by ``z0`` and accepted for the common
        controller interface of ``run_closed_loop``.
        """
        z0 = np.asarray(z0, dtype=float)
        N = self.layout.n_weights
        if z0.shape[-1:] != (N,) or (
            batch_shape is not None and z0.shape[:-1] != tuple(batch_shape)
        ):
            raise ValueError(
                "Incompatible dimensions of the 'z0' parameter of "
                f"DualIDCController; expected {(*(batch_shape or ()), N)} "
                f"but found {z0.shape}."
            )
        return self.core.initial_state(z0, self.P0)

    def policy_inputs(self, inputs):
        """(y_k, y_d,k+1); y_k is NaN (lost) where the ``valid`` input is 0."""
        y, y_d = super().policy_inputs(inputs)
        if self.valid_input and not inputs[2 * self.layout.s] >= 0.5:
            y = np.full(self.layout.s, np.nan)  # the sample was lost
        return y, y_d

    def recall(self, state: IDCState, vector) -> IDCState:
        """Reuse the network evaluation made when this state was created."""
        return state._replace(evaluation=self._evaluations.get(vector.tobytes()))

    def committed(self, vector, state: IDCState) -> None:
        _remember(self._evaluations, vector.tobytes(), state.evaluation)
