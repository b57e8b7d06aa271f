"""Continuous-time plants sampled with a zero-order hold, as discrete I/O systems.

python-control samples LTI systems (``ct.sample_system``) but has no
sampled-data helper for nonlinear ones, so a continuous ``ct.nlsys`` plant
cannot sit beside a discrete controller in ``ct.interconnect``
("incompatible timebases"). :func:`sampled_system` bridges that: inputs
are held over each interval [k dt, (k+1) dt), the state is integrated with
``scipy.integrate.solve_ivp``, and the output at step k is the system's
output function at t_k.

For Monte Carlo runs, :meth:`SampledSystem.step_batch` integrates a batch
of trials at once, stacked in one ``solve_ivp`` call per interval, when the
system's update function broadcasts over a leading batch axis (checked
once, against single evaluations); otherwise trial by trial. The stacked
solve divides both tolerances by sqrt(B) (see ``_stacked_tolerances``),
so that each trial is integrated at least as accurately as alone.
"""

from __future__ import annotations

import numbers

import control as ct
import numpy as np
from scipy.integrate import LSODA, OdeSolver, solve_ivp

from .._validation import check_positive_real, parameter_error
from .broadcast import broadcasts

__all__ = ["IntegrationError", "SampledSystem", "sampled_system"]

#: The methods ``solve_ivp`` knows by name.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


class IntegrationError(RuntimeError):
    """``solve_ivp`` failed on one sampling interval of a sampled system."""


def _check_method(method, owner):
    if isinstance(method, str) and method in METHODS:
        return method
    if isinstance(method, type) and issubclass(method, OdeSolver):
        return method
    raise parameter_error(
        "method",
        owner,
        f"be one of {list(METHODS)} or an OdeSolver subclass (solve_ivp's methods)",
        method,
    )


def _stacked_tolerances(method, rtol, atol, batch):
    """The tolerances that hold each of ``batch`` stacked trials to (rtol, atol).

    scipy's own RK, Radau and BDF solvers accept a step when the RMS over
    *all* components of error / (atol + rtol |y|) is at most 1. Over B
    stacked trials of n states each that RMS is sqrt(mean_j e_j^2), with
    e_j trial j's own RMS over its n components, so it only bounds each
    e_j by sqrt(B): one hard trial among easy ones has its error diluted.
    With both tolerances divided by sqrt(B) the accepted norm is
    sqrt(sum_j e_j^2) <= 1, which bounds every e_j by 1, the test a
    trial passes alone. Where one trial dominates, sqrt(sum_j e_j^2) is
    its e_j and the steps are the ones it takes alone; where all are
    alike the test is sqrt(B) times stricter than needed (for RK45 up to
    about B^(1/10) times the steps, 1.7 at B = 200). LSODA's error test is a
    weighted max norm, which already bounds each component, so its
    tolerances are kept.

    Parameters
    ----------
    method : str or OdeSolver subclass
        The ``solve_ivp`` method.
    rtol, atol : float
        The tolerances asked of each trial.
    batch : int
        Number of trials stacked, B >= 1.

    Returns
    -------
    rtol, atol : float
        The tolerances to pass ``solve_ivp`` for the stacked ODE.

    Examples
    --------
    >>> from dualadapt.model.sampled import _stacked_tolerances
    >>> _stacked_tolerances("RK45", 1e-6, 1e-8, 100)
    (1e-07, 1e-09)
    >>> _stacked_tolerances("LSODA", 1e-6, 1e-8, 100)
    (1e-06, 1e-08)
    """
    if method == "LSODA" or (isinstance(method, type) and issubclass(method, LSODA)):
        return rtol, atol
    scale = float(np.sqrt(batch))
    return rtol / scale, atol / scale


