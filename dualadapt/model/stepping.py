"""Any discrete plant, stepped for a batch of trials by the native simulation.

The native loop needs three things of a plant: which inputs are the
controls ``u[i]`` and which the noise ``e[i]`` (optional), its output y_k,
and its next state. :func:`plant_signals` finds the signals by name (the
default names or the plant's own, mapped with ``u=``, ``y=``, ``e=``) and
says what is missing and how to map it; :func:`batch_plant` wraps an
:class:`AffinePlant`, a :class:`SampledSystem` or any discrete
``ct.NonlinearIOSystem`` so that a batch of trials advances at once where
the plant's functions broadcast (checked, never assumed) and trial by trial
where they do not.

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


#: The roles of a plant's signals in the loop, for the messages.
_ROLES = {"u": "control inputs", "y": "outputs", "e": "noise inputs"}


def _role_names(value, role: str, owner: str):
    """A role's mapping as given: None, one name, or a tuple of names."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return tuple(value)
    raise parameter_error(
        role, owner, "be a signal name or a list of signal names", value, TypeError
    )


def _find(labels, role: str, given):
    """{i: position} of the role's signals among ``labels`` under a mapping.

    None: the labels ``role[i]``; a tuple: those names, in order; a name:
    that label if the plant has it (one signal), else the labels ``name[i]``.
    """
    labels = list(labels)
    if isinstance(given, tuple):
        return {i: labels.index(n) for i, n in enumerate(given) if n in labels}
    if given is not None and given in labels:
        return {0: labels.index(given)}
    return _indexed(labels, role if given is None else given)


def _expected(labels, role: str, given, s: int) -> list:
    """The labels the mapping asks for, for ``s`` signals."""
    if isinstance(given, tuple):
        return list(given)
    if given is not None and given in labels:
        return [given]
    base = role if given is None else given
    return [f"{base}[{i}]" for i in range(s)]


def _how_to_map(role: str, candidates: list, s: int, owner: str) -> str:
    """How to name a role's signals: "pass u='tau' (or u=[...]) to owner"."""
    if s == 1:
        example = repr(candidates[0]) if candidates else "'NAME'"
        return f"pass {role}={example} (or {role}=[...]) to {owner}"
    example = repr(candidates[:s]) if len(candidates) >= s else "[...]"
    return f"pass {role}={example} (a list of {s} names) to {owner}"


