"""Comparison controllers for the dual adaptive controller.

:class:`KnownModelController` applies the law (11) with the *true* f and G
and no weight uncertainty (N_GG = 0, kappa_Gf = 0): the lower bound on the
cost C that any adaptive controller of the same structure can reach.

Each controller here is a discrete ``ct.NonlinearIOSystem`` with the
``y[i]``, ``r[i]`` -> ``u[i]`` signals of :class:`DualIDCController` and a
batched ``policy`` for the native simulation (``advance(state, y, y_d)``).
"""

from __future__ import annotations

from typing import NamedTuple

import control as ct
import numpy as np

from ._validation import check_positive_real, parameter_error
from .affine import RegressorLayout
from .controller import PRESET, Diagnostics
from .idc import idc_solve, validate_weighting
from .plants import AffinePlant

__all__ = ["KnownModelController", "KnownModelState"]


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


class KnownModelController(ct.NonlinearIOSystem):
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
        self._policy = _KnownModelPolicy(plant, q1, q2, u_max)
        dx = self.regressor.dim
        super().__init__(
            self._update,
            self._output,
            inputs=[f"y[{i}]" for i in range(s)] + [f"r[{i}]" for i in range(s)],
            outputs=[f"u[{i}]" for i in range(s)],
            states=[f"x[{i}]" for i in range(dx)] + [f"u_prev[{i}]" for i in range(s)],
            dt=plant.dt,
            name=name,
        )

    @property
    def policy(self):
        """The batched step the native simulation runs."""
        return self._policy

    def initial_policy_state(self, z0=None, batch_shape=None) -> KnownModelState:
        """Zero history; ``z0`` only fixes the batch shape (it has no weights)."""
        batch = batch_shape if z0 is None else np.shape(z0)[:-1]
        batch = () if batch is None else tuple(batch)
        s, dx = self.regressor.s, self.regressor.dim
        return KnownModelState(np.zeros((*batch, dx)), np.zeros((*batch, s)))

    def initial_state(self, rng=None) -> np.ndarray:
        """Zero history (``rng`` is accepted for symmetry and unused)."""
        return np.zeros(self.nstates)

    def _split(self, state, inputs):
        dx, s = self.regressor.dim, self.regressor.s
        st = KnownModelState(
            np.asarray(state[:dx], float), np.asarray(state[dx:], float)
        )
        return st, np.asarray(inputs[:s], float), np.asarray(inputs[s : 2 * s], float)

    def _output(self, t, state, inputs, params):
        return self._policy.advance(*self._split(state, inputs))[0]

    def _update(self, t, state, inputs, params):
        _, new, _ = self._policy.advance(*self._split(state, inputs))
        return np.concatenate([new.x_prev, new.u_prev])