class SampledSystem(ct.NonlinearIOSystem):
    """A continuous ``ct.NonlinearIOSystem`` under a zero-order hold.

    Build it with :func:`sampled_system`. The state is the continuous
    system's state at t_k = k dt, the inputs are held over
    [t_k, t_{k+1}), and the output at step k is the continuous output
    function at (t_k, x(t_k), u_k). Signal names are the continuous
    system's.

    Parameters
    ----------
    continuous : ct.NonlinearIOSystem
        The continuous-time system (``dt = 0``).
    dt : float
        Sampling period (s).
    method : str or OdeSolver subclass
        ``solve_ivp`` method.
    rtol, atol : float
        ``solve_ivp`` tolerances, per trial in :meth:`step_batch` too.
    name : str, optional
        System name (default: the continuous system's name + "$sampled").
    params : dict, optional
        Parameters passed to the continuous update and output functions;
        python-control's ``params`` at simulation time override them.

    Attributes
    ----------
    continuous : ct.NonlinearIOSystem
    method, rtol, atol
        As given.
    """

    def __init__(self, continuous, dt, method, rtol, atol, name=None, params=None):
        self.continuous = continuous
        self.method, self.rtol, self.atol = method, rtol, atol
        self._batchable = None
        super().__init__(
            self._update,
            self._output,
            inputs=list(continuous.input_labels),
            outputs=list(continuous.output_labels),
            states=list(continuous.state_labels),
            dt=dt,
            name=name if name is not None else f"{continuous.name}$sampled",
            params={**continuous.params, **(params or {})},
        )

    # -- the continuous functions, evaluated as python-control does -----------
    def _merged(self, params) -> dict:
        return {**self.params, **(params or {})}

    def rhs(self, t, x, u, params=None) -> np.ndarray:
        """dx/dt of the continuous system, the user's update function.

        Parameters
        ----------
        t : float
        x : ndarray, shape (..., nstates)
        u : ndarray, shape (..., ninputs)
        params : dict, optional

        Returns
        -------
        ndarray, shape (..., nstates)
        """
        return np.asarray(
            self.continuous.updfcn(t, x, u, self._merged(params)), dtype=float
        )

    def _output(self, t, x, u, params):
        if self.continuous.outfcn is None:  # python-control: outputs are states
            return np.array(x, dtype=float, copy=True)
        return np.asarray(
            self.continuous.outfcn(t, x, u, self._merged(params)), dtype=float
        )

    def output_batch(self, t, x, u, params=None) -> np.ndarray:
        """Outputs at t_k for a batch, row by row unless the function broadcasts.

        Parameters
        ----------
        t : float
        x : ndarray, shape (B, nstates)
        u : ndarray, shape (B, ninputs)
        params : dict, optional

        Returns
        -------
        ndarray, shape (B, noutputs)
        """
        if self._batchable is None:
            self._batchable = self._check_batch(t, x, u, params)
        if self._batchable and x.shape[0] > 1:
            return self._output(t, x, u, params).reshape(x.shape[0], self.noutputs)
        return np.stack(
            [self._output(t, xi, ui, params) for xi, ui in zip(x, u, strict=True)]
        )

    # -- one sampling interval ---------------------------------------------------
    def _fail(self, t, message):
        k = int(round(t / self.dt))
        return IntegrationError(
            f"sampled_system: solve_ivp ({self.method}) failed on step k = {k}, "
            f"t in [{t:.6g}, {t + self.dt:.6g}] s: {message}"
        )

    def _integrate(self, t, x0, fun, batch=1):
        rtol, atol = _stacked_tolerances(self.method, self.rtol, self.atol, batch)
        sol = solve_ivp(
            fun,
            (t, t + self.dt),
            x0,
            method=self.method,
            rtol=rtol,
            atol=atol,
            t_eval=(t + self.dt,),
        )
        if not sol.success or not np.all(np.isfinite(sol.y)):
            raise self._fail(t, sol.message if not sol.success else "non-finite state")
        return sol.y[:, -1]

    def _update(self, t, x, u, params):
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        merged = self._merged(params)
        updfcn = self.continuous.updfcn

        def fun(tau, state):
            return np.asarray(updfcn(tau, state, u, merged), dtype=float).reshape(-1)

        return self._integrate(t, x, fun)

    def _check_batch(self, t, x, u, params) -> bool:
        """Whether the update and output functions broadcast over a leading axis."""

        def both(xs, us):  # rows of [dx/dt, y]: (..., nstates + noutputs)
            rhs = np.atleast_1d(self.rhs(t, xs, us, params))
            out = np.atleast_1d(self._output(t, xs, us, params))
            return np.concatenate([rhs, out], axis=-1)

        return broadcasts(both, x, u)

    def step_batch(self, t, x, u, params=None) -> np.ndarray:
        """x(t_{k+1}) for a batch of trials: one stacked solve, or one per trial.

        The stacked solve runs with the tolerances of
        ``_stacked_tolerances``, so each trial's error is held to
        ``rtol`` and ``atol`` as when it is integrated alone, whatever the
        other trials in the batch.

        Parameters
        ----------
        t : float
            t_k.
        x : ndarray, shape (B, nstates)
            States at t_k.
        u : ndarray, shape (B, ninputs)
            Inputs held over [t_k, t_{k+1}).
        params : dict, optional

        Returns
        -------
        ndarray, shape (B, nstates)
        """
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if self._batchable is None:
            self._batchable = self._check_batch(t, x, u, params)
        if not self._batchable or x.shape[0] == 1:
            return np.stack(
                [self._update(t, xi, ui, params) for xi, ui in zip(x, u, strict=True)]
            )
        merged, shape = self._merged(params), x.shape

        def fun(tau, flat):  # all trials stacked: one ODE of B * nstates states
            dx = self.continuous.updfcn(tau, flat.reshape(shape), u, merged)
            return np.asarray(dx, dtype=float).reshape(-1)

        # Tolerances per trial, not per stack: see _stacked_tolerances.
        return self._integrate(t, x.reshape(-1), fun, batch=shape[0]).reshape(shape)

    @property
    def batchable(self) -> bool | None:
        """Whether batches are integrated stacked (None: not checked yet)."""
        return self._batchable


