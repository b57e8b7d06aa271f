"""The policy protocol, and the one wrapper that makes a policy an I/O system.

Every controller of the package is a *policy*: a pure, batched step

    u_k, state_{k+1}, diagnostics = policy.advance(state_k, y_k, y_d,k+1)

with ``policy.initial_state(batch, rng)`` for k = 0 and a description of its
state (:class:`StateField`) from which the flat state vector, its labels and
the packing follow. :class:`PolicyIOSystem` turns any policy into a discrete
``ct.NonlinearIOSystem``; the native simulation and the live loop call the
same ``advance``, so all paths run the same operations.

python-control evaluates a subsystem's output function several times per
step inside ``ct.interconnect`` (its fixed-point search), then its update
function once. :class:`PolicyIOSystem` memoises the policy step per
(state, input, params), so each step's estimator update is computed once,
and the state moves on exactly once per sample. The key holds the values
of all three (the bytes with their dtype and shape), not the time: a
policy never sees t, its step count lives in its state. The memo keeps
copies of what it was given and hands out copies, so a caller that
rewrites its arrays in place cannot change what it returns later.
"""

from __future__ import annotations

import inspect
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import lru_cache
from typing import Any, NamedTuple, Protocol, runtime_checkable

import control as ct
import numpy as np

from .._validation import (
    check_flag,
    check_positive_real,
    dimension_error,
    parameter_error,
    short_form,
)
from ..estimation.covariance import is_positive_definite

__all__ = [
    "BuiltValue",
    "Diagnostics",
    "Policy",
    "PolicyIOSystem",
    "StateField",
    "bound_input",
    "check_initial_covariance",
    "draw_per_trial",
    "initial_weights",
    "param_defaults",
    "replace_applied_input",
    "with_input_bound",
]


class Diagnostics(NamedTuple):
    """Per-step quantities a simulation may record (None when not defined).

    Attributes
    ----------
    trace_P : ndarray, shape (...) or None
        tr P_{k+1|k} of the policy's estimator.
    innovation : ndarray, shape (..., s) or None
        i_k (None at k = 0, where nothing is corrected).
    """

    trace_P: np.ndarray | None
    innovation: np.ndarray | None


class StateField(NamedTuple):
    """One field of a policy state as it appears in the flat state vector.

    Parameters
    ----------
    attr : str
        Attribute of the policy's state object (a NamedTuple).
    shape : tuple of int
        Shape for one trial; ``()`` for a scalar.
    label : str, optional
        Base of the labels, ``label[i]`` or ``label[i,j]`` (default ``attr``).
    labels : tuple of str, optional
        Explicit labels, one per element, instead.
    integer : bool
        A scalar count kept as a Python int in the state object (the step
        counter k).
    """

    attr: str
    shape: tuple
    label: str | None = None
    labels: tuple | None = None
    integer: bool = False

    @property
    def size(self) -> int:
        """Number of elements in the state vector."""
        return int(np.prod(self.shape, dtype=int))

    def names(self) -> list[str]:
        """The labels of this field's elements, row-major."""
        if self.labels is not None:
            return list(self.labels)
        base = self.label or self.attr
        if not self.shape:
            return [base]
        return list(_indexed_names(base, tuple(self.shape)))

    def group(self) -> str:
        """A short name for all elements: ``z_hat[0..64]``, ``P[0..64,0..64]``."""
        if self.labels is not None or not self.shape:
            return ", ".join(self.names())
        base = self.label or self.attr
        return f"{base}[{','.join(f'0..{n - 1}' for n in self.shape)}]"


@lru_cache(maxsize=64)
def _indexed_names(base: str, shape: tuple) -> tuple:
    """``base[i,j,...]`` for every index of ``shape``, row-major (cached:
    the 4,225 labels of a 65 x 65 P cost milliseconds per controller)."""
    return tuple(
        f"{base}[{','.join(str(i) for i in index)}]" for index in np.ndindex(*shape)
    )


