"""Any discrete plant, stepped for a batch of trials by the native simulation.

The native loop needs three things of a plant: which inputs are the
controls ``u[i]`` and which the noise ``e[i]`` (optional), its output y_k,
and its next state. :func:`plant_signals` finds the signals by name and
says what is missing; :func:`batch_plant` wraps an :class:`AffinePlant`, a
:class:`SampledSystem` or any discrete ``ct.NonlinearIOSystem`` so that a
batch of trials advances at once where the plant's functions broadcast
(checked, never assumed) and trial by trial where they do not.

Timing (docs/design.md): the output y_k does not depend on u_k (no direct
feedthrough); ``e[i]`` at step k is the noise e_{k+1} that enters y_{k+1}.
A plant without ``e[i]`` inputs gets the noise added to its output:
y_k = h(x_k) + e_k (output noise), with e_0 = 0.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import control as ct
import numpy as np

from .._validation import dimension_error, parameter_error
from .broadcast import broadcasts
from .plants import AffinePlant
from .sampled import SampledSystem

__all__ = [
    "BatchPlant",
    "PlantSignals",
    "batch_plant",
    "output_noise_system",
    "plant_signals",
]


class PlantSignals(NamedTuple):
    """Where a plant's signals sit in its input and output vectors.

    Attributes
    ----------
    s : int
        Number of controls and outputs.
    u : tuple of int
        Input indices of ``u[0..s-1]``.
    e : tuple of int or None
        Input indices of ``e[0..s-1]``; None when the plant has no noise
        inputs (the noise is then added to its output).
    y : tuple of int
        Output indices of ``y[0..s-1]``.
    """

    s: int
    u: tuple
    e: tuple | None
    y: tuple


def _indexed(labels, base):
    """{i: position} of the labels ``base[i]``."""
    found = {}
    for pos, label in enumerate(labels):
        m = re.fullmatch(rf"{re.escape(base)}\[(\d+)\]", label)
        if m:
            found[int(m.group(1))] = pos
    return found


def plant_signals(plant, s: int | None = None, owner: str = "closed_loop"):
    """Find a plant's ``u[i]``, optional ``e[i]`` and ``y[i]`` signals.

    Parameters
    ----------
    plant : ct.NonlinearIOSystem
    s : int, optional
        Expected number of controls and outputs (the controller's).
    owner : str
        Function name for error messages.

    Returns
    -------
    PlantSignals

    Raises
    ------
    ct.ControlDimension
        If the plant has a full set u[0..m-1] (or y[...]) of another size
        than the controller's s.
    ValueError
        Naming the missing signal and the names found, or an input that
        nothing would drive.
    """
    name = plant.name
    found = {
        "u": _indexed(plant.input_labels, "u"),
        "y": _indexed(plant.output_labels, "y"),
    }
    e = _indexed(plant.input_labels, "e")
    s = len(found["u"]) if s is None else s
    for base, labels in (("u", plant.input_labels), ("y", plant.output_labels)):
        have = found[base]
        if have and sorted(have) == list(range(len(have))) and len(have) != s:
            raise dimension_error(
                "plant",
                owner,
                f"{s} signals {base}[i] (the controller's size)",
                f"{len(have)} ({base}[0]..{base}[{len(have) - 1}])",
            )
        missing = [f"{base}[{i}]" for i in range(s) if i not in have]
        if missing:
            raise ValueError(
                f"The 'plant' parameter of {owner} must have signals "
                f"{base}[0]..{base}[{s - 1}]; couldn't find signal "
                f"'{name}.{missing[0]}' among {list(labels)}."
            )
    if e and sorted(e) != list(range(s)):
        raise ValueError(
            f"The 'plant' parameter of {owner} must have noise inputs "
            f"e[0]..e[{s - 1}] or none; found {[f'e[{i}]' for i in sorted(e)]}."
        )
    used = set(found["u"].values()) | set(e.values())
    unrouted = [lbl for pos, lbl in enumerate(plant.input_labels) if pos not in used]
    if unrouted:
        raise ValueError(
            f"The 'plant' parameter of {owner} has an input that nothing drives: "
            f"'{name}.{unrouted[0]}' (the loop drives u[i] from the controller "
            "and e[i] from the noise); connect it yourself with ct.interconnect."
        )
    return PlantSignals(
        s,
        tuple(found["u"][i] for i in range(s)),
        tuple(e[i] for i in range(s)) if e else None,
        tuple(found["y"][i] for i in range(s)),
    )


def _check_no_feedthrough(plant, x, owner):
    """y_k must not depend on u_k: evaluate the output at two inputs."""
    rng = np.random.default_rng(0)
    u0 = np.zeros(plant.ninputs)
    u1 = rng.uniform(0.5, 1.0, plant.ninputs)
    y0 = np.asarray(plant.output(0.0, x, u0), float)
    y1 = np.asarray(plant.output(0.0, x, u1), float)
    if not np.allclose(y0, y1, rtol=1e-12, atol=0.0):
        raise ValueError(
            f"The 'plant' parameter of {owner} must have no direct feedthrough: "
            "its output y_k depends on its input at step k. The timing "
            "convention is y_k = h(x_k) and u_k = controller(y_k, y_d,k+1), so "
            "y_k cannot depend on u_k (python-control would report an algebraic "
            "loop); move the input's effect into the state update."
        )


class BatchPlant:
    """A discrete plant advanced for a batch of trials (see :func:`batch_plant`).

    Parameters
    ----------
    plant : ct.NonlinearIOSystem
        Discrete-time.
    signals : PlantSignals

    Attributes
    ----------
    plant : ct.NonlinearIOSystem
    signals : PlantSignals
    batched : bool or None
        Whether the plant's functions broadcast over trials (None: not
        checked yet).
    """

    def __init__(self, plant, signals: PlantSignals):
        self.plant, self.signals = plant, signals
        self.batched = None

    @property
    def s(self) -> int:
        """Number of controls and outputs."""
        return self.signals.s

    @property
    def dt(self) -> float:
        """Sampling period (s)."""
        return self.plant.dt

    def initial(self, batch: tuple, x0=None) -> np.ndarray:
        """The plant states at k = 0 for ``batch`` trials.

        Parameters
        ----------
        batch : tuple of int
        x0 : array_like, shape (nstates,) or ``(*batch, nstates)``, optional
            Default zeros.

        Returns
        -------
        ndarray, shape ``(*batch, nstates)``
        """
        n = self.plant.nstates
        if x0 is None:
            return np.zeros((*batch, n))
        x0 = np.asarray(x0, dtype=float)
        if x0.shape[-1:] != (n,):
            raise dimension_error("x0", "run_closed_loop", (*batch, n), x0.shape)
        return np.broadcast_to(x0, (*batch, n)).copy()

    def _inputs(self, u, e):
        full = np.zeros((*u.shape[:-1], self.plant.ninputs))
        full[..., list(self.signals.u)] = u
        if self.signals.e is not None:
            full[..., list(self.signals.e)] = e
        return full

    def _rows(self, fn, x, *args):
        """fn over a flat batch: all rows at once if it broadcasts, else one by one."""
        flat_x = x.reshape(-1, x.shape[-1])
        flat = [a.reshape(-1, a.shape[-1]) for a in args]
        if self.batched is None:
            self.batched = broadcasts(fn, flat_x, *flat)
        if self.batched and flat_x.shape[0] > 1:
            out = np.asarray(fn(flat_x, *flat), float)
        else:
            out = np.stack(
                [np.asarray(fn(*row), float) for row in zip(flat_x, *flat, strict=True)]
            )
        return out.reshape(*x.shape[:-1], -1)

    def output(self, k: int, x, e_prev) -> np.ndarray:
        """y_k of each trial (plus the output noise e_k when the plant has no e[i]).

        Parameters
        ----------
        k : int
        x : ndarray, shape (..., nstates)
        e_prev : ndarray, shape (..., s) or None
            e_k (None at k = 0).

        Returns
        -------
        ndarray, shape (..., s)
        """
        t = k * self.dt
        zero_u = np.zeros((*x.shape[:-1], self.plant.ninputs))
        outfcn = self.plant.outfcn
        if outfcn is None:
            y = x[..., list(self.signals.y)]
        else:
            y = self._rows(
                lambda xs, us: outfcn(t, xs, us, self.plant.params), x, zero_u
            )
            y = y[..., list(self.signals.y)]
        if self.signals.e is None and e_prev is not None:
            y = y + e_prev  # output noise: y_k = h(x_k) + e_k
        return y

    def step(self, k: int, x, u, e) -> np.ndarray:
        """x_{k+1} of each trial from x_k, u_k and e_{k+1}.

        Parameters
        ----------
        k : int
        x : ndarray, shape (..., nstates)
        u, e : ndarray, shape (..., s)

        Returns
        -------
        ndarray, shape (..., nstates)
        """
        t = k * self.dt
        full = self._inputs(u, e)
        if isinstance(self.plant, SampledSystem):
            flat_x = x.reshape(-1, x.shape[-1])
            out = self.plant.step_batch(t, flat_x, full.reshape(-1, full.shape[-1]))
            return out.reshape(x.shape)
        updfcn = self.plant.updfcn
        return self._rows(lambda xs, us: updfcn(t, xs, us, self.plant.params), x, full)


class _AffineBatch(BatchPlant):
    """An :class:`AffinePlant`: x is the regressor, f and G are batched."""

    def output(self, k, x, e_prev):
        return self.plant.regressor.latest_output(x)

    def step(self, k, x, u, e):
        if self.batched is None:
            flat = x.reshape(-1, x.shape[-1])
            self.batched = broadcasts(self.plant.f, flat) and broadcasts(
                self.plant.G, flat
            )
        if self.batched or x.ndim == 1:
            return self.plant.step(x, u, e)  # y_{k+1} by (1)
        rows = zip(
            x.reshape(-1, x.shape[-1]),
            u.reshape(-1, u.shape[-1]),
            e.reshape(-1, e.shape[-1]),
            strict=True,
        )
        return np.stack([self.plant.step(*row) for row in rows]).reshape(x.shape)


def batch_plant(plant, s: int | None = None, owner: str = "run_closed_loop"):
    """Wrap a discrete plant for the native batched simulation.

    Parameters
    ----------
    plant : AffinePlant, SampledSystem or discrete ct.NonlinearIOSystem
    s : int, optional
        The controller's number of outputs (checked against the plant's).
    owner : str
        Function name for error messages.

    Returns
    -------
    BatchPlant

    Raises
    ------
    TypeError, ValueError
        For a continuous plant (sample it with ``sampled_system``), missing
        or unrouted signals, or direct feedthrough.
    """
    if not isinstance(plant, ct.NonlinearIOSystem):
        raise parameter_error(
            "plant",
            owner,
            "be a ct.NonlinearIOSystem (a StateSpace is one; convert a "
            "TransferFunction with ct.ss)",
            plant,
            TypeError,
        )
    if not plant.isdtime(strict=True):
        raise parameter_error(
            "plant",
            owner,
            "be a discrete-time system; sample a continuous one with "
            "dualadapt.sampled_system(plant, dt)",
            f"a system with dt = {plant.dt}",
        )
    signals = plant_signals(plant, s, owner)
    if isinstance(plant, AffinePlant):
        return _AffineBatch(plant, signals)
    _check_no_feedthrough(plant, np.zeros(plant.nstates), owner)
    return BatchPlant(plant, signals)


def output_noise_system(s: int, dt: float, name: str = "output_noise"):
    """The output noise of a plant without ``e[i]`` inputs, as an I/O system.

    y_k = h(x_k) + e_k with e_0 = 0, the native simulation's rule
    (:meth:`BatchPlant.output`), for ``ct.interconnect``: its input ``e[i]``
    at step k is e_{k+1}, as a plant's own noise input would be, so it is
    held for one sample (its state) before it reaches the output.

    Parameters
    ----------
    s : int
        Number of outputs.
    dt : float
        Sampling period, the plant's.
    name : str
        System name.

    Returns
    -------
    ct.NonlinearIOSystem
        Discrete; inputs ``y_plant[i]`` (h(x_k)) then ``e[i]`` (e_{k+1});
        outputs ``y[i]`` (y_k); states ``e_held[i]`` (e_k, zero at k = 0).
        Feedthrough from ``y_plant`` only.
    """

    def update(t, held, inputs, params):
        return inputs[s:]  # e_{k+1}, added to y_{k+1}

    def output(t, held, inputs, params):
        return inputs[:s] + held  # y_k = h(x_k) + e_k

    return ct.nlsys(
        update,
        output,
        inputs=[f"y_plant[{i}]" for i in range(s)] + [f"e[{i}]" for i in range(s)],
        outputs=[f"y[{i}]" for i in range(s)],
        states=[f"e_held[{i}]" for i in range(s)],
        dt=dt,
        name=name,
    )
