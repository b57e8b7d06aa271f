"""Monte Carlo study of Table I: seeds, parallel execution, checkpoints, statistics.

Work is split into fixed *units*: one controller and one chunk of
consecutive trials. A unit's result depends only on its controller, its
trial indices and the root seed, never on which worker ran it or how many
there were, so ``--jobs 1``, ``--jobs 2`` and a Dask cluster give the same
costs to the last bit. Each finished unit is written atomically to
``DIR/chunks/``; a restarted run with ``resume=True`` skips those.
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
from scipy import stats

from ._validation import check_positive_int, parameter_error
from .baselines import KnownModelController, RLSCEController
from .scenarios import PAPER, Scenario
from .simulate import run_closed_loop, scenario_inputs

__all__ = [
    "ALL_CONTROLLERS",
    "CONTROLLERS",
    "PAPER_TABLE1",
    "Table1Result",
    "build_controller",
    "paired_comparison",
    "run_table1",
    "run_unit",
    "summarise",
    "trial_seed",
]

#: The paper's Table I: (median, mean, variance) of C over 500 trials.
PAPER_TABLE1 = {
    "EKF-HCE": (86.13, 148.6, 6.3e4),
    "EKF-Cautious": (21.65, 24.24, 106.3),
    "EKF-Dual": (13.36, 16.23, 100.9),
    "UKF-HCE": (74.18, 106.4, 1.3e4),
    "UKF-Cautious": (16.13, 18.59, 82.55),
    "UKF-Dual": (11.76, 13.62, 55.67),
}

#: The default table: the paper's six rows and the known-model lower bound.
CONTROLLERS = (*PAPER_TABLE1, "Known-model")

#: Every controller `run_table1` can run, in table order. RLS-CE is the
#: classical certainty-equivalence adaptive controller (RLS on an ARX model).
ALL_CONTROLLERS = (*CONTROLLERS, "RLS-CE")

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

#: Trials per unit: small enough that a batch's covariances stay in cache.
CHUNK = 50


def trial_seed(seed: int, trial: int) -> np.random.SeedSequence:
    """Seed of trial ``trial``: ``SeedSequence(seed).spawn(n)[trial]``."""
    return np.random.SeedSequence(seed, spawn_key=(trial,))


def build_controller(name: str, scenario: Scenario):
    """The controller called ``name`` in Table I, for ``scenario``.

    Parameters
    ----------
    name : str
        One of :data:`ALL_CONTROLLERS`, e.g. ``"UKF-Dual"``.
    scenario : Scenario
        Supplies Q1, Q2, R, the input bound and the UT settings.
    """
    eye = np.eye(scenario.s)
    if name == "Known-model":
        return KnownModelController(
            scenario.plant(),
            Q1=scenario.q1 * eye,
            Q2=scenario.q2 * eye,
            u_max=scenario.u_max,
        )
    if name == "RLS-CE":
        return RLSCEController(
            scenario.s,
            1,
            0,
            Q1=scenario.q1 * eye,
            Q2=scenario.q2 * eye,
            R=scenario.r * eye,
            u_max=scenario.u_max,
            dt=scenario.dt,
        )
    if name not in PAPER_TABLE1:
        raise parameter_error(
            "controllers", "run_table1", f"be among {list(ALL_CONTROLLERS)}", name
        )
    estimator, mode = name.split("-")
    return scenario.with_(estimator=estimator.lower(), mode=mode.lower()).controller()


def _simulate_trials(name, scenario, seed, trials):
    plant, ctrl = scenario.plant(), build_controller(name, scenario)
    n_weights = getattr(getattr(ctrl, "layout", None), "n_weights", 1)
    inputs = [scenario_inputs(scenario, trial_seed(seed, t), n_weights) for t in trials]
    z0 = np.array([z for z, _ in inputs])
    noise = np.array([e for _, e in inputs])
    return run_closed_loop(plant, ctrl, scenario.reference(), noise, z0).cost


def run_unit(name: str, scenario: Scenario, seed: int, trials: Sequence[int]):
    """Costs of the trials ``trials`` of controller ``name``, batched.

    A trial whose numbers break down (overflow, NaN, a covariance that is
    no longer positive definite) is reported with ``diverged = True`` and
    cost inf; it never stops the unit. If the batch fails as a whole, each
    trial is rerun alone, so one bad trial cannot take the others with it.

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
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            cost = np.empty(len(trials))
            for i, t in enumerate(trials):
                try:
                    cost[i] = _simulate_trials(name, scenario, seed, [t])[0]
                except (np.linalg.LinAlgError, ValueError, FloatingPointError):
                    cost[i] = np.inf
    diverged = ~np.isfinite(cost)
    return np.where(diverged, np.inf, cost), diverged


