"""Fast native closed-loop simulation of one or many trials.

:func:`run_closed_loop` steps a plant and a controller with the very
operations their python-control callbacks use (``AffinePlant.step`` and
the controller's policy ``advance``), so a trial here equals the same trial
through ``ct.input_output_response``. Arrays may carry leading batch
dimensions (many trials at once).

Randomness of a trial: its seed is split into two child streams
(:func:`trial_streams`), one for the output noise and one for the
controller's own initial draw (z_0), so trial i sees the same noise
whatever controller, and whatever size of controller, it runs: common
random numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .. import preset
from .._validation import check_finite_reference, dimension_error
from ..control.policy import PolicyIOSystem, check_controller
from ..model.stepping import batch_plant, output_noise_system
from .scenario import PAPER, Scenario

__all__ = [
    "FIGURE2_MODES",
    "Trial",
    "closed_loop",
    "draw_trial_inputs",
    "figure2_trials",
    "reference_windows",
    "run_closed_loop",
    "scenario_inputs",
    "simulate",
    "tracking_cost",
    "plant_stream",
    "trial_noise",
    "trial_streams",
]

#: Rows of Figure 2, top to bottom, with their panel titles.
FIGURE2_MODES = {"hce": "HCE", "cautious": "cautious", "dual": "dual"}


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


def trial_streams(seed):
    """The two child streams of a trial's seed: (noise, controller's draw).

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence

    Returns
    -------
    noise_seq, draw_seq : numpy.random.SeedSequence
        The first two children ``seed.spawn(2)`` would give a fresh
        ``seed``; ``seed`` itself is not advanced, so calling this twice
        gives the same streams.
    """
    if not isinstance(seed, np.random.SeedSequence):
        seed = np.random.SeedSequence(seed)
    # seed.spawn(2) on a fresh sequence, without advancing its spawn counter:
    # the same seed always gives the same two streams
    noise_seq, draw_seq = (
        np.random.SeedSequence(
            seed.entropy, spawn_key=(*seed.spawn_key, i), pool_size=seed.pool_size
        )
        for i in range(2)
    )
    return noise_seq, draw_seq


def plant_stream(seed) -> np.random.SeedSequence:
    """A trial's third child stream: the plant's own random initial state.

    Independent of :func:`trial_streams`' two (``seed.spawn(3)[2]`` of a
    fresh seed), so problems that draw no plant state see the same trials.

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence

    Returns
    -------
    numpy.random.SeedSequence
    """
    if not isinstance(seed, np.random.SeedSequence):
        seed = np.random.SeedSequence(seed)
    return np.random.SeedSequence(
        seed.entropy, spawn_key=(*seed.spawn_key, 2), pool_size=seed.pool_size
    )


def trial_noise(noise_seq, s: int, n_steps: int, noise_var: float) -> np.ndarray:
    """Output noise e_1 ... e_T of one trial, i.i.d. N(0, noise_var).

    Parameters
    ----------
    noise_seq : numpy.random.SeedSequence
        The trial's noise stream (:func:`trial_streams`).
    s, n_steps : int
    noise_var : float

    Returns
    -------
    ndarray, shape (s, T)
        Column k is e_{k+1}, the noise entering y_{k+1}.
    """
    rng = np.random.default_rng(noise_seq)
    return rng.normal(0.0, np.sqrt(noise_var), (s, n_steps))


def draw_trial_inputs(
    seed,
    n_weights: int,
    s: int,
    n_steps: int,
    noise_var: float,
    z0_bound: float = preset.Z0_BOUND,
):
    """Initial weights z_0 and output noise of one trial from its seed.

    The noise and z_0 come from the two child streams of
    :func:`trial_streams`; z_0 is the draw a :class:`DualIDCController`
    with N weights makes from its stream, so passing it explicitly or
    giving the controller the stream yields the same trial.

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
    noise_seq, weight_seq = trial_streams(seed)
    noise = trial_noise(noise_seq, s, n_steps, noise_var)
    z0 = np.random.default_rng(weight_seq).uniform(-z0_bound, z0_bound, n_weights)
    return z0, noise


