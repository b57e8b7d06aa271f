"""Monte Carlo studies (Table I among them): seeds, parallel execution, checkpoints.

Work is split into fixed *units*: one controller and one chunk of
consecutive trials. A unit's result depends only on its controller, its
trial indices and the root seed, never on which worker ran it or how many
there were, so ``--jobs 1``, ``--jobs 2`` and a Dask cluster give the same
costs to the last bit. Each finished unit is written atomically to
``DIR/chunks/``; a restarted run with ``resume=True`` skips those. The
study writes its data (``costs.csv``, ``config.json``);
:mod:`dualadapt.report` renders tables and plots from the result.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import check_positive_int, parameter_error
from .problem import Problem
from .registry import CONTROLLERS, NotApplicable, build_controller, controller_names
from .scenario import PAPER, PAPER_TABLE1, Scenario
from .simulate import plant_stream, run_closed_loop, trial_noise, trial_streams
from .statistics import paired_comparison, summarise

__all__ = [
    "CHUNK",
    "StudyResult",
    "default_controllers",
    "pairs_markdown",
    "run_study",
    "short_number",
    "PAIRS",
    "ResumeMismatch",
    "Table1Result",
    "check_scheduler",
    "costs_csv",
    "default_jobs",
    "run_table1",
    "run_unit",
    "trial_seed",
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


def _simulate_trials(name, scenario, seed, trials):
    plant, ctrl = scenario.plant(), build_controller(name, scenario)
    streams = [trial_streams(trial_seed(seed, t)) for t in trials]
    sizes = (scenario.s, scenario.n_steps, scenario.noise_var)
    noise = np.array([trial_noise(noise_seq, *sizes) for noise_seq, _ in streams])
    # each controller draws its own start (z_0) from the trial's second stream
    draws = [draw_seq for _, draw_seq in streams]
    x0 = scenario.initial_plant_state(
        [plant_stream(trial_seed(seed, t)) for t in trials]
    )
    y_d = scenario.reference()
    return run_closed_loop(plant, ctrl, y_d, noise, x0=x0, rng=draws).cost


#: The numerical breakdowns a trial may end in (recorded as divergence).
_BREAKDOWNS = (np.linalg.LinAlgError, FloatingPointError)


def run_unit(name: str, scenario: Scenario, seed: int, trials: Sequence[int]):
    """Costs of the trials ``trials`` of controller ``name``, batched.

    A trial whose numbers break down (overflow or NaN in its cost, a
    ``FloatingPointError`` or ``LinAlgError``) is reported with
    ``diverged = True`` and cost inf; it never stops the unit. If the batch
    fails as a whole, each trial is rerun alone, so one bad trial cannot
    take the others with it. Any other exception (a programming error, a
    bad setting) propagates with its traceback.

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

    Returns
    -------
    cost : ndarray, shape (len(trials),)
    diverged : ndarray of bool, shape (len(trials),)
    """
    from threadpoolctl import threadpool_limits

    trials = list(trials)
    with threadpool_limits(1), np.errstate(all="ignore"):
        try:
            cost = _simulate_trials(name, scenario, seed, trials)
        except _BREAKDOWNS:
            cost = np.empty(len(trials))
            for i, t in enumerate(trials):
                try:
                    cost[i] = _simulate_trials(name, scenario, seed, [t])[0]
                except _BREAKDOWNS:
                    cost[i] = np.inf
    diverged = ~np.isfinite(cost)
    return np.where(diverged, np.inf, cost), diverged


def _run_unit_packed(args):
    return run_unit(*args)


def _init_worker():
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # one BLAS thread per worker process


# -- the run --------------------------------------------------------------
@dataclass
class StudyResult:
    """Outcome of :func:`run_study` (and :func:`run_table1`).

    Attributes
    ----------
    costs : dict[str, ndarray]
        Cost C of each trial, shape (trials,), per controller.
    diverged : dict[str, ndarray]
        Divergence flags, shape (trials,).
    summary : list[dict]
        One row per controller (see :func:`summarise`).
    pairs : list[dict]
        Paired comparisons (see :func:`paired_comparison`).
    config : dict
        Scenario, seed, trials, controllers, versions.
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

    def to_markdown(self) -> str:
        """``results.md``: the problem, the table and the paired tests.

        Returns
        -------
        str
        """
        cfg, problem = self.config, self.config["scenario"]["problem"]
        out = [
            f"# Study '{problem['name']}': accumulated cost C",
            "",
            f"Source: {problem['source']}.",
            "",
            f"{cfg['trials']} trials per controller, seed {cfg['seed']}, "
            f"{cfg['scenario']['n_steps']} samples of dt = {cfg['scenario']['dt']}, "
            f"noise variance {cfg['scenario']['noise_var']}, input bound "
            f"{cfg['scenario']['u_max']}. C = sum_k ||y_d,k - y_k||^2; statistics "
            "over the trials that did not diverge.",
            "",
            "| Controller | Median | Mean | Variance | Median 95% CI | Diverged |",
            "|---|---|---|---|---|---|",
        ]
        for row in self.summary:
            out.append(
                f"| {row['controller']} | {short_number(row['median'])} "
                f"| {short_number(row['mean'])} | {short_number(row['variance'])} "
                f"| [{short_number(row['median_ci_low'])}, "
                f"{short_number(row['median_ci_high'])}] | {row['diverged']} |"
            )
        return "\n".join(out + pairs_markdown(self.pairs)) + "\n"


