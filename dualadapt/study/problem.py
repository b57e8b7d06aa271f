"""A benchmark problem: the plant, its reference, noise, horizon and source, as data.

A :class:`Problem` says *what* is controlled; a
:class:`~dualadapt.study.scenario.Scenario` adds *how* (the controller
settings of a row). The plant and reference are built by module-level
functions named in the problem (so that a problem pickles by reference to
worker processes), called with the problem's parameters.

A trial *diverges* when its numbers break down or when an output leaves
the problem's bound, ``|y_i,k| > y_bound`` at some step k: a runaway. By
default (``y_bound="auto"``) the bound is
:func:`~dualadapt.study.default_y_bound` of the
reference, ``20 (max |y_d| + 1)``: an order of magnitude beyond its range.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import (
    check_finite_reference,
    check_nonnegative_real,
    check_output_bound,
    check_positive_int,
    check_positive_real,
    dimension_error,
    parameter_error,
)

__all__ = ["Y_BOUND_FACTOR", "Y_BOUND_MARGIN", "Problem", "default_y_bound"]

#: The default output bound is ``Y_BOUND_FACTOR * (max |y_d| + Y_BOUND_MARGIN)``
#: (``default_y_bound``): more than an order of magnitude beyond the
#: reference's range, and beyond what a bounded input lets the benchmark
#: plants reach, while an output that grows without limit passes it
#: (docs/reproduction.md, "Runaways", measures how far each problem's trials
#: reach and why Table I cannot move).
Y_BOUND_FACTOR = 20.0
#: The margin in the default bound, in the outputs' units, so that a
#: regulation problem (y_d = 0) still gets a bound (20). Problems whose
#: outputs are not of order one, or that know their physical range (a
#: pendulum's few turns, a tank's height), set ``y_bound`` themselves.
Y_BOUND_MARGIN = 1.0


def default_y_bound(y_d) -> float:
    """The default bound on the outputs: ``20 (max |y_d| + 1)``.

    ``Y_BOUND_FACTOR * (max_{k,i} |y_d,k,i| + Y_BOUND_MARGIN)``
    (the module's ``Y_BOUND_FACTOR`` and ``Y_BOUND_MARGIN``). A trial whose output
    passes it has at least one sample with ``||y_d,k - y_k||^2 > 400``.

    Parameters
    ----------
    y_d : array_like, shape (s, T)
        The reference over the horizon.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> from dualadapt.study.problem import default_y_bound
    >>> default_y_bound(np.array([[0.0, 0.5, -0.8]]))
    36.0
    """
    y_d = np.asarray(y_d, dtype=float)
    peak = float(np.max(np.abs(y_d))) if y_d.size else 0.0
    return Y_BOUND_FACTOR * (peak + Y_BOUND_MARGIN)


def _qualname(fn) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


@dataclass(frozen=True)
class Problem:
    """One closed-loop control problem, ready to simulate.

    Parameters
    ----------
    name : str
        Short name (``dualadapt study NAME``).
    plant : callable
        ``plant(dt=dt, **params) -> discrete ct.NonlinearIOSystem`` with
        inputs ``u[i]`` (optionally ``e[i]``) and outputs ``y[i]``, or the
        names that ``u``, ``y``, ``e`` give: an
        :class:`~dualadapt.AffinePlant`, a
        :func:`~dualadapt.sampled_system` or any ``ct.nlsys``. A
        module-level function, so the problem pickles to workers.
    reference : callable
        ``reference(n_samples, dt=dt, **params) -> ndarray (s, n_samples)``,
        y_d,0 ... y_d,n_samples-1.
    s, n, p : int
        Outputs (= inputs) of the plant, and the controllers' regressor
        orders: n past outputs and p past inputs, 0 <= p <= n.
    dt : float
        Sampling period (s); 1 for problems stated per sample.
    n_steps : int
        Samples k = 0 ... n_steps - 1 of the cost C = sum ||y_d,k - y_k||^2.
    noise_var : float
        Output-noise variance: e_k ~ N(0, noise_var I_s).
    u_max : float or None
        Input bound ``|u_i| <= u_max``.
    source : str
        The citation: authors, venue, year, equation or example number.
    x0 : tuple of float, optional
        The plant's initial state (default zeros).
    x0_draw : callable, optional
        ``x0_draw(generator) -> ndarray (nstates,)``: a random initial plant
        state per trial (e.g. an unknown parameter kept as a plant state,
        drawn from its prior), from the trial's third stream
        (:func:`~dualadapt.study.simulate.plant_stream`); overrides ``x0``.
    params : tuple of (str, value) pairs
        Keyword arguments for ``plant`` and ``reference`` (each takes the
        ones it knows: both receive all).
    hidden : tuple of int
        Default hidden units (L_f, L_G) of the neural controllers.
    settings : tuple of (str, value) pairs
        Controller settings for :meth:`Scenario.for_problem
        <dualadapt.study.scenario.Scenario.for_problem>` where the preset's
        do not suit the problem (e.g. ``(("q2", 0.003), ("p0", 0.1))``),
        chosen on seeds the reported studies do not use.
    notes : str
        What the source leaves open and how it was chosen.
    u, y, e : str or sequence of str, optional
        The plant's names of its controls, outputs and noise inputs, as
        :func:`~dualadapt.closed_loop` takes them (e.g. ``u="tau"``,
        ``y="theta"``); default ``u[i]``, ``y[i]``, ``e[i]``. A list is kept
        as a tuple (the problem is frozen and hashable).
    y_bound : float, "auto" or None
        Output bound: a trial in which some ``|y_i,k| > y_bound`` counts as
        diverged (a runaway; its cost is kept, see
        :func:`~dualadapt.study.montecarlo.run_unit`). ``"auto"`` (default):
        :func:`~dualadapt.study.default_y_bound` of the reference over the
        study's horizon;
        None: no bound (only a numerical breakdown is a divergence).
    """

    name: str
    plant: Callable
    reference: Callable
    s: int
    n: int
    p: int
    dt: float
    n_steps: int
    noise_var: float
    u_max: float | None
    source: str
    x0: tuple | None = None
    params: tuple = ()
    hidden: tuple = (6, 5)
    settings: tuple = ()
    x0_draw: Callable | None = None
    notes: str = ""
    u: str | tuple | None = None
    y: str | tuple | None = None
    e: str | tuple | None = None
    y_bound: float | str | None = "auto"

    def __post_init__(self):
        owner = f"Problem '{self.name}'"
        if not isinstance(self.name, str) or not self.name:
            raise parameter_error("name", "Problem", "be a non-empty str", self.name)
        for attr in ("plant", "reference"):
            if not callable(getattr(self, attr)):
                raise parameter_error(
                    attr, owner, "be callable", getattr(self, attr), TypeError
                )
        check_positive_int(self.s, "s", owner)
        check_positive_int(self.n, "n", owner)
        check_positive_int(self.p, "p", owner, minimum=0)
        if self.p > self.n:  # the controllers' regressor (RegressorLayout) needs it
            raise parameter_error("p", owner, f"satisfy 0 <= p <= n = {self.n}", self.p)
        check_positive_int(self.n_steps, "n_steps", owner)
        check_positive_real(self.dt, "dt", owner)
        check_nonnegative_real(self.noise_var, "noise_var", owner)
        if self.u_max is not None:
            check_positive_real(self.u_max, "u_max", owner)
        if len(self.hidden) != 2:
            raise dimension_error("hidden", owner, 2, len(self.hidden))
        for role in ("u", "y", "e"):
            names = getattr(self, role)
            if isinstance(names, list):
                object.__setattr__(self, role, tuple(names))
            names = getattr(self, role)
            if not (
                names is None
                or isinstance(names, str)
                or (isinstance(names, tuple) and all(isinstance(n, str) for n in names))
            ):
                raise parameter_error(
                    role,
                    owner,
                    "be a signal name or a list of signal names of the plant",
                    names,
                    TypeError,
                )
        object.__setattr__(
            self, "y_bound", check_output_bound(self.y_bound, "y_bound", owner)
        )

    @property
    def signals(self) -> dict:
        """The plant's signal names as keywords: ``{"u": ..., "y": ..., "e": ...}``.

        For :func:`~dualadapt.run_closed_loop` and
        :func:`~dualadapt.closed_loop` (``**problem.signals``).
        """
        return {"u": self.u, "y": self.y, "e": self.e}

    @property
    def kwargs(self) -> dict:
        """``params`` as a dict."""
        return dict(self.params)

    def make_plant(self, dt: float | None = None):
        """The discrete plant for sampling period ``dt`` (default the problem's).

        Parameters
        ----------
        dt : float, optional

        Returns
        -------
        ct.NonlinearIOSystem
        """
        return self.plant(dt=self.dt if dt is None else dt, **self.kwargs)

    def make_reference(self, n_samples: int, dt: float | None = None) -> np.ndarray:
        """y_d,0 ... y_d,n_samples-1, shape (s, n_samples).

        Parameters
        ----------
        n_samples : int
        dt : float, optional

        Returns
        -------
        ndarray, shape (s, n_samples)
        """
        y_d = np.asarray(
            self.reference(n_samples, dt=self.dt if dt is None else dt, **self.kwargs),
            dtype=float,
        )
        if y_d.shape != (self.s, n_samples):
            raise dimension_error(
                "reference", f"Problem '{self.name}'", (self.s, n_samples), y_d.shape
            )
        return check_finite_reference(y_d, "reference", f"Problem '{self.name}'")

    def output_bound(self, y_d) -> float | None:
        """The bound on the outputs for the reference ``y_d``; None if there is none.

        Parameters
        ----------
        y_d : array_like, shape (s, T)
            The reference over the study's horizon (for ``y_bound="auto"``).

        Returns
        -------
        float or None
            ``y_bound``, or :func:`~dualadapt.study.default_y_bound` of
            ``y_d`` if it is ``"auto"``.
        """
        return default_y_bound(y_d) if self.y_bound == "auto" else self.y_bound

    def to_dict(self) -> dict:
        """Plain-dict form for ``config.json`` (functions by qualified name)."""
        return {
            "name": self.name,
            "plant": _qualname(self.plant),
            "reference": _qualname(self.reference),
            "s": self.s,
            "n": self.n,
            "p": self.p,
            "dt": self.dt,
            "n_steps": self.n_steps,
            "noise_var": self.noise_var,
            "u_max": self.u_max,
            "y_bound": self.y_bound,
            "x0": None if self.x0 is None else list(self.x0),
            "x0_draw": None if self.x0_draw is None else _qualname(self.x0_draw),
            "params": {k: v for k, v in self.params},
            "hidden": list(self.hidden),
            "settings": {k: v for k, v in self.settings},
            "source": self.source,
            # the signal names only where given, so the configuration (and
            # the fingerprint) of a problem without them is as it was
            **{
                role: names if isinstance(names, str) else list(names)
                for role, names in self.signals.items()
                if names is not None
            },
        }