def plant_signals(
    plant,
    s: int | None = None,
    owner: str = "closed_loop",
    *,
    u=None,
    y=None,
    e=None,
):
    """Find a plant's controls, its outputs and its optional noise inputs.

    By default the controls are the inputs ``u[i]``, the outputs ``y[i]``
    and the noise inputs ``e[i]`` (or none). A plant with names of its own
    maps them: ``u='tau'`` (one signal with that label, or the labels
    ``tau[0]``, ``tau[1]``, ...) or ``u=['tau_1', 'tau_2']`` (in the
    controller's order), and likewise ``y`` and ``e``.

    Parameters
    ----------
    plant : ct.NonlinearIOSystem
    s : int, optional
        Expected number of controls and outputs (the controller's).
    owner : str
        Function name for error messages.
    u, y, e : str or sequence of str, optional
        The plant's labels for the controls u_k, the outputs y_k and the
        noise inputs (e_{k+1} at step k); default ``u[i]``, ``y[i]`` and
        ``e[i]`` (without noise inputs the noise is added to the output).

    Returns
    -------
    PlantSignals

    Raises
    ------
    ct.ControlDimension
        If the plant has a full set u[0..m-1] (or y[...]), or a mapping
        names a number of signals, of another size than the controller's s.
    ValueError
        Naming the missing signal, the names found and how to map it, a
        signal named twice, or an input that nothing would drive.
    ct.ControlArgument
        If a mapping is neither a name nor a list of names.
    """
    name = plant.name
    given = {
        "u": _role_names(u, "u", owner),
        "y": _role_names(y, "y", owner),
        "e": _role_names(e, "e", owner),
    }
    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    found = {
        "u": _find(inputs, "u", given["u"]),
        "y": _find(outputs, "y", given["y"]),
        "e": _find(inputs, "e", given["e"]),
    }
    if s is None:
        have_u = given["u"]
        s = len(have_u) if isinstance(have_u, tuple) else len(found["u"])
    noise = set(found["e"].values())
    candidates = {
        "u": [lbl for pos, lbl in enumerate(inputs) if pos not in noise],
        "y": outputs,
        "e": [lbl for pos, lbl in enumerate(inputs) if pos not in found["u"].values()],
    }
    roles = ("u", "y", "e") if given["e"] is not None else ("u", "y")
    for role in roles:
        labels, have, mapped = (
            outputs if role == "y" else inputs,
            found[role],
            given[role],
        )
        expected = _expected(labels, role, mapped, s)
        if isinstance(mapped, tuple) or (mapped is not None and mapped in labels):
            if len(expected) != s:
                raise dimension_error(
                    role,
                    owner,
                    f"{s} name{'s' if s != 1 else ''} of {_ROLES[role]} (the "
                    "controller's size)",
                    f"{len(expected)} ({expected})",
                )
        elif have and sorted(have) == list(range(len(have))) and len(have) != s:
            base = expected[0][: -len("[0]")]
            raise dimension_error(
                "plant",
                owner,
                f"{s} signals {base}[i] (the controller's size)",
                f"{len(have)} ({base}[0]..{base}[{len(have) - 1}])",
            )
        missing = [lbl for lbl in expected if lbl not in labels]
        if missing:
            wanted, what = _span(expected), f"'{name}.{missing[0]}'"
            if isinstance(mapped, str) and not have:  # neither 'tau' nor tau[i]
                wanted = f"{role}={mapped!r} names"
                what = f"'{name}.{mapped}' (or {_span(expected)})"
            raise ValueError(
                f"The 'plant' parameter of {owner} must have the {_ROLES[role]} "
                f"{wanted}; couldn't find signal {what} among {labels}; "
                f"{_how_to_map(role, candidates[role], s, owner)}."
            )
    e_found = found["e"]
    if given["e"] is None and e_found and sorted(e_found) != list(range(s)):
        raise ValueError(
            f"The 'plant' parameter of {owner} must have noise inputs "
            f"e[0]..e[{s - 1}] or none; found "
            f"{[f'e[{i}]' for i in sorted(e_found)]}; "
            f"{_how_to_map('e', candidates['e'], s, owner)}."
        )
    u_pos = [found["u"][i] for i in range(s)]
    e_pos = [e_found[i] for i in range(s)] if e_found else []
    y_pos = [found["y"][i] for i in range(s)]
    for positions, labels in ((u_pos + e_pos, inputs), (y_pos, outputs)):
        if len(set(positions)) != len(positions):
            twice = next(p for p in positions if positions.count(p) > 1)
            raise ValueError(
                f"The 'plant' parameter of {owner} must give each signal one "
                f"role; its signal '{name}.{labels[twice]}' is named twice "
                f"(u = {[inputs[p] for p in u_pos]}, e = "
                f"{[inputs[p] for p in e_pos] or None}, y = "
                f"{[outputs[p] for p in y_pos]})."
            )
    used = set(u_pos) | set(e_pos)
    unrouted = [lbl for pos, lbl in enumerate(inputs) if pos not in used]
    if unrouted:
        raise ValueError(
            f"The 'plant' parameter of {owner} has an input that nothing drives: "
            f"'{name}.{unrouted[0]}' (the loop drives the controls u from the "
            "controller and the noise inputs e from the noise; name them with "
            "u=... and e=...), or connect it yourself with ct.interconnect."
        )
    return PlantSignals(s, tuple(u_pos), tuple(e_pos) if e_pos else None, tuple(y_pos))


def _span(labels: list) -> str:
    """``u[0]..u[1]`` for indexed labels, else the list."""
    if len(labels) > 1 and all(re.fullmatch(r".+\[\d+\]", lbl) for lbl in labels):
        return f"{labels[0]}..{labels[-1]}"
    return labels[0] if len(labels) == 1 else str(labels)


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


def batch_plant(
    plant,
    s: int | None = None,
    owner: str = "run_closed_loop",
    *,
    u=None,
    y=None,
    e=None,
):
    """Wrap a discrete plant for the native batched simulation.

    Parameters
    ----------
    plant : AffinePlant, SampledSystem or discrete ct.NonlinearIOSystem
    s : int, optional
        The controller's number of outputs (checked against the plant's).
    owner : str
        Function name for error messages.
    u, y, e : str or sequence of str, optional
        The plant's names of the controls, outputs and noise inputs
        (:func:`plant_signals`; default ``u[i]``, ``y[i]``, ``e[i]``).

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
    signals = plant_signals(plant, s, owner, u=u, y=y, e=e)
    if isinstance(plant, AffinePlant) and signals == plant_signals(plant, s, owner):
        return _AffineBatch(plant, signals)  # its own u, e, y order: (1) as it is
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
