"""What a known model allows on the non-minimum-phase tank.

The predictive law's family (docs/reproduction.md, "The predictive law"):
u_k minimises sum_{j=1}^{H} ||y_d,k+1 - y_hat_{k+j}||^2_Q1 + u' Q2 u with
the input held over the horizon and the reference held at y_d,k+1 (the
policy sees no later reference), bounded by u_max. Q1 and Q2 are the
scenario's (``Scenario.cost_weights``, relative to the fitted scales), so
q2 here is the q2 that the rows take and the tuner draws.

Here the model is not learnt. The prediction is the plant's exact sampled
linearisation at the operating point (``ct.linearize``, ``ct.c2d`` with a
zero-order hold), started from the plant's true state: all four levels,
of which the package's controllers see two. It runs on the nonlinear
plant with the study's noise (trials 0 .. T-1 of seed 0, the held-out
trials of docs/benchmarks.md). So each number is what the law reaches
with nothing left to learn; a learning row pays its transient on top. It
is not a strict bound: the law with the true model is not the best
controller for this reference, and a wrong model can by chance do better.

For comparison: the same with H free moves, each penalised by Q2 (the
input not held), and the infinite-horizon LQ regulator
(``scipy.linalg.solve_discrete_are``) to the held reference's steady state.

With ``--preview`` the laws see the reference's next H samples,
y_d,k+1 .. y_d,k+H (the issue's cost, sum_j ||y_d,k+j - y_k+j||^2, read
with a known future reference), which no policy of the package is given:
the held input, moves blocked every 5 samples (with and without the
preview, to tell the two apart) and H free moves.

    python docs/experiments/tank_known_model.py [--trials 20] [--horizons 1,2,45]
        [--preview]

Prints the median cost C over the trials at the rows' defaults and, per law
and horizon, the best over a grid of q2 (for the held input refined
between the grid's neighbours by a bounded scalar search in log q2).
Takes about ten minutes on one core.
"""

from __future__ import annotations

import argparse

import control as ct
import numpy as np
import scipy.linalg as sl
from scipy.optimize import minimize_scalar

import dualadapt as da
from dualadapt.problems import PROBLEMS
from dualadapt.problems.johansson import quadruple_tank
from dualadapt.study.montecarlo import trial_seed
from dualadapt.study.simulate import trial_noise, trial_streams

PROBLEM = "quadruple-tank-non-min-phase"
HORIZONS = (1, 2, 3, 5, 10, 20, 45)
#: with --preview: horizons of the held input, of the blocked moves (a new
#: input every BLOCK samples) and of the free moves
PREVIEW_HELD = (1, 2, 3, 5, 10)
PREVIEW_BLOCKED = (45,)
BLOCK = 5
PREVIEW_FREE = (20, 45)
#: q2 per sample of the horizon: the law's q2 is this times H, so that the
#: input penalty keeps its weight against the H tracking terms
Q2_PER_STEP = (1e-4, 3e-4, 0.001, 0.003, 0.01, 0.02, 0.04, 0.08, 0.16, 0.32)


def linear_model(problem, x_op):
    """The sampled linearisation (A, B, C) at the operating point."""
    continuous = quadruple_tank(dict(problem.params)["phase"])
    lin = ct.linearize(continuous, x_op, np.zeros(problem.s))
    d = ct.c2d(ct.ss(lin.A, lin.B, lin.C, lin.D), problem.dt, method="zoh")
    return d.A, d.B, d.C


def prediction(A, B, C, H, moves):
    """Phi, Gamma of y_{k+1..k+H} = Phi dx_k + Gamma U.

    ``moves``: the number of free inputs U_0 .. U_{moves-1}, the last one
    held to the horizon's end (an int), or the samples at which a new input
    starts (a sequence beginning with 0: move blocking, each input held
    until the next start)."""
    starts = np.arange(moves) if np.isscalar(moves) else np.asarray(moves)
    m, s = B.shape[1], C.shape[0]
    owner = np.searchsorted(starts, np.arange(H), side="right") - 1
    Phi = np.vstack([C @ np.linalg.matrix_power(A, j) for j in range(1, H + 1)])
    Gamma = np.zeros((s * H, m * len(starts)))
    for j in range(1, H + 1):
        for i in range(j):
            b = owner[i]
            Gamma[s * (j - 1) : s * j, m * b : m * (b + 1)] += (
                C @ np.linalg.matrix_power(A, j - 1 - i) @ B
            )
    return Phi, Gamma


def horizon_law(A, B, C, H, moves, Q1, Q2, preview=False):
    """u_k(dx_k, y_d, u_prev) of the horizon law, a closure: the minimiser
    of (Y_d - Phi dx - Gamma U)' (I_H kron Q1) (...) + sum_i U_i' Q2 U_i.

    ``y_d`` (s, n) is the reference from y_d,k+1 on. Without ``preview`` the
    law holds y_d,k+1 over the horizon, as the package's laws do; with it,
    Y_d is y_d,k+1 .. y_d,k+H (the last sample held past the study's end).
    """
    m = B.shape[1]
    Phi, Gamma = prediction(A, B, C, H, moves)
    W = np.kron(np.eye(H), Q1)
    n_moves = Gamma.shape[1] // m
    hessian = Gamma.T @ W @ Gamma + np.kron(np.eye(n_moves), Q2)
    solve = sl.cho_factor(hessian)

    def law(dx, y_d, u_prev):
        if preview:
            window = y_d[:, np.minimum(np.arange(H), y_d.shape[1] - 1)]
            reference = window.T.reshape(-1)
        else:
            reference = np.tile(y_d[:, 0], H)
        target = reference[None] - dx @ Phi.T
        return sl.cho_solve(solve, (target @ W @ Gamma).T).T[:, :m]

    return law


