"""Tables of a Monte Carlo study: CSV and Markdown, the paper's numbers beside ours.

Nothing here runs a simulation: every function renders a
:class:`dualadapt.study.montecarlo.StudyResult`, and the caller writes the
text (``dualadapt.study.datafiles.write_files``).
"""

from __future__ import annotations

import numpy as np

from ..study.datafiles import float_text
from ..study.montecarlo import StudyResult
from ..study.scenario import PAPER_TABLE1

__all__ = [
    "pairs_markdown",
    "report_files",
    "short_number",
    "study_files",
    "study_md",
    "table1_csv",
    "table1_md",
]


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
        As in the ``pairs`` of :class:`dualadapt.StudyResult`.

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


def table1_csv(result: StudyResult) -> str:
    """The summary table as CSV.

    Parameters
    ----------
    result : StudyResult
        The study; only its ``summary`` rows are used.

    Returns
    -------
    str
        A header line with the columns controller, trials, median, mean,
        variance, median_ci_low, median_ci_high and diverged (the keys of
        :func:`dualadapt.study.statistics.summarise`), then one line per
        controller in the order of ``result.summary``; floats as their
        ``repr``. Ends in a newline.
    """
    keys = StudyResult.COLUMNS
    lines = [",".join(keys)]
    for row in result.summary:
        lines.append(
            ",".join(
                str(row[k]) if isinstance(row[k], (str, int)) else float_text(row[k])
                for k in keys
            )
        )
    return "\n".join(lines) + "\n"


def _output_bound(scenario: dict) -> str:
    """The output bound as the tables name it: the number, or ``none``."""
    bound = scenario.get("y_bound")
    return "none" if bound is None else short_number(bound)


def table1_md(result: StudyResult) -> str:
    """Table I as in the paper, the paper's numbers beside ours.

    Parameters
    ----------
    result : StudyResult
        The study: its ``config`` (trials, seed and scenario) heads the
        table, its ``summary`` gives one row per controller, and its
        ``pairs``, if any, a second table of paired comparisons.

    Returns
    -------
    str
        Markdown, ending in a newline. The paper's median, mean and variance
        are "-" for a controller the paper does not report.
    """
    cfg = result.config
    sc = cfg["scenario"]
    out = [
        "# Table I: statistical measures of the accumulated cost C",
        "",
        f"{cfg['trials']} trials per controller, seed {cfg['seed']}, "
        f"square wave {sc['problem']['params']['square_hz']} Hz, input bound "
        f"{'none' if sc['u_max'] is None else sc['u_max']}, Q2 = {sc['q2']} I. "
        "Statistics over the trials that did not diverge (numbers broke down, "
        f"or some |y_i| passed the output bound {_output_bound(sc)}).",
        "",
        "| Controller | Median | Mean | Variance | Median 95% CI | Diverged "
        "| Paper median | Paper mean | Paper variance |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in result.summary:
        paper = PAPER_TABLE1.get(row["controller"], (np.nan,) * 3)
        n = short_number
        ours = [n(row[k]) for k in ("median", "mean", "variance")]
        ci = f"[{n(row['median_ci_low'])}, {n(row['median_ci_high'])}]"
        cells = [row["controller"], *ours, ci, str(row["diverged"])]
        cells += [n(v) for v in paper]
        out.append("| " + " | ".join(cells) + " |")
    out += pairs_markdown(result.pairs)
    return "\n".join(out) + "\n"


def study_md(result: StudyResult) -> str:
    """``results.md`` of a study: the problem, the table and the paired tests.

    Parameters
    ----------
    result : StudyResult
        The study: its ``config`` names the problem, its source and the
        settings, its ``summary`` gives one row per controller, and its
        ``pairs``, if any, a second table of paired comparisons.

    Returns
    -------
    str
        Markdown, ending in a newline.
    """
    cfg, problem = result.config, result.config["scenario"]["problem"]
    out = [
        f"# Study '{problem['name']}': accumulated cost C",
        "",
        f"Source: {problem['source']}.",
        "",
        f"{cfg['trials']} trials per controller, seed {cfg['seed']}, "
        f"{cfg['scenario']['n_steps']} samples of dt = {cfg['scenario']['dt']}, "
        f"noise variance {cfg['scenario']['noise_var']}, input bound "
        f"{cfg['scenario']['u_max']}, output bound "
        f"{_output_bound(cfg['scenario'])}. C = sum_k ||y_d,k - y_k||^2; "
        "statistics over the trials that did not diverge (numbers broke down, "
        "or some |y_i| passed the output bound).",
        "",
        "| Controller | Median | Mean | Variance | Median 95% CI | Diverged |",
        "|---|---|---|---|---|---|",
    ]
    for row in result.summary:
        out.append(
            f"| {row['controller']} | {short_number(row['median'])} "
            f"| {short_number(row['mean'])} | {short_number(row['variance'])} "
            f"| [{short_number(row['median_ci_low'])}, "
            f"{short_number(row['median_ci_high'])}] | {row['diverged']} |"
        )
    return "\n".join(out + pairs_markdown(result.pairs)) + "\n"


def report_files(result: StudyResult) -> dict:
    """The report's text files for ``result``: ``table1.csv``, ``table1.md``.

    Parameters
    ----------
    result : StudyResult
        The study to render, as :func:`table1_csv` and :func:`table1_md`.

    Returns
    -------
    dict of str to str
        File name -> content, for ``dualadapt.study.datafiles.write_files``.
    """
    return {"table1.csv": table1_csv(result), "table1.md": table1_md(result)}


def study_files(result: StudyResult) -> dict:
    """The report's text files of a study: ``summary.csv``, ``results.md``.

    Parameters
    ----------
    result : StudyResult

    Returns
    -------
    dict of str to str
        File name -> content, for ``dualadapt.study.datafiles.write_files``.
    """
    return {"summary.csv": table1_csv(result), "results.md": study_md(result)}