def _run_unit_packed(args):
    return run_unit(*args)


def _init_worker():
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # one BLAS thread per worker process


# -- statistics -----------------------------------------------------------
def summarise(
    name: str, cost: np.ndarray, diverged: np.ndarray, seed: int, n_boot: int = 2000
) -> dict:
    """Median, mean, variance and a bootstrap 95% CI of the median.

    Statistics are over the trials that did not diverge; ``diverged``
    counts the others. The variance is the sample variance (ddof = 1).
    """
    finite = cost[~diverged]
    rng = np.random.default_rng([seed, 7919])
    if finite.size:
        idx = rng.integers(0, finite.size, (n_boot, finite.size))
        medians = np.median(finite[idx], axis=1)
        ci = np.percentile(medians, [2.5, 97.5])
        med, mean = float(np.median(finite)), float(np.mean(finite))
        var = float(np.var(finite, ddof=1)) if finite.size > 1 else float("nan")
    else:
        ci, med, mean, var = (np.nan, np.nan), np.nan, np.nan, np.nan
    return {
        "controller": name,
        "trials": int(cost.size),
        "median": med,
        "mean": mean,
        "variance": var,
        "median_ci_low": float(ci[0]),
        "median_ci_high": float(ci[1]),
        "diverged": int(diverged.sum()),
    }


def paired_comparison(cost_a: np.ndarray, cost_b: np.ndarray) -> dict:
    """Compare two controllers on the same trials (common random numbers).

    Returns
    -------
    dict
        ``better``: fraction of trials where A's cost is below B's;
        ``p_value``: two-sided Wilcoxon signed-rank test of the paired
        differences (trials where either diverged count as A better if only
        B diverged, and are left out of the test).
    """
    both = np.isfinite(cost_a) & np.isfinite(cost_b)
    better = np.mean(np.where(both, cost_a < cost_b, np.isfinite(cost_a)))
    d = cost_a[both] - cost_b[both]
    p = float(stats.wilcoxon(d).pvalue) if np.count_nonzero(d) > 0 else float("nan")
    return {"better": float(better), "p_value": p, "n": int(both.sum())}


# -- the run --------------------------------------------------------------
@dataclass
class Table1Result:
    """Outcome of :func:`run_table1`.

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
    """

    costs: dict
    diverged: dict
    summary: list
    pairs: list
    config: dict
    wall_time: float = 0.0
    files: dict = field(default_factory=dict)


def _versions() -> dict:
    import control
    import filterpy
    import scipy

    from . import __version__

    return {
        "dualadapt": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "control": control.__version__,
        "filterpy": filterpy.__version__,
    }


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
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
) -> Table1Result:
    """Run the Monte Carlo study of Table I.

    Parameters
    ----------
    trials : int
        Trials per controller (500 in the paper).
    seed : int
        Root seed; trial i of every controller uses ``trial_seed(seed, i)``,
        so all controllers see the same noise and z_0 (common random
        numbers).
    jobs : int, optional
        Worker processes (default: the cores available).
    controllers : sequence of str, optional
        Names from :data:`ALL_CONTROLLERS` (default: :data:`CONTROLLERS`).
    scenario : Scenario
        The experiment (default: the paper preset).
    out : path, optional
        Directory for the checkpoint chunks and ``costs.csv``, ``table1.csv``,
        ``table1.md``, ``config.json``. Without it nothing is written.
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
    Table1Result
    """
    owner = "run_table1"
    trials = check_positive_int(trials, "trials", owner)
    chunk = check_positive_int(chunk, "chunk", owner)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise parameter_error("seed", owner, "be an integer >= 0", seed)
    jobs = (
        len(os.sched_getaffinity(0))
        if jobs is None
        else check_positive_int(jobs, "jobs", owner)
    )
    controllers = list(CONTROLLERS if controllers is None else controllers)
    if not controllers:
        raise parameter_error(
            "controllers", owner, "name at least one controller", controllers
        )
    for name in controllers:
        if name not in ALL_CONTROLLERS:
            raise parameter_error(
                "controllers", owner, f"be among {list(ALL_CONTROLLERS)}", name
            )
    if len(set(controllers)) != len(controllers):
        raise parameter_error(
            "controllers", owner, "name each controller once", controllers
        )

    config = {
        "trials": trials,
        "seed": int(seed),
        "controllers": controllers,
        "chunk": chunk,
        "scenario": scenario.to_dict(),
    }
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
        stamp = chunk_dir / "fingerprint"
        if resume and stamp.exists() and stamp.read_text() != fingerprint:
            raise ValueError(
                f"The 'resume' parameter of run_table1 needs the results in {out} "
                "to come "
                "from the same configuration; they do not (use another out directory)."
            )
        if not resume:
            for old in chunk_dir.glob("*.json"):
                old.unlink()
        _atomic_write(stamp, fingerprint.encode())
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
    summary = [summarise(n, costs[n], diverged[n], seed) for n in controllers]
    pairs = [
        {"a": a, "b": b, **paired_comparison(costs[a], costs[b])}
        for a, b in PAIRS
        if a in costs and b in costs
    ]
    result = Table1Result(costs, diverged, summary, pairs, config, wall)
    if out is not None:
        result.files = write_results(result, out)
    return result


