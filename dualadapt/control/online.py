"""A live control loop: one ``step`` per sample, for hardware or your simulator.

::

    oc = da.OnlineController(ctrl, rng=0)
    for each sample k:
        u = oc.step(y_k, y_d_next)   # y_k measured now, y_d,k+1 the target

:class:`OnlineController` runs the very ``advance`` of the controller's
policy that the native simulation and the python-control I/O system run,
with no batch axes, so a trial driven by hand equals the same trial of
:func:`dualadapt.run_closed_loop` to the last bit.
"""

from __future__ import annotations

import numpy as np

from .._validation import dimension_error, parameter_error
from .policy import PolicyIOSystem, check_controller

__all__ = ["OnlineController"]


class OnlineController:
    """Drive any controller of the package sample by sample.

    Parameters
    ----------
    controller : PolicyIOSystem
        E.g. a :class:`~dualadapt.DualIDCController` (any mode or
        estimator), :class:`~dualadapt.RLSCEController` or
        :class:`~dualadapt.KnownModelController`.
    z0 : array_like, optional
        The controller's initial estimate (network weights z_0 of the dual
        controller, theta_0 of RLS-CE); drawn from ``rng`` when None.
    rng : int, Generator, SeedSequence or None
        Stream of the controller's initial draw.

    Attributes
    ----------
    controller : PolicyIOSystem
        The controller it drives.

    Examples
    --------
    >>> import numpy as np, dualadapt as da
    >>> oc = da.OnlineController(da.DualIDCController(2, 1, 0, u_max=4.0), rng=0)
    >>> u = oc.step(np.zeros(2), np.array([0.04, -0.04]))
    >>> u.shape, oc.k, oc.counts["n_lost"]
    ((2,), 1, 0)
    >>> u = oc.step(None, np.array([0.08, -0.08]))  # a lost sample
    >>> oc.counts["n_lost"]
    1
    """

    def __init__(self, controller: PolicyIOSystem, *, z0=None, rng=None):
        check_controller(controller, "OnlineController")
        self.controller = controller
        self._policy = controller.policy
        self._s = self._policy.s
        self.reset(z0=z0, rng=rng)

    def reset(self, z0=None, rng=None) -> None:
        """Start again at k = 0 with a fresh estimate.

        Parameters
        ----------
        z0 : array_like, optional
            Initial estimate (see the class); drawn from ``rng`` when None.
        rng : int, Generator, SeedSequence or None
        """
        init = {} if z0 is None else {"z0": np.asarray(z0, dtype=float)}
        self._state = self._policy.initial_state((), rng, **init)
        self._k = 0
        self._lost = np.full(self._s, np.nan)
        self._diagnostics = None

    def _vector(self, value, name):
        v = np.asarray(value, dtype=float)
        if v.shape != (self._s,):
            raise dimension_error(name, "OnlineController.step", (self._s,), v.shape)
        return v

    def step(self, y, r) -> np.ndarray:
        """u_k from the measurement y_k and the reference y_d,k+1.

        Parameters
        ----------
        y : array_like, shape (s,) or None
            The measured y_k. None, NaN or inf: the sample was lost; the
            controller answers it by the package's rule
            (:mod:`dualadapt.control.lost_samples`: its prediction stands
            in for y_k, no correction learns from it).
        r : array_like, shape (s,)
            The reference one step ahead, y_d,k+1.

        Returns
        -------
        ndarray, shape (s,)
            u_k, to apply until the next sample.
        """
        y = self._lost if y is None else self._vector(y, "y")
        r = self._vector(r, "r")
        if not np.isfinite(r).all():
            raise parameter_error("r", "OnlineController.step", "be finite", r)
        u, self._state, self._diagnostics = self._policy.advance(self._state, y, r)
        self._k += 1
        return u.copy()  # the state keeps u as u_{k-1}: hand out a copy

    @property
    def k(self) -> int:
        """Samples taken since the last reset."""
        return self._k

    @property
    def state(self):
        """The policy state (for the dual controller z_hat, P, x, u_prev, ...)."""
        return self._state

    @property
    def diagnostics(self):
        """The last step's :class:`~dualadapt.Diagnostics` (tr P, innovation)."""
        return self._diagnostics

    @property
    def counts(self) -> dict:
        """Counters the controller keeps (lost samples, skipped corrections, ...).

        Empty for a controller that keeps none.
        """
        fields = {f.attr: f for f in self._policy.state_fields}
        counts = fields.get("counts")
        if counts is None or counts.labels is None:
            return {}
        values = np.asarray(self._state.counts)
        return {label: int(v) for label, v in zip(counts.labels, values, strict=True)}

    def __repr__(self):
        return f"<OnlineController of {self.controller!r} at k = {self._k}>"
