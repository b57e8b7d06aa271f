"""This checkout against another one: the same timings, interleaved, as ratios.

On a shared machine absolute times drift by tens of percent within
minutes; ratios of runs taken in turn drift much less. This runs the three
hot-path timings (a 50-trial unit of UKF-Dual and of EKF-Dual, microseconds
per trial-step; one ``OnlineController.step`` of the paper preset) in a
fresh process per tree, alternating between the trees (and which goes
first), and reports the median and the fastest of each over the rounds and
the median of the paired ratios new / old (a unit's time is the fastest of
three runs in its process; a live step's the median of 1,300 calls).

    git worktree add /tmp/old <commit>
    python benchmarks/bench_compare.py /tmp/old [--rounds 5] [--bits]

With ``--bits`` it first checks that both trees compute the same bits: the
50-trial Table I rows' costs (seed 0), hashed in each tree on this machine.
This is where bit-exact comparison belongs (speed work that must not change
a result); the test suite compares numbers with tolerances instead, since
OpenBLAS picks other kernels, and so other last bits, on another CPU.

The other tree is imported in place of the installed package (an editable
install's import hook is set aside in that process).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

# Self-contained on purpose: the other tree may not have today's benchmark
# helpers (bench_online.live_trial_state), so the same warm-up is spelled here.
CHILD = r"""
import json, statistics, sys, time
tree = sys.argv[1]
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path.insert(0, tree)
import numpy as np
import dualadapt as da
assert da.__file__.startswith(tree), da.__file__
from dualadapt import study
from threadpoolctl import threadpool_limits
out = {}
with threadpool_limits(1):
    for name in ("UKF-Dual", "EKF-Dual"):
        study.run_unit(name, da.PAPER, 0, range(50))  # warm-up
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            study.run_unit(name, da.PAPER, 0, range(50))
            times.append(time.perf_counter() - t0)
        out[name] = 1e6 * min(times) / (50 * da.PAPER.n_steps)
    sc = da.PAPER
    oc = da.OnlineController(sc.controller(), rng=0)
    plant, y_d, x = sc.plant(), sc.reference(), np.zeros(2)
    for k in range(60):
        u = oc.step(x, y_d[:, k + 1])
        x = plant.step(x, u, np.zeros(2))
    r, times = y_d[:, 61], []
    for _ in range(1500):
        t0 = time.perf_counter()
        oc.step(x, r)
        times.append(time.perf_counter() - t0)
    out["live step"] = 1e6 * statistics.median(times[200:])
print(json.dumps(out))
"""


# The 50-trial Table I rows' costs as a digest, in the same guarded import.
BITS_CHILD = r"""
import hashlib, sys
tree = sys.argv[1]
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path.insert(0, tree)
import numpy as np
import dualadapt as da
assert da.__file__.startswith(tree), da.__file__
from dualadapt import study
from dualadapt.study.scenario import PAPER_TABLE1
from threadpoolctl import threadpool_limits
digest = hashlib.sha256()
with threadpool_limits(1):
    for name in (*PAPER_TABLE1, "Known-model"):
        costs = np.asarray(study.run_unit(name, da.PAPER, 0, range(50))[0], float)
        digest.update(name.encode() + costs.tobytes())
print(digest.hexdigest())
"""


def _child(code: str, tree: Path) -> str:
    """What ``code`` prints, run in a fresh process on ``tree``."""
    res = subprocess.run(
        [sys.executable, "-c", code, str(tree)],
        check=True,
        capture_output=True,
        text=True,
    )
    return res.stdout.strip()


def bits(tree: Path) -> str:
    """Digest of the 50-trial Table I costs computed by ``tree``."""
    return _child(BITS_CHILD, tree)


def measure(tree: Path) -> dict:
    """One fresh process timing the hot paths of ``tree``."""
    return json.loads(_child(CHILD, tree))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("other", type=Path, help="the other checkout (a worktree)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument(
        "--bits", action="store_true", help="first check that both give the same bits"
    )
    args = parser.parse_args(argv)
    other = args.other.resolve()
    if args.bits:
        old_bits, new_bits = bits(other), bits(HERE)
        same = "the same bits" if old_bits == new_bits else "DIFFERENT bits"
        print(
            f"50-trial Table I costs: {same} (old {old_bits[:12]}, new {new_bits[:12]})"
        )
    runs = {"old": [], "new": []}
    trees = [("old", other), ("new", HERE)]
    for i in range(args.rounds):
        # alternate which tree goes first, so a drifting machine favours neither
        for label, tree in trees if i % 2 == 0 else trees[::-1]:
            runs[label].append(measure(tree))
    print(f"old: {other}\nnew: {HERE}")
    print(
        f"{args.rounds} rounds, old and new in turn (alternating which goes first); "
        "medians and fastest runs over the rounds, and the median of the rounds' "
        "ratios (each old run next to its new one)"
    )
    print(
        f"{'':24s} {'old':>8s} {'new':>8s} {'new / old':>10s}"
        f" {'fastest old':>12s} {'new':>8s} {'ratio':>6s}"
    )
    for key in runs["new"][0]:
        old = [r[key] for r in runs["old"]]
        new = [r[key] for r in runs["new"]]
        ratio = statistics.median(n / o for n, o in zip(new, old, strict=True))
        unit = "us/trial-step" if key.endswith("Dual") else "us"
        label = f"{key} ({unit})"
        print(
            f"{label:24s} {statistics.median(old):8.1f} "
            f"{statistics.median(new):8.1f} {ratio:10.2f}"
            f" {min(old):12.1f} {min(new):8.1f} {min(new) / min(old):6.2f}"
        )


if __name__ == "__main__":
    main()
