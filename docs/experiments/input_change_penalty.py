"""Steady offset and input jitter on the quadruple tank, with and without Q_Delta.

UKF-Dual (and the other rows given) on ``quadruple-tank-min-phase``, the
trials of ``da.run_study`` (seed 0, trial i from ``trial_seed(0, i)``; the
script checks that its costs are run_study's), for the problem's settings
(Q2 = 0.003 I, no input-change penalty), the paper's Q2 = 0.01 I, and the
law with the penalty Q_Delta ||u_k - u_{k-1}||^2 (``Scenario.q_delta``):
Q_Delta alone, and Q2 = 0 with a small grid of Q_Delta; and, for the IDC
rows, integral action (``DualIDCController(Ki=...)``).

Over the settled samples of the second half (the last 25 samples, 50 s,
before each reference switch, and the last 25 of the run; the 10 s lag
has long decayed) it reports per setting, as the median over trials:

* offset: the mean of sign(y_d) (y_d - y) over those samples and both
  outputs, in cm: how far the levels stay short of the +-1 cm reference
  (the plain mean of y_d - y cancels between the +1 and -1 cm halves);
* |mean e|: the mean over outputs of |mean of y_d - y| on each settled
  stretch, in cm (an offset of either sign);
* var du: the variance of Delta u_k = u_k - u_{k-1} over each stretch,
  mean over stretches and the two pumps, in V^2 (the jitter);
* C 2nd: the cost C over the second half;
* C: the whole cost C.

docs/reproduction.md ("The input-change penalty Q_Delta") quotes it.

    python docs/experiments/input_change_penalty.py [--trials 100]
        [--controllers UKF-Dual RLS-CE] [--noise-var 1e-6] [--check]

``--noise-var`` replaces the problem's output-noise variance 0.0025 (and
R with it): at 1e-6 the offset that Q2 causes stands out from the one the
noise causes. ``--check`` also runs ``da.run_study`` and asserts the same
costs.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt.study import plant_stream, trial_noise, trial_seed, trial_streams

PROBLEM = "quadruple-tank-min-phase"

#: label: Scenario changes (over the problem's own settings).
SETTINGS = {
    "problem's (Q2 = 0.003 I)": {},
    "paper's Q2 = 0.01 I": {"q2": 0.01},
    "Q2 = 0.003 I, Q_Delta = 0.01 I": {"q_delta": 0.01},
    "Q2 = 0, Q_Delta = 0.003 I": {"q2": 0.0, "q_delta": 0.003},
    "Q2 = 0, Q_Delta = 0.01 I": {"q2": 0.0, "q_delta": 0.01},
    "Q2 = 0, Q_Delta = 0.03 I": {"q2": 0.0, "q_delta": 0.03},
    "Q2 = 0, Q_Delta = 0.1 I": {"q2": 0.0, "q_delta": 0.1},
    # integral action (DualIDCController's Ki; the IDC rows only)
    "Ki = 0.1 I": {"ki": 0.1},
    "Ki = 0.3 I": {"ki": 0.3},
    "Q2 = 0.003 I, Q_Delta = 0.01 I, Ki = 0.1 I": {"q_delta": 0.01, "ki": 0.1},
}

#: Settled samples: this many before each reference switch.
SETTLED = 25


def run_trials(name: str, scenario, trials: int, seed: int = 0, ki=None):
    """The trials ``0 .. trials - 1`` of ``run_study`` for row ``name``
    (with integral gain ``ki`` I on an IDC row: the same trials otherwise)."""
    plant, ctrl = scenario.plant(), da.build_controller(name, scenario)
    if ki is not None:
        core = replace(ctrl.core, ki=np.full(scenario.s, float(ki)))
        ctrl = da.PolicyIOSystem(core, dt=ctrl.dt)
    seeds = [trial_seed(seed, t) for t in range(trials)]
    streams = [trial_streams(q) for q in seeds]
    sizes = (scenario.s, scenario.n_steps, scenario.noise_var)
    noise = np.array([trial_noise(ns, *sizes) for ns, _ in streams])
    x0 = scenario.initial_plant_state([plant_stream(q) for q in seeds])
    with threadpool_limits(1), np.errstate(all="ignore"):
        return da.run_closed_loop(
            plant,
            ctrl,
            scenario.reference(),
            noise,
            x0=x0,
            rng=[ds for _, ds in streams],
            **scenario.problem.signals,
        )


def settled_stretches(y_d: np.ndarray) -> list[np.ndarray]:
    """Sample indices of the settled stretches in the second half.

    Each is the SETTLED samples k before the reference the controller
    aims at, y_d,k+1, starts to move to the other level (the reference has
    then been flat for 50 s, five times its lag).
    """
    T = y_d.shape[-1]
    moves = np.flatnonzero(np.abs(np.diff(y_d[0])) > 0.05)  # y_d,k+1 != y_d,k
    starts = moves[np.concatenate([[True], np.diff(moves) > 1])]  # first of each
    out, previous = [], 0
    # y_d,k+1 (what u_k aims at) is flat for k < end; the last stretch runs
    # to the end of the run
    for end in [*starts.tolist(), T]:
        first = end - SETTLED
        if first >= T // 2 and first >= previous + SETTLED:  # settled, 2nd half
            out.append(np.arange(first, end))
        previous = end
    return out


def metrics(trial) -> dict:
    """Medians over trials of the offsets, the jitter and the costs."""
    y_d, y, u = trial.y_d, trial.y, trial.u  # (s, T), (trials, s, T) twice
    T = y_d.shape[-1]
    err = y_d - y
    parts = settled_stretches(y_d)
    idx = np.concatenate(parts)
    # how far the levels stay short of the reference, in cm
    offset = np.mean((np.sign(y_d) * err)[..., idx], axis=(-2, -1))
    # |mean error| of each stretch and output, averaged
    abs_mean = np.mean([np.abs(err[..., k].mean(-1)).mean(-1) for k in parts], axis=0)
    du = np.diff(u, axis=-1)  # column k - 1: Delta u_k = u_k - u_{k-1}
    var_du = np.mean([du[..., k - 1].var(-1).mean(-1) for k in parts], axis=0)
    late = slice(T // 2, T)
    return {
        "offset": float(np.median(offset)),
        "|mean e|": float(np.median(abs_mean)),
        "var du": float(np.median(var_du)),
        "C 2nd": float(np.median(da.tracking_cost(y_d[:, late], y[..., late]))),
        "C": float(np.median(trial.cost)),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--controllers", nargs="+", default=["UKF-Dual"])
    ap.add_argument(
        "--noise-var",
        type=float,
        default=None,
        help="output-noise variance (and R) in place of the problem's 0.0025",
    )
    ap.add_argument(
        "--check", action="store_true", help="check the costs against run_study"
    )
    args = ap.parse_args(argv)
    problem = da.problems.get_problem(PROBLEM)
    noise = {} if args.noise_var is None else {"noise_var": args.noise_var}
    if noise:
        noise["r"] = args.noise_var
    columns = ("offset", "|mean e|", "var du", "C 2nd", "C")
    print(
        f"{PROBLEM}, {args.trials} trials (seed 0), medians over trials; "
        f"settled: the last {SETTLED} samples before each switch, second half"
        + (f"; noise variance {args.noise_var:g}" if noise else "")
    )
    print()
    print("| controller | setting | " + " | ".join(columns) + " |")
    print("|---|---|" + "---|" * len(columns))
    for name in args.controllers:
        for label, changes in SETTINGS.items():
            changes = dict(changes)
            ki = changes.pop("ki", None)
            if ki is not None and not name.startswith(("UKF", "EKF", "SRUKF")):
                continue  # integral action is the IDC controllers'
            scenario = da.Scenario.for_problem(problem, **noise, **changes)
            trial = run_trials(name, scenario, args.trials, ki=ki)
            if args.check and ki is None:
                ref = da.run_study(
                    scenario, [name], trials=args.trials, seed=0, jobs=1
                ).costs[name]
                np.testing.assert_allclose(trial.cost, ref, rtol=1e-9)
            row = metrics(trial)
            cells = " | ".join(f"{row[c]:.3g}" for c in columns)
            print(f"| {name} | {label} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
