"""A controller as a python-control I/O system driven by a batched policy.

python-control evaluates a subsystem's output function several times per
step inside ``ct.interconnect`` (its fixed-point search), then its update
function once. :class:`PolicyIOSystem` memoises the policy step per
(state, input), so each step's estimator update is computed once, and the
state moves on exactly once per sample.
"""

from __future__ import annotations

from collections import OrderedDict

import control as ct
import numpy as np

__all__ = ["PolicyIOSystem"]


def _remember(cache: OrderedDict, key, value, size: int = 8) -> None:
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > size:
        cache.popitem(last=False)


class PolicyIOSystem(ct.NonlinearIOSystem):
    """Discrete ``ct.NonlinearIOSystem`` around a policy's ``advance``.

    Subclasses provide ``pack(state) -> vector`` and ``unpack(vector) ->
    state`` for their policy state. Inputs are ``y[i]`` then ``r[i]``
    (y_d,k+1) then ``extra_inputs``; outputs ``u[i]``.

    Parameters
    ----------
    policy : object
        Has ``advance(state, y, y_d) -> (u, new_state, diagnostics)``.
    s : int
        Number of plant outputs and inputs.
    states : list of str
        State labels.
    dt : float
    name : str or None
    extra_inputs : list of str
        Inputs after ``r[i]`` (see :meth:`policy_inputs`).

    Attributes
    ----------
    n_updates : int
        Committed steps (calls of the update function).
    n_evaluations : int
        Distinct (state, input) steps computed.
    """

    def __init__(self, policy, *, s, states, dt, name, extra_inputs=()):
        self._policy = policy
        self._s = s
        self._steps: OrderedDict = OrderedDict()
        self.n_updates = 0
        self.n_evaluations = 0
        super().__init__(
            self._update,
            self._output,
            inputs=[f"y[{i}]" for i in range(s)]
            + [f"r[{i}]" for i in range(s)]
            + list(extra_inputs),
            outputs=[f"u[{i}]" for i in range(s)],
            states=states,
            dt=dt,
            name=name,
        )

    @property
    def policy(self):
        """The batched step the native simulation runs."""
        return self._policy

    def policy_inputs(self, inputs: np.ndarray):
        """(y_k, y_d,k+1) for the policy from the I/O system's input vector."""
        s = self._s
        return inputs[:s], inputs[s : 2 * s]

    def recall(self, state, vector: np.ndarray):
        """Hook: complete an unpacked state (e.g. with cached evaluations)."""
        return state

    def committed(self, vector: np.ndarray, state) -> None:
        """Hook: called with the new state vector after each update."""

    def _advance(self, vector, inputs):
        vector = np.ascontiguousarray(vector, dtype=float)
        inputs = np.ascontiguousarray(inputs, dtype=float)
        key = vector.tobytes() + inputs.tobytes()
        result = self._steps.get(key)
        if result is None:
            state = self.recall(self.unpack(vector), vector)
            result = self._policy.advance(state, *self.policy_inputs(inputs))
            self.n_evaluations += 1
            _remember(self._steps, key, result)
        return result

    def _output(self, t, vector, inputs, params):
        return self._advance(vector, inputs)[0]

    def _update(self, t, vector, inputs, params):
        _, new, _ = self._advance(vector, inputs)
        new_vector = self.pack(new)
        self.committed(new_vector, new)
        self.n_updates += 1
        return new_vector
