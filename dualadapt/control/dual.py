"""The dual adaptive IDC controller: its batched policy and its I/O system.

:class:`IDCCore` is the pure, batched step (estimator correction, sigma
points, law), a :class:`~dualadapt.control.policy.Policy`;
:class:`DualIDCController` wraps it as a discrete-time
``ct.NonlinearIOSystem`` and the native simulation calls the same
:meth:`IDCCore.advance`, so both paths run the same operations.

Timing of step k (docs/design.md): if k >= 1, correct (z_{k|k-1}, P_{k|k-1})
with y_k, regressor x_{k-1} and applied input u_{k-1}; then form x_k, the
sigma points of (z_{k+1|k}, P_{k+1|k}), and u_k by (11) with y_d,k+1.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .. import preset
from .._validation import (
    check_covariance,
    check_diagonal,
    check_flag,
    check_matrix,
    check_nonnegative_real,
    parameter_error,
    short_form,
)
from ..estimation.predictive import Correction
from ..estimation.unscented import UTWeights
from ..model.basis import rbf_approximator
from ..model.composite import linear_residual_approximator
from ..model.networks import NetworkLayout
from ..model.nominal import NominalModel
from ..model.scaled import ScaledApproximator, SignalScales
from .idc import (
    MODES,
    check_input_change,
    check_integral_gain,
    q3_for_mode,
    solve_law,
    validate_weighting,
)
from .lost_samples import (
    is_lost,
    regressor_holds_substitute,
    substitute_lost,
    withhold_from_correction,
)
from .policy import (
    Diagnostics,
    PolicyIOSystem,
    StateField,
    bound_input,
    check_initial_covariance,
    check_input_bound,
    initial_weights,
)
from .predictive import (
    RecedingHorizon,
    check_horizon,
    check_moves,
    check_reference_window,
)
from .probing import DEFAULT_PROBE_HORIZON, ProbingLookahead, check_probe_horizon
from .strategies import ESTIMATORS, predicted_output

__all__ = [
    "DualIDCController",
    "IDCCore",
    "IDCState",
    "SquareRootIDCState",
    "StepResult",
]

_KEEP = object()  # with_params: a setting left as it is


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
    evaluation : NamedTuple
        The estimator's evaluation of the networks at (z_{k+1|k},
        P_{k+1|k}) and x_k: what the next step's correction needs.
    correction : Correction or None
        Diagnostics of this step's correction (None at k = 0).
    lost : ndarray of bool, shape (...)
        y_k was lost (NaN or inf).
    repaired : ndarray of bool, shape (...)
        P_{k+1|k} was not positive definite and was repaired.
    substituted : ndarray, shape (...)
        How many regressors from x_k on hold a predicted output in place of
        a lost one (:mod:`dualadapt.control.lost_samples`).
    """

    u: np.ndarray
    z: np.ndarray
    P: np.ndarray
    x: np.ndarray
    evaluation: tuple
    correction: Correction | None
    lost: np.ndarray
    repaired: np.ndarray
    substituted: np.ndarray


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
    substituted : ndarray, shape (...)
        How many regressors from x_{k-1} on hold a predicted output in place
        of a lost one; no correction runs until it is 0
        (:mod:`dualadapt.control.lost_samples`).
    evaluation : NamedTuple or None
        The estimator's ``evaluate(z, P, x_prev)`` if known (not packed into
        the I/O system's state vector: a cache).
    integral : ndarray, shape (..., s), or None
        With integral action: sum_{j=1}^{k-1} (y_d,j - y_j), the integrated
        tracking error (None without it).
    r_prev : ndarray, shape (..., s), or None
        With integral action: y_d,k, the reference given at step k-1.
    """

    z: np.ndarray
    P: np.ndarray
    x_prev: np.ndarray
    u_prev: np.ndarray
    k: int
    counts: np.ndarray
    substituted: np.ndarray
    evaluation: tuple | None = None
    integral: np.ndarray | None = None
    r_prev: np.ndarray | None = None


class SquareRootIDCState(NamedTuple):
    """:class:`IDCState` of the square-root UKF: ``S`` in place of ``P``.

    Attributes
    ----------
    z : ndarray, shape (..., N)
        z_{k|k-1}.
    S : ndarray, shape (..., N, N)
        Lower-triangular factor of P_{k|k-1} = S S' (the filter never forms P).
    x_prev, u_prev, k, counts, substituted, evaluation, integral, r_prev
        As in :class:`IDCState`.
    """

    z: np.ndarray
    S: np.ndarray
    x_prev: np.ndarray
    u_prev: np.ndarray
    k: int
    counts: np.ndarray
    substituted: np.ndarray
    evaluation: tuple | None = None
    integral: np.ndarray | None = None
    r_prev: np.ndarray | None = None


#: The state type by what the estimator keeps: the covariance P or its factor S.
_STATE_TYPES = {"P": IDCState, "S": SquareRootIDCState}


@dataclass(frozen=True, eq=False)
class IDCCore:
    """One step of the IDC controller: estimator + law, batched (a policy).

    Parameters
    ----------
    layout : NetworkLayout
    estimator : UnscentedEstimator or ExtendedEstimator
        The weight estimator's strategy (:mod:`dualadapt.control.strategies`).
    q1, q2, q3 : ndarray, shape (s,)
        Diagonals of Q1, Q2, Q3.
    P0 : ndarray, shape (N, N)
        Initial weight covariance.
    z0_bound : float
        z_0 elements are drawn i.i.d. z0_center + U(-z0_bound, z0_bound).
    u_max : float or None
        Actuator bound ``|u_i| <= u_max`` applied after the law.
    z0_center : float
        Prior mean of the weights (0 in the paper preset).
    q_delta : ndarray, shape (s,), or None
        Diagonal of the input-change weight Q_Delta: the law also penalises
        u_k - u_{k-1}, with u_{k-1} the applied input of the state's
        ``u_prev`` (:func:`~dualadapt.idc_solve`). None: the law (11).
    ki : ndarray, shape (s,), or None
        Diagonal of the integral gain K_i: the law tracks
        y_d,k+1 + K_i sum_{j<=k} (y_d,j - y_j) (:meth:`advance`). None: no
        integral action (and no integral in the state).
    probing : bool
        The probing law (:mod:`dualadapt.control.probing`) in place of (11):
        u_k minimises the expected cost of y_{k+1} and what the measurement
        will teach, looked ahead; J_1 weighs y_{k+1} with this core's Q3
        (0, the cautious weighting, for ``mode="probing"``).
    probe_horizon : int
        H of the probing law: the knowledge counts for H steps.
    horizon : int
        H of the predictive law (:mod:`dualadapt.control.predictive`): u_k
        minimises the expected cost of y_{k+1} ... y_{k+H} with u held,
        weighted as (14) with this core's Q4. 1: the one-step law (11).
    moves : int
        M of the predictive law: free inputs along the horizon, 1 .. H
        (1: u held over it).
    preview : bool
        The predictive law reads the reference's next H samples: the y_d
        of :meth:`advance` and :meth:`step` is then y_d,k+1 ... y_d,k+H,
        shape (..., H, s) (:attr:`reference_window`).
    """

    layout: NetworkLayout
    estimator: object
    q1: np.ndarray
    q2: np.ndarray
    q3: np.ndarray
    P0: np.ndarray
    z0_bound: float = preset.Z0_BOUND
    u_max: float | None = None
    z0_center: float = 0.0
    q_delta: np.ndarray | None = None
    ki: np.ndarray | None = None
    probing: bool = False
    probe_horizon: int = DEFAULT_PROBE_HORIZON
    horizon: int = 1
    moves: int = 1
    preview: bool = False

    #: python-control ``params`` that may change at simulation time.
    param_names = ("mode", "Q3", "u_max", "Q_delta")

    @property
    def s(self) -> int:
        """Number of plant inputs and outputs."""
        return self.layout.s

    @property
    def reference_window(self) -> int | None:
        """How many reference samples, y_d,k+1 on, :meth:`advance` reads:
        H with ``preview``, else None (y_d,k+1 alone, shape (..., s))."""
        return self.horizon if self.preview else None

    @property
    def param_defaults(self) -> dict:
        """The built settings of the python-control ``params``: ``mode`` the
        one whose Q3 this core has ("probing" with the probing law; None for
        another Q3), ``Q3``, ``u_max``, ``Q_delta``."""
        Q3 = np.diag(self.q3)
        mode = self.mode
        q_delta = self.q_delta
        return {
            "mode": mode,
            "Q3": Q3,
            "u_max": self.u_max,
            "Q_delta": None if q_delta is None else np.diag(q_delta),
        }

    @property
    def mode(self) -> str | None:
        """The named mode of this core's law and Q3 (None for another Q3)."""
        if self.probing:
            return "probing"
        Q1, Q3 = np.diag(self.q1), np.diag(self.q3)
        return next(
            (
                m
                for m in MODES
                if m != "probing" and np.array_equal(q3_for_mode(m, Q1, "IDCCore"), Q3)
            ),
            None,
        )

    @property
    def state_type(self) -> type:
        """:class:`IDCState`, or :class:`SquareRootIDCState` for an estimator
        that keeps the factor S of P (its second field is named for it)."""
        return _STATE_TYPES[self.estimator.covariance_label]

    @property
    def state_fields(self) -> tuple:
        """The packed state: z_hat, P, x, u_prev, k, the three counters, the
        regressors still to come that hold a substituted output, and with
        integral action the integrated error and the last reference."""
        N, s, dx = self.layout.n_weights, self.layout.s, self.layout.regressor.dim
        return (
            StateField("z", (N,), label="z_hat"),
            StateField(self.estimator.covariance_label, (N, N)),  # P or S
            StateField("x_prev", (dx,), label="x"),
            StateField("u_prev", (s,)),
            StateField("k", (), integer=True),
            StateField("counts", (3,), labels=("n_lost", "n_skipped", "n_repaired")),
            StateField("substituted", ()),
        ) + (
            ()
            if self.ki is None
            else (StateField("integral", (s,)), StateField("r_prev", (s,)))
        )

    def with_params(self, mode=None, Q3=None, u_max=_KEEP, Q_delta=_KEEP) -> IDCCore:
        """A copy with Q3 (from ``mode`` or given), ``u_max``, ``Q_delta`` changed.

        ``u_max=None`` removes the bound and ``Q_delta=None`` the
        input-change penalty; leaving either out keeps it.

        Parameters
        ----------
        mode : {"hce", "cautious", "dual", "probing"}, optional
            Sets Q3 = -Q1, 0, -0.7 Q1 or 0 unless ``Q3`` is given; "probing"
            also turns the probing law on, any other mode turns it off.
        Q3 : array_like, shape (s, s), optional
            Diagonal Q3 of (6), -Q1 <= Q3 <= 0; overrides ``mode``.
        u_max : float or None, optional
            New actuator bound ``|u_i| <= u_max``; None: no bound.
        Q_delta : float or array_like, shape (s, s), or None, optional
            New diagonal input-change weight >= 0; None: none (refused
            where Q2 has a zero element, which only Q_delta kept valid).

        Returns
        -------
        IDCCore
        """
        owner = "DualIDCController (params)"
        changes = {}
        q_delta = self.q_delta
        if Q_delta is not _KEEP:
            q_delta = changes["q_delta"] = check_input_change(Q_delta, self.s, owner)
        if mode is not None:
            q3_for_mode(mode, np.diag(self.q1), owner)  # a known mode
            changes["probing"] = mode == "probing"
        if mode is not None or Q3 is not None or Q_delta is not _KEEP:
            Q1 = np.diag(self.q1)
            if Q3 is None:
                Q3 = np.diag(self.q3) if mode is None else q3_for_mode(mode, Q1, owner)
            _, _, changes["q3"] = validate_weighting(
                Q1, np.diag(self.q2), Q3, self.s, owner, q_delta=q_delta
            )
        if u_max is not _KEEP:
            changes["u_max"] = check_input_bound(u_max, owner)
        return replace(self, **changes)

    def evaluate(self, z, P, x):
        """The estimator's evaluation at (z, P) for regressor x.

        Returns ``(evaluation, P, repaired)``: see the estimator strategy.

        Parameters
        ----------
        z : ndarray, shape (..., N)
            Weight estimate.
        P : ndarray, shape (..., N, N)
            Its covariance.
        x : ndarray, shape (..., s (n + p))
            Regressor.
        """
        return self.estimator.evaluate(z, P, x)

    def correct(self, z, P, evaluation, u_prev, y):
        """Predictive correction with y_k (Sec. III-A, or its EKF analogue).

        Returns ``(z_{k+1|k}, P_{k+1|k}, Correction)``.

        Parameters
        ----------
        z, P : ndarray, shapes (..., N), (..., N, N)
            z_{k|k-1}, P_{k|k-1}.
        evaluation : NamedTuple
            :meth:`evaluate` of (z, P) at the regressor x_{k-1}.
        u_prev : ndarray, shape (..., s)
            Applied input u_{k-1}.
        y : ndarray, shape (..., s)
            Measurement y_k.
        """
        return self.estimator.correct(z, P, evaluation, u_prev, y)

    def law(self, evaluation, y_d, u_prev=None) -> np.ndarray:
        """u_k of (11) (or its linearised analogue), bounded by ``u_max``.

        Parameters
        ----------
        evaluation : NamedTuple
            :meth:`evaluate` of (z_{k+1|k}, P_{k+1|k}) at the regressor x_k.
        y_d : ndarray, shape (..., s)
            Reference y_d,k+1.
        u_prev : ndarray, shape (..., s), optional
            The applied input u_{k-1}, which the input-change penalty
            ``q_delta`` measures u_k from; needed only with it.

        Returns
        -------
        ndarray, shape (..., s)
        """
        terms = self.estimator.law_terms(evaluation, self.q4)
        u = solve_law(terms, y_d, self.q1, self.q2, self.q_delta, u_prev)  # (11)
        return bound_input(u, self.u_max)

    @cached_property
    def lookahead(self):
        """The probing law's :class:`~dualadapt.control.ProbingLookahead`
        (None without the probing law)."""
        return ProbingLookahead(self.probe_horizon) if self.probing else None

    def probing_law(
        self, evaluation, z, P, x, y_d, u_prev, learns, preview=None
    ) -> np.ndarray:
        """u_k of the probing law (:mod:`dualadapt.control.probing`), bounded.

        Parameters
        ----------
        evaluation : NamedTuple
            :meth:`evaluate` of (z, P) at x.
        z, P : ndarray, shapes (..., N), (..., N, N)
            z_{k+1|k} and P_{k+1|k} (or its factor S).
        x : ndarray, shape (..., s (n + p))
            Regressor x_k.
        y_d : ndarray, shape (..., s)
            y_d,k+1.
        u_prev : ndarray, shape (..., s)
            Applied u_{k-1}.
        learns : ndarray of bool, shape (...)
            Whether y_{k+1} will be learnt from; elsewhere the IDC u (the
            cautious u for ``mode="probing"``), or the predictive law's u
            with a ``horizon`` > 2.
        preview : ndarray, shape (..., W, s), optional
            y_d,k+1 ... y_d,k+W for the predictive law (``preview``).

        Returns
        -------
        ndarray, shape (..., s)
        """
        terms = self.estimator.law_terms(evaluation, self.q4)  # Q4 = Q1 + Q3
        tail = None
        if self.horizon > 2:  # composed: the search starts at the predictive u
            u, tail = self.predictor.control(
                self, evaluation, z, x, y_d, u_prev, u_prev, 2, preview
            )
        else:
            u = solve_law(terms, y_d, self.q1, self.q2, self.q_delta, u_prev)  # (11)
            u = bound_input(u, self.u_max)  # the search starts at the IDC u
        if not np.any(learns):
            return u
        spread = terms if self.q4.any() else None  # N_GG, for the probing scale
        if spread is None:  # HCE weighting: N_GG with Q1 for the scale only
            spread = self.estimator.law_terms(evaluation, self.q1)
        y_next = None  # y_d,k+2 for the step after, where the preview has it
        if preview is not None and preview.shape[-2] > 1:
            y_next = preview[..., 1, :]
        probe = self.lookahead.control(
            self, evaluation, terms, spread, z, P, x, y_d, u_prev, u, tail, y_next
        )
        return np.where(np.asarray(learns)[..., None], probe, u)

    @cached_property
    def predictor(self) -> RecedingHorizon:
        """The predictive law's :class:`~dualadapt.control.RecedingHorizon`
        (which checks the horizon and the moves)."""
        return RecedingHorizon(self.horizon, moves=self.moves)

    def predictive_law(self, evaluation, z, x, y_d, u_prev, preview=None):
        """u_k of the predictive law (:mod:`dualadapt.control.predictive`), bounded.

        Parameters
        ----------
        evaluation : NamedTuple
            :meth:`evaluate` of (z, P) at x.
        z : ndarray, shape (..., N)
            z_{k+1|k}.
        x : ndarray, shape (..., s (n + p))
            Regressor x_k.
        y_d : ndarray, shape (..., s)
            y_d,k+1, held over the horizon.
        u_prev : ndarray, shape (..., s)
            Applied u_{k-1}: the warm start, and the Q_Delta penalty's base.
        preview : ndarray, shape (..., W, s), optional
            y_d,k+1 ... y_d,k+W in place of y_d held (``preview``).

        Returns
        -------
        ndarray, shape (..., s)
        """
        return self.predictor.control(
            self, evaluation, z, x, y_d, u_prev, u_prev, preview=preview
        )

    @cached_property
    def q4(self) -> np.ndarray:
        """Diagonal of Q4 = Q1 + Q3, the weight of the caution terms (6)."""
        return self.q1 + self.q3

    def step(
        self,
        z,
        P,
        x_prev,
        u_prev,
        y,
        y_d,
        *,
        correct=True,
        evaluation=None,
        substituted=0,
    ):
        """Advance the controller by one sample.

        A lost y_k follows the package's rule
        (:mod:`dualadapt.control.lost_samples`): x_k holds the model's
        prediction y_{k|k-1} in its place, and no correction runs while the
        regressor it pairs with y_k holds such a prediction.

        Parameters
        ----------
        z, P : ndarray, shapes (..., N), (..., N, N)
            z_{k|k-1}, P_{k|k-1}.
        x_prev : ndarray, shape (..., s (n + p))
            Regressor x_{k-1}.
        u_prev : ndarray, shape (..., s)
            Applied input u_{k-1}.
        y : ndarray, shape (..., s)
            Measurement y_k; NaN or inf marks a lost sample.
        y_d : ndarray, shape (..., s), or (..., H, s) with ``preview``
            Reference y_d,k+1 (with ``preview`` y_d,k+1 ... y_d,k+H).
        correct : bool
            False at k = 0, when there is no earlier input to learn from.
        evaluation : NamedTuple, optional
            ``evaluate(z, P, x_prev)`` if already known (the previous step's
            ``StepResult.evaluation``); recomputed when None.
        substituted : int or ndarray, shape (...)
            How many regressors from x_{k-1} on hold a predicted output
            (the previous step's ``StepResult.substituted``; 0: none).

        Returns
        -------
        StepResult
        """
        info = None
        lost = is_lost(y)
        y_in_x = y
        if correct:
            if evaluation is None:
                evaluation = self.evaluate(z, P, x_prev)[0]
            # no correction that pairs y_k with a predicted sample in x_{k-1}
            y_seen = withhold_from_correction(y, substituted)
            z, P, info = self.correct(z, P, evaluation, u_prev, y_seen)
            if lost.any():  # y_{k|k-1} stands in for a lost y_k in x_k
                y_hat = predicted_output(info, evaluation, u_prev)
                y_in_x = substitute_lost(y, lost, y_hat)
        elif lost.any():  # k = 0: no prediction yet, so the last output
            y_in_x = substitute_lost(
                y, lost, self.layout.regressor.latest_output(x_prev)
            )
        x = self.layout.regressor.shift(x_prev, y_in_x, u_prev)  # x_k
        n = self.layout.regressor.n
        substituted = regressor_holds_substitute(substituted, lost, n)
        evaluation, P, repaired = self.evaluate(z, P, x)
        preview = None
        if self.preview:  # y_d,k+1 ... y_d,k+H: the law's y_d is the first
            y_d = np.asarray(y_d, dtype=float)
            check_reference_window(y_d, self.horizon, self.s, "IDCCore.step")
            preview, y_d = y_d, y_d[..., 0, :]
        if self.probing:  # no probing for a y_{k+1} that is withheld
            learns = np.asarray(substituted) == 0
            u = self.probing_law(evaluation, z, P, x, y_d, u_prev, learns, preview)
        elif self.horizon > 1:
            u = self.predictive_law(evaluation, z, x, y_d, u_prev, preview)
        else:
            u = self.law(evaluation, y_d, u_prev)  # u_prev: the applied u_{k-1}
        return StepResult(u, z, P, x, evaluation, info, lost, repaired, substituted)

    def initial_weights(self, batch: tuple = (), rng=None) -> np.ndarray:
        """z_0 with i.i.d. U(-z0_bound, z0_bound) elements, shape ``(*batch, N)``.

        Parameters
        ----------
        batch : tuple of int
            Batch shape (``()`` or ``(len(rng),)`` for a per-trial ``rng``).
        rng : int, Generator, SeedSequence, None or a sequence of them
            One stream, or a sequence of one stream per trial
            (:func:`~dualadapt.control.policy.draw_per_trial`).

        Returns
        -------
        ndarray, shape ``(*batch, N)``
        """
        return initial_weights(
            None,
            batch,
            rng,
            self.layout.n_weights,
            self.z0_bound,
            "IDCCore",
            self.z0_center,
        )

    def initial_state(self, batch: tuple = (), rng=None, z0=None):
        """State at k = 0: z_0 (drawn from ``rng`` unless given), P_0, zero history.

        Parameters
        ----------
        batch : tuple of int
            Batch shape (implied by ``z0`` or a per-trial ``rng`` if given).
        rng : int, Generator, SeedSequence, None or a sequence of them
            Stream(s) for z_0.
        z0 : array_like, shape ``(*batch, N)``, optional
            Initial weight estimates instead of a draw.

        Returns
        -------
        IDCState or SquareRootIDCState (:attr:`state_type`)
        """
        N, owner = self.layout.n_weights, "DualIDCController.initial_state"
        z0 = initial_weights(z0, batch, rng, N, self.z0_bound, owner, self.z0_center)
        batch = z0.shape[:-1]
        s, dx = self.layout.s, self.layout.regressor.dim
        P0 = self.estimator.initial_covariance(self.P0)  # P_0, or its factor
        P = np.broadcast_to(P0, (*batch, *P0.shape)).copy()
        zeros = np.zeros
        integral = {}
        if self.ki is not None:  # nothing integrated yet; y_d,0 is unknown
            integral = {"integral": zeros((*batch, s)), "r_prev": zeros((*batch, s))}
        return self.state_type(
            z0,
            P,
            zeros((*batch, dx)),
            zeros((*batch, s)),
            0,
            zeros((*batch, 3)),
            zeros(batch),
            **integral,
        )

    def _integrate(self, state, y, y_d) -> dict:
        """The integral fields after step k: the error y_d,k - y_k added.

        Integral action as a shift of the reference: the law tracks
        y_d,k+1 + K_i I_k with I_k = sum_{j=1}^{k} (y_d,j - y_j). With a
        model right but for a constant bias d, y_{k+1} = y_d,k+1 + K_i I_k
        + d, so I_{k+1} = (1 - K_i) I_k - d: for 0 < K_i < 2 it settles at
        -d / K_i, where the error is zero. The error is not integrated
        where y_k was lost, nor while the last applied input sat at the
        bound (conditional integration against wind-up).
        """
        integral = state.integral
        if state.k >= 1:  # y_d,k is known
            error = state.r_prev - y  # y_d,k - y_k
            hold = is_lost(y)
            if self.u_max is not None:
                hold = hold | (np.abs(state.u_prev) >= self.u_max).any(axis=-1)
            integral = integral + np.where(hold[..., None], 0.0, error)
        return {"integral": integral, "r_prev": np.asarray(y_d, dtype=float)}

    def advance(self, state: IDCState, y, y_d):
        """One sample: :meth:`step` on an :class:`IDCState`.

        Parameters
        ----------
        state : IDCState or SquareRootIDCState
            The state at step k (its P must be positive definite at k = 0).
        y : ndarray, shape (..., s)
            Measurement y_k; NaN or inf marks a lost sample.
        y_d : ndarray, shape (..., s), or (..., H, s) with ``preview``
            Reference y_d,k+1 (with ``preview`` y_d,k+1 ... y_d,k+H).

        Returns
        -------
        u : ndarray, shape (..., s)
        state : IDCState or SquareRootIDCState
        diagnostics : Diagnostics
        """
        P = state[1]  # P, or its factor S (SquareRootIDCState.S)
        if state.k == 0:
            check_initial_covariance(self.estimator.covariance(P), "DualIDCController")
        y_d = np.asarray(y_d, dtype=float)
        if self.preview:
            check_reference_window(y_d, self.horizon, self.s, "IDCCore.advance")
        target, integral = y_d, {}
        if self.ki is not None:
            first = y_d[..., 0, :] if self.preview else y_d  # y_d,k+1
            integral = self._integrate(state, y, first)
            shift = self.ki * integral["integral"]  # the shifted y_d,k+1 (.. k+H)
            target = y_d + (shift[..., None, :] if self.preview else shift)
        res = self.step(
            state.z,
            P,
            state.x_prev,
            state.u_prev,
            y,
            target,
            correct=state.k >= 1,
            evaluation=state.evaluation,
            substituted=state.substituted,
        )
        counts = state.counts
        skipped = None if res.correction is None else res.correction.skipped
        # most steps lose, skip and repair nothing: then the counts stay as
        # they were (a copy and three casting additions saved)
        if (
            res.lost.any()
            or res.repaired.any()
            or (skipped is not None and skipped.any())
        ):
            counts = counts.copy()
            counts[..., 0] += res.lost
            if skipped is not None:
                counts[..., 1] += skipped
            counts[..., 2] += res.repaired
        new = self.state_type(
            res.z,
            res.P,
            res.x,
            res.u,
            state.k + 1,
            counts,
            res.substituted,
            res.evaluation,
            **integral,
        )
        innovation = None if res.correction is None else res.correction.innovation
        trace_P = self.estimator.covariance(res.P).trace(axis1=-2, axis2=-1)
        return res.u, new, Diagnostics(trace_P, innovation)


