"""How far do Table I's medians move when only the rounding changes?

Issue 15 allows a faster kernel that changes the last bits of the numbers
if the pinned 50-trial medians (``dualadapt table1 --trials 50``) move by
less than 1e-9 relative. This measures what a change of rounding alone
does to them, two ways, against the unchanged code:

* ``R (1 + 2^-52)``: the output-noise covariance of the filters one ulp
  larger, a perturbation of the size any reordered sum makes, in every step;
* ``pairwise UT sums``: the unscented transform's sums over the sigma
  points taken by numpy's pairwise reduction instead of one BLAS product
  (what a compiled kernel would change first).

The closed loop amplifies the difference (each trial's cost moves by up to
~1e-5 relative); the medians move by what the trials next to the median do.

    python docs/experiments/rounding_sensitivity.py [--trials 50]
"""

from __future__ import annotations

import argparse

import numpy as np

import dualadapt as da
import dualadapt.control.idc as idc
import dualadapt.estimation.unscented as unscented
from dualadapt import study
from dualadapt.study.scenario import PAPER_TABLE1


def medians(scenario, trials: int) -> dict:
    """Median cost of each Table I row over trials 0 .. trials - 1."""
    rows = list(PAPER_TABLE1)
    return {
        n: float(np.median(study.run_unit(n, scenario, 0, range(trials))[0]))
        for n in rows
    }


def _pairwise_ut_mean(Y, weights):
    """ut_mean with the sum over sigma points by np.sum (pairwise)."""
    dev = Y[..., 1:, :] - Y[..., :1, :]
    m = weights.w * dev.sum(axis=-2)
    return Y[..., 0, :] + m, dev, m


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    args = parser.parse_args(argv)
    base = medians(da.PAPER, args.trials)
    one_ulp = medians(da.PAPER.with_(r=da.PAPER.r * (1 + 2.0**-52)), args.trials)
    original = unscented.ut_mean
    unscented.ut_mean = idc.ut_mean = _pairwise_ut_mean
    try:
        pairwise = medians(da.PAPER, args.trials)
    finally:
        unscented.ut_mean = idc.ut_mean = original
    print(f"{args.trials}-trial medians, relative change against the unchanged code")
    print(
        f"{'row':14s} {'median':>14s} {'R (1 + 2^-52)':>15s} {'pairwise UT sums':>17s}"
    )
    for name, m in base.items():
        a, b = abs(one_ulp[name] - m) / m, abs(pairwise[name] - m) / m
        print(f"{name:14s} {m:14.10g} {a:15.1e} {b:17.1e}")


if __name__ == "__main__":
    main()
