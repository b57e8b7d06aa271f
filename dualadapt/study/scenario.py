"""Closed-loop experiments as frozen, serialisable dataclasses.

A :class:`Scenario` is a :class:`~dualadapt.study.problem.Problem` (what is
controlled) with the settings of one controller row (how). :data:`PAPER` is
the pinned paper preset of docs/design.md on ``PAPER_PROBLEM``, Section
IV with the values the paper leaves unsaid (the numbers live in
:mod:`dualadapt.preset`), and :data:`PAPER_TABLE1` the paper's Table I.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from .. import preset
from .._validation import (
    check_flag,
    check_output_bound,
    check_positive_int,
    check_real,
    parameter_error,
)
from ..control.dual import DualIDCController
from ..control.idc import MODES
from ..control.predictive import check_horizon
from ..control.probing import DEFAULT_PROBE_HORIZON, check_probe_horizon
from ..model.nominal import constant_gain
from ..model.plants import paper_plant
from ..model.scaled import SignalScales
from ..model.signals import paper_reference
from .defaults import FITTED_APPROXIMATOR, predictive_regressor, problem_defaults
from .problem import Problem

__all__ = ["PAPER", "PAPER_PROBLEM", "PAPER_TABLE1", "Scenario", "paper_problem"]

#: The paper's Table I: (median, mean, variance) of C over 500 trials.
PAPER_TABLE1 = {
    "EKF-HCE": (86.13, 148.6, 6.3e4),
    "EKF-Cautious": (21.65, 24.24, 106.3),
    "EKF-Dual": (13.36, 16.23, 100.9),
    "UKF-HCE": (74.18, 106.4, 1.3e4),
    "UKF-Cautious": (16.13, 18.59, 82.55),
    "UKF-Dual": (11.76, 13.62, 55.67),
}


def _paper_plant(dt, square_hz=None):
    return paper_plant(dt=dt)


def _paper_reference(n_samples, dt, square_hz=preset.SQUARE_HZ):
    return paper_reference(n_samples, dt=dt, freq=square_hz)


def paper_problem(square_hz: float = preset.SQUARE_HZ) -> Problem:
    """Section IV of the seed paper: the 2x2 plant, filtered square waves.

    Parameters
    ----------
    square_hz : float
        Square-wave frequency of the reference (Hz): 0.5 in the preset; the
        paper's printed 5 Hz is selectable (docs/reproduction.md).

    Returns
    -------
    Problem
    """
    return Problem(
        name="paper",
        plant=_paper_plant,
        reference=_paper_reference,
        s=2,
        n=1,
        p=0,
        dt=preset.DT,
        n_steps=preset.N_STEPS,
        noise_var=preset.NOISE_VAR,
        u_max=preset.U_MAX,
        source=(
            "M. K. Bugeja and S. G. Fabri, 'Unscented Transform-based Dual "
            "Adaptive Control of Nonlinear MIMO Systems', Section IV (plant, "
            "reference, noise, 50 Hz, k = 0..125); the values it leaves open "
            "are the preset of docs/design.md"
        ),
        params=(("square_hz", float(square_hz)),),
        hidden=(preset.HIDDEN_F, preset.HIDDEN_G),
        # the paper preset: the signals unscaled, the one-step law, the MLPs
        settings=(
            ("scales", None),
            ("horizon", None),
            ("approximator", "mlp"),
            ("gain_prior", 0.0),
        ),
        notes="Input bound |u_i| <= 4 and the 0.5 Hz square wave are ours.",
    )


#: Section IV of the paper with the preset's reference (0.5 Hz).
PAPER_PROBLEM = paper_problem()


@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment: a problem and one controller row's settings.

    Build one for a problem with :meth:`for_problem`, which takes the
    problem's horizon, sampling period, noise and input bound; the defaults
    here are the paper preset's.

    Parameters
    ----------
    problem : Problem
        The plant, reference, noise and source (default: the paper's).
    estimator : {"ukf", "ekf", "srukf"}
    mode : {"hce", "cautious", "dual", "probing"}
        The law: (11) with Q3 of the mode, or the probing law
        (:mod:`dualadapt.control.probing`).
    q3_fraction : float, optional
        Q3 = -q3_fraction Q1 instead of the mode's value (0 <= fraction <= 1).
    probe_horizon : int, optional
        H of the probing law (``mode="probing"``); None (default): the
        row's own, 1 for the networks
        (:data:`~dualadapt.control.DEFAULT_PROBE_HORIZON`) and 10
        for the one-weight gain row.
    horizon : int, optional
        Prediction horizon of the predictive law
        (:mod:`dualadapt.control.predictive`); None (default): 1, the
        one-step law, except in the predictive rows, which choose it from
        the problem (:func:`~dualadapt.study.horizon_for_problem`).
    n_steps : int
        Samples k = 0 ... n_steps - 1 (126 gives k = 0..125 of the cost C).
    dt : float
        Sampling period (s).
    noise_var : float
        Output-noise variance, e_k ~ N(0, noise_var I).
    u_max : float or None
        Actuator bound ``|u_i| <= u_max`` (4 in the paper scenario).
    q1, q2, r, q_rho, p0 : float
        Q1 = q1 I, Q2 = q2 I, R = r I, Q_rho = q_rho I, P0 = p0 I.
    q_delta : float
        Q_Delta = q_delta I, the weight of the input change (u_k - u_{k-1})
        in the law's cost (ours; 0 in the paper preset: no such term). With
        q_delta > 0, q2 may be 0.
    hidden_f, hidden_g : int
        Hidden units of the networks.
    approximator : {"mlp", "arx-mlp", "rbf"}
        The controller's model (:class:`~dualadapt.DualIDCController`'s
        ``approximator``): the paper's MLPs (default), or the MLPs plus
        an affine ARX part in the same weight vector.
    z0_bound : float
        Initial weights z_0 are i.i.d. U(-z0_bound, z0_bound) (the dual
        rows'; NN-GD-CE keeps its own, the preset's 0.2, unless its row
        settings give ``z0_bound``). :meth:`for_problem` narrows it
        where H = 1 for the ARX + MLP model (not where the step test could
        not run or moved no output with some input); a later
        ``with_(approximator=...)`` keeps the value, so give ``z0_bound``
        with it.
    alpha, beta : float
        UT parameters (kappa = 3 - N).
    y_bound : float, "auto" or None
        Output bound: a trial in which some ``|y_i,k| > y_bound`` counts as
        diverged (:meth:`output_bound`). ``"auto"`` (default): the
        problem's ``y_bound``, itself ``"auto"`` unless the problem sets one:
        :func:`~dualadapt.study.default_y_bound` of this scenario's
        reference, ``20 (max |y_d| + 1)``. None: no bound.
    scales : SignalScales, optional
        The outputs' centre and scale and the inputs' scale (ours): the
        networks see normalised signals and the law's weights are relative
        to the scales (:meth:`cost_weights`). None (default, the paper
        preset): the signals as they are. :meth:`for_problem` derives them
        (:func:`~dualadapt.study.problem_defaults`).
    gain_prior : float
        b_0 of the model's initial input gain (ours): the controller's model
        gets the nominal G0 = b_0 B_0 (:func:`~dualadapt.model.constant_gain`,
        the networks learn the residual), where B_0 = S_y S_u^-1 is the gain
        of one normalised unit (:meth:`nominal_gain`, I without scales) and
        RLS-CE's initial gain. 0 (default, the paper): G~ starts at the
        networks' own. :meth:`for_problem` sets it where the horizon is 1
        and the test's normalised one-step gain has one sign on the
        diagonal: on a SISO plant the gain the test measured where u_max
        caps the input's scale, else +-1, the test's sign; on a MIMO plant
        +-1 where every diagonal entry is within a factor of three of one
        unit, and where it is smaller on channels whose input scale u_max
        caps, the diagonal's entry of least size; else 0
        (:func:`~dualadapt.study.problem_defaults`).
    moves : int
        Free inputs along the predictive law's horizon (ours; default 1:
        the input held over it). A row that looks H samples ahead takes
        min(moves, H): a scenario's fields are every row's settings, and
        rows look ahead differently (one-step rows not at all).
        :meth:`for_problem` sets 4 on a plant whose step response goes the
        wrong way (:func:`~dualadapt.study.problem_defaults`).
    preview : bool
        The predictive law sees the reference's next ``horizon`` samples
        (ours; default False: y_d,k+1 held over the horizon). The study's
        reference is a known schedule, so the study can give them.
    """

    problem: Problem = PAPER_PROBLEM
    estimator: str = "ukf"
    mode: str = "dual"
    q3_fraction: float | None = None
    probe_horizon: int | None = None
    horizon: int | None = None
    n_steps: int = preset.N_STEPS
    dt: float = preset.DT
    noise_var: float = preset.NOISE_VAR
    u_max: float | None = preset.U_MAX
    q1: float = preset.Q1
    q2: float = preset.Q2
    q_delta: float = 0.0
    r: float = preset.R
    q_rho: float = preset.Q_RHO
    p0: float = preset.P0
    hidden_f: int = preset.HIDDEN_F
    hidden_g: int = preset.HIDDEN_G
    approximator: str = "mlp"
    z0_bound: float = preset.Z0_BOUND
    alpha: float = preset.ALPHA
    beta: float = preset.BETA
    y_bound: float | str | None = "auto"
    scales: SignalScales | None = None
    gain_prior: float = 0.0
    moves: int = 1
    preview: bool = False

    def __post_init__(self):
        owner = "Scenario"
        if not isinstance(self.problem, Problem):
            raise parameter_error(
                "problem", owner, "be a dualadapt Problem", self.problem, TypeError
            )
        check_positive_int(self.n_steps, "n_steps", owner)
        if self.mode not in MODES:
            raise parameter_error(
                "mode", owner, f"be one of {sorted(MODES)}", self.mode
            )
        if self.probe_horizon is not None:
            check_probe_horizon(self.probe_horizon, owner)
        if self.horizon is not None:
            check_horizon(self.horizon, owner)
        check_horizon(self.moves, owner, "moves")
        check_flag(self.preview, "preview", owner)
        if self.q3_fraction is not None and not 0.0 <= self.q3_fraction <= 1.0:
            raise parameter_error(
                "q3_fraction", owner, "satisfy 0 <= q3_fraction <= 1", self.q3_fraction
            )
        object.__setattr__(
            self, "y_bound", check_output_bound(self.y_bound, "y_bound", owner)
        )
        check_real(
            self.gain_prior, "gain_prior", owner, "be a finite real number", np.isfinite
        )
        if self.scales is not None:
            if not isinstance(self.scales, SignalScales):
                raise parameter_error(
                    "scales", owner, "be a SignalScales or None", self.scales, TypeError
                )
            if self.scales.s != self.problem.s:
                raise parameter_error(
                    "scales", owner, f"have s = {self.problem.s} channels", self.scales
                )

    @classmethod
    def for_problem(cls, problem: Problem, *, fit: bool = True, **changes) -> Scenario:
        """A scenario on ``problem``: its horizon, dt, noise, bound and settings.

        With ``fit`` the settings that depend on the plant's scales and
        dynamics come from the problem (:func:`~dualadapt.study.problem_defaults`:
        signal scales, the horizon, the ARX + MLP model, R), then the
        problem's own ``settings`` and ``changes`` override them. The
        narrow spread of z_0 that the defaults give where H = 1 is the ARX +
        MLP model's: where the problem's settings or ``changes`` choose
        another approximator and state no ``z0_bound``, it is the preset's. Where the
        horizon is above 1 and ``changes`` do not give a problem, the
        controller's regressor gets p >= n - 1 past inputs
        (:func:`~dualadapt.study.predictive_regressor`).

        Parameters
        ----------
        problem : Problem
        fit : bool
            Derive the defaults from the problem (default). False: the
            paper preset's settings, then the problem's and ``changes``.
        **changes
            Any other field of :class:`Scenario`.

        Returns
        -------
        Scenario
        """
        base = {
            "n_steps": problem.n_steps,
            "dt": problem.dt,
            "noise_var": problem.noise_var,
            "u_max": problem.u_max,
            "r": problem.noise_var if problem.noise_var > 0 else preset.R,
            "hidden_f": problem.hidden[0],
            "hidden_g": problem.hidden[1],
        }
        if fit:  # on the problem as changed: its range, bound, noise, horizon
            stated = ("n_steps", "dt", "noise_var", "u_max")
            seen = replace(problem, **{k: changes[k] for k in stated if k in changes})
            base.update(problem_defaults(seen))
        given = {**dict(problem.settings), **changes}
        merged = {**base, **given}
        if (  # the narrow spread is the ARX + MLP model's (problem_defaults)
            "z0_bound" in base  # fitted: only problem_defaults gives it here
            and "z0_bound" not in given
            and merged.get("approximator") != FITTED_APPROXIMATOR
        ):
            merged["z0_bound"] = preset.Z0_BOUND
        if fit and (merged.get("horizon") or 1) > 1 and "problem" not in changes:
            merged["problem"] = predictive_regressor(problem)
        return cls(**{"problem": problem, **merged})

    @property
    def s(self) -> int:
        """Number of plant outputs and inputs."""
        return self.problem.s

    def with_(self, **changes) -> Scenario:
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            Field names and their new values, checked as at construction.

        Returns
        -------
        Scenario
        """
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain-dict form (for config.json); the problem by its description.

        ``y_bound`` is the bound the study applies (:meth:`output_bound`: a
        number or None, ``"auto"`` resolved); the problem's entry keeps its
        own setting.
        """
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["problem"] = self.problem.to_dict()
        out["y_bound"] = self.output_bound()
        out["scales"] = None if self.scales is None else self.scales.to_dict()
        return out

    def output_bound(self) -> float | None:
        """The bound on the outputs beyond which a trial counts as diverged.

        Returns
        -------
        float or None
            ``y_bound`` if it is a number or None; for ``"auto"`` the
            problem's (:meth:`dualadapt.Problem.output_bound` of
            :meth:`reference`).

        Examples
        --------
        >>> import dualadapt as da
        >>> round(da.PAPER.output_bound(), 2)  # 20 (max |y_d| + 1)
        37.29
        >>> da.PAPER.with_(y_bound=None).output_bound() is None
        True
        """
        if self.y_bound != "auto":
            return self.y_bound
        return self.problem.output_bound(self.reference())

    def plant(self):
        """The problem's plant, sampled at this scenario's dt."""
        return self.problem.make_plant(self.dt)

    def controller(self, name: str = "ctrl") -> DualIDCController:
        """The controller this scenario describes.

        Parameters
        ----------
        name : str
            System name of the controller for ``ct.interconnect``.

        Returns
        -------
        DualIDCController
            For the problem's s, n, p, with this scenario's settings.
        """
        pr = self.problem
        Q1, Q2, Q_delta = self.cost_weights()
        Q3 = None if self.q3_fraction is None else -self.q3_fraction * Q1
        return DualIDCController(
            self.s,
            pr.n,
            pr.p,
            hidden_f=self.hidden_f,
            hidden_g=self.hidden_g,
            approximator=self.approximator,
            estimator=self.estimator,
            mode=self.mode,
            probe_horizon=self.probe_horizon or DEFAULT_PROBE_HORIZON,
            horizon=self.horizon or 1,
            moves=min(self.moves, self.horizon or 1),
            preview=self.preview,
            Q1=Q1,
            Q2=Q2,
            Q3=Q3,
            Q_delta=Q_delta,
            R=self.r * np.eye(self.s),
            Q_rho=self.q_rho,  # c I for the approximator's N
            P0=self.p0,
            alpha=self.alpha,
            beta=self.beta,
            u_max=self.u_max,
            dt=self.dt,
            name=name,
            z0_bound=self.z0_bound,
            scales=self.scales,
            G0=constant_gain(self.gain_prior * self.nominal_gain())
            if self.gain_prior
            else None,
        )

    def nominal_gain(self) -> np.ndarray:
        """B_0 = S_y S_u^-1, the input gain of one normalised unit.

        The gain that moves each normalised output by one per normalised
        input (I without ``scales``): RLS-CE's initial gain, and with
        ``gain_prior`` b_0 the dual rows' nominal G0 = b_0 B_0.

        Returns
        -------
        ndarray, shape (s, s)
        """
        if self.scales is None:
            return np.eye(self.s)
        return np.diag(self.scales.y_scale / self.scales.u_scale)

    def cost_weights(self):
        """Q1, Q2 and Q_Delta of the law, in the plant's units.

        Q1 = q1 I, Q2 = q2 I and Q_Delta = q_delta I (None when 0); with
        ``scales``, relative to them: Q1 = q1 S_y^-2, Q2 = q2 S_u^-2,
        Q_Delta = q_delta S_u^-2, so that the weights are those of the
        normalised signals.

        Returns
        -------
        Q1, Q2 : ndarray, shape (s, s)
        Q_delta : ndarray, shape (s, s), or None
        """
        y = u = np.ones(self.s)
        if self.scales is not None:
            y, u = self.scales.y_scale, self.scales.u_scale
        Q_delta = self.input_change_weight()
        if Q_delta is not None:
            Q_delta = np.diag(self.q_delta / u**2)
        return np.diag(self.q1 / y**2), np.diag(self.q2 / u**2), Q_delta

    def input_change_weight(self) -> np.ndarray | None:
        """Q_Delta = q_delta I for a controller's ``Q_delta``; None when 0.

        Returns
        -------
        ndarray, shape (s, s), or None
        """
        return self.q_delta * np.eye(self.s) if self.q_delta else None

    def reference(self) -> np.ndarray:
        """y_d_0 ... y_d_{n_steps}, shape (s, n_steps + 1) (one sample ahead)."""
        return self.problem.make_reference(self.n_steps + 1, self.dt)

    def initial_plant_state(self, plant_seqs=None):
        """The plant state at k = 0 (None: zeros), per trial if drawn.

        Parameters
        ----------
        plant_seqs : sequence of SeedSequence, optional
            One plant stream per trial (:func:`~dualadapt.study.simulate.plant_stream`),
            used when the problem draws its initial state (``x0_draw``).

        Returns
        -------
        ndarray, shape (nstates,) or (trials, nstates), or None
        """
        draw = self.problem.x0_draw
        if draw is not None and plant_seqs is not None:
            return np.stack(
                [np.asarray(draw(np.random.default_rng(q)), float) for q in plant_seqs]
            )
        x0 = self.problem.x0
        return None if x0 is None else np.asarray(x0, dtype=float)


#: The paper preset (docs/design.md), dual UKF mode.
PAPER = Scenario()
