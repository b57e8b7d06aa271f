"""airspeed velocity (asv) suite: the speed history of the hot paths.

    asv run --quick --python=same      # this checkout, the current Python
    asv check --python=same            # import and discover only (CI)

Each class times one of the paths the scripts beside it report:
``bench_table1.py`` (batched trial-steps, the full table) and
``bench_online.py`` (one live step).
"""

import numpy as np
from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt import study


class TrialStep:
    """One 50-trial unit of the paper study (per-trial-step cost = time / 6300)."""

    params = ["UKF-Dual", "EKF-Dual"]
    param_names = ["controller"]
    timeout = 120

    def setup(self, controller):
        self.trials = list(range(50))
        self._limits = threadpool_limits(1)

    def teardown(self, controller):
        self._limits.unregister()

    def time_unit(self, controller):
        study.run_unit(controller, da.PAPER, 0, self.trials)


class LiveStep:
    """One OnlineController.step of the paper preset (dual UKF, N = 65)."""

    def setup(self):
        sc = da.PAPER
        self.oc = da.OnlineController(sc.controller(), rng=0)
        plant, y_d, x = sc.plant(), sc.reference(), np.zeros(2)
        for k in range(30):
            u = self.oc.step(x, y_d[:, k + 1])
            x = plant.step(x, u, np.zeros(2))
        self.y, self.r = x, y_d[:, 31]

    def time_step(self):
        self.oc.step(self.y, self.r)


class Table:
    """A 100-trial Table I (all seven default rows), in-process, one job."""

    timeout = 300

    def time_table(self):
        study.run_table1(100, jobs=1)

    def peakmem_table(self):
        study.run_table1(100, jobs=1)
