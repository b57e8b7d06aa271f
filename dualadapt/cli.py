"""The ``dualadapt`` command: ``table1``, ``study``, ``tune``, ``problems``,
``figure2``.

Every bad argument is answered with one line and exit code 2 before any
computation starts.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import textwrap
from pathlib import Path

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line, exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Help that shows each default and never breaks a line at a hyphen.

    argparse wraps with textwrap, which breaks after hyphens by default
    ("NN-" / "GD-CE"), so a controller name copied from the help would not
    be a name.
    """

    def _split_lines(self, text, width):
        text = self._whitespace_matcher.sub(" ", text).strip()
        return textwrap.wrap(
            text, width, break_on_hyphens=False, break_long_words=False
        )

    def _fill_text(self, text, width, indent):
        text = self._whitespace_matcher.sub(" ", text).strip()
        return textwrap.fill(
            text,
            width,
            initial_indent=indent,
            subsequent_indent=indent,
            break_on_hyphens=False,
            break_long_words=False,
        )


def _bounded(convert, minimum, *, inclusive: bool, what: str):
    """An argparse type: ``convert(text)``, finite and >= (or >) ``minimum``."""

    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            value = None
        if (
            value is None
            or not math.isfinite(value)
            or (value < minimum if inclusive else value <= minimum)
        ):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


_positive_int = _bounded(int, 1, inclusive=True, what="a positive integer")
_nonnegative_int = _bounded(int, 0, inclusive=True, what="an integer >= 0")
_positive_float = _bounded(float, 0.0, inclusive=False, what="a positive number")


def _u_max(text: str):
    return None if text.lower() == "none" else _positive_float(text)


def _y_bound(text: str):
    """``--y-bound``: a number > 0, ``none`` or ``auto`` (as the lower-case word)."""
    word = text.lower()
    return word if word in ("none", "auto") else _positive_float(text)


def _y_bound_option(cmd) -> None:
    cmd.add_argument(
        "--y-bound",
        type=_y_bound,
        default=None,
        help="a trial whose |y_i| passes this bound counts as diverged (its "
        "cost is kept in costs.csv): a number, 'auto' (20 (max |y_d| + 1)) or "
        "'none' (None: the study's own, 'auto' unless it sets one)",
    )


def _with_y_bound(scenario, option):
    """``scenario`` with ``--y-bound`` applied, if it was given."""
    if option is None:
        return scenario
    return scenario.with_(y_bound=None if option == "none" else option)