@runtime_checkable
class Policy(Protocol):
    """What :class:`PolicyIOSystem`, the native simulation and the live loop need.

    Attributes
    ----------
    s : int
        Number of plant outputs y and inputs u.
    state_type : type
        The state object's class, a NamedTuple whose fields not in
        ``state_fields`` (caches) have defaults.
    state_fields : tuple of StateField
        The packed part of the state object, in state-vector order.
    param_names : tuple of str
        Keys of python-control's ``params`` that :meth:`with_params`
        accepts at simulation time (may be empty).

    Notes
    -----
    One optional method, outside the protocol so that a policy without it
    still is one: ``with_applied_input(state, u) -> state``, the state at
    step k with the input u_{k-1} replaced by the one the plant really got
    (``OnlineController.step(y, r, u_applied=u)``). A policy without it
    whose state has a field ``u_prev`` (the applied u_{k-1}, shape
    (..., s)) has that field replaced; see
    :func:`~dualadapt.control.replace_applied_input`.
    """

    s: int
    state_type: type
    state_fields: tuple
    param_names: tuple

    def initial_state(self, batch: tuple = (), rng=None) -> Any:
        """The state at k = 0 for ``batch`` trials (see :func:`draw_per_trial`).

        Parameters
        ----------
        batch : tuple of int
            Batch shape, the leading axes of the state's arrays.
        rng : int, Generator, SeedSequence, None or a sequence of them
            Stream(s) for what the policy draws at k = 0 (one per trial for
            a sequence); a policy that draws nothing ignores it.

        Returns
        -------
        state_type
        """

    def advance(self, state, y: np.ndarray, y_d: np.ndarray) -> tuple:
        """One sample: ``(u_k, state_{k+1}, Diagnostics)`` from y_k, y_d,k+1.

        Parameters
        ----------
        state : state_type
            The state at step k.
        y : ndarray, shape (..., s)
            Measurement y_k (:class:`PolicyIOSystem` passes NaN for a lost
            sample).
        y_d : ndarray, shape (..., s)
            Reference y_d,k+1.

        Returns
        -------
        u : ndarray, shape (..., s)
        state : state_type
        diagnostics : Diagnostics
        """

    def with_params(self, **params) -> Policy:
        """A copy with run-time settings changed (python-control ``params``).

        Parameters
        ----------
        **params
            New values of settings named in ``param_names``.

        Returns
        -------
        Policy
        """


def bound_input(u: np.ndarray, u_max: float | None) -> np.ndarray:
    """The actuator bound ``|u_i| <= u_max``, applied after a control law.

    The one place every controller bounds its input; the estimators learn
    from the bounded u that the plant receives.

    Parameters
    ----------
    u : ndarray, shape (..., s)
    u_max : float or None
        None: no bound.

    Returns
    -------
    ndarray, shape (..., s)
    """
    if u_max is None:
        return u
    # np.clip's value, as two ufuncs (np.clip's Python wrapper costs 3 us)
    return np.minimum(np.maximum(u, -u_max), u_max)


def check_input_bound(u_max, owner: str) -> float | None:
    """The actuator bound ``u_max`` as a float, or None for no bound.

    Parameters
    ----------
    u_max : float or None
        A real number > 0, or None.
    owner : str
        Controller name for the error message.

    Returns
    -------
    float or None
    """
    return None if u_max is None else check_positive_real(u_max, "u_max", owner)


def with_input_bound(policy, u_max, owner: str):
    """A copy of a (frozen dataclass) policy with the input bound ``u_max``.

    The ``with_params`` of the controllers whose only run-time setting is
    the bound.

    Parameters
    ----------
    policy : dataclass instance with a ``u_max`` field
    u_max : float or None
        A real number > 0, or None for no bound.
    owner : str
        Controller name for the error message.

    Returns
    -------
    policy
        A copy, ``u_max`` replaced.
    """
    return replace(policy, u_max=check_input_bound(u_max, owner))


def replace_applied_input(policy, state, u, owner: str):
    """``state`` with u_{k-1} replaced by the input the plant really got.

    The one place that knows where a policy keeps its last input: the
    policy's own ``with_applied_input(state, u)`` if it has one (MFAC moves
    Delta u with it, STR writes it into phi, MRAC keeps none), else the
    state's ``u_prev`` field, which every other controller of the package
    has (the dual controller's :class:`~dualadapt.IDCState` among
    them). The estimator then corrects with the applied input and the
    regressor x_k holds it, as if the controller's own bound had clipped it.

    Parameters
    ----------
    policy : Policy
    state : state_type
        The state at step k, before ``advance``.
    u : ndarray, shape (..., s)
        The applied u_{k-1}.
    owner : str
        The caller, for the message (``"OnlineController.step"``).

    Returns
    -------
    state_type

    Raises
    ------
    ct.ControlArgument
        Naming ``u_applied`` where the policy keeps no earlier input it
        could replace (no ``with_applied_input``, no ``u_prev`` field).
    """
    method = getattr(policy, "with_applied_input", None)
    if method is not None:
        return method(state, u)
    if "u_prev" in getattr(state, "_fields", ()):
        u = np.broadcast_to(np.asarray(u, dtype=float), np.shape(state.u_prev))
        return state._replace(u_prev=u.copy())
    raise parameter_error(
        "u_applied",
        owner,
        f"be None for {type(policy).__name__}, whose state keeps no input "
        "u_{k-1} to replace (no 'u_prev' field, no with_applied_input method)",
        u,
        TypeError,
    )