#: The methods an approximator object must have (the MLP's protocol).
APPROXIMATOR_PROTOCOL = (
    "n_weights",
    "regressor",
    "evaluate",
    "evaluate_spread",
    "jacobians",
    "summary",
)


def _approximator(approximator, s, n, p, hidden_f, hidden_g, owner):
    """The function estimator named or given by ``approximator``."""
    if isinstance(approximator, str):
        if approximator == "mlp":
            return NetworkLayout(s, n, p, hidden_f, hidden_g)
        if approximator == "rbf":
            return rbf_approximator(s, n, p)
        if approximator == "arx-mlp":
            return linear_residual_approximator(s, n, p, hidden_f, hidden_g)
        raise parameter_error(
            "approximator",
            owner,
            "be 'mlp', 'rbf', 'arx-mlp' or an approximator",
            approximator,
        )
    missing = [a for a in APPROXIMATOR_PROTOCOL if not hasattr(approximator, a)]
    if missing:
        raise parameter_error(
            "approximator",
            owner,
            f"have the approximator protocol (missing {missing})",
            approximator,
            TypeError,
        )
    if (
        approximator.regressor.s,
        approximator.regressor.n,
        approximator.regressor.p,
    ) != (
        s,
        n,
        p,
    ):
        raise parameter_error(
            "approximator",
            owner,
            f"be built for s = {s}, n = {n}, p = {p}",
            approximator.regressor,
        )
    return approximator