def _writable_dir(path: Path) -> str | None:
    """None if ``path`` can be created and written, else why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def _scheduler(text: str) -> str:
    from .study.executors import SCHEDULER_SCHEMES

    if text == "local-dask" or text.startswith(SCHEDULER_SCHEMES):
        return text
    raise argparse.ArgumentTypeError(
        f"expected 'local-dask' or a Dask scheduler address such as "
        f"tcp://host:8786, got {text!r}"
    )


def _run_options(
    cmd,
    chunk: int | None,
    out: Path | None,
    *,
    trials: int = 500,
    seed: int = 0,
    trials_help: str = "trials per controller",
    resume_help: str = "reuse finished chunks in --out",
    out_help: str = " (None: results/NAME, NAME the problem's name)",
) -> None:
    """The options every Monte Carlo command shares (``--chunk`` if ``chunk``)."""
    cmd.add_argument("--trials", type=_positive_int, default=trials, help=trials_help)
    cmd.add_argument("--seed", type=_nonnegative_int, default=seed, help="root seed")
    cmd.add_argument(
        "--jobs",
        type=_positive_int,
        default=None,
        help="worker processes (None: the cores this process may use)",
    )
    cmd.add_argument(
        "--out",
        type=Path,
        default=out,
        help="output directory" + ("" if out else out_help),
    )
    cmd.add_argument(
        "--scheduler",
        type=_scheduler,
        default=None,
        help="'local-dask' or a Dask scheduler address tcp://host:port "
        "(None: a local process pool)",
    )
    cmd.add_argument("--resume", action="store_true", help=resume_help)
    if chunk is not None:
        cmd.add_argument(
            "--chunk",
            type=_positive_int,
            default=chunk,
            help="trials per unit of work and checkpoint",
        )
    cmd.add_argument("--quiet", action="store_true", help="no progress bar")


def _build_parser() -> argparse.ArgumentParser:
    from ._version import __version__
    from .study import montecarlo
    from .study.registry import ALL_CONTROLLERS, CONTROLLERS

    parser = _Parser(
        prog="dualadapt",
        description="Dual adaptive neuro-control of nonlinear MIMO systems: "
        "reproduce the paper's Table I and Figure 2.",
        formatter_class=_HelpFormatter,
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}"
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    t1 = sub.add_parser(
        "table1",
        help="the paper's Monte Carlo Table I",
        formatter_class=_HelpFormatter,
    )
    _run_options(t1, montecarlo.CHUNK, Path("results/table1"))
    t1.add_argument(
        "--controllers",
        default=",".join(CONTROLLERS),
        help=f"comma-separated list from {', '.join(ALL_CONTROLLERS)}",
    )
    t1.add_argument(
        "--square-hz",
        type=_positive_float,
        default=None,
        help="reference square-wave frequency (Hz); None: the preset's 0.5",
    )
    t1.add_argument(
        "--u-max", type=_u_max, default="4", help="input bound |u_i| <= F, or 'none'"
    )
    _y_bound_option(t1)

    sub.add_parser(
        "problems",
        help="list the benchmark problems (name, sizes, source)",
        formatter_class=_HelpFormatter,
    )
    st = sub.add_parser(
        "study",
        help="a Monte Carlo study on a benchmark problem or your own file",
        formatter_class=_HelpFormatter,
    )
    st.add_argument(
        "problem",
        help="a name from `dualadapt problems`, or a .py file that defines "
        "`study = ...` (a Scenario or Problem) and optionally `controllers`",
    )
    _run_options(st, montecarlo.CHUNK, None)
    st.add_argument(
        "--controllers",
        default=None,
        help=f"comma-separated list from {', '.join(ALL_CONTROLLERS)} (None: "
        "the UKF and EKF rows, RLS-CE, and Known-model where the plant has a "
        "true model)",
    )
    _y_bound_option(st)
    st.add_argument(
        "--settings",
        type=Path,
        default=None,
        help="a settings file (settings.json of `dualadapt tune`, chosen on "
        "this problem): each row it names runs with its settings",
    )

    from .study.tuning import FINALISTS, TUNING_SEED

    tu = sub.add_parser(
        "tune",
        help="tune each row with the same budget of evaluations (Optuna)",
        description="Equal-budget tuning: each row gets BUDGET evaluations of "
        "TRIALS training trials (root seed SEED, disjoint from the reported "
        "studies' 0 and 1), the first its default, the others chosen by "
        "Optuna's TPE sampler; a setting scores the median training cost, a "
        "diverged trial counting as inf. The default and the FINALISTS other "
        "settings with the lowest finite training medians (distinct ones) then "
        "run on FINALIST_TRIALS fresh trials (trials TRIALS onwards of SEED), "
        "and the lowest median there chooses. "
        "Writes OUT/settings.json (for "
        "`dualadapt study --settings`) after each row, and one Optuna journal "
        "per row in OUT/journals, so --resume continues an interrupted run. "
        'Needs Optuna: pip install "dualadapt[tune]".',
        formatter_class=_HelpFormatter,
    )
    tu.add_argument(
        "problem",
        help="a name from `dualadapt problems`, or a .py file that defines "
        "`study = ...` (a Scenario or Problem) and optionally `controllers`",
    )
    _run_options(
        tu,
        None,
        None,
        trials=20,
        seed=TUNING_SEED,
        trials_help="training trials per evaluation",
        resume_help="continue the tuning journals in --out up to --budget",
        out_help=" (None: results/NAME/tuning, NAME the problem's name)",
    )
    tu.add_argument(
        "--controllers",
        default=None,
        help="comma-separated rows to tune, each with a search space (None: "
        "the UKF and EKF rows and RLS-CE); the dual and IDC rows tune q2, p0, "
        "q_rho, z0_bound, q_delta, RLS-CE q2, q_delta, P0, Q_theta, STR lam "
        "and n_a, the baselines MRAC, MFAC, NN-GD-CE and GPC their "
        "constructors' arguments",
    )
    tu.add_argument(
        "--budget",
        type=_positive_int,
        default=20,
        help="evaluations per row, the same for every row",
    )
    tu.add_argument(
        "--finalists",
        type=_nonnegative_int,
        default=FINALISTS,
        help="settings besides the default rerun on fresh trials to choose "
        "among them (0: the lowest training median chooses)",
    )
    tu.add_argument(
        "--finalist-trials",
        type=_positive_int,
        default=None,
        help="fresh trials per finalist (default: 2 x TRIALS)",
    )

    f2 = sub.add_parser(
        "figure2",
        help="the paper's Figure 2 (one trial of each mode)",
        formatter_class=_HelpFormatter,
    )
    f2.add_argument("--seed", type=_nonnegative_int, default=0, help="trial seed")
    f2.add_argument(
        "--out",
        type=Path,
        default=Path("fig2.png"),
        help="output image; its suffix picks the format (png, pdf, svg, ...)",
    )
    f2.add_argument(
        "--estimator", choices=["ukf", "ekf"], default="ukf", help="weight estimator"
    )
    return parser


def _controller_list(text, parser) -> list[str] | None:
    if text is None:
        return None
    names = [c.strip() for c in text.split(",") if c.strip()]
    return _known_controllers(names, parser, "argument --controllers")


def _known_controllers(names, parser, where: str) -> list[str]:
    """``names`` if each is a registered controller, once; else one line, exit 2."""
    from ._validation import did_you_mean
    from .study.registry import controller_names

    known = list(controller_names())
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        bad = repr(unknown[0]) if unknown else "(none given)"
        hint = did_you_mean(unknown[0], known) if unknown else ""
        parser.error(
            f"{where}: unknown controller {bad}; choose from {', '.join(known)}.{hint}"
        )
    if len(set(names)) != len(names):
        parser.error(f"{where}: a controller is named twice")
    return names


def _run(args, parser, scenario, names, files, settings=None) -> int:
    """Run a study, write its files, print its table; errors exit 2 early."""
    from .study import montecarlo
    from .study.checkpoints import ResumeMismatch
    from .study.datafiles import write_files
    from .study.registry import NotApplicable

    # a study that cannot run is refused before any trial, and before any
    # folder is made: the plant, its signals and reference, each row
    subject = "argument problem" if args.command == "study" else "argument"
    try:
        names = montecarlo.check_study(scenario, names, settings)
    except NotApplicable as exc:
        parser.error(f"argument --controllers: {exc}")
    except (ValueError, TypeError) as exc:
        parser.error(f"{subject}: {exc}")
    why = _writable_dir(args.out)
    if why:
        parser.error(f"argument --out: cannot write to {args.out}: {why}")

    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=len(names) * args.trials, unit="trial", file=sys.stderr)

        def progress(done, total):
            bar.n = done
            bar.refresh()
    else:
        progress = None
    try:
        result = montecarlo.run_study(
            scenario,
            controllers=names,
            trials=args.trials,
            seed=args.seed,
            jobs=args.jobs,
            out=args.out,
            resume=args.resume,
            scheduler=args.scheduler,
            progress=progress,
            chunk=args.chunk,
            settings=settings,
        )
    except ResumeMismatch as exc:  # raised before any trial runs
        if bar is not None:
            bar.close()
        parser.error(f"argument --resume: {exc}")
    finally:
        if bar is not None:
            bar.close()

    from .report import plot_cost_distribution

    texts = files(result)
    result.files.update(write_files(args.out, texts))
    fig = plot_cost_distribution(
        result.costs,
        diverged=result.diverged,
        title=f"Accumulated cost C per trial: problem '{scenario.problem.name}'",
    )
    fig.savefig(args.out / "costs.png", dpi=120)  # constrained layout: already fits
    markdown = next(name for name in texts if name.endswith(".md"))
    print(texts[markdown], end="")
    print(
        f"\n{len(names) * args.trials} trials in {result.wall_time:.1f} s; "
        f"files in {args.out}"
    )
    return 0


def _table1(args, parser) -> int:
    from .report import report_files
    from .study.scenario import PAPER, paper_problem

    names = _controller_list(args.controllers, parser)
    changes = {"u_max": args.u_max}
    if args.square_hz is not None:
        changes["problem"] = paper_problem(args.square_hz)
    scenario = _with_y_bound(PAPER.with_(**changes), args.y_bound)
    return _run(args, parser, scenario, names, report_files)


def load_study(path: Path):
    """``study`` (and optional ``controllers``) from a user's Python file.

    The module is registered in ``sys.modules`` under a name of its own, so
    that forked worker processes unpickle its functions; Dask workers get
    them by value (cloudpickle).

    Parameters
    ----------
    path : Path
        A ``.py`` file that defines ``study``.

    Returns
    -------
    study : Scenario or Problem
    controllers : list of str or None
    """
    import hashlib
    import importlib.util

    path = Path(path).resolve()
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    name = f"dualadapt_user_study_{path.stem}_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    try:
        import cloudpickle

        cloudpickle.register_pickle_by_value(module)
    except ImportError:  # no Dask installed: the process pool needs none
        pass
    if not hasattr(module, "study"):
        raise ValueError(f"{path} defines no `study` (a Scenario or a Problem)")
    controllers = getattr(module, "controllers", None)
    if isinstance(controllers, str):
        raise ValueError(
            f"{path.name}'s `controllers` must be a list of names, such as "
            f"[{controllers!r}]; got the str {controllers!r}"
        )
    return module.study, None if controllers is None else list(controllers)


def _target(args, parser):
    """The scenario and the rows of ``args.problem`` (a name or a .py file)."""
    from ._validation import did_you_mean
    from .problems import PROBLEMS
    from .study.problem import Problem
    from .study.scenario import Scenario

    names = _controller_list(args.controllers, parser)
    target = args.problem
    if target.endswith(".py"):
        path = Path(target)
        if not path.is_file():
            parser.error(f"argument problem: no such file {target!r}")
        try:
            study, file_names = load_study(path)
        except ValueError as exc:
            parser.error(f"argument problem: {exc}")
        if names is None and file_names is not None:
            where = f"argument problem: {path.name}'s `controllers`"
            names = _known_controllers(file_names, parser, where)
    elif target in PROBLEMS:
        study = PROBLEMS[target]
    else:
        parser.error(
            f"argument problem: unknown problem {target!r}; choose from "
            f"{', '.join(PROBLEMS)} or give a .py file.{did_you_mean(target, PROBLEMS)}"
        )
    if isinstance(study, Problem):
        try:
            study = Scenario.for_problem(study)
        except (ValueError, TypeError) as exc:
            parser.error(f"argument problem: {exc}")
    if not isinstance(study, Scenario):
        parser.error(
            f"argument problem: `study` must be a Scenario or a Problem, "
            f"got {type(study).__name__}"
        )
    return study, names


def _study(args, parser) -> int:
    from .report import study_files
    from .study.tuning import read_settings

    study, names = _target(args, parser)
    if args.out is None:  # the problem's name, whatever the file is called
        args.out = Path("results") / study.problem.name
    study = _with_y_bound(study, args.y_bound)
    settings = None
    if args.settings is not None:
        try:
            settings = read_settings(args.settings, problem=study)
        except (OSError, ValueError, TypeError) as exc:
            parser.error(f"argument --settings: {exc}")
    return _run(args, parser, study, names, study_files, settings)


def _setting_text(setting: dict) -> str:
    """``q2=0.05, lam=0.97`` for a row's setting; ``default`` for none."""
    values = {**setting["scenario"], **setting["controller"]}
    if not values:
        return "default"
    return ", ".join(
        f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
        for k, v in values.items()
    )


