"""The ``dualadapt`` command: ``dualadapt table1`` and ``dualadapt figure2``."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line, exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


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


def _writable_dir(path: Path) -> str | None:
    """None if ``path`` can be created and written, else why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def _build_parser() -> argparse.ArgumentParser:
    from . import montecarlo
    from .montecarlo import ALL_CONTROLLERS, CONTROLLERS

    parser = _Parser(
        prog="dualadapt",
        description="Dual adaptive neuro-control of nonlinear MIMO systems: "
        "reproduce the paper's Table I and Figure 2.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    t1 = sub.add_parser("table1", help="the paper's Monte Carlo Table I")
    t1.add_argument(
        "--trials", type=_positive_int, default=500, help="trials per controller"
    )
    t1.add_argument("--seed", type=_nonnegative_int, default=0, help="root seed")
    t1.add_argument(
        "--jobs",
        type=_positive_int,
        default=None,
        help="worker processes (default: cores available)",
    )
    t1.add_argument(
        "--out", type=Path, default=Path("results/table1"), help="output directory"
    )
    t1.add_argument(
        "--controllers",
        default=",".join(CONTROLLERS),
        help=f"comma-separated list from {', '.join(ALL_CONTROLLERS)} "
        "(default: all but RLS-CE)",
    )
    t1.add_argument(
        "--square-hz",
        type=_positive_float,
        default=None,
        help="reference square-wave frequency (Hz)",
    )
    t1.add_argument(
        "--u-max", type=_u_max, default="4", help="input bound |u_i| <= F, or 'none'"
    )
    t1.add_argument(
        "--scheduler",
        default=None,
        help="'local-dask' or a Dask scheduler address tcp://host:port",
    )
    t1.add_argument(
        "--resume", action="store_true", help="reuse finished chunks in --out"
    )
    t1.add_argument(
        "--chunk",
        type=_positive_int,
        default=montecarlo.CHUNK,
        help="trials per unit of work and checkpoint (default %(default)s)",
    )
    t1.add_argument("--quiet", action="store_true", help="no progress bar")

    f2 = sub.add_parser("figure2", help="the paper's Figure 2 (one trial of each mode)")
    f2.add_argument("--seed", type=_nonnegative_int, default=0, help="trial seed")
    f2.add_argument("--out", type=Path, default=Path("fig2.png"), help="output PNG")
    f2.add_argument("--estimator", choices=["ukf", "ekf"], default="ukf")
    return parser


def _table1(args, parser) -> int:
    from . import montecarlo
    from .scenarios import PAPER

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    known = list(montecarlo.ALL_CONTROLLERS)
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        bad = repr(unknown[0]) if unknown else "(none given)"
        parser.error(
            f"argument --controllers: unknown controller {bad}; "
            f"choose from {', '.join(known)}"
        )
    if len(set(names)) != len(names):
        parser.error("argument --controllers: a controller is named twice")
    why = _writable_dir(args.out)
    if why:
        parser.error(f"argument --out: cannot write to {args.out}: {why}")

    changes = {"u_max": args.u_max}
    if args.square_hz is not None:
        changes["square_hz"] = args.square_hz
    scenario = PAPER.with_(**changes)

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
        result = montecarlo.run_table1(
            args.trials,
            args.seed,
            jobs=args.jobs,
            controllers=names,
            scenario=scenario,
            out=args.out,
            resume=args.resume,
            scheduler=args.scheduler,
            progress=progress,
            chunk=args.chunk,
        )
    finally:
        if bar is not None:
            bar.close()

    from .plotting import plot_cost_distribution

    fig = plot_cost_distribution(result.costs)
    fig.savefig(args.out / "costs.png", dpi=120, bbox_inches="tight")
    print((args.out / "table1.md").read_text(), end="")
    print(
        f"\n{len(names) * args.trials} trials in {result.wall_time:.1f} s; "
        f"files in {args.out}"
    )
    return 0


def _figure2(args, parser) -> int:
    why = _writable_dir(args.out.parent if str(args.out.parent) else Path("."))
    if why:
        parser.error(f"argument --out: cannot write to {args.out}: {why}")
    from . import plotting

    trials = plotting.figure2_trials(seed=args.seed, estimator=args.estimator)
    fig = plotting.plot_figure2(trials)
    fig.savefig(args.out, dpi=120, bbox_inches="tight")
    controls = args.out.with_name(args.out.stem + "_controls" + args.out.suffix)
    plotting.plot_controls(trials).savefig(controls, dpi=120, bbox_inches="tight")
    for mode, trial in trials.items():
        print(f"{mode:9s} C = {float(trial.cost):.2f}")
    print(f"wrote {args.out} and {controls}")
    return 0


def main(argv=None) -> int:
    """Entry point of the ``dualadapt`` console script."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = _build_parser()
    args = parser.parse_args(argv)
    sub = parser._subparsers._group_actions[0].choices[args.command]
    if args.command == "table1":
        return _table1(args, sub)
    return _figure2(args, sub)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