def _plant_stepper(plant, controller, owner: str, **signals):
    """The plant's batch stepper, once ``controller`` is known to fit it.

    Checks that ``controller`` is one of the package's controllers, the
    plant (:func:`~dualadapt.model.stepping.batch_plant`: signals, under
    the mapping ``signals`` (u=, y=, e=), sizes, timing, broadcasting) and
    that both sample at the same dt.
    """
    check_controller(controller, owner)
    stepper = batch_plant(plant, controller.noutputs, owner, **signals)
    if not np.isclose(controller.dt, plant.dt, rtol=1e-12, atol=0):
        raise ValueError(
            f"The 'controller' parameter of {owner} must sample at the plant's "
            f"dt = {plant.dt}. Got a controller with dt = {controller.dt} instead."
        )
    return stepper


def reference_windows(y_d: np.ndarray, window: int) -> np.ndarray:
    """What a policy with a preview sees at each step: y_d,k+1 ... y_d,k+W.

    Past the reference's end its last sample is held.

    Parameters
    ----------
    y_d : ndarray, shape (s, T + 1)
    window : int
        W >= 1.

    Returns
    -------
    ndarray, shape (T, W, s)
        Row k: y_d,k+1 ... y_d,k+W.
    """
    T = y_d.shape[1] - 1
    index = np.minimum(np.arange(T)[:, None] + 1 + np.arange(window), T)
    return np.ascontiguousarray(y_d.T[index])


def run_closed_loop(
    plant,
    controller: PolicyIOSystem,
    y_d,
    noise,
    z0=None,
    x0=None,
    lost=None,
    *,
    rng=None,
    u=None,
    y=None,
    e=None,
) -> Trial:
    """Simulate plant and controller natively.

    Parameters
    ----------
    plant : AffinePlant, SampledSystem or discrete ct.NonlinearIOSystem
        Inputs ``u[i]`` and optionally ``e[i]``, outputs ``y[i]`` (or the
        names that ``u``, ``y``, ``e`` give), no direct feedthrough. Trials
        are batched where its functions broadcast over a leading axis
        (checked once against single evaluations), else run one by one
        (:func:`dualadapt.model.stepping.batch_plant`).
    controller : PolicyIOSystem
        Any controller of the package (its ``policy`` is stepped).
    y_d : ndarray, shape (s, T + 1)
        Reference y_d,0 ... y_d,T (the controller sees one sample ahead, or
        with a preview, a policy's ``reference_window`` W, the next W,
        the last held:
        ``reference_windows``).
    noise : ndarray, shape (..., s, T)
        Column k is e_{k+1}: the plant's ``e[i]`` input at step k, or, for a
        plant without noise inputs, output noise added to y_{k+1}.
    z0 : ndarray, shape (..., N), optional
        Initial estimate for controllers that have one (network weights of
        :class:`DualIDCController`, theta of :class:`RLSCEController`);
        drawn from ``rng`` by the controller when None.
    x0 : ndarray, shape (..., nstates), optional
        Initial plant state (default zeros; for an AffinePlant the
        regressor, zeros meaning y_0 = 0).
    lost : ndarray of bool, shape (..., T), optional
        Samples whose measurement never reaches the controller: it sees
        NaN for y_k there (the plant runs on; the cost uses the true y_k).
    rng : int, Generator, SeedSequence, None, or a sequence of them
        Stream(s) of the controller's initial draw when ``z0`` is None: one
        for the batch, or one per trial (see
        :func:`dualadapt.control.policy.draw_per_trial`).
    u, y, e : str or sequence of str, optional
        The plant's names of its controls, outputs and noise inputs, as in
        :func:`closed_loop`.

    Returns
    -------
    Trial

    Raises
    ------
    ValueError
        For a reference ``y_d`` that is not finite (naming the first k), or
        a plant that does not fit (:func:`closed_loop` says which).
    """
    owner = "run_closed_loop"
    stepper = _plant_stepper(plant, controller, owner, u=u, y=y, e=e)
    noise = np.asarray(noise, dtype=float)
    s, n_steps = noise.shape[-2], noise.shape[-1]
    batch = noise.shape[:-2]
    if s != stepper.s:
        raise dimension_error(
            "noise", owner, f"(..., {stepper.s}, T) for the plant", noise.shape
        )
    if y_d.shape != (s, n_steps + 1):
        raise dimension_error("y_d", owner, (s, n_steps + 1), y_d.shape)
    check_finite_reference(y_d, "y_d", owner)
    x = stepper.initial(batch, x0)
    policy = controller.policy
    init = {} if z0 is None else {"z0": z0}
    state = policy.initial_state(batch, rng, **init)
    ys = np.empty((*batch, s, n_steps))
    us = np.empty_like(ys)
    innovation = np.full_like(ys, np.nan)
    trace_P = np.full((*batch, n_steps), np.nan)
    window = getattr(policy, "reference_window", None)
    ahead = None if window is None else reference_windows(y_d, window)
    for k in range(n_steps):
        y = stepper.output(k, x, noise[..., k - 1] if k else None)  # y_k
        seen = y if lost is None else np.where(lost[..., k, None], np.nan, y)
        r = y_d[:, k + 1] if ahead is None else ahead[k]
        u, state, diag = policy.advance(state, seen, r)
        x = stepper.step(k, x, u, noise[..., k])  # x_{k+1}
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
    noise_seq, draw_seq = trial_streams(seed)
    noise = trial_noise(noise_seq, scenario.s, scenario.n_steps, scenario.noise_var)
    x0 = scenario.initial_plant_state([plant_stream(seed)])
    if scenario.problem.x0_draw is not None:
        x0 = x0[0]  # one trial: (nstates,)
    return run_closed_loop(
        plant,
        controller,
        scenario.reference(),
        noise,
        x0=x0,
        rng=draw_seq,
        **scenario.problem.signals,
    )


