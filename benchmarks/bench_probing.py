"""Cost of the probing law: its trial-step against IDC-dual's, paper preset.

The issue's budget: a trial-step of ``UKF-Probing`` costs at most 10x one
of ``UKF-Dual`` on the paper preset (s = 2, N = 65). Times one 50-trial
unit of ``dualadapt table1``'s native batched path per row (one BLAS
thread), the rows in alternating order each round (a drifting machine
biases a fixed order), and reports medians over ``--rounds`` and the
median of the paired ratios, for the UKF, EKF and SR-UKF.

    python benchmarks/bench_probing.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt import study as mc

#: Trials per unit, the batch the per-trial-step costs are stated for.
BATCH = 50


def unit_seconds(name: str, scenario=da.PAPER, batch: int = BATCH) -> float:
    """Wall time of one ``batch``-trial unit of the row ``name``."""
    t0 = time.perf_counter()
    mc.run_unit(name, scenario, 0, list(range(batch)))
    return time.perf_counter() - t0


def interleaved_times(measure, names, rounds: int, warm_up=None) -> dict:
    """Each name's ``measure(name)`` over ``rounds``, after one warm-up call
    each (``warm_up``, default ``measure``): the names in order on even
    rounds and reversed on odd ones, so that a drifting machine does not
    bias one of them.

    Returns
    -------
    dict
        name -> list of ``rounds`` times.
    """
    names = list(names)
    for name in names:
        (warm_up or measure)(name)
    times = {name: [] for name in names}
    for r in range(rounds):
        for name in names if r % 2 == 0 else names[::-1]:
            times[name].append(measure(name))
    return times


def paired_ratio(times: dict, name, base) -> float:
    """The median over rounds of ``name``'s time over ``base``'s."""
    paired = zip(times[name], times[base], strict=True)
    return statistics.median(t / b for t, b in paired)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    steps = BATCH * da.PAPER.n_steps
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, one BLAS thread"
    )
    print(f"{'row':16s} {'us/trial-step':>14s} {'vs Dual (paired)':>17s}")
    with threadpool_limits(1):
        for est in ("UKF", "EKF", "SRUKF"):
            dual, probing = f"{est}-Dual", f"{est}-Probing"
            times = interleaved_times(unit_seconds, (dual, probing), args.rounds)
            for name in (dual, probing):
                us = 1e6 * statistics.median(times[name]) / steps
                ratio = (
                    "" if name == dual else f"{paired_ratio(times, name, dual):.1f}x"
                )
                print(f"{name:16s} {us:14.1f} {ratio:>17s}")


if __name__ == "__main__":
    main()
