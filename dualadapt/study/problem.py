"""A benchmark problem: the plant, its reference, noise, horizon and source, as data.

A :class:`Problem` says *what* is controlled; a
:class:`~dualadapt.study.scenario.Scenario` adds *how* (the controller
settings of a row). The plant and reference are built by module-level
functions named in the problem (so that a problem pickles by reference to
worker processes), called with the problem's parameters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import (
    check_nonnegative_real,
    check_positive_int,
    check_positive_real,
    dimension_error,
    parameter_error,
)

__all__ = ["Problem"]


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
        inputs ``u[i]`` (optionally ``e[i]``) and outputs ``y[i]``: an
        :class:`~dualadapt.AffinePlant`, a
        :func:`~dualadapt.sampled_system` or any ``ct.nlsys``. A
        module-level function, so the problem pickles to workers.
    reference : callable
        ``reference(n_samples, dt=dt, **params) -> ndarray (s, n_samples)``,
        y_d,0 ... y_d,n_samples-1.
    s, n, p : int
        Outputs (= inputs) of the plant, and the controllers' regressor
        orders: n past outputs and p past inputs.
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
        check_positive_int(self.n_steps, "n_steps", owner)
        check_positive_real(self.dt, "dt", owner)
        check_nonnegative_real(self.noise_var, "noise_var", owner)
        if self.u_max is not None:
            check_positive_real(self.u_max, "u_max", owner)
        if len(self.hidden) != 2:
            raise dimension_error("hidden", owner, 2, len(self.hidden))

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
        return y_d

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
            "x0": None if self.x0 is None else list(self.x0),
            "x0_draw": None if self.x0_draw is None else _qualname(self.x0_draw),
            "params": {k: v for k, v in self.params},
            "hidden": list(self.hidden),
            "settings": {k: v for k, v in self.settings},
            "source": self.source,
        }