def lq_law(A, B, C, Q1, Q2):
    """The infinite-horizon LQ regulator to the held reference's steady state."""
    n, m = B.shape
    P = sl.solve_discrete_are(A, B, C.T @ Q1 @ C, Q2)
    K = np.linalg.solve(Q2 + B.T @ P @ B, B.T @ P @ A)
    steady = np.block([[A - np.eye(n), B], [C, np.zeros((C.shape[0], m))]])

    def law(dx, y_d, u_prev):
        xu = np.linalg.solve(steady, np.concatenate([np.zeros(n), y_d[:, 0]]))
        return xu[n:] - (dx - xu[:n]) @ K.T

    return law


def run(problem, law, noise, x_op, y_d, u_max):
    """Median cost C of ``law`` over the trials, as run_closed_loop counts it:
    y_k = (h1, h2)_k - (h1, h2)* + e_k, C = sum_k ||y_d,k - y_k||^2."""
    plant = problem.make_plant(problem.dt)
    B, (s, T) = noise.shape[0], noise.shape[1:]
    x = np.tile(x_op, (B, 1))
    u = np.zeros((B, s))
    cost = np.zeros(B)
    for k in range(T):
        y = x[:, :s] - x_op[:s] + (noise[:, :, k - 1] if k else 0.0)
        cost += np.sum((y_d[:, k] - y) ** 2, axis=1)
        u = np.clip(law(x - x_op, y_d[:, k + 1 :], u), -u_max, u_max)
        x = plant.step_batch(k * problem.dt, x, u)
    return float(np.median(cost))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--horizons", default=",".join(map(str, HORIZONS)))
    parser.add_argument(
        "--preview",
        action="store_true",
        help="the laws that see the reference's next H samples instead",
    )
    args = parser.parse_args(argv)
    problem = PROBLEMS[PROBLEM]
    scenario = da.Scenario.for_problem(problem)
    x_op = np.asarray(problem.x0, dtype=float)
    A, B, C = linear_model(problem, x_op)
    sizes = (problem.s, problem.n_steps, problem.noise_var)
    noise = np.array(
        [
            trial_noise(trial_streams(trial_seed(0, t))[0], *sizes)
            for t in range(args.trials)
        ]
    )
    y_d = scenario.reference()
    u_max = scenario.u_max

    def cost(law):
        return run(problem, law, noise, x_op, y_d, u_max)

    def weights(q2):
        return scenario.with_(q2=q2).cost_weights()[:2]

    nothing = cost(lambda dx, yd, u: np.zeros_like(u))
    print(f"u = 0: median C = {nothing:.1f} (half: {nothing / 2:.1f})")
    H0, q0 = scenario.horizon, scenario.q2
    default = cost(horizon_law(A, B, C, H0, 1, *weights(q0)))
    print(f"the rows' defaults, H = {H0}, q2 = {q0:g}: median C = {default:.4g}\n")
    horizons = list(map(int, args.horizons.split(",")))
    if args.preview:
        cases = [("held input, preview", H, 1, True) for H in PREVIEW_HELD]
        for H in PREVIEW_BLOCKED:
            blocks = tuple(range(0, H, BLOCK))
            cases += [(f"{len(blocks)} blocked moves", H, blocks, False)]
            cases += [(f"{len(blocks)} blocked moves, preview", H, blocks, True)]
        cases += [("H free moves, preview", H, H, True) for H in PREVIEW_FREE]
    else:
        cases = [("held input", H, 1, False) for H in horizons]
        cases += [("H free moves", H, H, False) for H in horizons if H >= 5]
    print("| law | H | best median C | q2 / H there |")
    print("|---|---|---|---|")
    for label, H, moves, preview in cases:

        def at(q, H=H, moves=moves, preview=preview):
            Q1, Q2 = weights(q * H)
            return cost(horizon_law(A, B, C, H, moves, Q1, Q2, preview))

        costs = {q: at(q) for q in Q2_PER_STEP}
        best = min(costs, key=costs.get)
        if moves == 1:  # refine between the grid's neighbours, in log q2
            i = Q2_PER_STEP.index(best)
            lo = np.log(Q2_PER_STEP[max(i - 1, 0)])
            hi = np.log(Q2_PER_STEP[min(i + 1, len(Q2_PER_STEP) - 1)])
            fine = minimize_scalar(
                lambda lq: at(np.exp(lq)),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 0.02, "maxiter": 12},
            )
            if fine.fun < costs[best]:
                best = float(np.exp(fine.x))
                costs[best] = float(fine.fun)
        print(f"| {label} | {H} | {costs[best]:.1f} | {best:.3g} |", flush=True)
    if args.preview:
        return
    lq = {q: cost(lq_law(A, B, C, *weights(q))) for q in 10.0 ** np.arange(-2, 5)}
    best = min(lq, key=lq.get)
    print(f"| infinite-horizon LQ | inf | {lq[best]:.1f} | q2 = {best:g} |")


if __name__ == "__main__":
    main()
