"""Neural certainty-equivalence control with a normalised-gradient weight update.

The same networks f~ (2) and G~ (3) as the dual controller, and the same
law (11) in its certainty-equivalence form, but the weights z are trained
by normalised gradient descent on the one-step prediction error instead of
a Kalman filter: no covariance, no caution, no probing. It is the classical
indirect neuro-adaptive controller of the kind of Chen and Khalil (IEEE
TAC 40(5), 1995), the rung between RLS-CE (a linear model) and the UKF dual
controller (the same model with its uncertainty).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ... import preset
from ..._validation import (
    check_positive_real,
    short_form,
)
from ...model.networks import NetworkLayout
from ..idc import ce_weighting, check_input_change, idc_solve
from ..lost_samples import (
    correction_allowed,
    is_lost,
    regressor_holds_substitute,
    substitute_lost,
)
from ..policy import (
    Diagnostics,
    PolicyIOSystem,
    StateField,
    bound_input,
    check_input_bound,
    initial_weights,
    with_input_bound,
)

__all__ = [
    "NNGD_PRESET",
    "NNGDCEController",
    "NNGDCEPolicy",
    "NNGDState",
    "normalised_gradient_step",
    "prediction_jacobian",
]

#: Defaults of :class:`NNGDCEController` (see its Notes for the reasons).
NNGD_PRESET = {"eta": 1.0, "mu": 1.0}


def prediction_jacobian(A, C, u) -> np.ndarray:
    """H = d(f~ + G~ u)/dz = A + sum_j u_j C_j, the prediction's Jacobian.

    Parameters
    ----------
    A : ndarray, shape (..., s, N)
        df~/dz (:meth:`NetworkLayout.jacobians`).
    C : ndarray, shape (..., s, s, N)
        dG~/dz, ``C[..., :, j, :]`` = C_j.
    u : ndarray, shape (..., s)
        The input the prediction is made for (u_{k-1}).

    Returns
    -------
    ndarray, shape (..., s, N)
    """
    return A + np.einsum("...ijn,...j->...in", C, u)


def normalised_gradient_step(z, H, e, eta, mu) -> np.ndarray:
    """z + eta H' e / (mu + ||H||_F^2), the normalised gradient step.

    Parameters
    ----------
    z : ndarray, shape (..., N)
        Weights before the step.
    H : ndarray, shape (..., s, N)
        Jacobian of the prediction with respect to z
        (:func:`prediction_jacobian`).
    e : ndarray, shape (..., s)
        Prediction error y_k - y_hat_k.
    eta : float
        Step size, 0 < eta < 2.
    mu : float
        Normalisation constant, mu > 0.

    Returns
    -------
    ndarray, shape (..., N)

    Examples
    --------
    >>> import numpy as np
    >>> normalised_gradient_step(np.zeros(2), np.array([[1.0, 1.0]]),
    ...                          np.array([3.0]), 1.0, 1.0)
    array([1., 1.])
    """
    grad = np.einsum("...in,...i->...n", H, e)  # H' e: minus the gradient of |e|^2/2
    norm2 = np.sum(H * H, axis=(-2, -1))  # ||H||_F^2 = tr(H H')
    return z + (eta / (mu + norm2))[..., None] * grad


class NNGDState(NamedTuple):
    """State of :class:`NNGDCEPolicy` between samples (batched).

    Attributes
    ----------
    z : ndarray, shape (..., N)
        The weights z_{k-1} (after the step that used y_{k-1}).
    x_prev : ndarray, shape (..., s (n + p))
        Regressor x_{k-1}.
    u_prev : ndarray, shape (..., s)
        Applied input u_{k-1}.
    k : int
        Samples taken so far.
    counts : ndarray, shape (..., 1)
        Lost samples so far.
    substituted : ndarray, shape (...)
        How many regressors from x_{k-1} on hold a predicted output in place
        of a lost one; no gradient step runs until it is 0
        (:mod:`dualadapt.control.lost_samples`).
    evaluation : tuple or None
        ``layout.jacobians(z, x_prev)`` if known (not packed into the I/O
        system's state vector: a cache).
    """

    z: np.ndarray
    x_prev: np.ndarray
    u_prev: np.ndarray
    k: int
    counts: np.ndarray
    substituted: np.ndarray
    evaluation: tuple | None = None


@dataclass(frozen=True, eq=False)
class NNGDCEPolicy:
    """One step of the NN-GD-CE controller, batched (a policy).

    Step k: if k >= 1, the prediction error e_k = y_k - (f~(x_{k-1}; z) +
    G~(x_{k-1}; z) u_{k-1}) and one normalised gradient step on z; form
    x_k; then u_k = (11) in its certainty-equivalence form with f~(x_k; z),
    G~(x_k; z) and y_d,k+1, bounded by ``u_max``. The timing of
    :class:`dualadapt.IDCCore`. A lost y_k (NaN or inf) follows
    :mod:`dualadapt.control.lost_samples`: the prediction y_hat_k stands in
    for it in x_k, and no gradient step runs at k nor while x_{k-1} holds
    that prediction.

    Parameters
    ----------
    layout : NetworkLayout
    eta, mu : float
    q1, q2 : ndarray, shape (s,)
    z0_bound : float
    u_max : float or None
    q_delta : ndarray, shape (s,), or None
        Diagonal of the input-change weight Q_Delta (None: none).
    """

    layout: NetworkLayout
    eta: float
    mu: float
    q1: np.ndarray
    q2: np.ndarray
    z0_bound: float = preset.Z0_BOUND
    u_max: float | None = None
    q_delta: np.ndarray | None = None

    state_type = NNGDState
    param_names = ("u_max",)

    @property
    def s(self) -> int:
        """Number of plant inputs and outputs."""
        return self.layout.s

    @property
    def state_fields(self) -> tuple:
        """The packed state: z, x_{k-1}, u_{k-1}, k, n_lost and the
        regressors still to come that hold a substituted output."""
        N, s, dx = self.layout.n_weights, self.layout.s, self.layout.regressor.dim
        return (
            StateField("z", (N,), label="z_hat"),
            StateField("x_prev", (dx,), label="x"),
            StateField("u_prev", (s,)),
            StateField("k", (), integer=True),
            StateField("counts", (1,), labels=("n_lost",)),
            StateField("substituted", ()),
        )

    def with_params(self, u_max=None) -> NNGDCEPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound |u_i| <= u_max, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        NNGDCEPolicy
        """
        return with_input_bound(self, u_max, "NNGDCEController")

    def initial_weights(self, batch: tuple = (), rng=None) -> np.ndarray:
        """z_0 with i.i.d. U(-z0_bound, z0_bound) elements, shape (*batch, N).

        The draw of :meth:`dualadapt.IDCCore.initial_weights`: the same
        stream gives this controller and the dual controller the same z_0
        (common random numbers).

        Parameters
        ----------
        batch : tuple of int
            Batch shape (``()`` or ``(len(rng),)`` for a per-trial ``rng``).
        rng : int, Generator, SeedSequence, None or a sequence of them
            One stream, or one stream per trial (:func:`draw_per_trial`).

        Returns
        -------
        ndarray, shape (*batch, N)
        """
        return initial_weights(
            None, batch, rng, self.layout.n_weights, self.z0_bound, "NNGDCEPolicy"
        )

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> NNGDState:
        """State at k = 0: z_0 (drawn from ``rng`` unless given), zero history.

        Parameters
        ----------
        batch : tuple of int
            Batch shape (implied by ``z0`` or a per-trial ``rng`` if given).
        rng : int, Generator, SeedSequence, None or a sequence of them
            Stream(s) for z_0.
        z0 : array_like, shape (*batch, N), optional
            Initial weights instead of a draw.

        Returns
        -------
        NNGDState

        Raises
        ------
        ct.ControlDimension
            If the last axis of ``z0`` is not N, or its leading axes differ
            from a non-empty ``batch``.
        """
        N, owner = self.layout.n_weights, "NNGDCEController.initial_state"
        z0 = initial_weights(z0, batch, rng, N, self.z0_bound, owner)
        batch = z0.shape[:-1]
        s, dx = self.layout.s, self.layout.regressor.dim
        zeros = np.zeros
        return NNGDState(
            z0,
            zeros((*batch, dx)),
            zeros((*batch, s)),
            0,
            zeros((*batch, 1)),
            zeros(batch),
        )

    def advance(self, state: NNGDState, y, y_d):
        """One sample.

        Parameters
        ----------
        state : NNGDState
            The state at step k.
        y : ndarray, shape (..., s)
            Measurement y_k; NaN or inf marks a lost sample.
        y_d : ndarray, shape (..., s)
            Reference y_d,k+1.

        Returns
        -------
        u : ndarray, shape (..., s)
            u_k, bounded by ``u_max``.
        state : NNGDState
        diagnostics : Diagnostics
            ``trace_P`` None (no covariance); ``innovation`` the prediction
            error e_k (None at k = 0, NaN where no step was taken: y_k lost,
            or x_{k-1} holding a predicted output).
        """
        y = np.asarray(y, dtype=float)
        layout, z, innovation = self.layout, state.z, None
        lost = is_lost(y)
        counts = state.counts.copy()
        counts[..., 0] += lost
        if state.k >= 1:
            evaluation = state.evaluation
            if evaluation is None:
                evaluation = layout.jacobians(z, state.x_prev)
            f, G, A, C = evaluation  # at (z_{k-1}, x_{k-1})
            y_hat = f + (G @ state.u_prev[..., :, None])[..., 0]  # (5)
            # no step pairs y_k with a predicted sample in x_{k-1}
            step = correction_allowed(state.substituted, lost)
            e = np.where(step[..., None], y - y_hat, 0.0)
            H = prediction_jacobian(A, C, state.u_prev)
            z = np.where(
                step[..., None], normalised_gradient_step(z, H, e, self.eta, self.mu), z
            )
            innovation = np.where(step[..., None], e, np.nan)
        else:  # k = 0: no prediction yet, so the last output (zero history)
            y_hat = layout.regressor.latest_output(state.x_prev)
        # y_hat_k stands in for a lost y_k in x_k (lost_samples, rule 1)
        y_in_x = substitute_lost(y, lost, y_hat)
        x = layout.regressor.shift(state.x_prev, y_in_x, state.u_prev)  # x_k
        substituted = regressor_holds_substitute(
            state.substituted, lost, layout.regressor.n
        )
        evaluation = layout.jacobians(z, x)  # f~, G~ for the law; reused next step
        u = idc_solve(  # (11), CE (with Q_Delta: the change from u_{k-1} too)
            evaluation[0],
            evaluation[1],
            y_d,
            self.q1,
            self.q2,
            q_delta=self.q_delta,
            u_prev=state.u_prev,
        )
        u = bound_input(u, self.u_max)
        new = NNGDState(z, x, u, state.k + 1, counts, substituted, evaluation)
        return u, new, Diagnostics(None, innovation)


class NNGDCEController(PolicyIOSystem):
    """Neural certainty-equivalence controller trained by normalised gradient.

    The networks f~ (2) and G~ (3) of :class:`DualIDCController`, with
    weights z trained online by one normalised gradient step per sample on
    the one-step prediction error, and the certainty-equivalence law (11)
    (N_GG = 0, kappa_Gf = 0: the HCE law on the point estimate).

    Parameters
    ----------
    s : int
        Number of plant inputs and outputs.
    n, p : int
        Past outputs and inputs in the regressor, 0 <= p <= n.
    hidden_f, hidden_g : int
        Hidden units L_f of f~ (2) and L_G of G~ (3) (defaults 6 and 5,
        as the dual controller).
    eta : float
        Step size of the normalised gradient, 0 < eta < 2 (default 1).
    mu : float
        Normalisation constant mu > 0 (default 1).
    Q1, Q2 : float or array_like, shape (s, s), optional
        Diagonal weights of the law; defaults Q1 = I, Q2 = 0.01 I (as for
        :class:`DualIDCController`; a real number c: c I).
    Q_delta : float or array_like, shape (s, s), optional
        Diagonal weight >= 0 of the input change, (u_k - u_{k-1})' Q_delta
        (u_k - u_{k-1}) added to the law's cost (ours;
        :func:`~dualadapt.idc_solve`). Q2 may be 0 where it is positive.
        Default None: no such term, the law (11).
    z0_bound : float
        z_0 elements are drawn i.i.d. U(-z0_bound, z0_bound) (default 0.2),
        exactly as :class:`DualIDCController` draws them.
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max``; the gradient step uses the applied
        (bounded) input. Default: no bound.
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    Step k (docs/design.md's timing; the controller gets y_k and y_d,k+1):

    1. For k >= 1, the prediction of y_k made with the weights before the
       step, y_hat_k = f~(x_{k-1}; z) + G~(x_{k-1}; z) u_{k-1} (the model
       (5) of the paper's Section II), and its error e_k = y_k - y_hat_k.
    2. The normalised gradient (projection) step

           H = d y_hat_k / dz = A + sum_j u_{k-1,j} C_j,
           z <- z + eta H' e_k / (mu + ||H||_F^2),

       A = df~/dz and C_j = dG~_{:,j}/dz from
       :meth:`NetworkLayout.jacobians` at (z, x_{k-1}).
       H' e_k is minus the gradient of ``|e_k|^2 / 2``. For a model linear in
       z (y_hat = H z) this is the normalised projection algorithm of
       G. C. Goodwin and K. S. Sin, Adaptive Filtering, Prediction and
       Control, Prentice-Hall, 1984, Ch. 3 (written there for one output
       as theta(t) = theta(t-1) + a phi(t-1) (y(t) - phi(t-1)' theta(t-1))
       / (c + phi(t-1)' phi(t-1)), 0 < a < 2, c > 0; here a = eta,
       c = mu and phi' phi becomes tr(H H') = ||H||_F^2 for s outputs), for
       which the parameter error does not grow when 0 < eta < 2. With the
       networks it is that rule on the linearisation of the prediction at
       the current z, as the gradient updates of neural adaptive
       controllers such as F.-C. Chen and H. K. Khalil, "Adaptive control
       of a class of nonlinear discrete-time systems using neural
       networks", IEEE TAC 40(5), 791-801, 1995. Their dead zone and
       projection of the weights onto a bounded set are not implemented;
       the equation numbers of both sources could not be checked here.
    3. x_k from y_k and u_{k-1}; u_k = (G~' Q1 G~ + Q2)^{-1} G~' Q1
       (y_d,k+1 - f~) with f~, G~ at (z, x_k): (11) with N_GG = 0,
       kappa_Gf = 0 (:func:`idc_solve`), then ``|u_i| <= u_max``.

    Defaults eta = 1, mu = 1: the projection algorithm's usual a = 1 (for
    one output, on the linearised model, the a-posteriori error is then
    the a-priori one times mu / (mu + ||H||^2)), and c = 1, of the order
    of ||H||_F^2 at z_0; they scored best of the grid of docs/baselines.md
    (``docs/experiments/tune_baselines.py``). As a certainty-equivalence
    law on a model without its uncertainty, expect costs of the order of
    the UKF's HCE row rather than its dual one (docs/baselines.md has the
    measured costs). Noise-free, the CE law can also turn itself off: with
    G~ near 0 the input is small, the prediction is exact and the weights
    stop moving, the failure that dual control's probing addresses.

    Inputs ``y[i]`` (y_k) and ``r[i]`` (y_d,k+1), outputs ``u[i]``, as for
    :class:`DualIDCController`. The state is ``[z_hat (N), x (s (n + p)),
    u_prev (s), k, n_lost, substituted]``; the networks' outputs and
    Jacobians at the last (z, x) are cached in the state object, not in
    the vector. Start it from :meth:`initial_state` (a zero z gives G~ = 0
    and u = 0, which never excites the plant). python-control ``params``
    at simulation time: ``u_max``.

    A lost y_k (NaN or inf; in ``ct.interconnect`` the ``valid`` input of
    ``PolicyIOSystem(ctrl.policy, dt=dt, valid_input=True)``) follows the
    package's rule (:mod:`dualadapt.control.lost_samples`): the networks'
    prediction y_hat_k of step 1 (at k = 0 the zero history's last output)
    stands in for y_k in x_k, so the law acts on where the model expects
    the plant to be; no gradient step is taken at k, nor at the n steps
    after it, whose x_{j-1} still holds the prediction (``substituted``
    counts them down), and ``n_lost`` counts the loss.

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.control.baselines.nn_gd import NNGDCEController
    >>> ctrl = NNGDCEController(2, u_max=4.0)
    >>> ctrl.n_weights, ctrl.nstates
    (65, 72)
    """

    def __init__(
        self,
        s: int,
        n: int = 1,
        p: int = 0,
        *,
        hidden_f: int = preset.HIDDEN_F,
        hidden_g: int = preset.HIDDEN_G,
        eta: float = NNGD_PRESET["eta"],
        mu: float = NNGD_PRESET["mu"],
        Q1=None,
        Q2=None,
        Q_delta=None,
        z0_bound: float = preset.Z0_BOUND,
        u_max: float | None = None,
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
    ):
        owner = "NNGDCEController"
        self.layout = NetworkLayout(s, n, p, hidden_f, hidden_g)
        self.n_weights = self.layout.n_weights
        eta = check_positive_real(eta, "eta", owner, upper=2.0, inclusive=False)
        mu = check_positive_real(mu, "mu", owner)
        q_delta = check_input_change(Q_delta, s, owner)
        q1, q2 = ce_weighting(Q1, Q2, s, owner, q_delta=q_delta)
        z0_bound = check_positive_real(z0_bound, "z0_bound", owner)
        u_max = check_input_bound(u_max, owner)
        super().__init__(
            NNGDCEPolicy(self.layout, eta, mu, q1, q2, z0_bound, u_max, q_delta),
            dt=dt,
            name=name,
            inputs=inputs,
            outputs=outputs,
            owner=owner,
        )

    def summary(self) -> list[str]:
        """Sizes, step size and weights in short form.

        Returns
        -------
        list of str
        """
        pol, lay = self.policy, self.layout
        return [
            f"s = {lay.s}, n = {lay.n}, p = {lay.p}, {lay.summary()}",
            f"normalised gradient eta = {pol.eta:g}, mu = {pol.mu:g}; CE law "
            f"Q1 = {short_form(pol.q1)}, Q2 = {short_form(pol.q2)}, "
            + ("" if pol.q_delta is None else f"Q_delta = {short_form(pol.q_delta)}, ")
            + f"z0_bound = {pol.z0_bound:g}, u_max = {short_form(pol.u_max)}",
        ]

    def initial_weights(self, rng=None) -> np.ndarray:
        """Draw z_0 with i.i.d. U(-z0_bound, z0_bound) elements.

        Parameters
        ----------
        rng : int, numpy.random.Generator, SeedSequence or None

        Returns
        -------
        ndarray, shape (N,)
        """
        return self.policy.initial_weights((), rng)
