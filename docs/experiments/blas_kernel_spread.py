"""How far do Table I's numbers move when only the BLAS kernels change?

OpenBLAS picks its kernels by CPU, so the same code gives other last bits
on another machine, and the UKF closed loop amplifies them. This runs the
50-trial table (``dualadapt table1 --trials 50 --jobs 2``) once under the
default kernels and once per core type named, with ``OPENBLAS_CORETYPE``
set in that child process alone, and reports per row how far each trial's
cost and the row's median, mean and variance move against the default
run. The tolerances of tests/test_cli.py::test_table1_numbers_are_pinned
come from this measurement (docs/reproduction.md, "Which numbers depend on
the machine").

Only core types that the CPU can run are meaningful: an AVX-512 kernel
(SkylakeX, Cooperlake) on a CPU without AVX-512 is refused or crashes.

    python docs/experiments/blas_kernel_spread.py [--cores Haswell Sandybridge]
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def kernel(core: str | None) -> str:
    """The OpenBLAS kernel a child process with ``core`` actually runs."""
    env = _env(core)
    code = (
        "import numpy, threadpoolctl;"
        "print([i.get('architecture') for i in threadpoolctl.threadpool_info()"
        " if i['internal_api'] == 'openblas'][0])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True
    )
    return out.stdout.strip() or f"failed: {out.stderr.strip()[-200:]}"


def _env(core: str | None) -> dict:
    env = dict(os.environ)
    if core is not None:
        env["OPENBLAS_CORETYPE"] = core  # this child process alone
    return env


def table_costs(core: str | None, trials: int) -> dict[str, np.ndarray]:
    """Per-trial costs of each row of ``dualadapt table1`` under ``core``."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "dualadapt", "table1", "--trials", str(trials)]
        cmd += ["--jobs", "2", "--out", out, "--quiet"]
        subprocess.run(cmd, env=_env(core), check=True)
        rows: dict[str, list] = {}
        with open(Path(out) / "costs.csv", newline="") as fh:
            for row in csv.DictReader(fh):
                rows.setdefault(row["controller"], []).append(
                    (int(row["trial"]), float(row["cost"]))
                )
    return {k: np.array([c for _, c in sorted(v)]) for k, v in rows.items()}


def relative(a, b) -> float:
    """max |a - b| / |b| (0 where both are 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--cores", nargs="+", default=["Haswell", "Sandybridge"])
    args = ap.parse_args(argv)
    print(f"default kernel: {kernel(None)}")
    base = table_costs(None, args.trials)
    for core in args.cores:
        print(f"\nOPENBLAS_CORETYPE={core} (runs {kernel(core)}) against the default")
        other = table_costs(core, args.trials)
        print("| row | max per-trial rel. | median rel. | mean rel. | variance rel. |")
        print("|---|---|---|---|---|")
        for name, c0 in base.items():
            c1 = other[name]
            print(
                f"| {name} | {relative(c1, c0):.1e} "
                f"| {relative(np.median(c1), np.median(c0)):.1e} "
                f"| {relative(c1.mean(), c0.mean()):.1e} "
                f"| {relative(c1.var(ddof=1), c0.var(ddof=1)):.1e} |"
            )


if __name__ == "__main__":
    main()