def draw_per_trial(rng, batch: tuple, draw: Callable) -> np.ndarray:
    """Random draws for a batch of trials, from one stream or one per trial.

    Parameters
    ----------
    rng : int, Generator, SeedSequence, None, or a sequence of these
        One stream for the whole batch, or a sequence with one stream per
        trial (its length is the batch size), so that trial i's draw does
        not depend on the other trials nor on the batch size.
    batch : tuple of int
        Batch shape; with a sequence ``rng`` it must be ``()`` or
        ``(len(rng),)``.
    draw : callable
        ``draw(generator, shape) -> ndarray`` for one stream.

    Returns
    -------
    ndarray, shape ``(*batch, ...)``
    """
    batch = tuple(batch)
    if isinstance(rng, (list, tuple)):
        if batch not in ((), (len(rng),)):
            raise dimension_error("rng", "draw_per_trial", batch, (len(rng),))
        return np.stack([draw(np.random.default_rng(r), ()) for r in rng])
    return draw(np.random.default_rng(rng), batch)


def initial_weights(
    z0, batch: tuple, rng, n_weights: int, bound: float, owner: str, center=0.0
) -> np.ndarray:
    """Network weights at k = 0: ``z0`` checked, or drawn i.i.d. U(-bound, bound).

    The one draw of z_0 (docs/design.md preset) for every controller with the
    networks (2), (3): the same stream gives them all the same z_0, so common
    random numbers hold across them.

    Parameters
    ----------
    z0 : array_like, shape (*batch, N), or None
        Given weights; None draws them.
    batch : tuple of int
        Batch shape (implied by ``z0`` or a per-trial ``rng`` if given).
    rng : int, Generator, SeedSequence, None or a sequence of them
        Stream(s) of the draw (:func:`draw_per_trial`).
    n_weights : int
        N.
    bound : float
        z0_bound (>= 0; 0 gives z_0 = center).
    owner : str
        Method name for the error message.
    center : float or ndarray, shape (N,)
        The prior mean of the weights (0 in the paper preset).

    Returns
    -------
    ndarray, shape (*batch, N)
    """
    if z0 is None:
        z0 = draw_per_trial(
            rng, batch, lambda g, shape: g.uniform(-bound, bound, (*shape, n_weights))
        )
        if np.any(center):  # the preset's zero-mean draw stays as it was
            z0 = z0 + center
    z0 = np.array(z0, dtype=float)
    if z0.shape[-1:] != (n_weights,) or (batch and z0.shape[:-1] != tuple(batch)):
        raise dimension_error("z0", owner, (*batch, n_weights), z0.shape)
    return z0


def check_initial_covariance(P: np.ndarray, owner: str) -> None:
    """Refuse an estimator covariance at k = 0 that is not positive definite.

    It comes from a zero or misaligned initial state: python-control starts
    from zeros when ``X0`` is not given and pads a short ``X0`` with zeros.
    A silent repair would hide that the controller never learns.

    Parameters
    ----------
    P : ndarray, shape (..., N, N)
        The covariance the initial state holds.
    owner : str
        Controller name for the message.

    Raises
    ------
    ValueError
        Naming ``initial_state`` and the order [plant states, controller
        states].
    """
    if np.all(is_positive_definite(P)):
        return
    raise ValueError(
        f"The initial state of {owner} must hold a positive definite "
        "covariance P; got a P that is not (a zero or misaligned initial "
        "state: python-control starts from zeros when X0 is not given). Pass "
        "X0 = [plant states, controller states] with the controller part "
        "from ctrl.initial_state(rng), e.g. "
        "np.concatenate([x0_plant, ctrl.initial_state(rng=0)])."
    )


def check_controller(controller, owner: str) -> None:
    """Refuse anything but a controller of this package (a PolicyIOSystem).

    Parameters
    ----------
    controller : object
    owner : str
        The function or class that received it, for the message.

    Raises
    ------
    TypeError
        ``ct.ControlArgument`` naming ``controller``.
    """
    if not isinstance(controller, PolicyIOSystem):
        raise parameter_error(
            "controller",
            owner,
            "be a controller of dualadapt (a PolicyIOSystem)",
            controller,
            TypeError,
        )