def scenario_inputs(scenario: Scenario, seed, n_weights: int):
    """:func:`draw_trial_inputs` with the sizes and noise of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        Supplies s, ``n_steps``, ``noise_var`` and ``z0_bound``.
    seed : int or numpy.random.SeedSequence
        Seed of the trial.
    n_weights : int
        N.

    Returns
    -------
    z0 : ndarray, shape (N,)
    noise : ndarray, shape (s, n_steps)
        Column k is e_{k+1}, the noise entering y_{k+1}.
    """
    return draw_trial_inputs(
        seed,
        n_weights,
        scenario.s,
        scenario.n_steps,
        scenario.noise_var,
        scenario.z0_bound,
    )


def closed_loop(
    plant: ct.NonlinearIOSystem,
    controller: PolicyIOSystem,
    name: str = "loop",
    *,
    u=None,
    y=None,
    e=None,
) -> ct.InterconnectedSystem:
    """Interconnect a plant and a controller of this package by signal roles.

    The plant's outputs ``y[i]`` feed the controller's measurement inputs,
    the controller's outputs feed the plant's ``u[i]``. The loop's inputs
    are the controller's references, the noise ``e[i]`` and the
    controller's ``valid`` input if it has one. The noise drives the plant's
    own ``e[i]`` inputs where it has them; for a plant without them it is
    output noise, y_k = h(x_k) + e_k with e_0 = 0, added by a third
    subsystem (:func:`~dualadapt.model.output_noise_system`), so
    the loop reproduces :func:`run_closed_loop`'s noisy trial either way.

    Parameters
    ----------
    plant : ct.NonlinearIOSystem
        Discrete, inputs ``u[i]`` and optionally ``e[i]``, outputs ``y[i]``
        (or the names ``u``, ``y``, ``e`` give) and no direct feedthrough,
        e.g. an :class:`~dualadapt.AffinePlant`, a
        :func:`~dualadapt.sampled_system` or your own ``ct.nlsys``.
    controller : PolicyIOSystem
        E.g. a :class:`~dualadapt.DualIDCController` (its signals may have
        any names: they are taken by position).
    name : str
        Name of the interconnected system.
    u : str or sequence of str, optional
        The plant's inputs that the controller drives: a label (``'tau'``,
        for one control), the base of indexed labels (``'tau'`` for
        ``tau[0]``, ``tau[1]``, ...) or a list of labels in the
        controller's order. Default ``u[i]``.
    y : str or sequence of str, optional
        The plant's outputs the controller measures, likewise; default
        ``y[i]``.
    e : str or sequence of str, optional
        The plant's noise inputs (e_{k+1} at step k), likewise; default
        ``e[i]`` or, for a plant without them, output noise.

    Returns
    -------
    ct.InterconnectedSystem
        Inputs ``r[i]`` (y_d,k+1), then ``e[i]`` (e_{k+1}), then ``valid``
        (if the controller has it); outputs ``y[i]`` (the measured y_k)
        then ``u[i]``; state [plant state, controller state], then, for a
        plant without ``e[i]`` inputs, the held e_k (``e_held[i]``, zero at
        k = 0: python-control pads a shorter initial state with zeros).

    Raises
    ------
    ValueError
        Naming a missing plant signal, the names found and how to map it
        (``u=``, ``y=``, ``e=``), an input nothing would drive, or direct
        feedthrough.
    ct.ControlDimension
        If the plant's and the controller's sizes differ.

    Examples
    --------
    A pendulum whose input is the torque ``tau`` and whose output is the
    angle ``theta``:

    >>> import control as ct
    >>> import numpy as np
    >>> import dualadapt as da
    >>> pend = ct.nlsys(
    ...     lambda t, x, u, p: np.array([x[1], -np.sin(x[0]) + u[0]]),
    ...     lambda t, x, u, p: x[:1],
    ...     inputs=["tau"],
    ...     outputs=["theta"],
    ...     states=2,
    ...     name="pend",
    ... )
    >>> plant = da.sampled_system(pend, 0.05)
    >>> ctrl = da.DualIDCController(1, 2, 0, dt=0.05, name="c")
    >>> loop = da.closed_loop(plant, ctrl, u="tau", y="theta")
    >>> loop.input_labels, loop.output_labels
    (['r[0]', 'e[0]'], ['y[0]', 'u[0]'])
    """
    owner = "closed_loop"
    stepper = _plant_stepper(plant, controller, owner, u=u, y=y, e=e)
    sig, s = stepper.signals, stepper.s
    p_in, p_out = plant.input_labels, plant.output_labels
    c_in, c_out = controller.input_labels, controller.output_labels
    P, C = plant.name, controller.name
    systems = [plant, controller]
    y_out = [f"{P}.{p_out[sig.y[i]]}" for i in range(s)]  # the measured y_k
    connections = [[f"{P}.{p_in[sig.u[i]]}", f"{C}.{c_out[i]}"] for i in range(s)]
    inplist = [f"{C}.{c_in[s + i]}" for i in range(s)]
    inputs = [f"r[{i}]" for i in range(s)]
    if sig.e is not None:
        inplist += [f"{P}.{p_in[sig.e[i]]}" for i in range(s)]
    else:  # output noise y_k = h(x_k) + e_k, as the native simulation adds it
        E = f"{P}_output_noise"
        systems.append(output_noise_system(s, plant.dt, E))
        connections += [[f"{E}.y_plant[{i}]", y_out[i]] for i in range(s)]
        inplist += [f"{E}.e[{i}]" for i in range(s)]
        y_out = [f"{E}.y[{i}]" for i in range(s)]
    inputs += [f"e[{i}]" for i in range(s)]
    connections += [[f"{C}.{c_in[i]}", y_out[i]] for i in range(s)]
    if controller.valid_input:
        inplist.append(f"{C}.{c_in[2 * s]}")
        inputs.append("valid")
    return ct.interconnect(
        systems,
        connections=connections,
        inplist=inplist,
        inputs=inputs,
        outlist=y_out + [f"{C}.{c_out[i]}" for i in range(s)],
        outputs=[f"y[{i}]" for i in range(s)] + [f"u[{i}]" for i in range(s)],
        name=name,
    )


def figure2_trials(
    seed=0, estimator: str = "ukf", scenario: Scenario = PAPER
) -> dict[str, Trial]:
    """One trial of each mode of Figure 2 with the same noise and z_0.

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence
        Seed of the trial (:func:`dualadapt.draw_trial_inputs`): the three
        modes see the same output noise and initial weights.
    estimator : {"ukf", "ekf"}
    scenario : Scenario
        The experiment; its ``mode`` and ``q3_fraction`` are replaced by
        each mode's Q3.

    Returns
    -------
    dict of str to Trial
        Keys ``"hce"``, ``"cautious"``, ``"dual"`` (Q3 = -Q1, 0, -0.7 Q1).

    Examples
    --------
    >>> import dualadapt as da
    >>> trials = da.figure2_trials(seed=0, scenario=da.PAPER.with_(n_steps=5))
    >>> list(trials), trials["dual"].y.shape
    (['hce', 'cautious', 'dual'], (2, 5))
    """
    return {
        mode: simulate(
            scenario.with_(mode=mode, estimator=estimator, q3_fraction=None), seed
        )
        for mode in FIGURE2_MODES
    }