def _tune(args, parser) -> int:
    from .study import montecarlo
    from .study.checkpoints import ResumeMismatch
    from .study.registry import NotApplicable
    from .study.tuning import SEARCH_SPACES, tune

    study, names = _target(args, parser)
    if names is None:
        names = [
            n for n in montecarlo.default_controllers(study) if SEARCH_SPACES.get(n)
        ]
    empty = [n for n in names if not SEARCH_SPACES.get(n)]
    if empty:
        parser.error(
            f"argument --controllers: {', '.join(empty)} has nothing to tune; "
            "choose rows with a search space: "
            + ", ".join(n for n, space in SEARCH_SPACES.items() if space)
        )
    try:
        montecarlo.check_study(study, names)
    except NotApplicable as exc:
        parser.error(f"argument --controllers: {exc}")
    except (ValueError, TypeError) as exc:
        parser.error(f"argument problem: {exc}")
    if args.out is None:
        args.out = Path("results") / study.problem.name / "tuning"
    why = _writable_dir(args.out)
    if why:
        parser.error(f"argument --out: cannot write to {args.out}: {why}")

    bar = None
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        def progress(done, total):  # first called once every check has passed
            nonlocal bar
            if bar is None:
                bar = tqdm(total=total, unit="eval", file=sys.stderr)
            bar.n = done
            bar.refresh()

    try:
        result = tune(
            study,
            names,
            args.budget,
            args.trials,
            args.seed,
            out=args.out,
            resume=args.resume,
            jobs=args.jobs,
            scheduler=args.scheduler,
            progress=progress,
            finalists=args.finalists,
            finalist_trials=args.finalist_trials,
        )
    except (ResumeMismatch, FileExistsError) as exc:  # before any evaluation
        if bar is not None:
            bar.close()
        parser.error(f"argument --resume: {exc}")
    except ImportError as exc:  # no Optuna: found before any evaluation
        if "dualadapt[tune]" not in str(exc):
            raise
        if bar is not None:
            bar.close()
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    finally:
        if bar is not None:
            bar.close()

    fresh = result.config["finalist_trials"]
    print(
        "| row | default: training median | chosen: training median | "
        "evaluation | default: fresh median | chosen: fresh median | setting |"
    )
    print("|---|---|---|---|---|---|---|")
    for row in names:
        chosen = result.chosen[row]
        medians = {f["evaluation"]: f["fresh_median"] for f in result.finalists[row]}
        on_fresh = [f"{medians[k]:.4g}" if k in medians else "-" for k in (0, chosen)]
        print(
            f"| {row} | {result.default[row]:.4g} | {result.best[row]:.4g} "
            f"| {chosen} | {on_fresh[0]} | {on_fresh[1]} "
            f"| {_setting_text(result.settings[row])} |"
        )
    finalists = (
        f", finalists on {fresh} fresh trials" if any(result.finalists.values()) else ""
    )
    print(
        f"\n{len(names)} rows x {args.budget} evaluations x {args.trials} trials "
        f"(seed {args.seed}){finalists} in {result.wall_time:.1f} s; settings in "
        f"{args.out / 'settings.json'} (dualadapt study {args.problem} "
        f"--settings {args.out / 'settings.json'})"
    )
    return 0


