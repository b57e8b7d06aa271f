"""Classical certainty-equivalence adaptive control: RLS on an ARX model.

The plant is modelled as y_k = Theta' [x_{k-1}; u_{k-1}; 1] + e_k, Theta is
estimated by recursive least squares (:mod:`dualadapt.estimation.rls`) and
u_k is the one-step-ahead certainty-equivalence law: what the neural dual
controller is measured against.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ... import preset
from ..._validation import (
    check_covariance,
    check_matrix,
    dimension_error,
    short_form,
)
from ...estimation.rls import RLSFilter, arx_regressor, arx_split, rls_correct
from ...model.affine import RegressorLayout
from ..idc import ce_weighting, check_input_change, idc_solve
from ..lost_samples import (
    is_lost,
    regressor_holds_substitute,
    substitute_lost,
    withhold_from_correction,
)
from ..policy import (
    Diagnostics,
    PolicyIOSystem,
    StateField,
    bound_input,
    check_initial_covariance,
    check_input_bound,
    with_input_bound,
)

__all__ = ["RLS_PRESET", "RLSCEController", "RLSCEPolicy", "RLSState", "rls_ce_law"]

#: Defaults of :class:`RLSCEController`: P0 = I (the neural controller's
#: prior scale; B_0 = I is O(1) off the paper plant's G) and a random walk
#: Q_theta = 1e-2 I that lets the linear model follow the nonlinear
#: plant's moving operating point (see the class Notes for the measurement).
RLS_PRESET = {"P0": 1.0, "Q_theta": 1e-2}


def rls_ce_law(theta, x, y_d, q1, q2, q_delta=None, u_prev=None) -> np.ndarray:
    """Certainty-equivalence one-step-ahead law on the ARX estimate.

    u_k = argmin (y_hat - y_d)' Q1 (y_hat - y_d) + u' Q2 u with
    y_hat = A x_k + B u + c: (11) with N_GG = 0, kappa_Gf = 0,
    f_hat = A x_k + c and G_hat = B; with Q_Delta, plus
    (u - u_{k-1})' Q_Delta (u - u_{k-1}) (:func:`~dualadapt.idc_solve`).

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
    q_delta : ndarray, shape (s,), optional
        Diagonal of the input-change weight Q_Delta; None or 0: none.
    u_prev : ndarray, shape (..., s), optional
        The applied input u_{k-1}; needed with a nonzero ``q_delta``.

    Returns
    -------
    ndarray, shape (..., s)
    """
    s = np.shape(y_d)[-1]
    A, B, c = arx_split(theta, s, x.shape[-1])
    f_hat = (A @ x[..., :, None])[..., 0] + c  # the part of y_hat not times u_k
    return idc_solve(f_hat, B, y_d, q1, q2, q_delta=q_delta, u_prev=u_prev)  # (11)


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
    substituted : ndarray, shape (...)
        How many regressors from x_{k-1} on hold a predicted output in place
        of a lost one; no correction runs until it is 0
        (:mod:`dualadapt.control.lost_samples`).
    """

    theta: np.ndarray
    P: np.ndarray
    x_prev: np.ndarray
    u_prev: np.ndarray
    k: int
    substituted: np.ndarray


