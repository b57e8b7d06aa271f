"""Model-free adaptive control (MFAC): compact-form dynamic linearisation, MIMO.

Hou and Jin's data-driven controller: no model of f and G at all. The
plant is described along the closed-loop trajectory by the compact-form
dynamic linearisation (CFDL)

    Delta y(k + 1) = Phi(k) Delta u(k),

Phi(k) the s x s pseudo-Jacobian matrix (PJM; the pseudo-partial derivative
of the SISO case), which is estimated from input/output increments by a
normalised projection rule with a reset, and the input follows from a
one-step criterion with a penalty on the input change. Sources:

- Z.-S. Hou and S. Jin, "A novel data-driven control approach for a class
  of discrete-time nonlinear systems", IEEE Trans. Control Systems
  Technology 19(6), 1549-1558, 2011 (SISO CFDL-MFAC);
- Z.-S. Hou and S. Jin, "Data-driven model-free adaptive control for a
  class of MIMO nonlinear discrete-time systems", IEEE Trans. Neural
  Networks 22(12), 2173-2188, 2011 (the MIMO CFDL, PFDL and FFDL schemes);
- Z.-S. Hou and S. Jin, Model Free Adaptive Control: Theory and
  Applications, CRC Press, 2013, Ch. 4.

The equations are transcribed in :class:`MFACController`'s Notes, which
also say which details could not be checked against the papers here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ... import preset
from ..._validation import (
    check_matrix,
    check_nonnegative_real,
    check_positive_int,
    check_positive_real,
    check_real,
    parameter_error,
    short_form,
)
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
    with_input_bound,
)

__all__ = [
    "MFAC_PRESET",
    "MFACController",
    "MFACPolicy",
    "MFACState",
    "mfac_law",
    "pjm_reset",
    "pjm_update",
]

#: Defaults of :class:`MFACController` (see its Notes for the reasons).
MFAC_PRESET = {
    "eta": 1.0,
    "mu": 1.0,
    "rho": 1.0,
    "lambda_": 0.5,
    "Phi1": 1.0,
    "b1": 0.5,
    "b2": 0.01,
    "alpha": 1000.0,
}


def pjm_update(Phi, du, dy, eta, mu) -> np.ndarray:
    """The PJM estimate's projection step (before the reset).

    Phi(k) = Phi(k-1) + eta (Delta y(k) - Phi(k-1) Delta u(k-1))
    Delta u(k-1)' / (mu + ||Delta u(k-1)||^2).

    Parameters
    ----------
    Phi : ndarray, shape (..., s, s)
        Phi_hat(k - 1).
    du : ndarray, shape (..., s)
        Delta u(k - 1) = u(k - 1) - u(k - 2).
    dy : ndarray, shape (..., s)
        Delta y(k) = y(k) - y(k - 1).
    eta : float
        Step size, 0 < eta <= 2.
    mu : float
        Weight of the change of Phi_hat, mu > 0.

    Returns
    -------
    ndarray, shape (..., s, s)
        Phi_hat(k) before the reset rule.

    Examples
    --------
    >>> import numpy as np
    >>> pjm_update(np.eye(1), np.array([1.0]), np.array([2.0]), 1.0, 1.0)
    array([[1.5]])
    """
    miss = dy - (Phi @ du[..., :, None])[..., 0]  # Delta y(k) - Phi du
    gain = eta / (mu + np.sum(du * du, axis=-1))
    return Phi + gain[..., None, None] * (miss[..., :, None] * du[..., None, :])


def pjm_reset(Phi, Phi1, du, b1, b2, alpha, epsilon=None):
    """The reset rule of the PJM estimate, element by element.

    phi_ii(k) = phi_ii(1) if |phi_ii(k)| < b2, |phi_ii(k)| > alpha b2 or
    sign phi_ii(k) != sign phi_ii(1); phi_ij(k) = phi_ij(1), i != j, if
    |phi_ij(k)| > b1 or sign phi_ij(k) != sign phi_ij(1); and, if
    ``epsilon`` is given, Phi(k) = Phi(1) whole when ||Delta u(k-1)|| <=
    epsilon (the SISO rule's input-change condition).

    Parameters
    ----------
    Phi : ndarray, shape (..., s, s)
        Phi_hat(k) from :func:`pjm_update`.
    Phi1 : ndarray, shape (s, s)
        Phi_hat(1), the initial and reset value.
    du : ndarray, shape (..., s)
        Delta u(k - 1).
    b1 : float
        Bound on the off-diagonal magnitudes.
    b2 : float
        Lower bound on the diagonal magnitudes.
    alpha : float
        alpha b2 bounds the diagonal magnitudes from above (may be inf).
    epsilon : float or None
        Threshold on ||Delta u(k - 1)||; None: no such condition.

    Returns
    -------
    Phi : ndarray, shape (..., s, s)
        Phi_hat(k) after the reset.
    reset : ndarray of bool, shape (..., s, s)
        The elements set back to Phi_hat(1).

    Examples
    --------
    >>> import numpy as np
    >>> Phi, reset = pjm_reset(np.array([[-0.2]]), np.eye(1), np.ones(1),
    ...                        0.5, 0.01, 100.0)
    >>> Phi, reset
    (array([[1.]]), array([[ True]]))
    """
    s = Phi.shape[-1]
    diagonal = np.eye(s, dtype=bool)
    magnitude = np.abs(Phi)
    flipped = np.sign(Phi) != np.sign(Phi1)
    out_diag = (magnitude < b2) | (magnitude > alpha * b2)
    reset = flipped | np.where(diagonal, out_diag, magnitude > b1)
    if epsilon is not None:
        small = np.sqrt(np.sum(du * du, axis=-1)) <= epsilon
        reset = reset | small[..., None, None]
    return np.where(reset, Phi1, Phi), reset


def mfac_law(Phi, u_prev, y, y_d, rho, lambda_) -> np.ndarray:
    """The CFDL-MFAC input u(k) before the actuator bound.

    u(k) = u(k-1) + rho Phi(k)' (y*(k+1) - y(k)) / (lambda + ||Phi(k)||^2),
    ||.|| the induced 2-norm (largest singular value).

    Parameters
    ----------
    Phi : ndarray, shape (..., s, s)
        Phi_hat(k).
    u_prev : ndarray, shape (..., s)
        u(k - 1), the applied input.
    y : ndarray, shape (..., s)
        y(k).
    y_d : ndarray, shape (..., s)
        y*(k + 1), the reference one step ahead.
    rho : float
        Step factor, 0 < rho <= 1.
    lambda_ : float
        Penalty on the input change, lambda > 0.

    Returns
    -------
    ndarray, shape (..., s)

    Examples
    --------
    >>> import numpy as np
    >>> mfac_law(2 * np.eye(1), np.zeros(1), np.zeros(1), np.ones(1), 1.0, 1.0)
    array([0.4])
    """
    norm2 = np.linalg.svd(Phi, compute_uv=False)[..., 0] ** 2  # ||Phi||_2^2
    step = (Phi.swapaxes(-1, -2) @ (y_d - y)[..., :, None])[..., 0]
    return u_prev + (rho / (lambda_ + norm2))[..., None] * step


class MFACState(NamedTuple):
    """State of :class:`MFACPolicy` between samples (batched).

    Attributes
    ----------
    Phi : ndarray, shape (..., s, s)
        Phi_hat(k - 1), the last PJM estimate.
    y_prev : ndarray, shape (..., s)
        y(k - 1), or the CFDL prediction that stood in for it where it was
        lost.
    u_prev : ndarray, shape (..., s)
        u(k - 1), the applied input.
    du_prev : ndarray, shape (..., s)
        Delta u(k - 1) = u(k - 1) - u(k - 2).
    k : int
        Samples taken so far.
    counts : ndarray, shape (..., 2)
        Lost samples and steps at which the reset rule fired, so far.
    substituted : ndarray, shape (...)
        1 where y(k - 1) was lost, so that Delta y(k) would hold its
        stand-in and the PJM is not updated at k
        (:mod:`dualadapt.control.lost_samples`); else 0.
    """

    Phi: np.ndarray
    y_prev: np.ndarray
    u_prev: np.ndarray
    du_prev: np.ndarray
    k: int
    counts: np.ndarray
    substituted: np.ndarray


@dataclass(frozen=True, eq=False)
class MFACPolicy:
    """One step of the CFDL-MFAC controller, batched (a policy).

    Step k: if k >= 1, Phi_hat(k) from Phi_hat(k - 1), Delta y(k) and
    Delta u(k - 1) (:func:`pjm_update`, then :func:`pjm_reset`); then u(k)
    by :func:`mfac_law` with y*(k + 1) = y_d,k+1, bounded by ``u_max``. At
    k = 0, Phi_hat(0) = Phi_hat(1) and u(-1) = 0. A lost y(k) (NaN or inf)
    follows :mod:`dualadapt.control.lost_samples`: the CFDL prediction
    y(k-1) + Phi_hat(k-1) Delta u(k-1) stands in for it in the law and in
    y(k-1) of the next step, and the estimate is not updated at k nor at
    k + 1 (whose Delta y(k+1) holds the stand-in).

    Parameters
    ----------
    s : int
    eta, mu, rho, lambda_ : float
    Phi1 : ndarray, shape (s, s)
    b1, b2, alpha : float
    epsilon : float or None
    u_max : float or None
    """

    s: int
    eta: float
    mu: float
    rho: float
    lambda_: float
    Phi1: np.ndarray
    b1: float
    b2: float
    alpha: float
    epsilon: float | None = None
    u_max: float | None = None

    state_type = MFACState
    param_names = ("u_max",)

    @property
    def state_fields(self) -> tuple:
        """The packed state: Phi_hat, y(k-1), u(k-1), Delta u(k-1), k, counts
        and whether y(k-1) was substituted."""
        s = self.s
        return (
            StateField("Phi", (s, s), label="Phi_hat"),
            StateField("y_prev", (s,)),
            StateField("u_prev", (s,)),
            StateField("du_prev", (s,)),
            StateField("k", (), integer=True),
            StateField("counts", (2,), labels=("n_lost", "n_reset")),
            StateField("substituted", ()),
        )

    def with_params(self, u_max=None) -> MFACPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound |u_i| <= u_max, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        MFACPolicy
        """
        return with_input_bound(self, u_max, "MFACController")

    def with_applied_input(self, state: MFACState, u) -> MFACState:
        """The state with u(k-1) replaced by the input the plant really got.

        Delta u(k-1) moves with it: the PJM learns Delta y(k) = Phi(k-1)
        Delta u(k-1) from the increment that was applied, and the law's
        u(k) = u(k-1) + ... starts from the applied input, so an input
        held at a bound does not wind up.

        Parameters
        ----------
        state : MFACState
            The state at step k, before :meth:`advance`.
        u : array_like, shape (..., s)
            The applied u(k-1) (at k = 0, the input u(-1) the plant had
            before the loop started; the zero history's is 0).

        Returns
        -------
        MFACState
        """
        u = np.broadcast_to(np.asarray(u, dtype=float), state.u_prev.shape)
        # u(k-1) - u(k-2) from the stored increment, exact where u is unchanged
        du = state.du_prev + (u - state.u_prev)
        return state._replace(u_prev=u.copy(), du_prev=du)

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> MFACState:
        """Phi_hat(1) and zero history (``rng`` is unused: nothing is drawn).

        Parameters
        ----------
        batch : tuple of int
            Batch shape, the leading axes of the state's arrays.
        rng : object, optional
            Accepted for the policy protocol; unused.
        z0 : None
            Must be None: the initial PJM is ``Phi1``, fixed at construction
            (it is also the reset value).

        Returns
        -------
        MFACState
            Phi_hat = Phi1 for every trial (copies), zero y(-1), u(-1),
            Delta u(-1), k = 0, zero counts and no substituted output.

        Raises
        ------
        ct.ControlArgument
            If ``z0`` is given.
        """
        if z0 is not None:
            raise parameter_error(
                "z0",
                "MFACController",
                "be None (its initial estimate is Phi1, set at construction)",
                z0,
                TypeError,
            )
        batch, s = tuple(batch), self.s
        Phi = np.broadcast_to(self.Phi1, (*batch, s, s)).copy()
        zeros = np.zeros((*batch, s))
        return MFACState(
            Phi,
            zeros,
            zeros.copy(),
            zeros.copy(),
            0,
            np.zeros((*batch, 2)),
            np.zeros(batch),
        )

    def advance(self, state: MFACState, y, y_d):
        """One sample.

        Parameters
        ----------
        state : MFACState
            The state at step k.
        y : ndarray, shape (..., s)
            y(k); NaN or inf marks a lost sample.
        y_d : ndarray, shape (..., s)
            y*(k + 1) = y_d,k+1.

        Returns
        -------
        u : ndarray, shape (..., s)
            u(k), bounded by ``u_max``.
        state : MFACState
        diagnostics : Diagnostics
            ``trace_P`` None (no covariance); ``innovation`` the CFDL
            model's a-priori error Delta y(k) - Phi_hat(k-1) Delta u(k-1)
            (None at k = 0, NaN where the estimate was not updated: y(k)
            lost, or y(k-1) a stand-in).
        """
        y = np.asarray(y, dtype=float)
        lost = is_lost(y)
        Phi, counts, innovation = state.Phi, state.counts.copy(), None
        counts[..., 0] += lost
        du = state.du_prev  # Delta u(k-1)
        if state.k >= 1:
            # the CFDL prediction y(k-1) + Phi_hat(k-1) Delta u(k-1)
            y_hat = state.y_prev + (Phi @ du[..., :, None])[..., 0]
        else:  # no increment yet: the last output (zero history)
            y_hat = state.y_prev
        y_seen = substitute_lost(y, lost, y_hat)  # stands in for a lost y(k)
        if state.k >= 1:
            dy = y_seen - state.y_prev  # Delta y(k)
            innovation = dy - (Phi @ du[..., :, None])[..., 0]
            new = pjm_update(Phi, du, dy, self.eta, self.mu)
            new, reset = pjm_reset(
                new, self.Phi1, du, self.b1, self.b2, self.alpha, self.epsilon
            )
            # no update with a lost y(k), nor with a stand-in y(k-1) in Delta y(k)
            step = correction_allowed(state.substituted, lost)
            Phi = np.where(step[..., None, None], new, Phi)
            # an element with phi(1) = 0 has sign 0 and is held at 0, not reset
            fired = np.any(reset & (self.Phi1 != 0), axis=(-2, -1))
            counts[..., 1] += step & fired
            innovation = np.where(step[..., None], innovation, np.nan)
        substituted = regressor_holds_substitute(state.substituted, lost, 1)
        u = mfac_law(Phi, state.u_prev, y_seen, y_d, self.rho, self.lambda_)
        u = bound_input(u, self.u_max)
        new_state = MFACState(
            Phi, y_seen, u, u - state.u_prev, state.k + 1, counts, substituted
        )
        return u, new_state, Diagnostics(None, innovation)


class MFACController(PolicyIOSystem):
    """Compact-form dynamic-linearisation model-free adaptive control (MIMO).

    The CFDL-MFAC scheme of Hou and Jin (IEEE TNN 22(12), 2011; the SISO
    scheme of IEEE TCST 19(6), 2011; their 2013 book, Ch. 4). It uses no
    model of f and G: the closed loop is described by Delta y(k + 1) =
    Phi(k) Delta u(k) with a time-varying pseudo-Jacobian matrix (PJM)
    Phi(k), whose estimate is updated from the measured increments, and
    the input moves by a normalised step towards y*(k + 1).

    Parameters
    ----------
    s : int
        Number of plant inputs and outputs (the PJM is s x s).
    eta : float
        Step size of the PJM estimate, 0 < eta <= 2 (default 1).
    mu : float
        Weight mu > 0 of the PJM change in the estimation criterion
        (default 1).
    rho : float
        Step factor of the control law, 0 < rho <= 1 (default 1).
    lambda_ : float
        Weight lambda > 0 of the input change in the control criterion
        (default 0.5); ``lambda`` is a Python keyword, hence the underscore.
    Phi1 : float or array_like, shape (s, s), optional
        Phi_hat(1), the initial PJM estimate and its reset value; a number
        c means c I (default I). Its diagonal fixes the assumed sign of each
        input's direct effect and must be non-zero; all of it must satisfy
        the reset bounds.
    b1 : float
        Off-diagonal bound: ``|phi_ij| > b1`` (i != j) resets phi_ij
        (default 0.5).
    b2 : float
        Diagonal lower bound: ``|phi_ii| < b2`` resets phi_ii (default 0.01;
        for s >= 2 below the papers' convergence condition, see Notes).
    alpha : float
        Diagonal upper bound factor, alpha >= 1: ``|phi_ii| > alpha b2`` resets
        phi_ii (default 1000, i.e. 10; ``inf``: no upper bound).
    epsilon : float, optional
        If given, ``||Delta u(k - 1)|| <= epsilon`` resets the whole Phi_hat(k)
        to Phi_hat(1) (the input-change condition of the SISO scheme).
        Default: no such condition.
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max``; u(k - 1) and Delta u(k - 1) are those
        of the applied (bounded) input. Default: no bound.
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    Step k (the controller gets y(k) and y*(k + 1) = y_d,k+1, and returns
    u(k); docs/design.md's timing):

    1. For k >= 1, the PJM estimate (the projection algorithm minimising
       ``|Delta y(k) - Phi Delta u(k-1)|^2 + mu ||Phi - Phi_hat(k-1)||^2``):

           Phi_hat(k) = Phi_hat(k-1) + eta (Delta y(k) - Phi_hat(k-1)
                        Delta u(k-1)) Delta u(k-1)' / (mu + ||Delta u(k-1)||^2)

       (``pjm_update``; the MIMO CFDL estimate of TNN 2011, the matrix
       form of the SISO estimate of TCST 2011).
    2. The reset rule, element-wise (``pjm_reset``):
       ``phi_ii(k) = phi_ii(1)`` if ``|phi_ii(k)| < b2`` or ``|phi_ii(k)| > alpha b2``
       or sign(phi_ii(k)) != sign(phi_ii(1)); phi_ij(k) = phi_ij(1), i != j,
       if ``|phi_ij(k)| > b1`` or sign(phi_ij(k)) != sign(phi_ij(1)). These
       are the bounds of the paper's diagonal-dominance assumption,
       ``|phi_ij| <= b1``, ``b2 <= |phi_ii| <= alpha b2``, alpha >= 1,
       b2 > b1 (2 alpha + 1)(s - 1) for the convergence proof (not
       enforced here). Optionally (``epsilon``) the whole matrix is reset
       when ``||Delta u(k-1)|| <= epsilon``, as in the SISO rule
       ``phi(k) = phi(1)`` if ``|phi(k)| <= eps``, ``|Delta u(k-1)| <= eps`` or its
       sign changes.
    3. The control law (from the criterion ||y*(k+1) - y(k) - Phi_hat(k)
       Delta u(k)||^2 + lambda ||Delta u(k)||^2, whose exact minimiser
       needs (lambda I + Phi' Phi)^{-1}; the scheme replaces the inverse by
       a scalar normalisation and a step factor rho):

           u(k) = u(k-1) + rho Phi_hat(k)' (y*(k+1) - y(k)) /
                  (lambda + ||Phi_hat(k)||^2)

       (``mfac_law``), then the bound ``|u_i| <= u_max``.

    What could not be verified here (the papers were not at hand; the
    forms above are transcribed from memory and cross-checked against a
    third-party MATLAB implementation of the MIMO CFDL scheme): the
    papers' equation numbers (hence none are quoted); that the MIMO paper
    uses the induced 2-norm ||Phi_hat(k)|| in the law (the Frobenius norm
    would give a smaller step; the third-party code uses MATLAB's
    ``norm``, the 2-norm, and the two agree for s = 1); that the MIMO reset
    has no ||Delta u|| condition (so ``epsilon`` is off by default); the
    admissible ranges eta in (0, 2], rho in (0, 1]. A zero element of
    ``Phi1`` has sign 0, so the rule as written keeps that element at 0:
    give off-diagonal elements of the expected sign to let them adapt.

    Defaults (none of them from the papers, which tune per example):
    Phi1 = I (any non-zero diagonal of the right sign is admissible, and
    the step is normalised, so its scale matters little for diagonal gains
    of order 0.1 to 10); eta = mu = rho = 1, the plain projection step and
    the full normalised control step; lambda = 0.5, the best of the grid
    of docs/baselines.md (``docs/experiments/tune_baselines.py``; a smaller
    lambda takes larger input steps, which can drive the estimate out of
    its bounds); b2 = 0.01 and alpha b2 = 10 leave each diagonal gain free
    over three decades, and b1 = 0.5 allows moderate coupling where
    ``Phi1`` gives it a sign.

    **The default bounds break the convergence condition** b2 > b1
    (2 alpha + 1)(s - 1) of step 2 for every s >= 2: with b1 = 0.5 and
    alpha = 1000 it asks for b2 > 1000.5 (s - 1), against b2 = 0.01. Only
    for s = 1 (where it reads b2 > 0) do the defaults satisfy it. A MIMO
    controller with the defaults therefore runs outside the convergence
    theorem; the defaults are kept because the suite's comparison
    (docs/baselines.md) was made with them.

    The one-step CFDL law acts as an integral controller, u(k) = u(k-1) +
    K (y* - y(k)): on a plant y(k+1) = a y(k) + b u(k) the closed-loop
    poles solve z^2 - (1 + a - b K) z + a = 0, so for any fixed K the
    slowest has modulus >= sqrt(a). The tracking error of a constant
    reference does converge to zero, as the theory promises, but for a
    close to 1 slowly, and output noise is amplified; a model-based
    one-step-ahead law (:class:`KnownModelController`) cancels the plant's
    memory in one step.

    Inputs ``y[i]`` (y(k)) and ``r[i]`` (y*(k + 1)), outputs ``u[i]``, as
    for :class:`DualIDCController`. The state is
    ``[Phi_hat (s * s, row-major), y_prev (s), u_prev (s), du_prev (s), k,
    n_lost, n_reset, substituted]``: the last PJM estimate, y(k-1), u(k-1),
    Delta u(k-1), the steps taken, lost samples, steps at which the
    reset rule fired (an element with phi_ij(1) = 0 is held at 0 and not
    counted), and whether y(k-1) was a stand-in. Start it from
    :meth:`initial_state`: python-control's zero state has Phi_hat = 0, so
    u(0) = 0 and only the reset rule at k = 1 brings Phi1 back (one sample
    late). python-control ``params`` at simulation time: ``u_max``.

    A lost sample (NaN or inf; in ``ct.interconnect`` the ``valid`` input
    of ``PolicyIOSystem(ctrl.policy, dt=dt, valid_input=True)``) follows
    the package's rule (:mod:`dualadapt.control.lost_samples`). The
    estimate learns from increments, not from a regressor of past outputs:
    Delta y(k) = y(k) - y(k-1) holds y(k) and the next one holds it too.
    So a lost y(k) is replaced by the CFDL model's own prediction y(k-1) +
    Phi_hat(k-1) Delta u(k-1), which the law acts on (the input still
    moves towards y*(k+1)) and which becomes y(k-1) of step k + 1; the
    estimate (the projection step and the reset rule) is not updated at k
    (no Delta y(k)) nor at k + 1 (Delta y(k+1) holds the stand-in), and
    resumes at k + 2 with the measured y(k+2) - y(k+1) against the applied
    u(k+1) - u(k).

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.control.baselines.mfac import MFACController
    >>> ctrl = MFACController(2, u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels, ctrl.nstates
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'], 14)
    """

    def __init__(
        self,
        s: int,
        *,
        eta: float = MFAC_PRESET["eta"],
        mu: float = MFAC_PRESET["mu"],
        rho: float = MFAC_PRESET["rho"],
        lambda_: float = MFAC_PRESET["lambda_"],
        Phi1=None,
        b1: float = MFAC_PRESET["b1"],
        b2: float = MFAC_PRESET["b2"],
        alpha: float = MFAC_PRESET["alpha"],
        epsilon: float | None = None,
        u_max: float | None = None,
        dt: float = preset.DT,
        name: str | None = None,
        inputs=None,
        outputs=None,
    ):
        owner = "MFACController"
        s = check_positive_int(s, "s", owner)
        eta = check_positive_real(eta, "eta", owner, upper=2.0)
        mu = check_positive_real(mu, "mu", owner)
        rho = check_positive_real(rho, "rho", owner, upper=1.0)
        lambda_ = check_positive_real(lambda_, "lambda_", owner)
        b1 = check_nonnegative_real(b1, "b1", owner)
        b2 = check_positive_real(b2, "b2", owner)
        alpha = check_real(
            alpha, "alpha", owner, "be a real number >= 1 (or inf)", lambda v: v >= 1
        )
        if epsilon is not None:
            epsilon = check_positive_real(epsilon, "epsilon", owner)
        u_max = check_input_bound(u_max, owner)
        Phi1 = self._check_phi1(Phi1, s, b1, b2, alpha, owner)
        super().__init__(
            MFACPolicy(s, eta, mu, rho, lambda_, Phi1, b1, b2, alpha, epsilon, u_max),
            dt=dt,
            name=name,
            inputs=inputs,
            outputs=outputs,
            owner=owner,
        )

    @staticmethod
    def _check_phi1(Phi1, s, b1, b2, alpha, owner) -> np.ndarray:
        if Phi1 is None:
            Phi1 = MFAC_PRESET["Phi1"]
        Phi1 = check_matrix(Phi1, (s, s), "Phi1", owner, identity=True)
        diag = np.abs(np.diag(Phi1))
        off = np.abs(Phi1[~np.eye(s, dtype=bool)])
        if np.any(diag < b2) or np.any(diag > alpha * b2) or np.any(off > b1):
            raise parameter_error(
                "Phi1",
                owner,
                f"satisfy the reset bounds b2 = {b2:g} <= |phi_ii| <= alpha b2 = "
                f"{alpha * b2:g} and |phi_ij| <= b1 = {b1:g} (i != j)",
                Phi1,
            )
        return Phi1

    def summary(self) -> list[str]:
        """Size, step sizes and reset bounds in short form.

        Returns
        -------
        list of str
        """
        pol = self.policy
        return [
            f"s = {pol.s}, CFDL pseudo-Jacobian {pol.s} x {pol.s}, "
            f"Phi1 = {short_form(pol.Phi1)}",
            f"eta = {pol.eta:g}, mu = {pol.mu:g}, rho = {pol.rho:g}, "
            f"lambda = {pol.lambda_:g}, b1 = {pol.b1:g}, b2 = {pol.b2:g}, "
            f"alpha = {pol.alpha:g}, epsilon = {short_form(pol.epsilon)}, "
            f"u_max = {short_form(pol.u_max)}",
        ]
