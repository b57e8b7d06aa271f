"""The known-model controller: the IDC law (11) with the plant's true f and G.

No weight uncertainty (N_GG = 0, kappa_Gf = 0): a reference, the same
one-step-ahead law an adaptive controller of this structure approximates,
with the true f and G in place of the estimates. It is not a lower bound on
the cost C: its input penalty Q2 leaves a steady tracking offset, which a
controller with integral action (MFAC, for one) does not have and can beat.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..._validation import parameter_error, short_form
from ...model.affine import affine_output
from ...model.plants import AffinePlant
from ..idc import ce_weighting, check_input_change, idc_solve
from ..lost_samples import is_lost, substitute_lost
from ..policy import (
    Diagnostics,
    PolicyIOSystem,
    StateField,
    bound_input,
    check_input_bound,
    with_input_bound,
)

__all__ = ["KnownModelController", "KnownModelPolicy", "KnownModelState"]


class KnownModelState(NamedTuple):
    """State of the known-model controller between samples (batched).

    Attributes
    ----------
    x_prev : ndarray, shape (..., s (n + p))
        Regressor x_{k-1}.
    u_prev : ndarray, shape (..., s)
        Applied input u_{k-1}.
    """

    x_prev: np.ndarray
    u_prev: np.ndarray


@dataclass(frozen=True, eq=False)
class KnownModelPolicy:
    """One step of the known-model law, batched (a policy).

    Parameters
    ----------
    plant : AffinePlant
        Supplies the true f, G and the regressor layout.
    q1, q2 : ndarray, shape (s,)
        Diagonals of Q1, Q2.
    u_max : float or None
    q_delta : ndarray, shape (s,), or None
        Diagonal of the input-change weight Q_Delta (None: none).
    """

    plant: AffinePlant
    q1: np.ndarray
    q2: np.ndarray
    u_max: float | None = None
    q_delta: np.ndarray | None = None

    state_type = KnownModelState
    param_names = ("u_max",)

    @property
    def s(self) -> int:
        """Number of plant inputs and outputs."""
        return self.plant.s

    @property
    def state_fields(self) -> tuple:
        """The packed state: x_{k-1}, u_{k-1}."""
        dx = self.plant.regressor.dim
        return (StateField("x_prev", (dx,), label="x"), StateField("u_prev", (self.s,)))

    def with_params(self, u_max=None) -> KnownModelPolicy:
        """A copy with the input bound ``u_max`` (None: no bound).

        Parameters
        ----------
        u_max : float or None
            New actuator bound ``|u_i| <= u_max``, a real number > 0; None (also
            when left out) removes the bound.

        Returns
        -------
        KnownModelPolicy
        """
        return with_input_bound(self, u_max, "KnownModelController")

    def initial_state(self, batch: tuple = (), rng=None, z0=None) -> KnownModelState:
        """Zero history (the controller draws nothing: ``rng`` is unused).

        Parameters
        ----------
        batch : tuple of int
            Batch shape, the leading axes of the state's arrays.
        rng : object, optional
            Accepted for the policy protocol; unused.
        z0 : None
            Must be None: there are no weights to start from.

        Returns
        -------
        KnownModelState
            Zero regressor, shape ``(*batch, s (n + p))``, and zero input, shape
            ``(*batch, s)``.

        Raises
        ------
        ct.ControlArgument
            If ``z0`` is given: this controller has no estimate to start.
        """
        if z0 is not None:
            raise parameter_error(
                "z0",
                "KnownModelController",
                "be None (it has no weights)",
                z0,
                TypeError,
            )
        s, dx = self.s, self.plant.regressor.dim
        return KnownModelState(np.zeros((*batch, dx)), np.zeros((*batch, s)))

    def advance(self, state: KnownModelState, y, y_d):
        """One sample: u_k from the true f(x_k), G(x_k) by (11) with Q4 = 0.

        A lost y_k is replaced in x_k by the true model's prediction
        f(x_{k-1}) + G(x_{k-1}) u_{k-1} (rule 1 of
        :mod:`dualadapt.control.lost_samples`; there is nothing to learn).

        Parameters
        ----------
        state : KnownModelState
            The state at step k (x_{k-1}, u_{k-1}).
        y : ndarray, shape (..., s)
            Measurement y_k; NaN or inf marks a lost sample.
        y_d : ndarray, shape (..., s)
            Reference y_d,k+1.

        Returns
        -------
        u : ndarray, shape (..., s)
            u_k, bounded by ``u_max``.
        state : KnownModelState
            (x_k, u_k).
        diagnostics : Diagnostics
            Both fields None: there is no estimator.
        """
        y = np.asarray(y, dtype=float)
        lost = is_lost(y)
        if lost.any():  # y_{k|k-1} of (1) with the true f, G stands in for y_k
            x_prev, u_prev = state.x_prev, state.u_prev
            y_hat = affine_output(self.plant.f(x_prev), self.plant.G(x_prev), u_prev)
            y = substitute_lost(y, lost, y_hat)
        x = self.plant.regressor.shift(state.x_prev, y, state.u_prev)  # x_k
        # (11) with f~ = f, G~ = G exactly: no uncertainty terms (with Q_Delta:
        # the change from the applied u_{k-1} penalised too)
        f, G = self.plant.f(x), self.plant.G(x)
        u = idc_solve(
            f, G, y_d, self.q1, self.q2, q_delta=self.q_delta, u_prev=state.u_prev
        )
        u = bound_input(u, self.u_max)
        return u, KnownModelState(x, u), Diagnostics(None, None)


class KnownModelController(PolicyIOSystem):
    """The IDC law with the plant's true f and G (a reference, not a bound on C).

    Parameters
    ----------
    plant : AffinePlant
        The plant whose f and G the controller knows.
    Q1, Q2 : float or array_like, shape (s, s), optional
        Diagonal weights of (6); defaults Q1 = I, Q2 = 0.01 I (a real
        number c: c I).
    u_max : float, optional
        Actuator bound ``|u_i| <= u_max``.
    Q_delta : float or array_like, shape (s, s), optional
        Diagonal weight >= 0 of the input change, (u_k - u_{k-1})' Q_delta
        (u_k - u_{k-1}) added to the law's cost (ours;
        :func:`~dualadapt.idc_solve`). Q2 may be 0 where it is positive.
        Default None: no such term, the law (11).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None.
    inputs, outputs : list of str, optional
        Names replacing ``y[i]``, ``r[i]`` and ``u[i]``.

    Notes
    -----
    State ``[x (s (n + p)), u_prev (s)]``; the zero state is its correct
    start. python-control ``params`` at simulation time: ``u_max``.

    A lost y_k (NaN or inf; in ``ct.interconnect`` the ``valid`` input of
    ``PolicyIOSystem(ctrl.policy, dt=dt, valid_input=True)``) is replaced
    in the regressor x_k by the true model's prediction f(x_{k-1}) +
    G(x_{k-1}) u_{k-1} of (1) (:mod:`dualadapt.control.lost_samples`):
    exact up to the noise e_k, so on a noise-free plant a loss changes
    nothing. From the zero state at k = 0 that is the prediction of a
    plant at rest at the origin.

    Examples
    --------
    >>> import dualadapt as da
    >>> ctrl = da.KnownModelController(da.paper_plant(), u_max=4.0)
    >>> ctrl.input_labels, ctrl.output_labels
    (['y[0]', 'y[1]', 'r[0]', 'r[1]'], ['u[0]', 'u[1]'])
    """

    def __init__(
        self,
        plant: AffinePlant,
        *,
        Q1=None,
        Q2=None,
        u_max=None,
        Q_delta=None,
        name=None,
        inputs=None,
        outputs=None,
    ):
        owner = "KnownModelController"
        if not isinstance(plant, AffinePlant):
            raise parameter_error("plant", owner, "be an AffinePlant", plant, TypeError)
        q_delta = check_input_change(Q_delta, plant.s, owner)
        q1, q2 = ce_weighting(Q1, Q2, plant.s, owner, q_delta=q_delta)
        u_max = check_input_bound(u_max, owner)
        self.regressor = plant.regressor
        super().__init__(
            KnownModelPolicy(plant, q1, q2, u_max, q_delta),
            dt=plant.dt,
            name=name,
            inputs=inputs,
            outputs=outputs,
            owner=owner,
        )

    def summary(self) -> list[str]:
        """The plant it knows and the weights in short form.

        Returns
        -------
        list of str
        """
        pol, reg = self.policy, self.regressor
        return [
            f"the true f, G of plant '{pol.plant.name}' (s = {reg.s}, n = {reg.n}, "
            f"p = {reg.p})",
            f"Q1 = {short_form(pol.q1)}, Q2 = {short_form(pol.q2)}, "
            + ("" if pol.q_delta is None else f"Q_delta = {short_form(pol.q_delta)}, ")
            + f"u_max = {short_form(pol.u_max)}",
        ]
