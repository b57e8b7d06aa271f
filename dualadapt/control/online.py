"""A live control loop: one ``step`` per sample, for hardware or your simulator.

::

    oc = da.OnlineController(ctrl, rng=0)
    for each sample k:
        u = oc.step(y_k, y_d_next)   # y_k measured now, y_d,k+1 the target
        # or, where the actuator reports what it did over the last interval:
        u = oc.step(y_k, y_d_next, u_applied=a_prev)   # a_prev = applied u_{k-1}

:class:`OnlineController` runs the very ``advance`` of the controller's
policy that the native simulation and the python-control I/O system run,
with no batch axes, so a trial driven by hand equals the same trial of
:func:`dualadapt.run_closed_loop` to the last bit.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_vector, dimension_error, parameter_error
from .policy import PolicyIOSystem, check_controller, replace_applied_input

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

    A SISO loop takes plain numbers, and learns from what the actuator did:

    >>> siso = da.OnlineController(da.RLSCEController(1), rng=0)
    >>> u0 = siso.step(0.0, 0.5)
    >>> u1 = siso.step(0.1, 0.5, u_applied=min(u0[0], 0.2))  # clipped at 0.2
    >>> u1.shape
    (1,)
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
        return check_vector(value, self._s, name, "OnlineController.step")

    def step(self, y, r, u_applied=None) -> np.ndarray:
        """u_k from the measurement y_k and the reference y_d,k+1.

        Parameters
        ----------
        y : array_like, shape (s,), float (s = 1) or None
            The measured y_k. None, NaN or inf: the sample was lost; the
            controller answers it by the package's rule
            (:mod:`dualadapt.control.lost_samples`: its prediction stands
            in for y_k, no correction learns from it).
        r : array_like, shape (s,), or float (s = 1)
            The reference one step ahead, y_d,k+1; for a controller with
            a preview (``policy.reference_window`` H, a
            ``DualIDCController(preview=True)``), the next H samples
            y_d,k+1 ... y_d,k+H, shape (H, s).
        u_applied : array_like, shape (s,), float (s = 1) or None
            The input the plant really got over the last interval, from
            sample k - 1 to k: the applied u_{k-1}, the one that produced
            y_k. None (default): the u_{k-1} this controller returned. At
            k = 0 it is u_{-1}, what the plant had before the loop started
            (the zero history's is 0).

        Returns
        -------
        ndarray, shape (s,)
            u_k, to apply until the next sample.

        Raises
        ------
        ct.ControlDimension
            For a y, r or u_applied of another shape; a plain number is a
            sample only when s = 1.
        ValueError
            For a non-finite r or u_applied.
        ct.ControlArgument
            For a u_applied given to a controller that keeps no earlier
            input (a user's policy with neither a ``u_prev`` state field
            nor ``with_applied_input``).

        Notes
        -----
        When to pass ``u_applied``: whenever the plant may not get what the
        controller asked for, i.e. an actuator that saturates or rate-limits
        outside the controller, a safety override, an operator in manual, a
        quantised or delayed command. The estimator learns y_k from u_{k-1};
        fed the commanded u where the actuator gave less, it explains the
        smaller response by a smaller gain, so the estimate is biased and
        the next commands grow to make up for it. With the applied input
        it learns from what really happened (and the regressor x_k, MFAC's
        increment and STR's law use it too), as when the controller's own
        ``u_max`` does the clipping. When the bound is known and fixed,
        ``u_max`` does the same without a read-back.

        Why at step k, with y_k, and not in a separate call after
        :meth:`step`: on hardware the read-back of what the actuator did
        over the last interval arrives with the measurement, and both are
        what step k learns from; one call per sample leaves no second call
        to forget, to make twice, or to make in the wrong order, and the
        input it names is the one that produced the y_k beside it.
        """
        owner = "OnlineController.step"
        y = self._lost if y is None else self._vector(y, "y")
        window = getattr(self._policy, "reference_window", None)
        if window:
            r = np.asarray(r, dtype=float)
            if r.shape != (window, self._s):
                raise dimension_error("r", owner, (window, self._s), r.shape)
        else:
            r = self._vector(r, "r")
        if not np.isfinite(r).all():
            raise parameter_error("r", owner, "be finite", r)
        state = self._state
        if u_applied is not None:
            u_applied = self._vector(u_applied, "u_applied")
            if not np.isfinite(u_applied).all():
                raise parameter_error("u_applied", owner, "be finite", u_applied)
            state = replace_applied_input(self._policy, state, u_applied, owner)
        u, self._state, self._diagnostics = self._policy.advance(state, y, r)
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