def _params_key(params: dict) -> tuple | None:
    """``params`` by value, hashable; None where a value has no such key.

    The bytes alone would not do: 4.0 and the int64 with its bits share
    them, as do arrays of two shapes.
    """
    key = []
    for name, value in sorted(params.items()):
        if value is None:
            key.append((name, None))
            continue
        arr = np.asarray(value)
        if arr.dtype.hasobject:  # its bytes are addresses, not values
            return None
        key.append((name, arr.dtype.str, arr.shape, arr.tobytes()))
    return tuple(key)


class PolicyIOSystem(ct.NonlinearIOSystem):
    """A policy as a discrete-time ``ct.NonlinearIOSystem``.

    Inputs are ``y[i]`` (y_k), then ``r[i]`` (y_d,k+1), then ``valid`` if
    asked for; outputs ``u[i]``; the state vector packs the policy state's
    :class:`StateField`\\ s in order, with their labels.

    Parameters
    ----------
    policy : Policy
        The batched step; the I/O system runs it with no batch axes.
    dt : float
        Sampling period (s).
    name : str, optional
        System name; python-control's generated ``sys[i]`` when None, so
        two controllers in one ``ct.interconnect`` do not clash.
    inputs, outputs : list of str, optional
        Signal names replacing ``y[i]``, ``r[i]`` (and ``valid``) and
        ``u[i]``, as python-control's factories allow; their number is
        fixed.
    valid_input : bool
        Add an input ``valid``: 1 when y_k is good, 0 when the sample was
        lost (inside ``ct.interconnect`` a NaN cannot mark it: the
        fixed-point search never settles on NaN). A lost y_k reaches the
        policy as NaN.
    owner : str, optional
        Class name used in error messages.

    Attributes
    ----------
    n_updates : int
        Committed steps (calls of the update function).
    n_evaluations : int
        Distinct (state, input, params) steps computed.

    Notes
    -----
    The policy's ``param_names`` may be set at simulation time through
    python-control's ``params`` (``ct.input_output_response(...,
    params={"mode": "hce"})``); as everywhere in python-control they reach
    every subsystem that reads them. ``params`` declares them, as
    python-control's systems do, each with its built value as a
    :class:`~dualadapt.control.BuiltValue` (python-control hands every subsystem of an
    interconnection the union of all declared defaults: a plain default of
    one controller would set another's).
    """

    def __init_subclass__(cls, **kwargs):
        # help(Controller.__init__) shows our parameters, not python-control's
        # generic NonlinearIOSystem text
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is not None and not init.__doc__:
            init.__doc__ = _constructor_doc(cls)

    def __init__(
        self,
        policy: Policy,
        *,
        dt: float,
        name: str | None = None,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
        valid_input: bool = False,
        owner: str | None = None,
    ):
        owner = owner or type(self).__name__
        if not isinstance(policy, Policy):
            raise parameter_error(
                "policy",
                owner,
                "implement the policy protocol (s, state_type, state_fields, "
                "param_names, initial_state, advance, with_params)",
                policy,
                TypeError,
            )
        check_flag(valid_input, "valid_input", owner)
        dt = check_positive_real(dt, "dt", owner)  # a discrete-time system
        s = policy.s
        self._policy = policy
        self._policies: dict = {}
        self._owner = owner
        self.valid_input = valid_input
        self._steps: OrderedDict = OrderedDict()
        self._states: OrderedDict = OrderedDict()
        self.n_updates = 0
        self.n_evaluations = 0
        default_inputs = [f"y[{i}]" for i in range(s)] + [f"r[{i}]" for i in range(s)]
        default_inputs += ["valid"] if valid_input else []
        inputs = self._signal_names(inputs, default_inputs, "inputs")
        outputs = self._signal_names(outputs, [f"u[{i}]" for i in range(s)], "outputs")
        states = [label for f in policy.state_fields for label in f.names()]
        self._param_defaults = param_defaults(policy)
        super().__init__(
            self._update,
            self._output,
            inputs=inputs,
            outputs=outputs,
            states=states,
            dt=dt,
            name=name,
            params=self._param_defaults,  # python-control's declared defaults
        )

    def _signal_names(self, given, default, what):
        if given is None:
            return default
        if isinstance(given, str) or not all(isinstance(g, str) for g in given):
            raise parameter_error(
                what, self._owner, "be a list of str", given, TypeError
            )
        if len(given) != len(default):
            raise dimension_error(what, self._owner, len(default), len(given))
        return list(given)

    @property
    def policy(self) -> Policy:
        """The batched step the native simulation and the live loop run."""
        return self._policy

    def initial_state(self, rng=None, z0=None) -> np.ndarray:
        """The state vector at k = 0, the controller's own draw from ``rng``.

        Parameters
        ----------
        rng : int, Generator, SeedSequence or None
            Stream of the controller's initial draw (controllers that learn
            no weights draw nothing).
        z0 : array_like, optional
            The controller's initial estimate instead of a draw (network
            weights, ARX parameters, ...; see the controller).

        Returns
        -------
        ndarray, shape (nstates,)
        """
        init = {}
        if z0 is not None:
            z0 = np.asarray(z0, dtype=float)
            if not np.all(np.isfinite(z0)):
                owner = f"{self._owner}.initial_state"
                raise parameter_error("z0", owner, "have finite entries", z0)
            init["z0"] = z0  # its shape is the policy's to check
        return self.pack(self._policy.initial_state((), rng, **init))

    # -- state vector ---------------------------------------------------------
    def pack(self, state) -> np.ndarray:
        """Flatten an (unbatched) policy state into the state vector.

        Parameters
        ----------
        state : state_type
            The policy's state object, without batch axes.

        Returns
        -------
        ndarray, shape (nstates,)
        """
        return np.concatenate(
            [
                np.ravel(np.asarray(getattr(state, f.attr), dtype=float))
                for f in self._policy.state_fields
            ]
        )

    def unpack(self, vector):
        """Split a state vector into the policy's state object (views).

        Parameters
        ----------
        vector : array_like, shape (nstates,)

        Returns
        -------
        state_type
            Integer fields (``StateField.integer``) as int, the others as
            views of the vector (as a float array), reshaped.

        Raises
        ------
        ct.ControlDimension
            If the vector's length is not ``nstates``.
        """
        v = np.asarray(vector, dtype=float)
        if v.shape != (self.nstates,):
            raise dimension_error("state", self._owner, (self.nstates,), v.shape)
        values, start = {}, 0
        for f in self._policy.state_fields:
            part = v[start : start + f.size].reshape(f.shape)
            values[f.attr] = int(part) if f.integer else part
            start += f.size
        return self._policy.state_type(**values)

    # -- python-control callbacks -------------------------------------------
    def _policy_for(self, params) -> tuple[Policy, tuple | None]:
        """The policy with python-control's run-time ``params`` applied, and
        the key of those params (None: not memoisable)."""
        names = self._policy.param_names
        # python-control hands every subsystem the declared defaults (ours and
        # any other subsystem's) merged with what was given: a default keeps
        # the built setting, a given value changes it
        given = {
            k: v
            for k, v in (params or {}).items()
            if k in names and not isinstance(v, BuiltValue)
        }
        if not given:
            return self._policy, ()
        key = _params_key(given)
        if key is None:
            return self._policy.with_params(**given), None
        if key not in self._policies:
            self._policies[key] = self._policy.with_params(**given)
        return self._policies[key], key

    def policy_inputs(self, inputs: np.ndarray):
        """(y_k, y_d,k+1) from the input vector; y_k is NaN where ``valid`` is 0.

        Parameters
        ----------
        inputs : ndarray, shape (2 s,) or (2 s + 1,)
            ``[y_k, y_d,k+1]``, then ``valid`` with ``valid_input``.

        Returns
        -------
        y, y_d : ndarray, shape (s,)
        """
        s = self._policy.s
        if getattr(self._policy, "reference_window", None):
            raise ValueError(
                f"{type(self).__name__} '{self.name}' was built with "
                "preview=True, which reads the reference's next H samples, "
                "and its python-control inputs r[i] carry y_d,k+1 alone. Run "
                "it natively (da.run_closed_loop, da.run_study, or "
                "policy.advance with y_d of shape (..., H, s)), or build it "
                "with preview=False."
            )
        y, y_d = inputs[:s], inputs[s : 2 * s]
        if self.valid_input and not inputs[2 * s] >= 0.5:
            y = np.full(s, np.nan)  # the sample was lost
        return y, y_d

    def _advance(self, vector, inputs, params):
        """``(u, new state, params key)`` of the step from ``vector``."""
        vector = np.ascontiguousarray(vector, dtype=float)
        inputs = np.ascontiguousarray(inputs, dtype=float)
        policy, params_key = self._policy_for(params)
        key = (vector.tobytes(), inputs.tobytes(), params_key)
        result = None if params_key is None else self._steps.get(key)
        if result is None:
            # a state this system created keeps what packing drops (cached
            # network evaluations); any other vector is unpacked from a
            # copy, so that no result holds a view of the caller's array
            state = self._states.get(key[0::2])
            if state is None:
                state = self.unpack(vector.copy())
            u, new, _ = policy.advance(state, *self.policy_inputs(inputs.copy()))
            result = (np.array(u, dtype=float), new)  # u kept apart from new
            self.n_evaluations += 1
            if params_key is not None:
                _remember(self._steps, key, result)
        return (*result, params_key)

    def _output(self, t, vector, inputs, params):
        return self._advance(vector, inputs, params)[0].copy()

    def _update(self, t, vector, inputs, params):
        _, new, params_key = self._advance(vector, inputs, params)
        new_vector = self.pack(new)
        if params_key is not None:
            _remember(self._states, (new_vector.tobytes(), params_key), new)
        self.n_updates += 1
        return new_vector

    # -- printing ---------------------------------------------------------------
    def state_groups(self) -> list[str]:
        """The state vector's parts, one short name each (``z_hat[0..64]``).

        Returns
        -------
        list of str
        """
        return [f.group() for f in self._policy.state_fields]

    def summary(self) -> list[str]:
        """Lines that describe the controller's settings (for ``str``).

        Returns
        -------
        list of str
            Empty here; each controller says what defines it.
        """
        return []

    def __str__(self):
        """Sizes, settings, signals and state *groups*, not every state label."""
        lines = [f"<{type(self).__name__}>: {self.name}", *self.summary()]
        lines += [
            f"Inputs ({self.ninputs}): {self.input_labels}",
            f"Outputs ({self.noutputs}): {self.output_labels}",
            f"States ({self.nstates}): {', '.join(self.state_groups())}",
            f"dt = {self.dt}",
        ]
        return "\n".join(lines)


