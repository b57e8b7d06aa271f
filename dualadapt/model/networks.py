"""The two one-hidden-layer sigmoid MLPs f~ (2) and G~ (3).

All weights and hidden-neuron parameters live in one vector z = [q; r]
ordered exactly as Definition 3::

    q = [w_1' ... w_s'  s_1' ... s_Lf']'             (f~ network)
    r = [v_11' ... v_1s' ... v_s1' ... v_ss'  t_1' ... t_LG']'   (G~ network)

so N = L_f (s + L_a) + L_G (s^2 + L_a), L_a = s (n + p) + 1. Every function
takes a *batch* of weight vectors with leading dimensions (the 2N + 1 sigma
points, and many Monte Carlo trials), so the single-trial filter and the
batched simulation share one implementation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._validation import check_positive_int
from .affine import RegressorLayout

__all__ = ["NetworkLayout", "sigmoid"]


def sigmoid(a: np.ndarray) -> np.ndarray:
    """The logistic 1 / (1 + exp(-a)) of Definition 2, as 0.5 + 0.5 tanh(a/2).

    The tanh form is the same function, cannot overflow, and is faster
    than ``scipy.special.expit`` on small arrays.

    Parameters
    ----------
    a : array_like, shape (...)
        Pre-activations, such as s_i' x~; at least one-dimensional (the
        result is computed in place in a new array). Not modified.

    Returns
    -------
    ndarray, shape (...)
        sigma(a), element-wise, in [0, 1].
    """
    return _sigmoid_inplace(np.multiply(a, 0.5))


def _sigmoid_inplace(t: np.ndarray) -> np.ndarray:
    """sigma(2 t) computed in t's own memory: 0.5 + 0.5 tanh(t)."""
    np.tanh(t, out=t)
    t *= 0.5
    t += 0.5
    return t


def _centre_plus_minus(half, centre, dev):
    """Fill ``half`` with the rows [centre; centre + dev; centre - dev].

    ``half`` has shape (..., 2m + 1, L), ``centre`` (..., 1, L) and ``dev``
    (..., m, L). numpy runs the broadcast form's inner loop over the short
    last axis L (5 or 6 hidden units); for a batch of trials, each trial's
    m L elements are one line against ``centre`` repeated m times, twice as
    fast. The same additions either way, so the same bits.
    """
    m, n = dev.shape[-2:]
    batch = half.shape[:-2]
    half[..., :1, :] = centre
    if centre.shape[:-2] != batch or dev.shape[:-2] != batch or math.prod(batch) <= 1:
        np.add(centre, dev, out=half[..., 1 : m + 1, :])
        np.subtract(centre, dev, out=half[..., m + 1 :, :])
        return
    lines = half.reshape(*batch, (2 * m + 1) * n)  # a view: half is C-contiguous
    centre = centre.repeat(m, axis=-2).reshape(*batch, m * n)
    dev = dev.reshape(*batch, m * n)
    np.add(centre, dev, out=lines[..., n : (m + 1) * n])
    np.subtract(centre, dev, out=lines[..., (m + 1) * n :])