def _initial_covariance(P0, layout, owner):
    """P0 checked: as given, or c I for a scalar c (default preset.P0), or
    c diag(prior_variance) where the approximator declares its weights'
    relative prior variances."""
    N = layout.n_weights
    scalar = P0 is None or np.ndim(P0) == 0
    P0 = check_covariance(preset.P0 * np.eye(N) if P0 is None else P0, N, "P0", owner)
    prior = getattr(layout, "prior_variance", None)
    if scalar and prior is not None:
        P0 = P0 * prior[:, None]  # c I -> c diag(prior_variance)
    return P0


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
    estimator : {"ukf", "ekf", "srukf"}
        Weight estimator: the UKF of Section III-A, the EKF comparison of
        Table I (with the linearised IDC law), or the square-root UKF (the
        state keeps S, P = S S', in place of P; labels ``S[i,j]``).
    mode : {"hce", "cautious", "dual", "probing"}
        Sets Q3 = -Q1, 0 or -0.7 Q1 unless ``Q3`` is given. "probing" (ours,
        not the paper's) is the probing dual law of
        :mod:`dualadapt.control.probing`: u_k minimises the cautious cost of
        y_{k+1} plus the value of what y_{k+1} will teach over
        ``probe_horizon`` steps; it excites the plant where the estimate is
        too uncertain to control it (Q3 = 0 underneath).
    probe_horizon : int
        H of the probing law (default 1): what the next measurement teaches
        counts for H steps; larger H probes more. Used with
        ``mode="probing"``.
    horizon : int
        Prediction horizon (ours, not the paper's; default 1, the one-step
        law (11)). With H > 1, u_k minimises the expected cost (14) summed
        over y_{k+1} ... y_{k+H}, the input held and the learnt model
        rolled forward (:mod:`dualadapt.control.predictive`); the mode's Q3
        weighs the predicted spread as in (6). For plants where u_k barely
        shows in y_{k+1}: sampled mechanical plants, non-minimum-phase
        plants (:func:`~dualadapt.study.check_one_step_gain` tells).
    moves : int
        Free inputs along the horizon, 1 .. ``horizon`` (ours; default 1,
        the input held): the predictive law also chooses u_{k+1}, ...,
        each of M held over its block of about H / M samples, Q2 weighing
        each and Q_delta each change (:mod:`dualadapt.control.predictive`);
        u_k alone is applied. With ``mode="probing"`` the predictive law
        runs only for H > 2 (the probing law is the same at H = 1 and 2),
        and so do the moves and the preview.
    preview : bool
        The predictive law reads the reference's next ``horizon`` samples
        (ours; default False: y_d,k+1 held over the horizon). Natively
        only: :meth:`IDCCore.advance` and
        :meth:`~dualadapt.OnlineController.step` take them as an array of
        shape (H, s), :func:`~dualadapt.run_closed_loop` (and so every
        study) from the reference array. The python-control system's
        inputs ``r[i]`` carry y_d,k+1 alone, and it refuses to run.
    Q1, Q2, Q3 : float or array_like, shape (s, s), optional
        Diagonal weighting matrices of (6); defaults Q1 = I, Q2 = 0.01 I. A
        real number c stands for c I, here and for R, Q_rho and P0.
    Q_delta : float or array_like, shape (s, s), optional
        Diagonal weight >= 0 of the input change: the law minimises (6)
        plus (u_k - u_{k-1})' Q_delta (u_k - u_{k-1}), u_{k-1} the applied
        input (ours, not the paper's; :func:`~dualadapt.idc_solve` derives
        the law). Q2 may then be 0 where Q_delta is positive, which removes
        the steady tracking offset that Q2 causes. Default None (or 0): no
        such term, the law (11) exactly.
    Ki : float or array_like, shape (s, s), optional
        Diagonal integral gain >= 0 (ours, not the paper's): the law tracks
        y_d,k+1 + Ki sum_{j<=k} (y_d,j - y_j) instead of y_d,k+1, which
        removes a steady offset that a biased model or Q2 leaves
        (:meth:`IDCCore.advance`; 0 < Ki_ii < 2, e.g. 0.1 to 0.5 on a
        noisy plant). Not integrated while y_k is lost or the last input
        sat at ``u_max``. Default None: no integral action and no integral
        in the state.
    R : float or array_like, shape (s, s), optional
        Output-noise covariance R_eps (default 0.0015 I).
    Q_rho : float or array_like, shape (N, N), optional
        Weight process-noise covariance (default 1e-8 I).
    P0 : float or array_like, shape (N, N), optional
        Initial weight covariance (default I). A real number c stands for
        c I, or for c diag(prior_variance) with an approximator that
        declares its weights' relative prior variances (``"arx-mlp"``:
        the MLP weights get :data:`~dualadapt.model.RESIDUAL_PRIOR`
        of the ARX weights' variance).
    alpha, beta : float
        UT parameters.
    kappa : float, optional
        UT secondary scaling (default 3 - N).
    u_max : float, optional
        Actuator bound: the law's output is clipped to ``|u_i| <= u_max`` and
        the estimator learns from the clipped input. Default: no bound.
    valid_input : bool
        Add an input ``valid``: 1 when y_k is good, 0 when the sample was
        lost (inside ``ct.interconnect`` a NaN cannot mark it: the
        fixed-point search never settles on NaN). On a lost sample the
        correction is skipped (z_hat keeps its prediction, P grows by
        Q_rho), the model's prediction y_{k|k-1} stands in for y_k in the
        regressor, no correction runs while the regressor holds it (n
        samples), and ``n_lost`` counts the loss
        (:mod:`dualadapt.control.lost_samples`). Natively, NaN or inf in
        y_k means the same.
    dt : float
        Sampling period (s).
    name : str, optional
        System name for ``ct.interconnect``; python-control's generated
        ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` (and ``valid``) and ``u[i]``.
    z0_bound : float
        z_0 elements are drawn i.i.d. z0_center + U(-z0_bound, z0_bound) by
        :meth:`initial_state` (default 0.2; 0 gives z_0 = z0_center).
    z0_center : float
        The weights' prior mean (default 0, the paper).
    approximator : {"mlp", "rbf", "arx-mlp"} or approximator object
        The function estimators: the paper's sigmoid MLPs (2), (3) with
        ``hidden_f``, ``hidden_g`` units; Gaussian RBFs with the defaults of
        :func:`~dualadapt.model.basis.rbf_approximator`; the MLPs plus an
        affine ARX part in the same weight vector
        (:func:`~dualadapt.model.composite.linear_residual_approximator`),
        which learns a near-linear plant as fast as RLS; or any object with
        the approximator protocol (``n_weights``, ``regressor``, ``s``,
        ``evaluate``, ``evaluate_spread``, ``jacobians``, ``summary``), e.g. a
        :class:`~dualadapt.model.basis.BasisApproximator` for the same s, n, p.
    f0, G0 : callable, optional
        A nominal model (:class:`~dualadapt.model.nominal.NominalModel`):
        the controller's model of (1) becomes f0 + f~ + (G0 + G~) u, and the
        networks learn only the residual. ``f0(x) -> (..., s)``,
        ``G0(x) -> (..., s, s)`` for regressors of shape (..., s (n + p)),
        broadcasting over leading axes; None (default) is zero, the paper.
    scales : SignalScales, optional
        Centres and scales of the outputs and inputs
        (:class:`~dualadapt.model.scaled.SignalScales`; ours, not the
        paper's): the approximator then sees the normalised regressor and
        its f~, G~ are mapped back to the plant's units
        (:class:`~dualadapt.model.scaled.ScaledApproximator`), so P0,
        Q_rho and ``z0_bound`` are relative to the plant's scales. None
        (default): the plant's signals as they are, the paper.
        :meth:`dualadapt.Scenario.for_problem` derives them from a problem
        (:func:`~dualadapt.study.problem_scales`).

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
    Start it from :meth:`initial_state`: a zero state (python-control's
    default ``X0``) has P = 0 and is refused at the first step.

    python-control ``params`` at simulation time: ``mode`` (``"probing"``
    among them), ``Q3``, ``u_max`` and ``Q_delta`` (``ct.input_output_response(...,
    params={"mode": "hce"})``).

    python-control evaluates output functions several times per step (its
    fixed-point search over the interconnection); results are memoised per
    (state, input, params), so each step's estimator update runs once.

    Examples
    --------
    >>> import control as ct, numpy as np, dualadapt as da
    >>> plant = da.paper_plant()
    >>> ctrl = da.DualIDCController(2, 1, 0, mode="dual", dt=0.02, name="ctrl")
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
        hidden_f: int = preset.HIDDEN_F,
        hidden_g: int = preset.HIDDEN_G,
        estimator: str = "ukf",
        mode: str = "dual",
        probe_horizon: int = DEFAULT_PROBE_HORIZON,
        horizon: int = 1,
        moves: int = 1,
        preview: bool = False,
        Q1=None,
        Q2=None,
        Q3=None,
        Q_delta=None,
        Ki=None,
        R=None,
        Q_rho=None,
        P0=None,
        alpha: float = preset.ALPHA,
        beta: float = preset.BETA,
        kappa: float | None = None,
        u_max: float | None = None,
        valid_input: bool = False,
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
        z0_bound: float = preset.Z0_BOUND,
        f0=None,
        G0=None,
        approximator="mlp",
        z0_center: float = 0.0,
        scales=None,
    ):
        owner = "DualIDCController"
        self.layout = _approximator(approximator, s, n, p, hidden_f, hidden_g, owner)
        if scales is not None:
            if not isinstance(scales, SignalScales):
                raise parameter_error(
                    "scales", owner, "be a SignalScales or None", scales, TypeError
                )
            self.layout = ScaledApproximator(self.layout, scales)
        N = self.layout.n_weights
        if not isinstance(estimator, str) or estimator not in ESTIMATORS:
            raise parameter_error(
                "estimator", owner, f"be one of {list(ESTIMATORS)}", estimator
            )
        Q1 = preset.Q1 * np.eye(s) if Q1 is None else Q1
        Q1 = check_diagonal(Q1, s, "Q1", owner)
        Q3m = q3_for_mode(mode, Q1, owner)
        probe_horizon = check_probe_horizon(probe_horizon, owner)
        horizon = check_horizon(horizon, owner)
        moves = check_moves(moves, horizon, owner)
        preview = check_flag(preview, "preview", owner)
        self.mode = mode
        Q2 = preset.Q2 * np.eye(s) if Q2 is None else Q2
        Q3 = Q3m if Q3 is None else Q3
        q_delta = check_input_change(Q_delta, s, owner)
        ki = check_integral_gain(Ki, s, owner)
        q1, q2, q3 = validate_weighting(Q1, Q2, Q3, s, owner, q_delta=q_delta)
        R = check_covariance(preset.R * np.eye(s) if R is None else R, s, "R", owner)
        Q_rho = preset.Q_RHO * np.eye(N) if Q_rho is None else Q_rho
        Q_rho = check_covariance(Q_rho, N, "Q_rho", owner, definite=False)
        if not np.any(Q_rho - np.diag(np.diag(Q_rho))):
            Q_rho = np.diag(Q_rho).copy()  # diagonal: add it to diag(P) only
        self.P0 = _initial_covariance(P0, self.layout, owner)
        u_max = check_input_bound(u_max, owner)
        z0_bound = check_nonnegative_real(z0_bound, "z0_bound", owner)
        z0_center = float(check_matrix(z0_center, (), "z0_center", owner))
        weights = UTWeights.create(N, alpha, beta, kappa, owner)
        nominal = None
        if f0 is not None or G0 is not None:
            nominal = NominalModel(f0, G0, s, self.layout.regressor.dim, owner)
        strategy = ESTIMATORS[estimator](self.layout, weights, R, Q_rho, nominal)
        self.core = IDCCore(
            self.layout,
            strategy,
            q1,
            q2,
            q3,
            self.P0,
            float(z0_bound),
            u_max,
            z0_center,
            q_delta,
            ki,
            mode == "probing",
            probe_horizon,
            horizon,
            moves,
            preview,
        )
        super().__init__(
            self.core,
            dt=dt,
            name=name,
            inputs=inputs,
            outputs=outputs,
            valid_input=valid_input,
            owner=owner,
        )

    def summary(self) -> list[str]:
        """Sizes, estimator, mode and weights in short form.

        Returns
        -------
        list of str
        """
        core, lay = self.core, self.layout
        reg, est = lay.regressor, core.estimator
        mode = core.mode or "custom Q3"
        if core.probing:
            mode = f"probing (H = {core.probe_horizon})"
        if core.horizon > 1:
            mode = f"{mode}, predictive over {core.horizon} samples"
            if core.moves > 1:
                mode = f"{mode} with {core.moves} moves"
            if core.preview:
                mode = f"{mode}, reference seen ahead"
        q_delta = core.q_delta
        return [
            f"s = {lay.s}, n = {reg.n}, p = {reg.p}, {lay.summary()}",
            f"estimator {est.name}, mode {mode}: Q1 = {short_form(core.q1)}, "
            f"Q2 = {short_form(core.q2)}, Q3 = {short_form(core.q3)}"
            + ("" if q_delta is None else f", Q_delta = {short_form(q_delta)}"),
            f"R = {short_form(est.R)}, Q_rho = {short_form(est.Q_rho)}, "
            f"P0 = {short_form(core.P0)}, u_max = {short_form(core.u_max)}",
        ] + (
            ["nominal model f0, G0 (the networks learn the residual)"]
            if est.nominal is not None
            else []
        )

    @staticmethod
    def n_weights_for(s, n, p, hidden_f=preset.HIDDEN_F, hidden_g=preset.HIDDEN_G):
        """N of Definition 3 for these sizes (65 for the paper preset)."""
        return NetworkLayout(s, n, p, hidden_f, hidden_g).n_weights

    def initial_weights(self, rng=None) -> np.ndarray:
        """Draw z_0 with i.i.d. U(-z0_bound, z0_bound) elements (paper preset).

        Parameters
        ----------
        rng : int, numpy.random.Generator or None

        Returns
        -------
        ndarray, shape (N,)
        """
        return self.core.initial_weights((), rng)
