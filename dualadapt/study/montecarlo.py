"""Monte Carlo studies (Table I among them): seeds, units of work, the run.

Work is split into fixed *units*: one controller and one chunk of
consecutive trials. A unit's result depends only on its controller, its
trial indices and the root seed, never on which worker ran it or how many
there were, so ``--jobs 1``, ``--jobs 2`` and a Dask cluster give the same
costs to the last bit. The run hands the units to an executor
(:mod:`.executors`), stores each finished one (:mod:`.checkpoints`; a
restarted run with ``resume=True`` skips those) and writes the study's data,
``costs.csv`` and ``config.json`` (:mod:`.datafiles`);
:mod:`dualadapt.report` renders tables and plots from the result.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import check_choice, check_positive_int, parameter_error
from ..model.stepping import plant_signals
from .checkpoints import Checkpoints, ResumeMismatch, fingerprint
from .datafiles import costs_csv, write_files, write_results
from .defaults import warn_one_step_misfit
from .executors import check_scheduler, default_jobs, make_executor
from .problem import Problem
from .registry import (
    CONTROLLERS,
    build_controller,
    controller_applies,
    controller_names,
)
from .scenario import PAPER, PAPER_TABLE1, Scenario
from .simulate import (
    _plant_stepper,
    plant_stream,
    run_closed_loop,
    trial_noise,
    trial_streams,
)
from .statistics import paired_comparison, summarise
from .tuning import check_settings, read_settings

__all__ = [
    "CHUNK",
    "PAIRS",
    "StudyResult",
    "Table1Result",
    "check_study",
    "default_controllers",
    "run_study",
    "run_table1",
    "run_unit",
    "trial_seed",
    # their homes are .checkpoints, .datafiles and .executors; importable
    # from here as before
    "ResumeMismatch",
    "check_scheduler",
    "costs_csv",
    "default_jobs",
    "write_files",
    "write_results",
]

#: Paired comparisons reported beside the table (first is expected better).
PAIRS = (
    ("UKF-Dual", "UKF-Cautious"),
    ("UKF-Dual", "UKF-HCE"),
    ("UKF-Cautious", "UKF-HCE"),
    ("EKF-Dual", "EKF-Cautious"),
    ("EKF-Dual", "EKF-HCE"),
    ("EKF-Cautious", "EKF-HCE"),
    ("UKF-Dual", "EKF-Dual"),
    ("UKF-Cautious", "EKF-Cautious"),
    ("UKF-HCE", "EKF-HCE"),
    ("UKF-Dual", "RLS-CE"),
)

#: Trials per unit of work and checkpoint. The cost per trial-step falls
#: with the batch up to 100-170 trials (per-call overhead amortised; see
#: docs/performance.md), and a unit of the UKF is still under a second, so
#: an interrupted run loses little. Results do not depend on it.
CHUNK = 100


def trial_seed(seed: int, trial: int) -> np.random.SeedSequence:
    """Seed of trial ``trial``: ``SeedSequence(seed).spawn(n)[trial]``.

    Parameters
    ----------
    seed : int
        Root seed of the study, >= 0.
    trial : int
        Trial index, >= 0; the same for every controller, so trial ``trial``
        of each sees the same noise and z_0.

    Returns
    -------
    numpy.random.SeedSequence
        Independent of how many trials there are.
    """
    return np.random.SeedSequence(seed, spawn_key=(trial,))


def _simulate_trials(name, scenario, seed, trials, controller_settings=None):
    plant = scenario.plant()
    ctrl = build_controller(name, scenario, **(controller_settings or {}))
    streams = [trial_streams(trial_seed(seed, t)) for t in trials]
    sizes = (scenario.s, scenario.n_steps, scenario.noise_var)
    noise = np.array([trial_noise(noise_seq, *sizes) for noise_seq, _ in streams])
    # each controller draws its own start (z_0) from the trial's second stream
    draws = [draw_seq for _, draw_seq in streams]
    x0 = scenario.initial_plant_state(
        [plant_stream(trial_seed(seed, t)) for t in trials]
    )
    y_d = scenario.reference()
    signals = scenario.problem.signals
    trial = run_closed_loop(plant, ctrl, y_d, noise, x0=x0, rng=draws, **signals)
    return trial.cost, np.max(np.abs(trial.y), axis=(-2, -1))


#: The numerical breakdowns a trial may end in (recorded as divergence).
_BREAKDOWNS = (np.linalg.LinAlgError, FloatingPointError)


def run_unit(
    name: str,
    scenario: Scenario,
    seed: int,
    trials: Sequence[int],
    *,
    controller_settings: dict | None = None,
):
    """Costs of the trials ``trials`` of controller ``name``, batched.

    A trial diverges in two ways, and either never stops the unit:

    * its numbers break down (overflow or NaN in its cost, a
      ``FloatingPointError`` or ``LinAlgError``): reported with
      ``diverged = True`` and cost inf. If the batch fails as a whole, each
      trial is rerun alone, so one bad trial cannot take the others with it;
    * it runs away: some output leaves the scenario's bound,
      ``|y_i,k| > scenario.output_bound()`` at some step k. Reported with
      ``diverged = True`` and its real, finite cost, so nothing is lost; the
      statistics leave it out as they leave out a breakdown
      (:func:`~dualadapt.study.statistics.summarise`).

    Any other exception (a programming error, a bad setting) propagates
    with its traceback.

    Parameters
    ----------
    name : str
        Registered controller name (:func:`~dualadapt.study.registry.controller_names`).
    scenario : Scenario
        The experiment: plant, reference, noise and controller settings.
    seed : int
        Root seed; trial t uses ``trial_seed(seed, t)``.
    trials : sequence of int
        Trial indices, simulated as one batch.
    controller_settings : dict, optional
        Keyword arguments of the row's factory
        (``build_controller(name, scenario, **controller_settings)``); None
        or empty: its defaults.

    Returns
    -------
    cost : ndarray, shape (len(trials),)
        C of each trial; inf where its numbers broke down.
    diverged : ndarray of bool, shape (len(trials),)
        Trials that broke down or ran away.
    """
    from threadpoolctl import threadpool_limits

    trials = list(trials)
    bound = scenario.output_bound()
    with threadpool_limits(1), np.errstate(all="ignore"):
        try:
            cost, peak = _simulate_trials(
                name, scenario, seed, trials, controller_settings
            )
        except _BREAKDOWNS:
            cost, peak = np.empty(len(trials)), np.zeros(len(trials))
            for i, t in enumerate(trials):
                try:
                    (cost[i],), (peak[i],) = _simulate_trials(
                        name, scenario, seed, [t], controller_settings
                    )
                except _BREAKDOWNS:
                    cost[i] = np.inf
        broke = ~np.isfinite(cost)
        ran_away = np.zeros_like(broke) if bound is None else peak > bound
    return np.where(broke, np.inf, cost), broke | ran_away


def _run_unit_packed(args):
    name, scenario, seed, trials, controller_settings = args
    return run_unit(
        name, scenario, seed, trials, controller_settings=controller_settings
    )


# -- the run --------------------------------------------------------------
@dataclass
class StudyResult:
    """Outcome of :func:`run_study` (and :func:`run_table1`).

    Data only: :mod:`dualadapt.report` renders it (``table1_md``,
    ``study_md``, the plots).

    Attributes
    ----------
    costs : dict[str, ndarray]
        Cost C of each trial, shape (trials,), per controller: inf where
        its numbers broke down, the real cost where it ran away.
    diverged : dict[str, ndarray]
        Divergence flags, shape (trials,): a breakdown, or an output beyond
        the scenario's bound (:meth:`Scenario.output_bound
        <dualadapt.study.scenario.Scenario.output_bound>`).
    summary : list[dict]
        One row per controller (see :func:`summarise`).
    pairs : list[dict]
        Paired comparisons (see :func:`paired_comparison`).
    config : dict
        Scenario, seed, trials, controllers, versions; ``settings``, the
        per-row settings, where the study applied any.
    wall_time : float
        Seconds the run took (this invocation only).
    files : dict[str, Path]
        Files written for this result, name -> path: ``costs.csv`` and
        ``config.json`` when :func:`run_study` was given ``out``, else empty.
    """

    costs: dict
    diverged: dict
    summary: list
    pairs: list
    config: dict
    wall_time: float = 0.0
    files: dict = field(default_factory=dict)

    #: Columns of :meth:`table`, in order.
    COLUMNS = (
        "controller",
        "trials",
        "median",
        "mean",
        "variance",
        "median_ci_low",
        "median_ci_high",
        "diverged",
    )

    def diverged_as_inf(self, controller: str) -> np.ndarray:
        """Costs of one row with every diverged trial counting as inf.

        A runaway keeps its real, finite cost in ``costs``; ranking
        settings or rows by that cost would reward a run that diverged
        early. This is the score :func:`~dualadapt.tune` takes the median
        of.

        Parameters
        ----------
        controller : str
            A row of this result.

        Returns
        -------
        ndarray, shape (trials,)
        """
        check_choice(controller, self.costs, "controller", "diverged_as_inf")
        return np.where(self.diverged[controller], np.inf, self.costs[controller])

    def median_diverged_as_inf(self, controller: str) -> float:
        """Median of :meth:`diverged_as_inf`: inf where half the trials or
        more diverged.

        Parameters
        ----------
        controller : str

        Returns
        -------
        float
        """
        return float(np.median(self.diverged_as_inf(controller)))

    def table(self) -> dict:
        """The summary as columns of numpy arrays (no pandas needed).

        Returns
        -------
        dict of str to ndarray
            :attr:`COLUMNS` -> one entry per controller, in table order.
        """
        return {
            key: np.array([row[key] for row in self.summary]) for key in self.COLUMNS
        }


#: The name :func:`run_table1` gave its result before studies were general.
Table1Result = StudyResult


def _versions() -> dict:
    import control
    import filterpy
    import scipy

    from .._version import __version__

    return {
        "dualadapt": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "control": control.__version__,
        "filterpy": filterpy.__version__,
    }


def _units(controllers, trials, chunk, first=0):
    """Work units ``(row, index, trial numbers)``: trials ``first ..
    first + trials - 1`` in chunks of ``chunk``."""
    end = first + trials
    return [
        (name, i, list(range(start, min(start + chunk, end))))
        for name in controllers
        for i, start in enumerate(range(first, end, chunk))
    ]


def run_table1(
    trials: int = 500,
    seed: int = 0,
    *,
    jobs: int | None = None,
    controllers: Sequence[str] | None = None,
    scenario: Scenario = PAPER,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    chunk: int = CHUNK,
) -> StudyResult:
    """Run the Monte Carlo study of Table I: :func:`run_study` on the paper.

    Parameters are those of :func:`run_study`, with ``scenario`` (default
    :data:`PAPER`) in place of ``study`` and the paper's rows
    (:data:`CONTROLLERS`) as the default controllers.

    Parameters
    ----------
    trials, seed, jobs, out, resume, scheduler, progress, chunk
        As in :func:`run_study`.
    controllers : sequence of str, optional
        Default: :data:`CONTROLLERS`.
    scenario : Scenario
        The experiment (default: the paper preset).

    Returns
    -------
    StudyResult
    """
    return _run_study(
        scenario,
        CONTROLLERS if controllers is None else controllers,
        trials,
        seed,
        jobs=jobs,
        out=out,
        resume=resume,
        scheduler=scheduler,
        progress=progress,
        chunk=chunk,
        _owner="run_table1",
    )


def default_controllers(scenario: Scenario) -> list[str]:
    """The rows a study runs by default: those that apply to its plant.

    The six UKF and EKF rows, RLS-CE, and Known-model where the plant has a
    known input-affine form.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    list of str
    """
    names = [*PAPER_TABLE1, "RLS-CE", "Known-model"]
    return [n for n in names if n != "Known-model" or controller_applies(n, scenario)]


def check_study(
    scenario: Scenario,
    controllers: Sequence[str] | None = None,
    settings: dict | None = None,
) -> list[str]:
    """Refuse a study that cannot run, before any trial runs or file is written.

    Builds the problem's plant and its reference (finite, of the problem's
    size), checks that the plant has the problem's s controls and outputs
    (under its signal names ``u``, ``y``, ``e``), then builds each
    controller for the scenario and checks that it fits the plant (sizes,
    timing, dt).

    Parameters
    ----------
    scenario : Scenario
    controllers : sequence of str, optional
        Registered names (:func:`~dualadapt.study.registry.controller_names`);
        default :func:`default_controllers`, found once the plant is known
        to fit the problem.
    settings : dict, optional
        Row -> ``{"scenario": {...}, "controller": {...}}``
        (:func:`~dualadapt.study.check_settings`): a row is built on
        ``scenario.with_(**scenario_part)`` with the controller part as its
        factory's keyword arguments.

    Returns
    -------
    list of str
        The controllers checked.

    Raises
    ------
    NotApplicable
        For a row that cannot run on the plant (e.g. Known-model without a
        known input-affine form).
    ValueError, TypeError
        Naming what does not fit: the plant's signals (and how to map
        them), its size against the problem's s, the reference, or a
        controller's setting.
    """
    problem = scenario.problem
    owner = f"Problem '{problem.name}'"
    plant = scenario.plant()
    scenario.reference()  # its shape and finiteness
    plant_signals(plant, problem.s, owner, **problem.signals)
    if controllers is None:
        controllers = default_controllers(scenario)
    settings = settings or {}
    for name in controllers:
        row_scenario, kwargs = _row_setup(scenario, name, settings)
        ctrl = build_controller(name, row_scenario, **kwargs)
        _plant_stepper(plant, ctrl, owner, **problem.signals)
    warn_one_step_misfit(scenario, controllers)
    return list(controllers)


def _row_setup(scenario: Scenario, name: str, settings: dict):
    """The scenario and the factory's keyword arguments of row ``name``."""
    row = settings.get(name)
    if row is None:
        return scenario, {}
    changed = scenario.with_(**row["scenario"]) if row["scenario"] else scenario
    return changed, dict(row["controller"])


def _study_settings(settings, scenario, controllers, owner) -> dict:
    """The checked settings of the rows a study runs (rows it does not run,
    and rows with nothing set, left out)."""
    if settings is None:
        return {}
    if isinstance(settings, (str, os.PathLike)):
        rows = read_settings(settings, problem=scenario)
    else:
        rows = check_settings(settings, owner)
    return {
        name: rows[name]
        for name in controllers
        if name in rows and (rows[name]["scenario"] or rows[name]["controller"])
    }


def _run_study(
    study,
    controllers,
    trials,
    seed,
    *,
    jobs,
    out,
    resume,
    scheduler,
    progress,
    chunk,
    settings=None,
    first_trial=0,
    _owner,
) -> StudyResult:
    """:func:`run_study`, with the owner named in error messages.

    ``first_trial``: run trials ``first_trial .. first_trial + trials - 1``
    of ``seed`` (the fresh trials of :func:`~dualadapt.tune`'s finalists).
    """
    owner = _owner
    scenario = Scenario.for_problem(study) if isinstance(study, Problem) else study
    if not isinstance(scenario, Scenario):
        raise parameter_error(
            "study", owner, "be a Scenario or a Problem", study, TypeError
        )
    trials = check_positive_int(trials, "trials", owner)
    chunk = check_positive_int(chunk, "chunk", owner)
    if first_trial and out is not None:  # the data files number trials from 0
        raise ValueError("_run_study: first_trial > 0 writes no files (out=None)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise parameter_error("seed", owner, "be an integer >= 0", seed)
    jobs = default_jobs() if jobs is None else check_positive_int(jobs, "jobs", owner)
    scheduler = check_scheduler(scheduler)
    known = controller_names()
    if controllers is None:  # the plant is checked before the rows that apply
        controllers = check_study(scenario)
    controllers = list(controllers)
    if not controllers:
        raise parameter_error(
            "controllers", owner, "name at least one controller", controllers
        )
    for name in controllers:
        check_choice(name, known, "controllers", owner, f"be among {list(known)}")
    if len(set(controllers)) != len(controllers):
        raise parameter_error(
            "controllers", owner, "name each controller once", controllers
        )
    settings = _study_settings(settings, scenario, controllers, owner)
    check_study(scenario, controllers, settings)  # before any trial or file

    config = {
        "trials": trials,
        "seed": int(seed),
        "controllers": controllers,
        "chunk": chunk,
        "scenario": scenario.to_dict(),
    }
    if settings:  # absent without: the fingerprint of a plain study is kept
        config["settings"] = settings
    if first_trial:  # likewise
        config["first_trial"] = first_trial
    # the chunks of a resumed run are checked against the configuration
    # before it gains its fingerprint and the versions
    checkpoints = None if out is None else Checkpoints(out, config, resume=resume)
    config["fingerprint"] = fingerprint(config)
    config["versions"] = _versions()

    units = _units(controllers, trials, chunk, first_trial)
    results: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]] = {}
    if checkpoints is not None:
        results.update(checkpoints.finished(units))

    todo = [u for u in units if (u[0], u[1]) not in results]
    total = len(controllers) * trials
    done = total - sum(len(u[2]) for u in todo)
    if progress:
        progress(done, total)

    def record(unit, res):
        nonlocal done
        name, index, unit_trials = unit
        cost, diverged = res
        results[name, index] = (cost, diverged)
        if checkpoints is not None:
            checkpoints.save(name, index, unit_trials, cost, diverged)
        done += len(unit_trials)
        if progress:
            progress(done, total)

    start = time.perf_counter()
    # Longest units first keeps the workers busy to the end.
    order = sorted(
        todo, key=lambda u: (not u[0].startswith("UKF"), u[0].startswith("Known"))
    )
    rows = {name: _row_setup(scenario, name, settings) for name in controllers}
    args = [
        (name, rows[name][0], int(seed), unit_trials, rows[name][1])
        for name, _, unit_trials in order
    ]
    executor = make_executor(scheduler, jobs) if todo else make_executor(None, 1)
    try:
        for i, res in executor.map(_run_unit_packed, args):
            record(order[i], res)
    finally:
        executor.shutdown()
    wall = time.perf_counter() - start

    costs, diverged = {}, {}
    for name in controllers:
        parts = [results[name, i] for i in range(len(range(0, trials, chunk)))]
        costs[name] = np.concatenate([c for c, _ in parts])
        diverged[name] = np.concatenate([d for _, d in parts])
    summary = [summarise(n, costs[n], diverged[n]) for n in controllers]
    pairs = [
        {
            "a": a,
            "b": b,
            **paired_comparison(
                costs[a], costs[b], diverged_a=diverged[a], diverged_b=diverged[b]
            ),
        }
        for a, b in PAIRS
        if a in costs and b in costs
    ]
    result = StudyResult(costs, diverged, summary, pairs, config, wall)
    if out is not None:
        result.files = write_results(result, out)
    return result


def run_study(
    study,
    controllers: Sequence[str] | None = None,
    trials: int = 500,
    seed: int = 0,
    *,
    jobs: int | None = None,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    chunk: int = CHUNK,
    settings: dict | str | os.PathLike | None = None,
) -> StudyResult:
    """Run a Monte Carlo study of several controllers on one problem.

    Parameters
    ----------
    study : Scenario or Problem
        The experiment; a :class:`~dualadapt.study.problem.Problem` runs
        as ``Scenario.for_problem(problem)``.
    trials : int
        Trials per controller (500 in the paper).
    seed : int
        Root seed; trial i of every controller uses ``trial_seed(seed, i)``,
        so all controllers see the same noise and z_0 (common random
        numbers).
    jobs : int, optional
        Worker processes (default: the cores available).
    controllers : sequence of str, optional
        Registered names (:func:`dualadapt.study.registry.controller_names`);
        default ``default_controllers``. A named row that cannot apply
        to the plant is refused before any trial runs.
    out : path, optional
        Directory for the checkpoint chunks and the study's data,
        ``costs.csv`` and ``config.json`` (:func:`dualadapt.report.report_files`
        renders ``table1.csv`` and ``table1.md``, and
        :func:`dualadapt.report.study_files` ``summary.csv`` and
        ``results.md``). Without it nothing is written.
    resume : bool
        Reuse the chunks a previous run with the same configuration left
        in ``out``.
    scheduler : str, optional
        ``"local-dask"`` for a Dask ``LocalCluster`` of ``jobs`` worker
        processes, or the address of a running Dask scheduler
        (``"tcp://host:port"``). Default: a local process pool.
    progress : callable, optional
        Called as ``progress(done, total)`` in trials after each unit.
    chunk : int
        Trials per unit of work (and per checkpoint file). Part of the
        configuration: results depend on it only through batching, so keep
        it fixed to compare runs bit for bit.
    settings : dict or path, optional
        Per-row settings, row -> ``{"scenario": {...}, "controller":
        {...}}``, or a settings file (:func:`~dualadapt.read_settings`,
        which :func:`~dualadapt.tune` writes; it must have
        been chosen on this problem). A row runs on
        ``scenario.with_(**row["scenario"])`` and builds its controller with
        ``build_controller(name, scenario, **row["controller"])``. Rows
        the study does not run are ignored; an unregistered name, or a
        field the problem fixes (``n_steps``, ``dt``, ...), is refused. Part
        of the configuration (``config["settings"]``), so of the
        fingerprint a resumed run must match.

    Returns
    -------
    StudyResult
    """
    return _run_study(
        study,
        controllers,
        trials,
        seed,
        jobs=jobs,
        out=out,
        resume=resume,
        scheduler=scheduler,
        progress=progress,
        chunk=chunk,
        settings=settings,
        _owner="run_study",
    )