@dataclass(frozen=True)
class NetworkLayout:
    """Sizes and weight-vector layout (Definition 3) of the two MLPs.

    Parameters
    ----------
    s, n, p : int
        System sizes of (1): s outputs, n past outputs and p past inputs in
        the regressor x.
    hidden_f : int
        L_f, hidden sigmoid units of the f~ network (2).
    hidden_g : int
        L_G, hidden sigmoid units of the G~ network (3).

    Examples
    --------
    >>> import dualadapt as da
    >>> da.NetworkLayout(s=2, n=1, p=0, hidden_f=6, hidden_g=5).n_weights
    65
    """

    s: int
    n: int
    p: int
    hidden_f: int = 6
    hidden_g: int = 5

    def __post_init__(self):
        check_positive_int(self.hidden_f, "hidden_f", "NetworkLayout")
        check_positive_int(self.hidden_g, "hidden_g", "NetworkLayout")
        RegressorLayout(self.s, self.n, self.p)  # validates s, n, p

    @cached_property
    def regressor(self) -> RegressorLayout:
        """Layout of the regressor x (built once: the live step reads it)."""
        return RegressorLayout(self.s, self.n, self.p)

    @property
    def n_inputs(self) -> int:
        """L_a, the length of the bias-augmented regressor x~ = [x; 1]."""
        return self.s * (self.n + self.p) + 1

    @property
    def n_q(self) -> int:
        """Length L_f (s + L_a) of q, the f~ part of z."""
        return self.hidden_f * (self.s + self.n_inputs)

    @property
    def n_r(self) -> int:
        """Length L_G (s^2 + L_a) of r, the G~ part of z."""
        return self.hidden_g * (self.s**2 + self.n_inputs)

    @property
    def n_weights(self) -> int:
        """N, the length of z (Definition 3)."""
        return self.n_q + self.n_r

    def summary(self) -> str:
        """One line for printing: the hidden units and N.

        Returns
        -------
        str
        """
        return f"L_f = {self.hidden_f}, L_G = {self.hidden_g}, N = {self.n_weights}"

    def split(self, z: np.ndarray):
        """Views of z as the network matrices of Definitions 1-3.

        Parameters
        ----------
        z : ndarray, shape (..., N)

        Returns
        -------
        w : ndarray, shape (..., s, L_f)
            Row i is w_i, output weights of f~_i.
        a : ndarray, shape (..., L_f, L_a)
            Row j is s_j, hidden parameters of phi_f(j).
        v : ndarray, shape (..., s, s, L_G)
            Entry [i, j] is v_{i,j}, output weights of G~_{ij}.
        b : ndarray, shape (..., L_G, L_a)
            Row j is t_j, hidden parameters of phi_G(j).
        """
        s, lf, lg, la = self.s, self.hidden_f, self.hidden_g, self.n_inputs
        batch = z.shape[:-1]
        i0 = s * lf
        i1 = i0 + lf * la
        i2 = i1 + s * s * lg
        w = z[..., :i0].reshape(*batch, s, lf)
        a = z[..., i0:i1].reshape(*batch, lf, la)
        v = z[..., i1:i2].reshape(*batch, s, s, lg)
        b = z[..., i2:].reshape(*batch, lg, la)
        return w, a, v, b

    def augment(self, x: np.ndarray) -> np.ndarray:
        """x~ = [x; 1] of Definition 2, shape (..., L_a).

        Parameters
        ----------
        x : array_like, shape (..., s (n + p))
            Regressor x.
        """
        x = np.asarray(x, dtype=float)
        xt = np.empty((*x.shape[:-1], x.shape[-1] + 1))
        xt[..., :-1] = x
        xt[..., -1] = 1.0
        return xt

    def hidden(self, z: np.ndarray, x: np.ndarray):
        """Hidden-layer activations phi_f and phi_G (Definition 2).

        Parameters
        ----------
        z : ndarray, shape (..., N)
        x : ndarray, shape (..., s (n + p))
            Regressor, broadcast against the batch dimensions of ``z``.

        Returns
        -------
        phi_f : ndarray, shape (..., L_f)
        phi_g : ndarray, shape (..., L_G)
        """
        _, a, _, b = self.split(z)
        xt = self.augment(x)[..., :, None]
        phi_f = sigmoid((a @ xt)[..., 0])  # phi_f(i) = 1 / (1 + exp(-s_i' x~))
        phi_g = sigmoid((b @ xt)[..., 0])  # phi_G(i) = 1 / (1 + exp(-t_i' x~))
        return phi_f, phi_g

    def evaluate(self, z: np.ndarray, x: np.ndarray):
        """Network outputs f~ (2) and G~ (3).

        Parameters
        ----------
        z : ndarray, shape (..., N)
            Weight vectors, e.g. the (2N + 1, N) sigma points of one trial.
        x : ndarray, shape (..., s (n + p))
            Regressor x_{k-1}, broadcast against the batch dimensions of
            ``z`` (pass ``x[..., None, :]`` for a batch of sigma points).

        Returns
        -------
        f : ndarray, shape (..., s)
            f~ of (2): f~_i = phi_f' w_i.
        G : ndarray, shape (..., s, s)
            G~ of (3): G~_ij = phi_G' v_{i,j}.
        """
        return self._forward(z, x)[:2]

    def evaluate_spread(
        self, z: np.ndarray, D: np.ndarray, x: np.ndarray, scale=1.0, *, upper=False
    ):
        """f~ and G~ at z and at z +- scale D_i for every row D_i of D.

        This is :meth:`evaluate` at the 2M + 1 points [z; z + scale D; z -
        scale D] (the sigma points of Section III-A when D is the transposed
        Cholesky factor and scale = gamma), computed without forming them:
        the hidden pre-activations are linear in the weights, so only the
        M deviations of the pre-activations and output weights are
        evaluated. That reads D once instead of writing and reading a
        (2M + 1, N) array, which is most of the cost of a UKF step.

        Parameters
        ----------
        z : ndarray, shape (..., N)
        D : ndarray, shape (..., M, N)
        x : ndarray, shape (..., s (n + p))
            Regressor, broadcast against the batch dimensions of ``z``.
        scale : float
        upper : bool
            Declare D upper triangular with M = N (D[i, j] = 0 for j < i), as
            the transposed Cholesky factor is. Rows i >= len(q) then leave
            f~ exactly unchanged, and only the others are evaluated for it.

        Returns
        -------
        F : ndarray, shape (..., 2M + 1, s)
        G : ndarray, shape (..., 2M + 1, s, s)
            Point 0 is z, points 1..M are z + scale D_i, points M+1..2M are
            z - scale D_i.
        """
        s, lf, lg, la = self.s, self.hidden_f, self.hidden_g, self.n_inputs
        xt = self.augment(x)[..., :, None]  # (..., L_a, 1)
        batch = D.shape[:-2]
        i0, i1 = s * lf, s * lf + lf * la
        i2 = i1 + s * s * lg

        def layer(out_w, hid, out_dev, hid_dev, n_out, n_hid):
            m = hid_dev.shape[-2]
            # pre-activations at z + c D_i are hid' x~ + c hid_dev,i' x~,
            # one matmul for all rows (Definition 2), written straight into
            # the (2M + 1)-row buffer the sigmoid then works in
            pre0 = (hid @ xt)[..., None, :, 0]  # (..., 1, L)
            hid_dev = np.ascontiguousarray(hid_dev).reshape(*batch, m * n_hid, la)
            pre_dev = scale * (hid_dev @ xt).reshape(*batch, m, n_hid)
            points = pre_dev.shape[:-2]  # the batch of points, as broadcast
            if pre0.shape[:-2] != points:
                points = np.broadcast_shapes(pre0.shape[:-2], points)
            half = np.empty((*points, 2 * m + 1, n_hid))
            _centre_plus_minus(half, pre0, pre_dev)
            half *= 0.5
            phi = _sigmoid_inplace(half)  # sigmoid of Definition 2
            # outputs (2), (3) at z + c D_i: (w + c w_dev,i) phi_i
            out = phi @ out_w.swapaxes(-1, -2)  # (..., 2M + 1, n_out)
            # phi_pm[..., i, :, 0] = phi at z + c D_i, [..., 1] at z - c D_i
            phi_pm = np.empty((*points, m, n_hid, 2))
            phi_pm[..., 0] = phi[..., 1 : m + 1, :]
            phi_pm[..., 1] = phi[..., m + 1 :, :]
            out_dev = out_dev.reshape(*batch, m, n_out, n_hid)
            dev = out_dev @ phi_pm  # (..., M, n_out, 2)
            dev *= scale
            out[..., 1 : m + 1, :] += dev[..., 0]
            out[..., m + 1 :, :] -= dev[..., 1]
            return out

        w, a, v, b = self.split(z)
        if upper:
            # rows n_q.. of an upper-triangular D are zero in q: f~ stays f~(z)
            nq, m = self.n_q, D.shape[-2]
            Fq = layer(w, a, D[..., :nq, :i0], D[..., :nq, i0:i1], s, lf)
            F = np.empty((*Fq.shape[:-2], 2 * m + 1, s))
            F[..., : nq + 1, :] = Fq[..., : nq + 1, :]
            F[..., nq + 1 : m + 1, :] = Fq[..., :1, :]
            F[..., m + 1 : m + 1 + nq, :] = Fq[..., nq + 1 :, :]
            F[..., m + 1 + nq :, :] = Fq[..., :1, :]
        else:
            F = layer(w, a, D[..., :i0], D[..., i0:i1], s, lf)
        v = v.reshape(*v.shape[:-3], s * s, lg)
        G = layer(v, b, D[..., i1:i2], D[..., i2:], s * s, lg)
        return F, G.reshape(*G.shape[:-1], s, s)

    def _forward(self, z, x):
        """f~ (2), G~ (3) and the intermediate terms the Jacobians reuse."""
        w, _, v, _ = self.split(z)
        phi_f, phi_g = self.hidden(z, x)
        s, lg = self.s, self.hidden_g
        f = (w @ phi_f[..., :, None])[..., 0]  # (2): f~_i = phi_f' w_i
        v_flat = v.reshape(*v.shape[:-3], s * s, lg)
        G = (v_flat @ phi_g[..., :, None])[..., 0]  # (3): G~_ij = phi_G' v_ij
        return f, G.reshape(*G.shape[:-1], s, s), w, v_flat, phi_f, phi_g

    def jacobians(self, z: np.ndarray, x: np.ndarray):
        """f~, G~ and their analytic Jacobians with respect to z (for the EKF).

        Parameters
        ----------
        z : ndarray, shape (..., N)
        x : ndarray, shape (..., s (n + p))
            Broadcast against the batch dimensions of ``z``.

        Returns
        -------
        f : ndarray, shape (..., s)
        G : ndarray, shape (..., s, s)
        A : ndarray, shape (..., s, N)
            df~/dz; zero in the r columns.
        C : ndarray, shape (..., s, s, N)
            dG~/dz; ``C[..., :, j, :]`` is C_j = dG~_{:, j}/dz, zero in the
            q columns.
        """
        f, G, w, v_flat, phi_f, phi_g = self._forward(z, x)
        s, lf, lg = self.s, self.hidden_f, self.hidden_g
        xt = self.augment(x)
        batch = G.shape[:-2]
        N, nq = self.n_weights, self.n_q
        A = np.zeros((*batch, s, N))
        C = np.zeros((*batch, s * s, N))
        # d f~_i / d w_i = phi_f; d f~_i / d s_j = w_ij phi_j (1 - phi_j) x~
        eye_s = np.eye(s)
        A[..., : s * lf] = (eye_s[:, :, None] * phi_f[..., None, None, :]).reshape(
            *batch, s, s * lf
        )
        slope_f = w * (phi_f * (1.0 - phi_f))[..., None, :]  # (..., s, L_f)
        A[..., s * lf : nq] = (
            slope_f[..., :, :, None] * xt[..., None, None, :]
        ).reshape(*batch, s, lf * self.n_inputs)
        # d G~_il / d v_il = phi_G; d G~_il / d t_j = v_il,j psi_j (1 - psi_j) x~
        eye_ss = np.eye(s * s)
        C[..., nq : nq + s * s * lg] = (
            eye_ss[:, :, None] * phi_g[..., None, None, :]
        ).reshape(*batch, s * s, s * s * lg)
        slope_g = v_flat * (phi_g * (1.0 - phi_g))[..., None, :]  # (..., s*s, L_G)
        C[..., nq + s * s * lg :] = (
            slope_g[..., :, :, None] * xt[..., None, None, :]
        ).reshape(*batch, s * s, lg * self.n_inputs)
        return f, G, A, C.reshape(*batch, s, s, N)