def sampled_system(
    sys,
    dt: float,
    *,
    method="RK45",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    name: str | None = None,
    params: dict | None = None,
):
    """Sample a continuous-time system with a zero-order hold.

    Parameters
    ----------
    sys : ct.NonlinearIOSystem, ct.StateSpace or ct.TransferFunction
        A continuous-time system (``dt = 0``).
    dt : float
        Sampling period (s), > 0.
    method : str or OdeSolver subclass
        ``scipy.integrate.solve_ivp`` method for a nonlinear system.
    rtol, atol : float
        ``solve_ivp`` tolerances, which each trial of a batch stacked by
        :meth:`SampledSystem.step_batch` is held to as well.
    name : str, optional
        Name of the sampled system.
    params : dict, optional
        Parameters for the continuous update and output functions (as
        python-control's ``params``); overridden at simulation time.

    Returns
    -------
    SampledSystem or LTI
        A discrete-time ``ct.NonlinearIOSystem`` with the same input,
        output and state names; for an LTI system exactly
        ``ct.sample_system(sys, dt, "zoh")``, python-control's own.

    Raises
    ------
    ValueError
        For a system that is already discrete, ``dt <= 0`` or an unknown
        method.
    IntegrationError
        At simulation time, naming the step and time where ``solve_ivp``
        failed.

    Examples
    --------
    >>> import control as ct, numpy as np, dualadapt as da
    >>> lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1)
    >>> d = da.sampled_system(lag, 0.1)
    >>> d.isdtime(strict=True), round(float(d.updfcn(0.0, [0.0], [1.0], {})[0]), 6)
    (True, 0.095163)
    """
    owner = "sampled_system"
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise parameter_error("dt", owner, "be a real number > 0", dt, TypeError)
    dt = check_positive_real(dt, "dt", owner)
    if not isinstance(sys, (ct.NonlinearIOSystem, ct.LTI)):
        raise parameter_error(
            "sys",
            owner,
            "be a python-control system (ct.NonlinearIOSystem, StateSpace or "
            "TransferFunction)",
            sys,
            TypeError,
        )
    if not sys.isctime(strict=True):
        raise parameter_error(
            "sys",
            owner,
            "be a continuous-time system (dt = 0)",
            f"a system with dt = {sys.dt}",
        )
    if isinstance(sys, ct.LTI):
        return ct.sample_system(sys, dt, "zoh", name=name)
    method = _check_method(method, owner)
    rtol = check_positive_real(rtol, "rtol", owner)
    atol = check_positive_real(atol, "atol", owner)
    return SampledSystem(sys, dt, method, rtol, atol, name=name, params=params)