def _problems(args, parser) -> int:
    from .problems import PROBLEMS

    print("| name | s | n | p | dt | samples | source |")
    print("|---|---|---|---|---|---|---|")
    for pr in PROBLEMS.values():
        print(
            f"| {pr.name} | {pr.s} | {pr.n} | {pr.p} | {pr.dt:g} | {pr.n_steps} "
            f"| {pr.source} |"
        )
    return 0


def _figure_path(out: Path, parser) -> Path:
    """``out`` with a format matplotlib writes (``.png`` added if none)."""
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if not out.suffix:
        return out.with_suffix(".png")
    if out.suffix[1:].lower() not in formats:
        parser.error(
            f"argument --out: cannot write a {out.suffix!r} image; "
            f"use one of {', '.join('.' + f for f in sorted(formats))}"
        )
    return out


def _figure2(args, parser) -> int:
    out = _figure_path(args.out, parser)
    why = _writable_dir(out.parent if str(out.parent) else Path("."))
    if why:
        parser.error(f"argument --out: cannot write to {out}: {why}")
    from . import report
    from .study.simulate import figure2_trials

    trials = figure2_trials(seed=args.seed, estimator=args.estimator)
    report.plot_figure2(trials).savefig(out, dpi=120, bbox_inches="tight")
    controls = out.with_name(out.stem + "_controls" + out.suffix)
    report.plot_controls(trials).savefig(controls, dpi=120, bbox_inches="tight")
    for mode, trial in trials.items():
        print(f"{mode:9s} C = {float(trial.cost):.2f}")
    print(f"wrote {out} and {controls}")
    return 0


def main(argv=None) -> int:
    """Entry point of the ``dualadapt`` console script.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (2 for a usage error, which argparse reports itself).
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
    # Every command computes with one BLAS thread per process (each unit of
    # work runs under threadpool_limits(1)). Saying so before numpy loads
    # also spares OpenBLAS starting and, at exit, joining a thread pool it
    # never uses: about 0.3 s of every run on the development machine.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:  # a bare `dualadapt`
        parser.print_help()
        return 2
    sub = parser._subparsers._group_actions[0].choices[args.command]
    commands = {
        "table1": _table1,
        "study": _study,
        "tune": _tune,
        "problems": _problems,
        "figure2": _figure2,
    }
    return commands[args.command](args, sub)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
