"""Equal-budget tuning of the rows with Optuna, and the settings file.

Every row of a comparison gets the same budget: ``budget`` evaluations,
each a Monte Carlo run of the same ``trials`` training trials of one
setting (:func:`~dualadapt.tune`), then its finalists (the default and
the best few) on fresh trials, which choose among them. The first
evaluation of a row is its default, and the default is always a finalist,
so a tuned row is never worse than the untuned one on the trials that
chose it. The training seed :data:`~dualadapt.study.TUNING_SEED` is
disjoint from the seeds of the reported studies. The settings chosen are
written to a JSON file (:func:`~dualadapt.write_settings`,
:func:`~dualadapt.read_settings`) that :func:`~dualadapt.study.run_study`
and ``dualadapt study --settings`` apply.

What is tuned, per row (:data:`~dualadapt.study.SEARCH_SPACES`, and
:func:`~dualadapt.study.search_space` on a scenario): the dual and IDC rows
(UKF-, EKF-, SRUKF-) the :class:`~dualadapt.study.scenario.Scenario` fields
of their filter, law and model (q2, p0, q_rho, z0_bound, q_delta,
gain_prior), and where they look H > 1 samples ahead their horizon in
1 .. H; RLS-CE q2 and q_delta; the baselines MRAC, STR, MFAC,
NN-GD-CE and GPC the keyword arguments of their constructors, over ranges
around the grids of docs/experiments/tune_baselines.py. The rows that have
nothing to tune (Known-model, the Gain- rows) have an empty space, and
:func:`~dualadapt.tune` refuses them.

Optuna is an optional dependency (``pip install "dualadapt[tune]"``),
imported by :func:`~dualadapt.tune` only.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import numbers
import os
import re
import time
import warnings
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .._validation import (
    check_choice,
    check_positive_int,
    did_you_mean,
    parameter_error,
)
from ..control.baselines import (
    GPCController,
    MFACController,
    MRACController,
    NNGDCEController,
    STRController,
)
from ..control.baselines.rls_ce import RLS_PRESET
from . import registry
from .checkpoints import ResumeMismatch, _differences
from .datafiles import atomic_write
from .executors import check_scheduler, default_jobs
from .problem import Problem
from .scenario import Scenario

__all__ = [
    "FORBIDDEN_FIELDS",
    "SEARCH_SPACES",
    "SETTINGS_FORMAT",
    "TUNING_SEED",
    "Tunable",
    "TuningResult",
    "check_settings",
    "read_settings",
    "search_space",
    "tune",
    "write_settings",
]

#: Root seed of the training trials: trial t of an evaluation is
#: ``SeedSequence(2024, spawn_key=(t,))``. The reported studies use the
#: roots 0 and 1, and the earlier defaults were chosen on 1000, so no
#: reported trial and no trial that chose a default is a training trial
#: (different roots give independent streams).
TUNING_SEED = 2024

#: Finalists of :func:`~dualadapt.tune` by default: the default and the two
#: best other evaluations run again on fresh trials, which choose among them.
FINALISTS = 2

#: The ``format`` entry of a settings file, and its ``version``.
SETTINGS_FORMAT = ("dualadapt-settings", 1)

#: Scenario fields a settings row may not set: they are the problem's or
#: the study's (what is controlled and how a trial is scored), or the row's
#: identity (its estimator and law).
FORBIDDEN_FIELDS = (
    "problem",
    "n_steps",
    "dt",
    "noise_var",
    "u_max",
    "y_bound",
    "estimator",
    "mode",
    "scales",  # the problem's (dualadapt.study.defaults), not a number to tune
)

#: The keys of a settings row.
_ROW_KEYS = ("scenario", "controller")

#: Startup trials of the TPE sampler: random settings, the default among
#: them, before the sampler models the results. Optuna's default, 10,
#: left two evaluations of the budget of 12 that the reported tables use
#: to the model: a random search, which favours the rows with the fewest
#: dimensions. Four is a third of that budget (docs/benchmarks.md, "Every
#: row tuned on one budget"). One number for every budget, so that a
#: longer run continues a shorter one's draws.
_STARTUP_TRIALS = 4

#: The sampler, as the journals and the settings file record it.
_SAMPLER = {"name": "TPESampler", "n_startup_trials": _STARTUP_TRIALS}


@dataclass(frozen=True)
class Tunable:
    """One tuned setting of a row: its name, its range and where it goes.

    Parameters
    ----------
    name : str
        A :class:`~dualadapt.study.scenario.Scenario` field (``target =
        "scenario"``) or a keyword argument of the row's factory
        (``target = "controller"``, passed through
        :func:`~dualadapt.study.registry.build_controller`).
    low, high : float
        The range, ``low <= value <= high``.
    log : bool
        Sample log-uniformly (``low > 0``), else uniformly.
    integer : bool
        An integer setting (``low`` and ``high`` integers).
    zero : bool
        The setting may also be exactly 0: a switch ``use_<name>`` (False:
        0) is tuned first, then the value in [low, high] where it is on.
    target : {"scenario", "controller"}
        Where the value goes.
    default : float, optional
        The untuned value, for the first evaluation's record. None: the
        scenario's field (``target = "scenario"``); for a controller
        argument with no default given, the first evaluation records no
        value for it (it still runs the untuned row).

    Examples
    --------
    >>> q_delta = Tunable("q_delta", 1e-4, 1.0, log=True, zero=True)
    >>> q_delta.fixed(0.0)  # the paper's default: the switch off
    {'use_q_delta': False}
    >>> q_delta.fixed(0.01)
    {'use_q_delta': True, 'q_delta': 0.01}
    """

    name: str
    low: float
    high: float
    log: bool = False
    integer: bool = False
    zero: bool = False
    target: str = "scenario"
    default: float | None = None

    def __post_init__(self):
        owner = "Tunable"
        if not isinstance(self.name, str) or not self.name:
            raise parameter_error("name", owner, "be a non-empty str", self.name)
        check_choice(self.target, ("scenario", "controller"), "target", owner)
        for key in ("low", "high"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise parameter_error(key, owner, "be a real number", value, TypeError)
            if not math.isfinite(value):
                raise parameter_error(key, owner, "be finite", value)
            if self.integer and value != int(value):
                raise parameter_error(key, owner, "be an integer (integer=True)", value)
        if not self.low < self.high:
            raise parameter_error("high", owner, f"be > low = {self.low!r}", self.high)
        if self.log and not self.low > 0:
            raise parameter_error("low", owner, "be > 0 (log=True)", self.low)

    def suggest(self, trial):
        """The value of this setting in an Optuna trial.

        Parameters
        ----------
        trial : optuna.Trial

        Returns
        -------
        float or int
            0 where the ``use_<name>`` switch of a ``zero`` setting is off.
        """
        switch = f"use_{self.name}"
        if self.zero and not trial.suggest_categorical(switch, (False, True)):
            return 0.0
        if self.integer:
            return trial.suggest_int(
                self.name, int(self.low), int(self.high), log=self.log
            )
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)

    def fixed(self, default) -> dict:
        """The Optuna parameters that stand for ``default`` (the first trial's).

        Parameters
        ----------
        default : float or None
            The untuned value; None or a non-number: none.

        Returns
        -------
        dict
            Parameter name -> value, for ``study.enqueue_trial``.
        """
        if isinstance(default, bool) or not isinstance(default, numbers.Real):
            return {}
        if self.zero and default == 0:
            return {f"use_{self.name}": False}
        value = int(default) if self.integer else float(default)
        return {**({f"use_{self.name}": True} if self.zero else {}), self.name: value}


def _constructor_default(cls, name: str):
    return inspect.signature(cls).parameters[name].default


def _controller_space(cls, ranges) -> tuple[Tunable, ...]:
    return tuple(
        Tunable(
            name,
            low,
            high,
            target="controller",
            default=_constructor_default(cls, name),
            **options,
        )
        for name, low, high, options in ranges
    )


#: The filter's and the law's settings of the dual and IDC rows.
_IDC_SPACE = (
    Tunable("q2", 1e-4, 1.0, log=True),
    Tunable("p0", 1e-3, 10.0, log=True),
    Tunable("q_rho", 1e-10, 1e-3, log=True),
    Tunable("z0_bound", 0.02, 1.0),
    Tunable("q_delta", 1e-4, 1.0, log=True, zero=True),
    Tunable("gain_prior", 0.1, 3.0, log=True, zero=True),
)

_LOG = {"log": True}

#: The baselines: ranges around the grids of docs/experiments/tune_baselines.py
#: (MRAC gamma 0.1-1, alpha 0.1-1; STR lam 0.95-0.999; MFAC rho 0.3-1,
#: lambda_ 0.1-2; NN-GD-CE eta 0.1-1, mu 0.1-1), and GPC's horizon N2, its
#: control weight lam and its forgetting factor.
_BASELINE_SPACES = {
    "MRAC": _controller_space(
        MRACController, [("gamma", 0.01, 10.0, _LOG), ("alpha", 0.01, 10.0, _LOG)]
    ),
    "STR": _controller_space(
        STRController, [("lam", 0.9, 0.9999, {}), ("n_a", 1, 2, {"integer": True})]
    ),
    "MFAC": _controller_space(
        MFACController, [("rho", 0.05, 1.0, {}), ("lambda_", 0.01, 10.0, _LOG)]
    ),
    "NN-GD-CE": _controller_space(
        NNGDCEController, [("eta", 0.01, 1.9, _LOG), ("mu", 0.01, 10.0, _LOG)]
    ),
    "GPC": _controller_space(
        GPCController,
        [
            ("N2", 2, 30, {"integer": True}),
            ("lam", 1e-4, 10.0, _LOG),
            ("forgetting", 0.9, 0.9999, {}),
        ],
    ),
}


#: RLS-CE's prior P0 and random walk Q_theta (numbers c for c I, on the
#: scenario's scales: the registry's RLS-CE row).
_RLS_SPACE = (
    Tunable("P0", 1e-3, 1e2, log=True, target="controller", default=RLS_PRESET["P0"]),
    Tunable(
        "Q_theta",
        1e-8,
        1.0,
        log=True,
        target="controller",
        default=RLS_PRESET["Q_theta"],
    ),
)


def _default_space(name: str) -> tuple[Tunable, ...]:
    if name.startswith(("UKF-", "EKF-", "SRUKF-")):
        return _IDC_SPACE
    if name == "RLS-CE":  # q2, q_delta, and the RLS prior and random walk
        return (_IDC_SPACE[0], _IDC_SPACE[4], *_RLS_SPACE)
    return _BASELINE_SPACES.get(name, ())


#: Row name -> its search space, a tuple of :class:`~dualadapt.study.Tunable`,
#: for every row the package registers; empty for the rows with nothing to
#: tune (Known-model, the Gain- rows). On a scenario whose dual rows look
#: H > 1 samples ahead, :func:`search_space` adds their horizon.
#: ``tune(..., space=...)`` replaces a row's.
SEARCH_SPACES = MappingProxyType(
    {name: _default_space(name) for name in registry.controller_names()}
)


def _row_horizon(row: str, scenario: Scenario) -> int:
    """The horizon row ``row`` looks ahead on ``scenario`` (1: one step)."""
    if not row.startswith(("UKF-", "EKF-", "SRUKF-")):
        return 1
    if row.endswith("-Predictive"):
        return registry.predictive_horizon(scenario)
    return scenario.horizon or 1


def search_space(row: str, scenario: Scenario) -> tuple[Tunable, ...]:
    """Row ``row``'s search space on ``scenario``.

    Its :data:`SEARCH_SPACES` entry; for a dual or IDC row whose law looks
    H > 1 samples ahead on ``scenario`` (the scenario's ``horizon``, or a
    predictive row's horizon from the problem), also that horizon, an
    integer in 1 .. H drawn log-uniformly. The default H is the first
    evaluation, as every default is; H = 1 is the one-step law on the same
    model and regressor. The probing and predictive rows get it only where
    H > 2: their probing law looks two samples ahead at H = 1 and 2 alike
    and composes with the horizon only above 2
    (:mod:`dualadapt.control.probing`), so at H = 2 the horizon would be a
    dimension that changes nothing. A predictive row on a scenario without
    a ``horizon`` (``fit=False``) draws H in 2 .. H: at H = 1 its factory
    builds the one-step probing row on the scenario's own model and
    regressor, not on the predictive rows' ARX + MLP model.

    Parameters
    ----------
    row : str
        A registered row name.
    scenario : Scenario

    Returns
    -------
    tuple of Tunable

    Raises
    ------
    ValueError
        For a row that is not registered.
    TypeError
        For a ``scenario`` that is not a Scenario.

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.study import search_space
    >>> from dualadapt.problems import PROBLEMS
    >>> tank = da.Scenario.for_problem(PROBLEMS["quadruple-tank-non-min-phase"])
    >>> search_space("UKF-Dual", tank)[-1]
    Tunable(name='horizon', low=1, high=45, log=True, integer=True, zero=False, \
target='scenario', default=None)
    >>> [t.name for t in search_space("UKF-Dual", da.PAPER)][-1]
    'gain_prior'
    """
    owner = "search_space"
    known = registry.controller_names()
    check_choice(row, known, "row", owner, f"be among {list(known)}")
    if not isinstance(scenario, Scenario):
        raise parameter_error("scenario", owner, "be a Scenario", scenario, TypeError)
    space = SEARCH_SPACES.get(row, ())
    horizon = _row_horizon(row, scenario)
    # the probing law looks two samples ahead already: H = 1 and 2 are one law
    shortest = 3 if row.endswith(("-Probing", "-Predictive")) else 2
    if horizon >= shortest:
        if scenario.horizon is None:  # a predictive row's H from the problem
            # at H = 1 its factory builds the probing row on another model
            tunable = Tunable("horizon", 2, horizon, log=True, integer=True)
            space = (*space, dataclasses.replace(tunable, default=horizon))
        else:
            space = (*space, Tunable("horizon", 1, horizon, log=True, integer=True))
    return tuple(space)


# -- the settings format -----------------------------------------------------
def _plain(value):
    """``value`` with numpy scalars as Python ones (for JSON)."""
    return value.item() if isinstance(value, np.generic) else value


def _setting_error(owner, expectation, value, kind=ValueError, choices=()):
    error = parameter_error("settings", owner, expectation, value, kind)
    return type(error)(f"{error}{did_you_mean(value, choices)}")


#: The constructors behind the baselines' factories, whose keyword
#: arguments a settings row's "controller" part may give.
_CONSTRUCTORS = {
    "MRAC": MRACController,
    "STR": STRController,
    "MFAC": MFACController,
    "NN-GD-CE": NNGDCEController,
    "GPC": GPCController,
}

#: Constructor arguments the factories set from the scenario (its sizes,
#: bound and period) or that name the system.
_SET_BY_FACTORY = ("s", "n", "p", "u_max", "dt", "name", "inputs", "outputs")


def _controller_keywords(row: str) -> list[str] | None:
    """The keyword arguments row ``row``'s factory takes; None: any."""
    cls = _CONSTRUCTORS.get(row)
    if cls is not None:
        params = inspect.signature(cls).parameters.values()
        return [p.name for p in params if p.name not in _SET_BY_FACTORY]
    params = list(inspect.signature(registry._FACTORIES[row]).parameters.values())
    if any(p.kind is p.VAR_KEYWORD for p in params[1:]):
        return None
    return [p.name for p in params[1:] if p.kind is not p.VAR_POSITIONAL]


def check_settings(settings, owner: str = "check_settings") -> dict:
    """Check per-row settings and return them in their full form.

    Parameters
    ----------
    settings : mapping
        Row name -> ``{"scenario": {...}, "controller": {...}}``: Scenario
        field overrides and keyword arguments of the row's factory (either
        may be left out). The names must be registered
        (:func:`~dualadapt.study.registry.controller_names`).
    owner : str
        Who is checking, for the error messages.

    Returns
    -------
    dict
        Row -> ``{"scenario": dict, "controller": dict}``, numpy scalars
        as Python numbers.

    Raises
    ------
    TypeError
        If ``settings`` or a part of it is not a mapping with str keys.
    ValueError
        For an unknown row, an unknown key of a row, a field that is not a
        Scenario field, one of :data:`~dualadapt.study.FORBIDDEN_FIELDS`, or
        a keyword the row's factory does not take; the message names the
        row and the key.

    Examples
    --------
    >>> check_settings({"UKF-Dual": {"scenario": {"q2": 0.05}}})
    {'UKF-Dual': {'scenario': {'q2': 0.05}, 'controller': {}}}
    >>> check_settings({"UKF-Dual": {"scenario": {"n_steps": 10}}})
    Traceback (most recent call last):
    ...
    ValueError: The 'settings' parameter of check_settings must not set 'n_steps' ...
    """
    if not isinstance(settings, Mapping):
        raise parameter_error(
            "settings", owner, "be a mapping of row names", settings, TypeError
        )
    known = registry.controller_names()
    scenario_fields = [f.name for f in fields(Scenario)]
    out = {}
    for row, entry in settings.items():
        check_choice(row, known, "settings", owner, f"name rows among {list(known)}")
        if not isinstance(entry, Mapping):
            raise _setting_error(
                owner,
                f"map row {row!r} to {{'scenario': {{...}}, 'controller': {{...}}}}",
                entry,
                TypeError,
            )
        for key in entry:
            if key not in _ROW_KEYS:
                raise _setting_error(
                    owner,
                    f"have only the keys 'scenario' and 'controller' in row {row!r}",
                    key,
                    choices=_ROW_KEYS,
                )
        parts = {}
        for key in _ROW_KEYS:
            part = entry.get(key, {})
            if not isinstance(part, Mapping) or not all(
                isinstance(k, str) for k in part
            ):
                raise _setting_error(
                    owner,
                    f"have a dict with str keys as the {key!r} of row {row!r}",
                    part,
                    TypeError,
                )
            parts[key] = {k: _plain(v) for k, v in part.items()}
        for name in parts["scenario"]:
            if name in FORBIDDEN_FIELDS:
                raise _setting_error(
                    owner,
                    f"not set {name!r} in row {row!r}: the problem and the study "
                    f"fix {', '.join(FORBIDDEN_FIELDS)}; a row sets its own only",
                    name,
                )
            if name not in scenario_fields:
                raise _setting_error(
                    owner,
                    f"set only Scenario fields in the 'scenario' of row {row!r}",
                    name,
                    choices=scenario_fields,
                )
        allowed = _controller_keywords(row)
        for name in parts["controller"]:
            if allowed is not None and name not in allowed:
                raise _setting_error(
                    owner,
                    f"give in the 'controller' of row {row!r} only keyword "
                    f"arguments of its factory ({', '.join(allowed) or 'none'})",
                    name,
                    choices=allowed,
                )
        out[row] = parts
    return out


def _problem_name(problem, owner: str) -> str:
    if isinstance(problem, Scenario):
        problem = problem.problem
    if isinstance(problem, Problem):
        return problem.name
    if isinstance(problem, str) and problem:
        return problem
    raise parameter_error(
        "problem",
        owner,
        "be a problem's name, a Problem or a Scenario",
        problem,
        TypeError,
    )


def _finite_or_none(value):
    value = float(value)
    return value if math.isfinite(value) else None


def write_settings(
    path: str | os.PathLike,
    rows: Mapping,
    *,
    problem,
    tuning: Mapping | None = None,
) -> Path:
    """Write per-row settings to a settings file (JSON), atomically.

    The file::

        {"format": "dualadapt-settings", "version": 1, "problem": "paper",
         "rows": {"UKF-Dual": {"scenario": {"q2": 0.05}, "controller": {}}},
         "tuning": {"budget": 20, "trials": 20, "seed": 2024, ...}}

    Parameters
    ----------
    path : path
        The file; its directory is created.
    rows : mapping
        Row -> ``{"scenario": {...}, "controller": {...}}``
        (:func:`~dualadapt.study.check_settings`).
    problem : str, Problem or Scenario
        The problem the settings were chosen on (its name is stored).
    tuning : mapping, optional
        How they were chosen (budget, trials, seed, finalists, wall
        seconds, per row the default's and the chosen setting's training
        medians, ``best_median`` and ``best_evaluation`` naming the chosen
        one, and the finalists' fresh medians); JSON-serialisable,
        non-finite numbers as null.

    Returns
    -------
    Path
    """
    owner = "write_settings"
    doc = {
        "format": SETTINGS_FORMAT[0],
        "version": SETTINGS_FORMAT[1],
        "problem": _problem_name(problem, owner),
        "rows": check_settings(rows, owner),
    }
    if tuning is not None:
        doc["tuning"] = dict(tuning)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
    atomic_write(path, text.encode())
    return path


def read_settings(path: str | os.PathLike, *, problem=None) -> dict:
    """The per-row settings of a settings file (:func:`~dualadapt.write_settings`).

    Parameters
    ----------
    path : path
        A ``dualadapt-settings`` JSON file, version 1.
    problem : str, Problem or Scenario, optional
        Refuse a file chosen on another problem.

    Returns
    -------
    dict
        Row -> ``{"scenario": dict, "controller": dict}``, checked
        (:func:`~dualadapt.study.check_settings`).

    Raises
    ------
    ValueError
        If the file is not a settings file of this version, was chosen on
        another problem than ``problem``, or has a bad row
        (:func:`~dualadapt.study.check_settings`).
    """
    owner = "read_settings"
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not a settings file: not JSON ({exc})") from None
    fmt, version = SETTINGS_FORMAT
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(
            f"{path} is not a settings file: its 'format' must be {fmt!r}, got {got!r}"
        )
    if doc.get("version") != version:
        raise ValueError(
            f"{path} is a settings file of version {doc.get('version')!r}; this "
            f"dualadapt reads version {version}"
        )
    if problem is not None:
        want = _problem_name(problem, owner)
        if doc.get("problem") != want:
            raise ValueError(
                f"{path} holds settings chosen on the problem "
                f"{doc.get('problem')!r}, not on {want!r}: tune them on this "
                "problem (dualadapt tune)"
            )
    return check_settings(doc.get("rows", {}), f"read_settings ({path.name})")


# -- tuning ------------------------------------------------------------------
@dataclass
class TuningResult:
    """Outcome of :func:`~dualadapt.tune`.

    Attributes
    ----------
    settings : dict[str, dict]
        Row -> the chosen setting, ``{"scenario": {...}, "controller":
        {...}}``; both empty where the default was chosen.
    default : dict[str, float]
        Row -> the training median of its default (the first evaluation).
    best : dict[str, float]
        Row -> the training median of the chosen setting. With
        ``finalists=0`` the lowest, <= ``default[row]``; else the fresh
        trials chose, and it may be higher.
    history : dict[str, list[dict]]
        Row -> its evaluations in order: ``{"evaluation", "setting",
        "median", "seconds"}`` each.
    config : dict
        Problem, budget, trials, seed, finalists, chunk and the search
        spaces.
    wall_time : float
        Seconds this call took.
    files : dict[str, Path]
        ``settings.json`` and the journals, when ``out`` was given.
    chosen : dict[str, int]
        Row -> the evaluation (index into ``history[row]``) chosen.
    finalists : dict[str, list[dict]]
        Row -> its finalists, the default first, then by training median:
        ``{"evaluation", "median", "fresh_median"}`` each, ``fresh_median``
        the median on the fresh trials (inf as in ``median``). Empty where
        ``finalists=0`` or where the default was the only candidate.
    """

    settings: dict
    default: dict
    best: dict
    history: dict
    config: dict
    wall_time: float = 0.0
    files: dict = field(default_factory=dict)
    chosen: dict = field(default_factory=dict)
    finalists: dict = field(default_factory=dict)


def _import_optuna():
    try:
        import optuna
    except ImportError:
        raise ImportError(
            'tune needs Optuna: pip install "dualadapt[tune]" (or pip install optuna)'
        ) from None
    try:  # Optuna >= 4.0
        from optuna.storages.journal import JournalFileBackend
    except ImportError:  # Optuna 3.x
        from optuna.storages import JournalFileStorage as JournalFileBackend
    return optuna, JournalFileBackend


def _journal_path(out: Path, row: str) -> Path:
    return out / "journals" / (re.sub(r"[^A-Za-z0-9._-]", "_", row) + ".journal")


def _check_space(space, controllers, owner, scenario) -> dict:
    spaces = {row: search_space(row, scenario) for row in controllers}
    if space is None:
        return spaces
    if not isinstance(space, Mapping):
        raise parameter_error(
            "space", owner, "be a mapping of row -> Tunables", space, TypeError
        )
    for row, tunables in space.items():
        check_choice(
            row, controllers, "space", owner, f"name rows among {list(controllers)}"
        )
        tunables = tuple(tunables)
        if not all(isinstance(t, Tunable) for t in tunables):
            raise parameter_error(
                "space", owner, f"give Tunables for row {row!r}", tunables, TypeError
            )
        names = [t.name for t in tunables]
        if len(set(names)) != len(names):
            raise parameter_error(
                "space", owner, f"name each setting of row {row!r} once", names
            )
        probe = {
            "scenario": {t.name: t.low for t in tunables if t.target == "scenario"},
            "controller": {t.name: t.low for t in tunables if t.target == "controller"},
        }
        check_settings({row: probe}, f"{owner} (space)")
        spaces[row] = tunables
    return spaces


def _sampler_seed(seed: int, row: str, evaluation: int) -> int:
    """The TPE sampler's seed of one evaluation of one row.

    From the evaluation's index, not Optuna's trial number, so that a
    resumed run asks for the same settings as one never interrupted.
    """
    key = [seed, zlib.crc32(row.encode()), evaluation]
    return int(np.random.SeedSequence(key).generate_state(1)[0])


def _setting(trial, tunables) -> dict:
    setting = {"scenario": {}, "controller": {}}
    for t in tunables:
        setting[t.target][t.name] = t.suggest(trial)
    return setting


def _default_params(tunables, scenario) -> dict:
    params = {}
    for t in tunables:
        default = t.default
        if default is None and t.target == "scenario":
            default = getattr(scenario, t.name)
        params.update(t.fixed(default))
    return params


def tune(
    study,
    controllers: Sequence[str] | None,
    budget: int,
    trials: int = 20,
    seed: int = TUNING_SEED,
    *,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    space: Mapping[str, Sequence[Tunable]] | None = None,
    finalists: int = FINALISTS,
    finalist_trials: int | None = None,
) -> TuningResult:
    r"""Tune each row with the same budget, on training trials, with Optuna.

    For each row an Optuna study (TPE, seeded, so a run is repeatable)
    makes ``budget`` evaluations: the row's default, then random draws,
    then from the fifth on TPE's (4 start-up trials where Optuna's
    default is 10, so that a budget of 12 is not a random search).
    An evaluation runs the row with one
    setting on trials ``0 .. trials - 1`` of the root ``seed``
    (:func:`~dualadapt.study.run_study` with ``settings``) and scores it
    by the median training cost, a diverged trial counting as inf:

    .. math::

        J = \operatorname{median}_t \tilde C_t, \qquad
        \tilde C_t = C_t \text{ unless trial } t \text{ diverged, else } \infty

    so a setting that diverges in half its trials or more scores inf.

    The lowest of ``budget`` such medians is biased low: with ten trials of
    heavy-tailed costs, a setting that was lucky on them wins. So the
    choice is made on fresh trials: the row's finalists, its default and
    the ``finalists`` other evaluations with the lowest finite training
    medians (distinct settings), each run on the ``finalist_trials``
    trials ``trials .. trials + finalist_trials - 1`` of the same root
    seed, none of them a training trial. The finalist with the lowest
    median J there is the row's setting. The first evaluation of each row
    is its default (the untuned row), and the default is always a
    finalist, so the tuned row is never worse than the default on the
    trials that chose it. Ties on the fresh trials go to the default, then
    to the lower training median; ties on training medians to the earlier
    evaluation. Every row gets the same number of finalists and fresh
    trials, so the budget stays equal, except that a draw scoring inf on
    the training trials, or repeating a finalist's setting, is no
    finalist: a row with fewer such draws reruns fewer, and where only
    the default is left it is kept without fresh trials.

    Parameters
    ----------
    study : Scenario or Problem
        The experiment, as in :func:`~dualadapt.study.run_study`.
    controllers : sequence of str or None
        The rows to tune; each must have a search space (Known-model and
        the Gain- rows have none and are refused). None: the rows a study
        runs by default that have one.
    budget : int
        Evaluations per row, >= 1, the same for every row.
    trials : int
        Training trials per evaluation.
    seed : int
        Root seed of the training trials; default :data:`~dualadapt.study.TUNING_SEED`
        (2024), disjoint from the reported studies' 0 and 1 and from the
        1000 that earlier defaults were chosen on.
    out : path, optional
        Directory for the Optuna journals (``journals/ROW.journal``, one
        per row) and ``settings.json``, rewritten after each row.
    resume : bool
        Continue the journals in ``out`` up to ``budget`` evaluations per
        row; the evaluations done are reused, not rerun. Without it, a
        journal already in ``out`` is refused.
    jobs : int, optional
        Worker processes of each evaluation (default: the cores
        available); the trials are split into ``ceil(trials / jobs)``-trial
        units so that every worker has one.
    scheduler : str, optional
        As in :func:`~dualadapt.study.run_study`.
    progress : callable, optional
        Called as ``progress(done, total)`` in evaluations.
    space : mapping, optional
        Row -> sequence of :class:`~dualadapt.study.Tunable`, in place of the row's
        :func:`~dualadapt.study.search_space` on the scenario (its
        :data:`~dualadapt.study.SEARCH_SPACES` entry, and the horizon where
        the row looks more than one step ahead).
    finalists : int
        Evaluations besides the default that run again on the fresh
        trials, >= 0; default :data:`~dualadapt.study.FINALISTS` (2). 0:
        no fresh trials, the lowest training median chooses (the
        ``tune`` of dualadapt 0.1).
    finalist_trials : int, optional
        Fresh trials per finalist; default ``2 * trials``. Their medians
        are stored in the journals, so a resumed run does not rerun them.

    Returns
    -------
    TuningResult

    Raises
    ------
    ImportError
        Without Optuna (``pip install "dualadapt[tune]"``).
    ValueError
        For a bad argument, a row with nothing to tune, or ``resume``
        without ``out``.
    FileExistsError
        If ``out`` holds tuning journals and ``resume`` is False.
    ResumeMismatch
        If ``resume`` and a journal in ``out`` comes from another
        configuration (problem, scenario, trials, seed or space).

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.problems import PROBLEMS
    >>> scenario = da.Scenario.for_problem(PROBLEMS["integrator-unknown-gain"])
    >>> result = da.tune(scenario.with_(n_steps=20), ["STR"], budget=3, trials=4,
    ...                  jobs=1)
    >>> result.history["STR"][0]["setting"]  # the first is the default
    {'scenario': {}, 'controller': {}}
    >>> finals = result.finalists["STR"]  # the default, then by training median
    >>> sorted(f["evaluation"] for f in finals)
    [0, 1, 2]
    >>> chosen = next(f for f in finals if f["evaluation"] == result.chosen["STR"])
    >>> chosen["fresh_median"] <= finals[0]["fresh_median"]  # finals[0]: the default
    True
    """
    from .montecarlo import _run_study

    start = time.perf_counter()
    scenario, controllers, spaces, out = _check_tune(study, controllers, space, out)
    owner = "tune"
    budget = check_positive_int(budget, "budget", owner)
    trials = check_positive_int(trials, "trials", owner)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise parameter_error("seed", owner, "be an integer >= 0", seed)
    seed = int(seed)
    if (
        isinstance(finalists, bool)
        or not isinstance(finalists, (int, np.integer))
        or finalists < 0
    ):
        raise parameter_error("finalists", owner, "be an integer >= 0", finalists)
    finalists = int(finalists)
    if finalist_trials is None:
        finalist_trials = 2 * trials
    finalist_trials = check_positive_int(finalist_trials, "finalist_trials", owner)
    jobs = default_jobs() if jobs is None else check_positive_int(jobs, "jobs", owner)
    scheduler = check_scheduler(scheduler)
    if resume and out is None:
        raise parameter_error(
            "resume", owner, "come with out (the directory of the journals)", resume
        )
    found = [] if out is None else sorted(out.glob("journals/*.journal"))
    if found and not resume:
        raise FileExistsError(
            f"The 'resume' parameter of tune must be True to continue the "
            f"tuning journals in {out} ({', '.join(p.name for p in found)}); "
            "pass resume=True (--resume) or use another out directory."
        )
    journals = {} if out is None else {r: _journal_path(out, r) for r in controllers}

    optuna, backend = _import_optuna()
    from optuna.trial import TrialState

    def evaluate(row, setting, chunk, n=trials, first=0) -> float:
        res = _run_study(
            scenario,
            [row],
            n,
            seed,
            jobs=jobs,
            out=None,
            resume=False,
            scheduler=scheduler,
            progress=None,
            chunk=chunk,
            settings={row: setting},
            first_trial=first,
            _owner=owner,
        )
        # the objective: the median cost, a diverged trial counting as inf
        return res.median_diverged_as_inf(row)

    result = TuningResult({}, {}, {}, {}, {})
    records = {}
    # progress in evaluations: the budget, then at most 1 + finalists reruns
    others = min(finalists, budget - 1)
    per_row = budget + (others + 1 if others else 0)
    total, done = len(controllers) * per_row, 0
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no line per trial
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            opened = {}
            for row in controllers:  # every journal checked before evaluating
                config = {
                    "row": row,
                    "scenario": scenario.to_dict(),
                    "trials": trials,
                    "seed": seed,
                    "space": [dataclasses.asdict(t) for t in spaces[row]],
                    "sampler": _SAMPLER,
                }
                opened[row] = _open_study(
                    optuna,
                    backend,
                    row,
                    json.loads(json.dumps(config)),  # as the journal stores it
                    math.ceil(trials / jobs),  # one unit per worker
                    journals.get(row),
                )
                ostudy = opened[row][0]
                done += min(budget, len(_finished(ostudy)))
                history = _history(ostudy, budget)
                if len(history) == budget:  # its finalists' reruns stored already
                    stored = ostudy.user_attrs  # one read of the journal
                    done += sum(
                        _fresh_key(h, finalist_trials) in stored
                        for h in _finalists(history, finalists)
                    )
            if progress:
                progress(done, total)
            for row in controllers:
                ostudy, chunk = opened[row]
                defaults = _default_params(spaces[row], scenario)
                while (evaluation := len(_finished(ostudy))) < budget:
                    sampler_seed = _sampler_seed(seed, row, evaluation)
                    trial, setting = _ask(
                        optuna, ostudy, spaces[row], defaults, sampler_seed
                    )
                    try:
                        value = evaluate(row, setting, chunk)
                    except BaseException:
                        ostudy.tell(trial, state=TrialState.FAIL)
                        raise
                    ostudy.tell(trial, value)
                    done += 1
                    if progress:
                        progress(done, total)
                history = _history(ostudy, budget)
                picks = _finalists(history, finalists)
                fresh, fresh_seconds = [], 0.0
                attrs = ostudy.user_attrs  # one read of the journal per row
                for h in picks:
                    key = _fresh_key(h, finalist_trials)
                    stored = attrs.get(key)
                    if stored is None:  # not stored by a run before
                        tic = time.perf_counter()
                        value = evaluate(
                            row, h["setting"], chunk, finalist_trials, trials
                        )
                        stored = {
                            "median": _finite_or_none(value),
                            "seconds": time.perf_counter() - tic,
                        }
                        ostudy.set_user_attr(key, stored)
                        done += 1
                        if progress:
                            progress(done, total)
                    median = stored["median"]
                    fresh.append(math.inf if median is None else float(median))
                    fresh_seconds += stored["seconds"]
                if len(picks) < per_row - budget:  # fewer finalists than allotted
                    done += per_row - budget - len(picks)
                    if progress:
                        progress(done, total)
                if fresh:  # the fresh trials choose, the first of ties
                    best = picks[min(range(len(picks)), key=lambda i: fresh[i])]
                else:  # the lowest training median chooses, the first of ties
                    best = min(history, key=lambda h: h["median"])
                result.history[row] = history
                result.default[row] = history[0]["median"]
                result.best[row] = best["median"]
                result.settings[row] = best["setting"]
                result.chosen[row] = best["evaluation"]
                result.finalists[row] = [
                    {
                        "evaluation": h["evaluation"],
                        "median": h["median"],
                        "fresh_median": f,
                    }
                    for h, f in zip(picks, fresh, strict=True)
                ]
                records[row] = _row_record(
                    history, best, chunk, result.finalists[row], fresh_seconds
                )
                if out is not None:
                    result.files["settings.json"] = write_settings(
                        out / "settings.json",
                        result.settings,
                        problem=scenario,
                        tuning=_tuning_section(
                            budget,
                            trials,
                            seed,
                            optuna.__version__,
                            records,
                            finalists,
                            finalist_trials,
                        ),
                    )
    finally:
        optuna.logging.set_verbosity(verbosity)
    for path in journals.values():
        result.files[f"journals/{path.name}"] = path
    result.config = {
        "problem": scenario.problem.name,
        "budget": budget,
        "trials": trials,
        "seed": seed,
        "finalists": finalists,
        "finalist_trials": finalist_trials,
        "chunk": {row: records[row]["chunk"] for row in controllers},
        "space": {
            row: [dataclasses.asdict(t) for t in spaces[row]] for row in controllers
        },
    }
    result.wall_time = time.perf_counter() - start
    return result


def _check_tune(study, controllers, space, out):
    """The scenario, the rows, their search spaces and ``out`` of :func:`tune`."""
    from .montecarlo import default_controllers

    owner = "tune"
    scenario = Scenario.for_problem(study) if isinstance(study, Problem) else study
    if not isinstance(scenario, Scenario):
        raise parameter_error(
            "study", owner, "be a Scenario or a Problem", study, TypeError
        )
    if controllers is None:
        controllers = [n for n in default_controllers(scenario) if SEARCH_SPACES.get(n)]
    if isinstance(controllers, str):
        raise parameter_error(
            "controllers",
            owner,
            "be a sequence of row names, not a str",
            controllers,
            TypeError,
        )
    controllers = list(controllers)
    known = registry.controller_names()
    if not controllers:
        raise parameter_error(
            "controllers", owner, "name at least one row", controllers
        )
    for name in controllers:
        check_choice(name, known, "controllers", owner, f"be among {list(known)}")
    if len(set(controllers)) != len(controllers):
        raise parameter_error("controllers", owner, "name each row once", controllers)
    spaces = _check_space(space, controllers, owner, scenario)
    empty = [row for row in controllers if not spaces[row]]
    if empty:
        raise parameter_error(
            "controllers",
            owner,
            "name rows with something to tune (a search space: SEARCH_SPACES or "
            f"space=...); {empty} have none",
            empty,
        )
    return scenario, controllers, spaces, None if out is None else Path(out)


def _ask(optuna, ostudy, tunables, defaults: dict, sampler_seed: int):
    """The next evaluation of a row: its Optuna trial and its setting.

    The first is the default (enqueued unless evaluated already): the
    untuned row, its default values recorded as the trial's parameters.
    The sampler is seeded for this evaluation alone (by its index, not
    Optuna's trial number), so a resumed run asks what an uninterrupted
    one would have asked.
    """
    if not _has_default(ostudy):
        ostudy.enqueue_trial(defaults, user_attrs={"default": True})
    ostudy.sampler = optuna.samplers.TPESampler(
        seed=sampler_seed, n_startup_trials=_STARTUP_TRIALS, constant_liar=False
    )
    trial = ostudy.ask()
    if trial.user_attrs.get("default"):
        for t in tunables:  # the enqueued values, for the sampler's model
            if t.name in defaults or f"use_{t.name}" in defaults:
                t.suggest(trial)
        setting = {"scenario": {}, "controller": {}}
    else:
        setting = _setting(trial, tunables)
    trial.set_user_attr("setting", setting)
    return trial, setting


def _finalists(history, k) -> list[dict]:
    """The default and the ``k`` other evaluations of ``history`` with the
    lowest finite training medians, distinct settings, ties to the earlier;
    none where the default is the only candidate or ``k`` is 0."""
    picks = [history[0]]
    for h in sorted(history[1:], key=lambda h: (h["median"], h["evaluation"])):
        if len(picks) > k:
            break
        if math.isfinite(h["median"]) and all(
            h["setting"] != p["setting"] for p in picks
        ):
            picks.append(h)
    return picks if len(picks) > 1 else []


def _fresh_key(h, finalist_trials) -> str:
    """The journal's study attribute for evaluation ``h``'s fresh median."""
    return f"fresh:{finalist_trials}:{h['evaluation']}"


def _row_record(history, best, chunk, finalists, fresh_seconds) -> dict:
    """A row's entry in the settings file's ``tuning`` section."""
    return {
        "default_median": _finite_or_none(history[0]["median"]),
        "best_median": _finite_or_none(best["median"]),
        "best_evaluation": best["evaluation"],
        "evaluations": len(history),
        "finalists": [
            {
                "evaluation": f["evaluation"],
                "median": _finite_or_none(f["median"]),
                "fresh_median": _finite_or_none(f["fresh_median"]),
            }
            for f in finalists
        ],
        "chunk": chunk,
        "wall_seconds": sum(h["seconds"] for h in history) + fresh_seconds,
        "finalist_seconds": fresh_seconds,
    }


def _tuning_section(
    budget, trials, seed, optuna_version, rows, finalists, finalist_trials
) -> dict:
    fresh = finalists > 0 and budget > 1
    objective = "median training cost, a diverged trial counting as inf (null: inf)"
    if fresh:
        objective += (
            "; the finalists' median on the fresh trials "
            f"{trials} .. {trials + finalist_trials - 1} chooses (a row without "
            "finalists keeps its default)"
        )
    else:
        objective += "; the lowest chooses"
    return {
        "budget": budget,
        "trials": trials,
        "seed": seed,
        "finalists": finalists,
        "finalist_trials": finalist_trials if fresh else None,
        "objective": objective,
        "sampler": _SAMPLER,
        "optuna": optuna_version,
        "rows": rows,
    }


def _open_study(optuna, backend, row, config, chunk, path):
    """The Optuna study of ``row`` and its chunk: new, or loaded to resume.

    A loaded journal must hold the same configuration; it keeps the chunk
    it was started with (so a resumed run may use other ``jobs``), and the
    evaluations an interrupted run left running are marked failed.
    """
    from optuna.trial import TrialState

    storage = None
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        storage = optuna.storages.JournalStorage(backend(str(path)))
    ostudy = optuna.create_study(
        storage=storage, study_name=row, direction="minimize", load_if_exists=True
    )
    stored = ostudy.user_attrs.get("config")
    if stored is None:
        ostudy.set_user_attr("config", config)
        ostudy.set_user_attr("chunk", chunk)
        return ostudy, chunk
    if stored != config:
        differ = _differences(stored, config) or ["an unknown setting"]
        raise ResumeMismatch(
            f"The 'resume' parameter of tune needs the journal {path} to come "
            f"from the same configuration; it differs in {', '.join(differ)} "
            "(use another out directory, or drop --resume)."
        )
    for t in ostudy.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
    return ostudy, int(ostudy.user_attrs["chunk"])


def _finished(ostudy) -> list:
    from optuna.trial import TrialState

    return ostudy.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


def _has_default(ostudy) -> bool:
    """Whether the default is evaluated, or enqueued (``WAITING``)."""
    from optuna.trial import TrialState

    states = (TrialState.COMPLETE, TrialState.WAITING)
    return any(
        t.user_attrs.get("default")
        for t in ostudy.get_trials(deepcopy=False, states=states)
    )


def _history(ostudy, budget) -> list[dict]:
    """The first ``budget`` finished evaluations, in order (the default first)."""
    done = sorted(_finished(ostudy), key=lambda t: t.number)[:budget]
    return [
        {
            "evaluation": i,
            "setting": t.user_attrs["setting"],
            "median": float(t.value),
            "seconds": (t.datetime_complete - t.datetime_start).total_seconds(),
        }
        for i, t in enumerate(done)
    ]