class BuiltValue:
    """A declared ``params`` default: the value the controller was built with.

    python-control merges every subsystem's declared defaults into an
    interconnection's ``params`` and hands the union to each subsystem, so a
    plain default of one controller (``u_max = 4``) would reach another one
    in the same ``ct.interconnect`` as if it were given. A built value from
    any controller means "keep your own setting" to every controller of the
    package; a plain value given at simulation time changes it.

    Parameters
    ----------
    value : object
        The built setting (shown, not applied).

    Examples
    --------
    >>> import dualadapt as da
    >>> da.DualIDCController(2, 1, 0, u_max=4.0).params["u_max"]
    built(4)
    """

    __slots__ = ("value",)

    def __init__(self, value):
        self.value = value

    def __repr__(self) -> str:
        v = self.value
        shown = repr(v) if v is None or isinstance(v, str) else short_form(v)
        return f"built({shown})"


def param_defaults(policy) -> dict:
    """The run-time parameters of ``policy`` with their defaults, for ``params``.

    python-control's systems declare their parameters in ``sys.params``, a
    dict of default values; ``ct.input_output_response(..., params=...)``
    overrides them. Each default is a
    :class:`~dualadapt.control.BuiltValue` of the built setting: the
    policy's own ``param_defaults`` (a dict: the IDC core's ``mode`` is the
    one its Q3 belongs to, its ``Q3`` the diagonal matrix)
    or, failing that, its attributes of the names in ``param_names``
    (``u_max``).

    Parameters
    ----------
    policy : Policy

    Returns
    -------
    dict
        One :class:`~dualadapt.control.BuiltValue` per name in
        ``policy.param_names``, in order.
    """
    own = getattr(policy, "param_defaults", None)
    if own is None:
        own = {name: getattr(policy, name) for name in policy.param_names}
    return {name: BuiltValue(own[name]) for name in policy.param_names}


def _constructor_doc(cls) -> str:
    """The docstring of ``cls.__init__``: the class's own, which documents
    the constructor's parameters (numpydoc's convention)."""
    return f"Build a {cls.__name__}.\n\n" + inspect.cleandoc(cls.__doc__ or "")


PolicyIOSystem.__init__.__doc__ = _constructor_doc(PolicyIOSystem)


def _remember(cache: OrderedDict, key, value, size: int = 8) -> None:
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > size:
        cache.popitem(last=False)