@dataclass(frozen=True, eq=False)
class RLSCEPolicy:
    """One step of the RLS certainty-equivalence controller, batched (a policy).

    Step k: if k >= 1, correct (theta, P) with y_k and
    phi_{k-1} = [x_{k-1}; u_{k-1}; 1] (:func:`rls_correct`); form x_k; then
    u_k by :func:`rls_ce_law` with y_d,k+1, bounded by ``u_max``. The same
    timing as :class:`dualadapt.IDCCore`, and the same rule for a lost
    sample (:mod:`dualadapt.control.lost_samples`): the prediction
    y_{k|k-1} = Theta' phi_{k-1} stands in for a lost y_k in x_k, and no
    correction runs while phi_{k-1} holds such a prediction (there
    theta_{k+1|k} = theta_{k|k-1}, P_{k+1|k} = P_{k|k-1} + Q_theta).

    Parameters
    ----------
    regressor : RegressorLayout
    q1, q2 : ndarray, shape (s,)
    R : ndarray, shape (s, s)
    Q_theta, P0 : ndarray, shape (s d, s d)
    theta0 : ndarray, shape (s d,)
    u_max : float or None
    q_delta : ndarray, shape (s,), or None
        Diagonal of the input-change weight Q_Delta (None: none).
    """

    regressor: RegressorLayout
    q1: np.ndarray
    q2: np.ndarray
    R: np.ndarray
    Q_theta: np.ndarray
    P0: np.ndarray
    theta0: np.ndarray
    u_max: float | None = None
    q_delta: np.ndarray | None = None

    state_type = RLSState
    param_names = ("u_max",)

    @property
    def s(self) -> int:
        """Number of plant inputs and outputs."""
        return self.regressor.s

    @property
    def state_fields(self) -> tuple:
        """The packed state: theta, P, x_{k-1}, u_{k-1}, k and the regressors
        still to come that hold a substituted output."""
        nd, dx = self.theta0.shape[0], self.regressor.dim
        return (
            StateField("theta", (nd,)),
            StateField("P", (nd, nd)),
            StateField("x_prev", (dx,), label="x"),
            StateField("u_prev", (self.s,)),
            StateField("k", (), integer=True),
            StateField("substituted", ()),
        )

    def with_params(self, u_max=None) -> RLSCEPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound ``|u_i| <= u_max``, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        RLSCEPolicy
        """
        return with_input_bound(self, u_max, "RLSCEController")

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> RLSState:
        """theta_0 (``z0`` if given, shape ``(*batch, s d)``), P_0 and zero history.

        ``rng`` is unused: the controller draws nothing.

        Parameters
        ----------
        batch : tuple of int
            Batch shape, the leading axes of the state's arrays (implied by
            ``z0`` if given).
        rng : object, optional
            Accepted for the policy protocol; unused.
        z0 : array_like, shape ``(*batch, s d)``, optional
            Initial parameters theta_0 instead of the policy's ``theta0``.

        Returns
        -------
        RLSState
            theta_0 and P_0 = ``P0`` for every trial (copies), zero
            regressor and input history, k = 0 and no substituted output.

        Raises
        ------
        ct.ControlDimension
            If the last axis of ``z0`` is not s d, or its leading axes differ
            from a non-empty ``batch``.
        """
        theta = self.theta0 if z0 is None else np.asarray(z0, dtype=float)
        nd = self.theta0.shape[0]
        if theta.shape[-1:] != (nd,) or (
            z0 is not None and batch and theta.shape[:-1] != tuple(batch)
        ):
            raise dimension_error(
                "z0", "RLSCEController.initial_state", (*batch, nd), theta.shape
            )
        batch = tuple(batch) if z0 is None else theta.shape[:-1]
        s, dx = self.regressor.s, self.regressor.dim
        theta = np.broadcast_to(theta, (*batch, nd)).copy()
        P = np.broadcast_to(self.P0, (*batch, *self.P0.shape)).copy()
        zeros = np.zeros
        return RLSState(
            theta, P, zeros((*batch, dx)), zeros((*batch, s)), 0, zeros(batch)
        )

    def advance(self, state: RLSState, y, y_d):
        """One sample.

        Parameters
        ----------
        state : RLSState
        y : ndarray, shape (..., s)
            y_k; NaN or inf marks a lost sample.
        y_d : ndarray, shape (..., s)
            y_d,k+1.

        Returns
        -------
        u : ndarray, shape (..., s)
        state : RLSState
        diagnostics : Diagnostics
            tr P_{k+1|k} and i_k (None at k = 0; zero where the correction
            was skipped, as :func:`dualadapt.predictive_update` gives it).
        """
        theta, P, innovation = state.theta, state.P, None
        y = np.asarray(y, float)
        lost = is_lost(y)
        y_in_x = y
        if state.k == 0:
            check_initial_covariance(P, "RLSCEController")
            if lost.any():  # no prediction yet: the last output (zero history)
                y_in_x = substitute_lost(
                    y, lost, self.regressor.latest_output(state.x_prev)
                )
        else:
            phi = arx_regressor(state.x_prev, state.u_prev)  # phi_{k-1}
            # no correction pairs y_k with a predicted sample in phi_{k-1}: a
            # NaN makes rls_correct skip it (theta kept, P + Q_theta)
            y_seen = withhold_from_correction(y, state.substituted)
            theta, P, info = rls_correct(theta, P, phi, y_seen, self.R, self.Q_theta)
            innovation = info.innovation
            # y_{k|k-1} = Theta' phi_{k-1} stands in for a lost y_k in x_k
            y_in_x = substitute_lost(y, lost, info.y_hat)
        x = self.regressor.shift(state.x_prev, y_in_x, state.u_prev)  # x_k
        substituted = regressor_holds_substitute(
            state.substituted, lost, self.regressor.n
        )
        u = rls_ce_law(theta, x, y_d, self.q1, self.q2, self.q_delta, state.u_prev)
        u = bound_input(u, self.u_max)
        new = RLSState(theta, P, x, u, state.k + 1, substituted)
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
    Q1, Q2 : float or array_like, shape (s, s), optional
        Diagonal weights of the cost; defaults Q1 = I, Q2 = 0.01 I (as for
        :class:`DualIDCController`). A real number c stands for c I, here
        and for P0, Q_theta and R.
    Q_delta : float or array_like, shape (s, s), optional
        Diagonal weight >= 0 of the input change, (u_k - u_{k-1})' Q_delta
        (u_k - u_{k-1}) added to the cost (ours; :func:`~dualadapt.idc_solve`).
        Q2 may be 0 where it is positive. Default None: no such term.
    P0 : float or array_like, shape (s d, s d), optional
        Initial parameter covariance, d = s (n + p) + s + 1 (default I).
    Q_theta : float or array_like, shape (s d, s d), optional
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
    R : float or array_like, shape (s, s), optional
        Output-noise covariance (default 0.0015 I).
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max``; the estimator learns from the
        clipped input. Default: no bound.
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    Inputs ``y[i]`` (y_k) and ``r[i]`` (y_d,k+1), outputs ``u[i]``, as for
    :class:`DualIDCController`. The state is
    ``[theta (s d), P (s d * s d, row-major), x (s (n + p)), u_prev (s), k,
    substituted]``.
    Steps are memoised per (state, input), so the estimator update runs
    once per step inside ``ct.interconnect``. Start it from
    :meth:`initial_state`: a zero state has P = 0 and is refused.
    python-control ``params`` at simulation time: ``u_max``.

    A lost y_k (NaN or inf; in ``ct.interconnect`` the ``valid`` input of
    ``PolicyIOSystem(ctrl.policy, dt=dt, valid_input=True)``) follows the
    package's rule (:mod:`dualadapt.control.lost_samples`): the ARX
    prediction y_{k|k-1} = Theta' phi_{k-1} (at k = 0 the zero history's
    last output) stands in for y_k in x_k, so the law acts on where the
    model expects the plant to be; the correction with y_k is skipped, and
    so are the n corrections after it, whose phi_{j-1} still holds the
    prediction (``substituted`` counts them down). A skipped correction is
    the Kalman filter's step without a measurement: theta kept, P grown by
    Q_theta.

    The defaults were chosen on the paper scenario (seed 1, not the seed 0
    of the reported tables), before the tuning script of docs/baselines.md
    existed: a random walk Q_theta lets the local ARX model follow the
    operating point of a nonlinear plant, and a vague prior (large P0)
    hurts, since early estimates from few samples are wild and the CE law
    trusts them. The costs of the default row are in docs/benchmarks.md.

    Examples
    --------
    >>> import dualadapt as da
    >>> ctrl = da.RLSCEController(2, u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels, ctrl.nstates
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'], 116)
    """

    def __init__(
        self,
        s: int,
        n: int = 1,
        p: int = 0,
        *,
        Q1=None,
        Q2=None,
        Q_delta=None,
        P0=None,
        Q_theta=None,
        theta0=None,
        R=None,
        u_max: float | None = None,
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
    ):
        owner = "RLSCEController"
        self.regressor = RegressorLayout(s, n, p)
        dx = self.regressor.dim
        d = dx + s + 1
        self.n_params = nd = s * d
        q_delta = check_input_change(Q_delta, s, owner)
        q1, q2 = ce_weighting(Q1, Q2, s, owner, q_delta=q_delta)
        R = preset.R * np.eye(s) if R is None else R
        R = check_covariance(R, s, "R", owner)
        P0 = check_covariance(
            RLS_PRESET["P0"] * np.eye(nd) if P0 is None else P0, nd, "P0", owner
        )
        Q_theta = RLS_PRESET["Q_theta"] * np.eye(nd) if Q_theta is None else Q_theta
        Q_theta = check_covariance(Q_theta, nd, "Q_theta", owner, definite=False)
        if theta0 is None:
            theta0 = np.zeros((s, d))
            theta0[:, dx : dx + s] = np.eye(s)  # B_0 = I
        theta0 = check_matrix(np.ravel(theta0), (nd,), "theta0", owner)
        u_max = check_input_bound(u_max, owner)
        super().__init__(
            RLSCEPolicy(self.regressor, q1, q2, R, Q_theta, P0, theta0, u_max, q_delta),
            dt=dt,
            name=name,
            inputs=inputs,
            outputs=outputs,
            owner=owner,
        )

    def summary(self) -> list[str]:
        """Sizes and the RLS prior in short form.

        Returns
        -------
        list of str
        """
        pol, reg = self.policy, self.regressor
        return [
            f"s = {reg.s}, n = {reg.n}, p = {reg.p}, parameters {self.n_params} "
            f"(ARX [x; u; 1] per output)",
            f"Q1 = {short_form(pol.q1)}, Q2 = {short_form(pol.q2)}, "
            + ("" if pol.q_delta is None else f"Q_delta = {short_form(pol.q_delta)}, ")
            + f"R = {short_form(pol.R)}, P0 = {short_form(pol.P0)}, "
            f"Q_theta = {short_form(pol.Q_theta)}, u_max = {short_form(pol.u_max)}",
        ]

    def estimator(self) -> RLSFilter:
        """A fresh :class:`RLSFilter` (filterpy) with this controller's prior."""
        pol, s = self.policy, self.regressor.s
        return RLSFilter(
            s, self.n_params // s, x=pol.theta0, P=pol.P0, R=pol.R, Q=pol.Q_theta
        )