# -- files ----------------------------------------------------------------
def _fmt(x: float) -> str:
    return repr(float(x))


def costs_csv(result: Table1Result) -> str:
    """``controller,trial,seed,cost,diverged``, one row per trial."""
    seed = result.config["seed"]
    lines = ["controller,trial,seed,cost,diverged"]
    for name, cost in result.costs.items():
        for t, (c, d) in enumerate(zip(cost, result.diverged[name], strict=True)):
            lines.append(f"{name},{t},{seed},{_fmt(c)},{int(d)}")
    return "\n".join(lines) + "\n"


def table1_csv(result: Table1Result) -> str:
    """The summary table as CSV."""
    keys = [
        "controller",
        "trials",
        "median",
        "mean",
        "variance",
        "median_ci_low",
        "median_ci_high",
        "diverged",
    ]
    lines = [",".join(keys)]
    for row in result.summary:
        lines.append(
            ",".join(
                str(row[k]) if isinstance(row[k], (str, int)) else _fmt(row[k])
                for k in keys
            )
        )
    return "\n".join(lines) + "\n"


def _sci(x: float) -> str:
    if not np.isfinite(x):
        return "-"
    if abs(x) >= 1e3:
        m, e = f"{x:.2e}".split("e")
        return f"{float(m):.2g}e{int(e)}"
    return f"{x:.4g}"


def table1_md(result: Table1Result) -> str:
    """Table I as in the paper, the paper's numbers beside ours."""
    cfg = result.config
    sc = cfg["scenario"]
    out = [
        "# Table I: statistical measures of the accumulated cost C",
        "",
        f"{cfg['trials']} trials per controller, seed {cfg['seed']}, "
        f"square wave {sc['square_hz']} Hz, input bound "
        f"{'none' if sc['u_max'] is None else sc['u_max']}, Q2 = {sc['q2']} I. "
        "Statistics over the trials that did not diverge.",
        "",
        "| Controller | Median | Mean | Variance | Median 95% CI | Diverged "
        "| Paper median | Paper mean | Paper variance |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in result.summary:
        paper = PAPER_TABLE1.get(row["controller"], (np.nan,) * 3)
        out.append(
            f"| {row['controller']} | {_sci(row['median'])} | {_sci(row['mean'])} "
            f"| {_sci(row['variance'])} | [{_sci(row['median_ci_low'])}, "
            f"{_sci(row['median_ci_high'])}] | {row['diverged']} "
            f"| {_sci(paper[0])} | {_sci(paper[1])} | {_sci(paper[2])} |"
        )
    if result.pairs:
        out += [
            "",
            "## Paired comparisons (same noise and z_0 in each trial)",
            "",
            "| A | B | trials with C_A < C_B | Wilcoxon p (two-sided) |",
            "|---|---|---|---|",
        ]
        for p in result.pairs:
            out.append(
                f"| {p['a']} | {p['b']} | {100 * p['better']:.1f}% "
                f"| {p['p_value']:.2g} |"
            )
    return "\n".join(out) + "\n"


def write_results(result: Table1Result, out) -> dict:
    """Write ``costs.csv``, ``table1.csv``, ``table1.md``, ``config.json``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "costs.csv": costs_csv(result),
        "table1.csv": table1_csv(result),
        "table1.md": table1_md(result),
        "config.json": json.dumps(result.config, indent=2, sort_keys=True) + "\n",
    }
    paths = {}
    for name, text in files.items():
        _atomic_write(out / name, text.encode())
        paths[name] = out / name
    return paths
