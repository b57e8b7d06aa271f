"""Fast native closed-loop simulation of one or many trials.

:func:`run_closed_loop` steps a plant and a controller with the very
operations their python-control callbacks use (``AffinePlant.step`` and
``IDCCore.step``), so a trial here equals the same trial through
``ct.input_output_response``. Arrays may carry leading batch dimensions
(many trials at once).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .controller import INITIAL_WEIGHT_BOUND
from .plants import AffinePlant
from .scenarios import PAPER, Scenario

__all__ = [
    "Trial",
    "closed_loop",
    "draw_trial_inputs",
    "run_closed_loop",
    "scenario_inputs",
    "simulate",
    "tracking_cost",
]


@dataclass
class Trial:
    """Histories of one (or a batch of) closed-loop run(s).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times (s).
    y : ndarray, shape (..., s, T)
        Plant outputs y_0 ... y_{T-1}.
    u : ndarray, shape (..., s, T)
        Applied controls u_0 ... u_{T-1}.
    y_d : ndarray, shape (s, T)
        Reference y_d,0 ... y_d,T-1.
    cost : ndarray, shape (...)
        C = sum_k ||y_d,k - y_k||^2 (Section IV).
    trace_P : ndarray, shape (..., T)
        tr P_{k+1|k} after step k.
    innovation : ndarray, shape (..., s, T)
        i_k (NaN at k = 0, where there is no correction).
    final_state : object
        The controller's policy state after the last sample (for the IDC
        controller an ``IDCState``, whose ``counts`` hold the lost
        samples, skipped corrections and repaired covariances).
    """

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    y_d: np.ndarray
    cost: np.ndarray
    trace_P: np.ndarray
    innovation: np.ndarray
    final_state: object = None


def tracking_cost(y_d: np.ndarray, y: np.ndarray) -> np.ndarray:
    """C = sum_{k} ||y_d,k - y_k||^2 of Section IV.

    Parameters
    ----------
    y_d : ndarray, shape (..., s, T)
    y : ndarray, shape (..., s, T)

    Returns
    -------
    ndarray, shape (...)
    """
    return np.sum((y_d - y) ** 2, axis=(-2, -1))


def draw_trial_inputs(
    seed,
    n_weights: int,
    s: int,
    n_steps: int,
    noise_var: float,
    z0_bound: float = INITIAL_WEIGHT_BOUND,
):
    """Initial weights z_0 and output noise of one trial from its seed.

    The noise and z_0 come from two independent child streams of ``seed``,
    so trial i sees the same noise whatever controller (or N) it runs:
    common random numbers across controllers.

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence
    n_weights : int
        N.
    s : int
        Number of outputs.
    n_steps : int
        Number of samples T.
    noise_var : float
        Variance of each noise element.
    z0_bound : float
        z_0 elements are i.i.d. U(-z0_bound, z0_bound) (0.2 in the preset).

    Returns
    -------
    z0 : ndarray, shape (N,)
    noise : ndarray, shape (s, T)
        Column k is e_{k+1}, the noise entering y_{k+1}.
    """
    if not isinstance(seed, np.random.SeedSequence):
        seed = np.random.SeedSequence(seed)
    noise_seq, weight_seq = seed.spawn(2)
    noise = np.random.default_rng(noise_seq).normal(
        0.0, np.sqrt(noise_var), (s, n_steps)
    )
    z0 = np.random.default_rng(weight_seq).uniform(-z0_bound, z0_bound, n_weights)
    return z0, noise


def run_closed_loop(
    plant: AffinePlant, controller, y_d, noise, z0=None, x0=None, lost=None
) -> Trial:
    """Simulate plant and controller natively.

    Parameters
    ----------
    plant : AffinePlant
    controller : DualIDCController or another controller with ``policy``
        and ``initial_policy_state(z0)`` (see ``dualadapt.baselines``).
    y_d : ndarray, shape (s, T + 1)
        Reference y_d,0 ... y_d,T (the controller sees one sample ahead).
    noise : ndarray, shape (..., s, T)
        Column k is e_{k+1}.
    z0 : ndarray, shape (..., N), optional
        Initial weight estimates (for learning controllers).
    x0 : ndarray, shape (..., s (n + p)), optional
        Initial plant regressor (default zeros: y_0 = 0).
    lost : ndarray of bool, shape (..., T), optional
        Samples whose measurement never reaches the controller: it sees
        NaN for y_k there (the plant runs on; the cost uses the true y_k).

    Returns
    -------
    Trial
    """
    s, n_steps = noise.shape[-2], noise.shape[-1]
    batch = noise.shape[:-2]
    if not np.isclose(controller.dt, plant.dt, rtol=1e-12, atol=0):
        raise ValueError(
            "The 'controller' parameter of run_closed_loop must sample at the "
            f"plant's dt = {plant.dt}. Got a controller with dt = {controller.dt} "
            "instead."
        )
    if s != plant.s or controller.noutputs != plant.s:
        raise ValueError(
            "Incompatible dimensions of the 'noise' parameter of run_closed_loop; "
            f"expected {plant.s} signals for the plant and controller but found "
            f"{s} (controller outputs {controller.noutputs})."
        )
    if y_d.shape != (s, n_steps + 1):
        raise ValueError(
            f"Incompatible dimensions of the 'y_d' parameter of run_closed_loop; "
            f"expected {(s, n_steps + 1)} but found {y_d.shape}."
        )
    x = np.zeros((*batch, plant.regressor.dim)) if x0 is None else np.array(x0, float)
    policy = controller.policy
    state = controller.initial_policy_state(z0=z0, batch_shape=batch)
    ys = np.empty((*batch, s, n_steps))
    us = np.empty_like(ys)
    innovation = np.full_like(ys, np.nan)
    trace_P = np.full((*batch, n_steps), np.nan)
    for k in range(n_steps):
        y = plant.regressor.latest_output(x)
        seen = y if lost is None else np.where(lost[..., k, None], np.nan, y)
        u, state, diag = policy.advance(state, seen, y_d[:, k + 1])
        x = plant.step(x, u, noise[..., k])  # y_{k+1} by (1)
        ys[..., k], us[..., k] = y, u
        if diag.trace_P is not None:
            trace_P[..., k] = diag.trace_P
        if diag.innovation is not None:
            innovation[..., k] = diag.innovation
    t = controller.dt * np.arange(n_steps)
    ref = y_d[:, :n_steps]
    cost = tracking_cost(ref, ys)
    return Trial(t, ys, us, ref, cost, trace_P, innovation, state)


def simulate(scenario: Scenario = PAPER, seed=0) -> Trial:
    """One trial of ``scenario``, its noise and z_0 drawn from ``seed``.

    Parameters
    ----------
    scenario : Scenario
    seed : int or numpy.random.SeedSequence

    Returns
    -------
    Trial

    Examples
    --------
    >>> import dualadapt as da
    >>> trial = da.simulate(da.PAPER, seed=0)
    >>> trial.y.shape, bool(trial.cost > 0)
    ((2, 126), True)
    """
    plant, controller = scenario.plant(), scenario.controller()
    z0, noise = scenario_inputs(scenario, seed, controller.layout.n_weights)
    return run_closed_loop(plant, controller, scenario.reference(), noise, z0)


def scenario_inputs(scenario: Scenario, seed, n_weights: int):
    """:func:`draw_trial_inputs` with the sizes and noise of ``scenario``."""
    return draw_trial_inputs(
        seed,
        n_weights,
        scenario.s,
        scenario.n_steps,
        scenario.noise_var,
        scenario.z0_bound,
    )


def closed_loop(
    plant: ct.NonlinearIOSystem, controller: ct.NonlinearIOSystem, name: str = "loop"
) -> ct.InterconnectedSystem:
    """Interconnect a plant and a controller whose signals share names.

    The plant's ``y[i]`` feed the controller's ``y[i]`` and the
    controller's ``u[i]`` the plant's ``u[i]``.

    Returns
    -------
    ct.InterconnectedSystem
        Inputs ``r[i]`` (y_d,k+1) then ``e[i]``; outputs ``y[i]`` then
        ``u[i]``; state [plant state, controller state].
    """
    s = controller.noutputs
    return ct.interconnect(
        [plant, controller],
        inplist=[f"{controller.name}.r[{i}]" for i in range(s)]
        + [f"{plant.name}.e[{i}]" for i in range(s)],
        inputs=[f"r[{i}]" for i in range(s)] + [f"e[{i}]" for i in range(s)],
        outlist=[f"{plant.name}.y[{i}]" for i in range(s)]
        + [f"{controller.name}.u[{i}]" for i in range(s)],
        outputs=[f"y[{i}]" for i in range(s)] + [f"u[{i}]" for i in range(s)],
        name=name,
    )
