"""Statistics of a Monte Carlo study: summaries and paired comparisons.

Trials of different controllers share their noise and z_0 streams (common
random numbers), so controllers are compared trial by trial.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

__all__ = ["median_ci", "paired_comparison", "summarise"]


def median_ci(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Exact distribution-free CI of the median: two order statistics.

    The number of values below the median is Binomial(n, 1/2), so
    [x_(j), x_(n+1-j)] (1-based order statistics) covers the median with
    probability 1 - 2 P(B <= j - 1) >= ``level`` for the largest such j
    (Hahn & Meeker, Statistical Intervals, 1991, Sec. 5.2). It needs one
    sort and no resampling, so memory stays flat in the number of trials.

    Parameters
    ----------
    values : ndarray, shape (n,)
        Finite values.
    level : float
        Coverage, 0 < level < 1.

    Returns
    -------
    low, high : float
        NaN when n is too small for the coverage (n < 6 at 95%).
    """
    n = values.size
    j = int(stats.binom.ppf((1.0 - level) / 2.0, n, 0.5)) if n else 0
    # ppf gives the smallest j with P(B <= j) >= alpha/2, so P(B <= j-1) < alpha/2
    if j < 1:
        return float("nan"), float("nan")
    ordered = np.partition(values, [j - 1, n - j])
    return float(ordered[j - 1]), float(ordered[n - j])


def summarise(name: str, cost: np.ndarray, diverged: np.ndarray) -> dict:
    """Median, mean, variance and the exact 95% CI of the median.

    Statistics are over the trials that did not diverge; ``diverged``
    counts the others. The variance is the sample variance (ddof = 1).

    Parameters
    ----------
    name : str
        Controller name, copied to the row's ``controller``.
    cost : ndarray, shape (trials,)
        Accumulated cost C of each trial.
    diverged : ndarray of bool, shape (trials,)
        Trials that diverged; their costs are left out.

    Returns
    -------
    dict
        ``controller``; ``trials`` (all of them, diverged included);
        ``median``, ``mean``, ``variance``; ``median_ci_low``,
        ``median_ci_high`` (``median_ci``); ``diverged`` (their number).
        The statistics are NaN when every trial diverged, the variance also
        when only one did not.
    """
    finite = cost[~diverged]
    if finite.size:
        ci = median_ci(finite)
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


def paired_comparison(
    cost_a: np.ndarray,
    cost_b: np.ndarray,
    *,
    diverged_a: np.ndarray | None = None,
    diverged_b: np.ndarray | None = None,
) -> dict:
    """Compare two controllers on the same trials (common random numbers).

    Parameters
    ----------
    cost_a, cost_b : ndarray, shape (trials,)
        Costs C of controllers A and B, trial by trial (inf where a trial's
        numbers broke down, as :func:`dualadapt.study.montecarlo.run_unit`
        reports).
    diverged_a, diverged_b : ndarray of bool, shape (trials,), optional
        The trials of A and B that diverged (``StudyResult.diverged``): a
        trial that ran away keeps its finite cost and is known only by its
        flag. Default: the trials whose cost is not finite.

    Returns
    -------
    dict
        ``better``: fraction of trials where A's cost is below B's;
        ``p_value``: two-sided Wilcoxon signed-rank test of the paired
        differences (trials where either diverged count as A better if only
        B diverged, and are left out of the test); NaN when no difference
        is nonzero; ``n``: trials in the test (neither diverged).
    """
    ok_a = np.isfinite(cost_a) if diverged_a is None else ~np.asarray(diverged_a, bool)
    ok_b = np.isfinite(cost_b) if diverged_b is None else ~np.asarray(diverged_b, bool)
    both = ok_a & ok_b
    better = np.mean(np.where(both, cost_a < cost_b, ok_a))
    d = cost_a[both] - cost_b[both]
    p = float(stats.wilcoxon(d).pvalue) if np.count_nonzero(d) > 0 else float("nan")
    return {"better": float(better), "p_value": p, "n": int(both.sum())}