#: The name :func:`run_table1` gave its result before studies were general.
Table1Result = StudyResult


def short_number(x: float) -> str:
    """A table entry: 4 significant digits, ``1.3e4`` style from 1000, ``-`` if NaN.

    Parameters
    ----------
    x : float

    Returns
    -------
    str
    """
    if not np.isfinite(x):
        return "-"
    if abs(x) >= 1e3:
        m, e = f"{x:.2e}".split("e")
        return f"{float(m):.2g}e{int(e)}"
    return f"{x:.4g}"


def pairs_markdown(pairs: list) -> list[str]:
    """The paired comparisons as Markdown lines (empty when there are none).

    Parameters
    ----------
    pairs : list of dict
        As in :attr:`StudyResult.pairs`.

    Returns
    -------
    list of str
    """
    if not pairs:
        return []
    out = [
        "",
        "## Paired comparisons (same noise and z_0 in each trial)",
        "",
        "| A | B | trials with C_A < C_B | Wilcoxon p (two-sided) |",
        "|---|---|---|---|",
    ]
    for p in pairs:
        out.append(
            f"| {p['a']} | {p['b']} | {100 * p['better']:.1f}% | {p['p_value']:.2g} |"
        )
    return out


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


def _atomic_write(path: Path, data) -> None:
    """Write ``data`` (bytes, or an iterable of str pieces) to ``path``
    atomically, with the user's umask."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp creates the file 0600
        with os.fdopen(fd, "wb") as fh:
            if isinstance(data, bytes):
                fh.write(data)
            else:  # streamed piece by piece
                for piece in data:
                    fh.write(piece.encode())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _unit_path(chunk_dir: Path, name: str, index: int) -> Path:
    return chunk_dir / f"{name}__{index:05d}.json"


def _units(controllers, trials, chunk):
    return [
        (name, i, list(range(start, min(start + chunk, trials))))
        for name in controllers
        for i, start in enumerate(range(0, trials, chunk))
    ]


#: Address schemes of a remote Dask scheduler.
SCHEDULER_SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")


def check_scheduler(scheduler: str | None) -> str | None:
    """``scheduler`` if it is None, ``"local-dask"`` or a Dask address.

    Parameters
    ----------
    scheduler : str or None

    Returns
    -------
    str or None

    Raises
    ------
    ValueError
        Naming the accepted forms.
    """
    if scheduler is None or scheduler == "local-dask":
        return scheduler
    if isinstance(scheduler, str) and scheduler.startswith(SCHEDULER_SCHEMES):
        return scheduler
    raise parameter_error(
        "scheduler",
        "run_table1",
        "be 'local-dask' or a Dask scheduler address such as tcp://host:8786",
        scheduler,
    )


def default_jobs() -> int:
    """The CPUs this process may use (affinity where the OS reports it)."""
    if hasattr(os, "process_cpu_count"):  # Python >= 3.13
        return os.process_cpu_count() or 1
    if hasattr(os, "sched_getaffinity"):  # Linux
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1  # macOS, Windows


class ResumeMismatch(ValueError):
    """``resume=True`` with results in ``out`` from another configuration."""


def _differences(old: dict, new: dict, prefix="") -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key} ({a!r} there, {b!r} now)")
    return out


def _executor(scheduler: str | None, jobs: int):
    """An object whose ``map(fn, items)`` yields ``(index, result)`` as
    units finish (so each is checkpointed at once), with ``shutdown()``."""
    if scheduler is None:
        if jobs == 1:
            return _SerialMap()
        import multiprocessing as mp

        ctx = mp.get_context(
            "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        )
        return _PoolMap(
            ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker)
        )
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise RuntimeError(
            "The 'scheduler' parameter needs dask.distributed: "
            "pip install 'dualadapt[dask]'"
        ) from exc
    if scheduler == "local-dask":
        cluster = LocalCluster(
            n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None
        )
        return _DaskMap(Client(cluster), cluster)
    return _DaskMap(Client(scheduler), None)


class _SerialMap:
    def map(self, fn, items):
        for i, item in enumerate(items):
            yield i, fn(item)

    def shutdown(self):
        pass


class _PoolMap:
    def __init__(self, pool):
        self.pool = pool

    def map(self, fn, items):
        futures = {self.pool.submit(fn, item): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()

    def shutdown(self):
        self.pool.shutdown(cancel_futures=True)


class _DaskMap:
    def __init__(self, client, cluster):
        self.client, self.cluster = client, cluster

    def map(self, fn, items):
        from dask.distributed import as_completed

        items = list(items)
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            yield index[fut.key], fut.result()

    def shutdown(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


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
    return [n for n in names if n != "Known-model" or _applies(n, scenario)]


def _applies(name: str, scenario: Scenario) -> bool:
    try:
        build_controller(name, scenario)
    except NotApplicable:
        return False
    return True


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
    _owner,
) -> StudyResult:
    """:func:`run_study`, with the owner named in error messages."""
    owner = _owner
    scenario = Scenario.for_problem(study) if isinstance(study, Problem) else study
    if not isinstance(scenario, Scenario):
        raise parameter_error(
            "study", owner, "be a Scenario or a Problem", study, TypeError
        )
    trials = check_positive_int(trials, "trials", owner)
    chunk = check_positive_int(chunk, "chunk", owner)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise parameter_error("seed", owner, "be an integer >= 0", seed)
    jobs = default_jobs() if jobs is None else check_positive_int(jobs, "jobs", owner)
    scheduler = check_scheduler(scheduler)
    known = controller_names()
    if controllers is None:
        controllers = default_controllers(scenario)
    controllers = list(controllers)
    if not controllers:
        raise parameter_error(
            "controllers", owner, "name at least one controller", controllers
        )
    for name in controllers:
        if name not in known:
            raise parameter_error("controllers", owner, f"be among {list(known)}", name)
    if len(set(controllers)) != len(controllers):
        raise parameter_error(
            "controllers", owner, "name each controller once", controllers
        )
    for name in controllers:  # refuse a row that cannot apply, before any trial
        build_controller(name, scenario)

    config = {
        "trials": trials,
        "seed": int(seed),
        "controllers": controllers,
        "chunk": chunk,
        "scenario": scenario.to_dict(),
    }
    plain = json.loads(json.dumps(config))  # as it reads back from disk
    fingerprint = hashlib.sha256(
        json.dumps(config, sort_keys=True).encode()
    ).hexdigest()
    config["fingerprint"] = fingerprint
    config["versions"] = _versions()

    units = _units(controllers, trials, chunk)
    results: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]] = {}
    chunk_dir = None
    if out is not None:
        out = Path(out)
        chunk_dir = out / "chunks"
        chunk_dir.mkdir(parents=True, exist_ok=True)
        stamp, stamp_config = chunk_dir / "fingerprint", chunk_dir / "config.json"
        if resume and stamp.exists() and stamp.read_text() != fingerprint:
            old = json.loads(stamp_config.read_text()) if stamp_config.exists() else {}
            differ = _differences(old, plain) or ["an unknown setting"]
            raise ResumeMismatch(
                f"The 'resume' parameter of run_table1 needs the results in {out} "
                f"to come from the same configuration; they differ in "
                f"{', '.join(differ)} (use another out directory, or drop --resume)."
            )
        if not resume:
            for old in chunk_dir.glob("*__*.json"):
                old.unlink()
        _atomic_write(stamp, fingerprint.encode())
        _atomic_write(stamp_config, json.dumps(plain, sort_keys=True).encode())
        for name, index, _ in units:
            path = _unit_path(chunk_dir, name, index)
            if resume and path.exists():
                data = json.loads(path.read_text())
                results[name, index] = (
                    np.array(data["cost"], float),
                    np.array(data["diverged"], bool),
                )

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
        if chunk_dir is not None:
            payload = {
                "trials": unit_trials,
                "cost": [float(c) for c in cost],
                "diverged": diverged.tolist(),
            }
            _atomic_write(
                _unit_path(chunk_dir, name, index), json.dumps(payload).encode()
            )
        done += len(unit_trials)
        if progress:
            progress(done, total)

    start = time.perf_counter()
    # Longest units first keeps the workers busy to the end.
    order = sorted(
        todo, key=lambda u: (not u[0].startswith("UKF"), u[0].startswith("Known"))
    )
    args = [(name, scenario, int(seed), unit_trials) for name, _, unit_trials in order]
    executor = _executor(scheduler, jobs) if todo else _SerialMap()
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
        {"a": a, "b": b, **paired_comparison(costs[a], costs[b])}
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
        renders ``table1.csv`` and ``table1.md``). Without it nothing is
        written.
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
        _owner="run_study",
    )


# -- files ----------------------------------------------------------------
def _fmt(x: float) -> str:
    return repr(float(x))


def costs_csv_pieces(result: StudyResult, chunk: int = CHUNK):
    """``costs.csv`` piece by piece: the header, then ``chunk`` rows at a time.

    Parameters
    ----------
    result : StudyResult
    chunk : int
        Rows per piece.

    Yields
    ------
    str
    """
    seed = result.config["seed"]
    yield "controller,trial,seed,cost,diverged\n"
    for name, cost in result.costs.items():
        diverged = result.diverged[name]
        for start in range(0, cost.size, chunk):
            part = slice(start, start + chunk)
            rows = zip(cost[part], diverged[part], strict=True)
            yield "".join(
                f"{name},{t},{seed},{_fmt(c)},{int(d)}\n"
                for t, (c, d) in enumerate(rows, start=start)
            )


def costs_csv(result: StudyResult) -> str:
    """``controller,trial,seed,cost,diverged``, one row per trial.

    Parameters
    ----------
    result : StudyResult

    Returns
    -------
    str
    """
    return "".join(costs_csv_pieces(result))


def write_files(out, files: dict) -> dict:
    """Write text files atomically, with the user's umask.

    Parameters
    ----------
    out : path
        Directory (created if needed).
    files : dict of str to str
        File name -> content.

    Returns
    -------
    dict of str to Path
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, text in files.items():
        _atomic_write(out / name, text.encode())
        paths[name] = out / name
    return paths


def write_results(result: StudyResult, out) -> dict:
    """Write the study's data, ``costs.csv`` and ``config.json``, to ``out``.

    Parameters
    ----------
    result : StudyResult
    out : path
        Directory (created if needed).

    Returns
    -------
    dict of str to Path
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write(out / "costs.csv", costs_csv_pieces(result))  # streamed
    config = json.dumps(result.config, indent=2, sort_keys=True) + "\n"
    return {"costs.csv": out / "costs.csv", **write_files(out, {"config.json": config})}
