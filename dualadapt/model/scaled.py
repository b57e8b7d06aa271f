"""A model in normalised signals: the network sees O(1) inputs and outputs.

With signal scales c_y (centre), s_y and s_u (per channel), the regressor
enters the approximator as

    x~ = [(y_j - c_y) / s_y ...,  u_j / s_u ...]

and its outputs are mapped back to the plant's units,

    f~(x) = c_y + S_y f~_n(x~),      G~(x) = S_y G~_n(x~) S_u^-1,

S_y = diag(s_y), S_u = diag(s_u). The weights z are those of the
normalised model f~_n, G~_n, so a prior P_0 = c I, the process noise Q_rho
and the spread of z_0 mean the same on a plant in millimetres and newtons
as on one of order one (ours, not the paper's: the paper's plant is of
order one and its preset runs unscaled). The model stays input-affine in
u, so (1), (5), (7) and the law of Theorem 1 hold in the plant's units
unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import parameter_error

__all__ = ["ScaledApproximator", "SignalScales"]


@dataclass(frozen=True, eq=False)
class SignalScales:
    """Centres and scales of a plant's outputs and inputs.

    Parameters
    ----------
    y_centre : array_like, shape (s,)
        c_y, the outputs' centre (e.g. the middle of the reference's range).
    y_scale : array_like, shape (s,)
        s_y > 0, the outputs' half range.
    u_scale : array_like, shape (s,)
        s_u > 0, the inputs' scale (e.g. the bound u_max).
    """

    y_centre: np.ndarray
    y_scale: np.ndarray
    u_scale: np.ndarray

    def __post_init__(self):
        owner = "SignalScales"
        arrays = {}
        for name in ("y_centre", "y_scale", "u_scale"):
            value = getattr(self, name)
            a = np.atleast_1d(np.asarray(value, dtype=float))
            if a.ndim != 1 or not np.all(np.isfinite(a)):
                raise parameter_error(
                    name, owner, "be a finite vector of shape (s,)", value
                )
            if name != "y_centre" and not np.all(a > 0):
                raise parameter_error(name, owner, "be > 0 in every channel", value)
            a.flags.writeable = False
            arrays[name] = a
        if len({a.shape for a in arrays.values()}) != 1:
            raise parameter_error(
                "u_scale",
                owner,
                f"have the shape {arrays['y_centre'].shape} of y_centre and y_scale",
                value,
            )
        for name, a in arrays.items():
            object.__setattr__(self, name, a)

    @property
    def s(self) -> int:
        """Number of outputs and inputs."""
        return self.y_scale.shape[0]

    def to_dict(self) -> dict:
        """Plain-dict form (lists), for config.json."""
        return {
            "y_centre": self.y_centre.tolist(),
            "y_scale": self.y_scale.tolist(),
            "u_scale": self.u_scale.tolist(),
        }

    def __eq__(self, other):
        if not isinstance(other, SignalScales):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self):
        return hash(tuple(map(tuple, self.to_dict().values())))

    def __repr__(self) -> str:
        d = {k: np.round(v, 6).tolist() for k, v in self.to_dict().items()}
        return f"SignalScales({', '.join(f'{k}={v}' for k, v in d.items())})"


@dataclass(frozen=True, eq=False)
class ScaledApproximator:
    """An approximator on normalised signals, in the plant's units outside.

    Parameters
    ----------
    inner : approximator
        Any object with the approximator protocol (``n_weights``,
        ``regressor``, ``evaluate``, ``evaluate_spread``, ``jacobians``,
        ``summary``), e.g. the paper's MLPs; it sees x~ and gives f~_n, G~_n.
    scales : SignalScales
        For the inner approximator's s.
    """

    inner: object
    scales: SignalScales

    def __post_init__(self):
        owner = "ScaledApproximator"
        if not isinstance(self.scales, SignalScales):
            raise parameter_error(
                "scales", owner, "be a SignalScales", self.scales, TypeError
            )
        if self.scales.s != self.inner.regressor.s:
            raise parameter_error(
                "scales",
                owner,
                f"have s = {self.inner.regressor.s} channels",
                self.scales,
            )
        reg, sc = self.inner.regressor, self.scales
        # x = [y_{k-n+1} ... y_k, u_{k-p} ... u_{k-1}] (RegressorLayout)
        centre = np.concatenate([np.tile(sc.y_centre, reg.n), np.zeros(reg.s * reg.p)])
        spread = np.concatenate(
            [np.tile(sc.y_scale, reg.n), np.tile(sc.u_scale, reg.p)]
        )
        object.__setattr__(self, "_x_centre", centre)
        object.__setattr__(self, "_x_scale", spread)
        # G~ = S_y G~_n S_u^-1, elementwise
        object.__setattr__(self, "_g_scale", sc.y_scale[:, None] / sc.u_scale[None, :])

    @property
    def regressor(self):
        """The inner approximator's regressor layout."""
        return self.inner.regressor

    @property
    def s(self) -> int:
        """Number of outputs and inputs."""
        return self.inner.regressor.s

    @property
    def n_weights(self) -> int:
        """N, the inner approximator's weights."""
        return self.inner.n_weights

    @property
    def prior_variance(self):
        """The inner approximator's relative prior variances (or None)."""
        return getattr(self.inner, "prior_variance", None)

    def summary(self) -> str:
        """One line for printing.

        Returns
        -------
        str
        """
        return f"{self.inner.summary()}, on normalised signals"

    def normalise(self, x: np.ndarray) -> np.ndarray:
        """x~ = (x - c_x) / s_x, the regressor the inner model sees.

        Parameters
        ----------
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        ndarray, shape (..., s (n + p))
        """
        return (np.asarray(x, dtype=float) - self._x_centre) / self._x_scale

    def evaluate(self, z: np.ndarray, x: np.ndarray):
        """f~ = c_y + S_y f~_n(x~) and G~ = S_y G~_n(x~) S_u^-1.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        f : ndarray, shape (..., s)
        G : ndarray, shape (..., s, s)
        """
        f, G = self.inner.evaluate(z, self.normalise(x))
        return self.scales.y_centre + self.scales.y_scale * f, G * self._g_scale

    def evaluate_spread(self, z, D, x, scale=1.0, *, upper=False):
        """f~ and G~ at z and at z +- scale D_i (the inner model's spread, mapped).

        Parameters
        ----------
        z : ndarray, shape (..., N)
        D : ndarray, shape (..., M, N)
        x : ndarray, shape (..., s (n + p))
        scale : float
        upper : bool
            D is upper triangular with M = N.

        Returns
        -------
        F : ndarray, shape (..., 2M + 1, s)
        G : ndarray, shape (..., 2M + 1, s, s)
        """
        F, G = self.inner.evaluate_spread(z, D, self.normalise(x), scale, upper=upper)
        F = F * self.scales.y_scale
        F += self.scales.y_centre
        return F, G * self._g_scale

    def jacobians(self, z: np.ndarray, x: np.ndarray):
        """f~, G~ and their Jacobians with respect to z, in the plant's units.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        x : ndarray, shape (..., s (n + p))

        Returns
        -------
        f : ndarray, shape (..., s)
        G : ndarray, shape (..., s, s)
        A : ndarray, shape (..., s, N)
        C : ndarray, shape (..., s, s, N)
        """
        f, G, A, C = self.inner.jacobians(z, self.normalise(x))
        ys = self.scales.y_scale
        return (
            self.scales.y_centre + ys * f,
            G * self._g_scale,
            A * ys[:, None],
            C * self._g_scale[..., None],
        )
