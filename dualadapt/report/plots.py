"""Figures: the paper's Figure 2, controls, cost distributions, uncertainty.

Every function returns a :class:`matplotlib.figure.Figure` built with the
object API (no ``pyplot`` state, no ``show()``): save it with
``fig.savefig(path)``, or let a notebook display it (in Jupyter after
``%matplotlib inline`` or an ``import matplotlib.pyplot``, which register
the figure display). Single-trial plots take
:class:`dualadapt.Trial` objects without batch dimensions (y of shape
(s, T)); :func:`dualadapt.figure2_trials` runs the three modes of Figure 2.
Nothing here runs a simulation.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from .._validation import dimension_error, parameter_error
from ..study.simulate import FIGURE2_MODES, Trial

__all__ = [
    "plot_controls",
    "plot_cost_distribution",
    "plot_figure2",
    "plot_suite",
    "plot_uncertainty",
]


def _single(trials, owner: str) -> dict[str, Trial]:
    if isinstance(trials, Trial):
        trials = {"trial": trials}
    if not isinstance(trials, Mapping) or not trials:
        raise parameter_error(
            "trials", owner, "be a non-empty dict of str to Trial", trials, TypeError
        )
    for name, trial in trials.items():
        if not isinstance(trial, Trial):
            raise parameter_error(
                "trials", owner, "map names to Trial objects", trial, TypeError
            )
        if trial.y.ndim != 2:
            raise parameter_error(
                "trials",
                owner,
                f"hold single trials (y of shape (s, T)); {name!r} has y of shape "
                f"{trial.y.shape}",
                name,
            )
    return dict(trials)


def _title(name: str) -> str:
    return FIGURE2_MODES.get(name, name)


def _grid(trials, signal: str, owner: str, figsize) -> Figure:
    trials = _single(trials, owner)
    s = next(iter(trials.values())).y.shape[0]
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(len(trials), s, sharex=True, squeeze=False)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for r, (name, trial) in enumerate(trials.items()):
        for i in range(s):
            ax = axes[r, i]
            panel = letters[(r * s + i) % 26]
            if signal == "y":
                ax.plot(trial.t, trial.y[i], label=f"$y_{i + 1}$")
                ax.plot(trial.t, trial.y_d[i], "--", color="k", lw=1, label="reference")
                ax.set_ylabel(f"$y_{i + 1}$")
            else:
                ax.step(trial.t, trial.u[i], where="post", label=f"$u_{i + 1}$")
                ax.axhline(0.0, color="0.7", lw=0.8)
                ax.set_ylabel(f"$u_{i + 1}$")
            ax.set_title(f"({panel}) {_title(name)}: ${signal}_{i + 1}$")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")  # shared time axis, labelled once
    if signal == "y":
        axes[0, 0].legend(loc="best", fontsize="small")
    return fig


def plot_figure2(trials, *, ylim=None, figsize=(9.0, 7.0)) -> Figure:
    """The paper's Figure 2: outputs and references, one row per mode.

    Parameters
    ----------
    trials : dict of str to Trial, or Trial
        Single trials, one row each (e.g. :func:`figure2_trials`: rows HCE,
        cautious, dual); columns are the outputs y_1 ... y_s, each with its
        reference y_d,i (dashed).
    ylim : (float, float), optional
        Common y limits; the paper truncates the HCE overshoot this way.
    figsize : (float, float)
        Inches.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(trials) * s`` axes, row-major; the shared time axis (s) is
        labelled on the bottom row. In each axis ``lines[0]`` is y_i,
        ``lines[1]`` the reference.

    Examples
    --------
    >>> import dualadapt as da
    >>> trials = da.figure2_trials(scenario=da.PAPER.with_(n_steps=5))
    >>> fig = da.plot_figure2(trials)
    >>> len(fig.axes), fig.axes[-1].get_xlabel()
    (6, 'time (s)')
    """
    fig = _grid(trials, "y", "plot_figure2", figsize)
    if ylim is not None:
        for ax in fig.axes:
            ax.set_ylim(*ylim)
    return fig


def plot_controls(trials, *, figsize=(9.0, 7.0)) -> Figure:
    """The controls u of the trials of :func:`plot_figure2`, same layout.

    Parameters
    ----------
    trials : dict of str to Trial, or Trial
    figsize : (float, float)

    Returns
    -------
    matplotlib.figure.Figure
        ``len(trials) * s`` axes; axis (r, i) shows u_i of trial r as
        zero-order-hold steps (``lines[0]``).
    """
    return _grid(trials, "u", "plot_controls", figsize)


def plot_cost_distribution(
    costs: Mapping[str, np.ndarray],
    *,
    diverged: Mapping[str, np.ndarray] | None = None,
    kind: str = "box",
    reference: Mapping[str, float] | None = None,
    title: str = "Accumulated cost C per trial",
    figsize=None,
) -> Figure:
    """Distribution of the cost C per controller, log y axis.

    Parameters
    ----------
    costs : dict of str to ndarray, shape (trials,)
        C of every trial for each controller (e.g. ``run_table1(...).costs``).
    diverged : dict of str to ndarray of bool, shape (trials,), optional
        The trials that diverged (e.g. ``run_table1(...).diverged``); a
        trial that ran away past the output bound keeps a finite cost and is
        known by its flag only. Default: the trials whose cost is not
        finite.
    kind : {"box", "violin"}
    reference : dict of str to float, optional
        A value per controller drawn as a marker (e.g. the paper's median).
    title : str
    figsize : (float, float), optional

    Returns
    -------
    matplotlib.figure.Figure
        One axis. Diverged trials (flagged in ``diverged``, or with a
        non-finite cost) are left out of the distribution, as the
        statistics leave them out: each controller with any gets a red
        triangle at the top of the axis (``"v"`` marker, in axis
        coordinates) labelled with their number, and the number in its tick
        label. Costs <= 0 (impossible on a log axis) are dropped and
        counted in the tick label too.

    Examples
    --------
    >>> import numpy as np, dualadapt as da
    >>> fig = da.plot_cost_distribution(
    ...     {"a": np.array([1.0, 2.0, 3e5, np.inf])},
    ...     diverged={"a": np.array([False, False, True, True])},
    ... )
    >>> fig.axes[0].get_yscale(), fig.axes[0].get_xticklabels()[0].get_text()
    ('log', 'a\\nn=2, 2 diverged')
    """
    owner = "plot_cost_distribution"
    if not isinstance(costs, Mapping) or not costs:
        raise parameter_error(
            "costs", owner, "be a non-empty dict of str to arrays", costs, TypeError
        )
    if kind not in ("box", "violin"):
        raise parameter_error("kind", owner, "be one of ['box', 'violin']", kind)
    names, data, labels, n_diverged = list(costs), [], [], []
    for name in names:
        c = np.asarray(costs[name], dtype=float).ravel()
        bad = ~np.isfinite(c)
        if diverged is not None and name in diverged:
            flags = np.asarray(diverged[name], dtype=bool).ravel()
            if flags.shape != c.shape:
                what = f"diverged[{name!r}]"
                raise dimension_error(what, owner, c.shape, flags.shape)
            bad |= flags
        finite = c[~bad]
        kept = finite[finite > 0]
        label = f"{name}\nn={kept.size}"
        if bad.any():
            label += f", {int(bad.sum())} diverged"
        if finite.size - kept.size:
            label += f", {finite.size - kept.size} <= 0 dropped"
        data.append(kept)
        labels.append(label)
        n_diverged.append(int(bad.sum()))
    if figsize is None:
        figsize = (max(5.0, 1.4 * len(names) + 1.5), 4.5)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    pos = np.arange(1, len(names) + 1)
    drawn = [(p, d) for p, d in zip(pos, data, strict=True) if d.size]
    if drawn:
        where, values = zip(*drawn, strict=True)
        if kind == "box":
            ax.boxplot(values, positions=where, whis=(5, 95), showfliers=True)
        else:
            ax.violinplot(
                [np.log10(v) for v in values], positions=where, showmedians=True
            )
    if kind == "violin":  # drawn in log10 units on a linear axis
        ax.set_ylabel("log10 C")
    else:
        ax.set_yscale("log")
        ax.set_ylabel("C")
    if reference:
        for p, name in zip(pos, names, strict=True):
            if name in reference:
                v = reference[name]
                ax.plot(p, np.log10(v) if kind == "violin" else v, "rx", ms=8)
    top = ax.get_xaxis_transform()  # x in data, y in axis coordinates
    for p, count in zip(pos, n_diverged, strict=True):
        if count:  # off the scale: at the top edge, with their number
            ax.plot(p, 1.0, "v", color="C3", ms=8, transform=top, clip_on=False)
            ax.annotate(
                f"{count} diverged",
                (p, 1.0),
                xycoords=top,
                xytext=(6, -4),
                textcoords="offset points",
                color="C3",
                fontsize="small",
                va="top",
            )
    ax.set_xticks(pos, labels, fontsize="small")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3, which="both")
    return fig


def plot_uncertainty(trials, *, noise_var: float | None = None, figsize=None) -> Figure:
    """The estimator's uncertainty over a trial: tr P and the innovations.

    Parameters
    ----------
    trials : dict of str to Trial, or Trial
        Single trials with ``trace_P`` (T,) and ``innovation`` (s, T).
    noise_var : float, optional
        Output-noise variance; draws the +-2 sigma band of a perfect model's
        innovations.
    figsize : (float, float), optional

    Returns
    -------
    matplotlib.figure.Figure
        1 + s axes: tr P_{k+1|k} (log y) over time, then the innovation
        i_{k,j} of each output j.
    """
    trials = _single(trials, "plot_uncertainty")
    s = next(iter(trials.values())).y.shape[0]
    fig = Figure(figsize=figsize or (8.0, 2.4 * (s + 1)), layout="constrained")
    axes = fig.subplots(1 + s, 1, sharex=True)
    for name, trial in trials.items():
        axes[0].plot(trial.t, trial.trace_P, label=_title(name))
        for j in range(s):
            axes[1 + j].plot(trial.t, trial.innovation[j], lw=1, label=_title(name))
    axes[0].set_yscale("log")
    axes[0].set_ylabel(r"tr $P_{k+1|k}$")
    axes[0].set_title("Weight uncertainty")
    axes[0].legend(fontsize="small")
    for j in range(s):
        ax = axes[1 + j]
        if noise_var is not None:
            band = 2.0 * np.sqrt(noise_var)
            ax.axhspan(-band, band, color="0.85", label=r"$\pm 2\sigma_e$")
        ax.set_ylabel(f"$i_{{k,{j + 1}}}$")
        ax.set_title(f"Innovation of output {j + 1}")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    return fig


def plot_suite(results: Mapping, *, ncols: int = 4, figsize=None) -> Figure:
    """The benchmark suite at a glance: median C with its 95% CI, per problem.

    Parameters
    ----------
    results : dict of str to StudyResult
        One study result per problem name (``dualadapt.run_study``).
    ncols : int
        Panels per row.
    figsize : (float, float), optional

    Returns
    -------
    matplotlib.figure.Figure
        One panel per problem: a dot per controller at its median C, a bar
        over its exact 95% CI (the summary's ``median_ci_low/high``), log x
        axis; controllers in the same order on every panel.

    Examples
    --------
    >>> import numpy as np, dualadapt as da
    >>> res = da.run_study(da.PAPER.with_(n_steps=10), ["Known-model"], trials=6,
    ...                    jobs=1)
    >>> fig = da.plot_suite({"paper": res})
    >>> [ax.get_title() for ax in fig.axes], fig.axes[0].get_xscale()
    (['paper'], 'log')
    """
    owner = "plot_suite"
    if not isinstance(results, Mapping) or not results:
        raise parameter_error(
            "results",
            owner,
            "be a non-empty dict of str to StudyResult",
            results,
            TypeError,
        )
    names = list(dict.fromkeys(n for r in results.values() for n in r.costs))
    ncols = min(ncols, len(results))
    nrows = -(-len(results) // ncols)
    fig = Figure(figsize=figsize or (3.2 * ncols, 0.32 * len(names) * nrows + 1.5))
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
    ypos = {name: i for i, name in enumerate(names)}
    for ax, (problem, result) in zip(axes.flat, results.items(), strict=False):
        for row in result.summary:
            y, med = ypos[row["controller"]], row["median"]
            if not np.isfinite(med) or med <= 0:
                continue
            lo, hi = row["median_ci_low"], row["median_ci_high"]
            if np.isfinite(lo) and np.isfinite(hi) and lo > 0:
                ax.plot([lo, hi], [y, y], color="0.5", lw=2)
            ax.plot([med], [y], "o", color="C0" if "Dual" in row["controller"] else "k")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # no labels on minor ticks
        ax.set_title(problem, fontsize=9)
        ax.grid(True, axis="x", alpha=0.3)
    for ax in axes.flat[len(results) :]:
        ax.set_visible(False)
    axes[0, 0].set_yticks(range(len(names)), names)
    axes[0, 0].invert_yaxis()
    for ax in axes[-1]:
        ax.set_xlabel("median C (95% CI)")
    fig.tight_layout()
    return fig
