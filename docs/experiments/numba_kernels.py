"""Would compiled kernels buy the speed targets of issue 15 with the same bits?

Two numba kernels for the hot spots that a fused loop can take over without
changing a bit, each with an explicit fused multiply-add (LLVM's
``llvm.fma.f64``) so that every entry is the same chain OpenBLAS's gemm
computes (acc = a_0 b_0, then acc = fma(a_k, b_k, acc) for k = 1, 2, ...):

* the covariance update P - (K C)(K C)' + Q_rho of ``predictive_update``
  (UKF and EKF), one pass instead of gemm, a subtraction and the diagonal;
* the deviation outputs of the sigma-point layers in
  ``NetworkLayout.evaluate_spread`` (out[1 + i] += c (w_dev,i phi_i+),
  out[m + 1 + i] -= c (w_dev,i phi_i-)): one loop instead of a copy into
  ``phi_pm``, 65 tiny gemm calls a trial and two in-place updates.

The script takes the arrays of real 50-trial steps of the paper preset,
checks the kernels against the numpy forms entry by entry, then against
numpy on other sizes (where numpy hands the product to another BLAS kernel
the chains differ), and times both. numba is not a dependency of the
package; run it where numba is installed (``pip install numba``):

    python docs/experiments/numba_kernels.py

What it printed on the 2-core development machine is in
docs/performance.md ("The targets, and what they would take").
"""

from __future__ import annotations

import statistics
import time
import timeit
from functools import partial

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from threadpoolctl import threadpool_limits

import dualadapt as da
from dualadapt import study
from dualadapt.estimation import extended, predictive, unscented
from dualadapt.model import networks


@intrinsic
def fma(typingctx, a, b, c):
    """round(a b + c) with one rounding (LLVM's fma intrinsic)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fnty = ir.FunctionType(d, [d, d, d])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@njit(boundscheck=False, error_model="numpy")
def covariance_update(P, KC, q, out):
    """out = P - KC KC' with q added to the diagonal; KC (B, n, s)."""
    B, n, s = KC.shape
    c = np.empty((s, n))
    acc = np.empty(n)
    for b in range(B):
        for k in range(s):
            for j in range(n):
                c[k, j] = KC[b, j, k]
        Pf, of = P[b].ravel(), out[b].ravel()
        for i in range(n):
            a = KC[b, i, 0]
            for j in range(n):  # one vector loop per k: the chain over k per entry
                acc[j] = a * c[0, j]
            for k in range(1, s):
                a = KC[b, i, k]
                for j in range(n):
                    acc[j] = fma(a, c[k, j], acc[j])
            base = i * n
            for j in range(n):
                of[base + j] = Pf[base + j] - acc[j]
            of[base + i] += q[i]
    return out


@njit(boundscheck=False, error_model="numpy")
def deviation_outputs(out, out_dev, phi, scale):
    """out[:, 1 + i] += scale w_i phi_{1+i}; out[:, m+1+i] -= scale w_i phi_{m+1+i}."""
    B, m, n_out, L = out_dev.shape
    for b in range(B):
        for i in range(m):
            plus, minus = phi[b, 1 + i], phi[b, m + 1 + i]
            for o in range(n_out):
                w = out_dev[b, i, o]
                dp, dm = w[0] * plus[0], w[0] * minus[0]
                for h in range(1, L):
                    dp = fma(w[h], plus[h], dp)
                    dm = fma(w[h], minus[h], dm)
                out[b, 1 + i, o] += dp * scale
                out[b, m + 1 + i, o] -= dm * scale
    return out


def numpy_covariance_update(P, KC, q):
    """The numpy form of ``predictive_update``."""
    out = KC @ np.ascontiguousarray(KC.swapaxes(-1, -2))
    np.subtract(P, out, out=out)
    n = q.shape[0]
    out.reshape(*out.shape[:-2], n * n)[..., :: n + 1] += q
    return out


def numpy_deviation_outputs(out, out_dev, phi, scale):
    """The numpy form of the end of ``evaluate_spread``'s layer."""
    m = out_dev.shape[-3]
    phi_pm = np.empty((*phi.shape[:-2], m, phi.shape[-1], 2))
    phi_pm[..., 0] = phi[..., 1 : m + 1, :]
    phi_pm[..., 1] = phi[..., m + 1 :, :]
    dev = out_dev @ phi_pm
    dev *= scale
    out[..., 1 : m + 1, :] += dev[..., 0]
    out[..., m + 1 :, :] -= dev[..., 1]
    return out


def recorded_steps(trials: int = 50, steps: int = 30):
    """Inputs of the two hot spots in real steps of UKF-Dual and EKF-Cautious."""
    updates, layers = [], []
    update, spread = (
        predictive.predictive_update,
        networks.NetworkLayout.evaluate_spread,
    )

    def spy_update(z, P, Pzy, Pyy, y, y_hat, Q_rho):
        if len(updates) < steps:
            g = predictive.kalman_gain(Pzy, Pyy, y, y_hat)
            updates.append((P.copy(), np.ascontiguousarray(g.K @ g.C), Q_rho.copy()))
        return update(z, P, Pzy, Pyy, y, y_hat, Q_rho)

    def spy_spread(self, z, D, x, scale=1.0, *, upper=False):
        if len(layers) < steps:
            layers.append((self, z.copy(), D.copy(), x.copy(), scale))
        return spread(self, z, D, x, scale, upper=upper)

    unscented.predictive_update = extended.predictive_update = spy_update
    networks.NetworkLayout.evaluate_spread = spy_spread
    try:
        study.run_unit("UKF-Dual", da.PAPER, 0, range(trials))
        study.run_unit("EKF-Cautious", da.PAPER, 0, range(trials))
    finally:
        unscented.predictive_update = extended.predictive_update = update
        networks.NetworkLayout.evaluate_spread = spread
    return updates, layers


def layer_inputs(layout, z, D, x, scale):
    """(out, out_dev, phi, scale) of the f~ and G~ layers, as the layer forms them."""
    s, lf, lg, la = layout.s, layout.hidden_f, layout.hidden_g, layout.n_inputs
    i0, i1 = s * lf, s * lf + lf * la
    i2 = i1 + s * s * lg
    batch = D.shape[:-2]
    w, a, v, b = layout.split(z)
    v = v.reshape(*v.shape[:-3], s * s, lg)
    xt = layout.augment(x)[..., :, None]
    nq = layout.n_q
    parts = [
        (w, a, D[..., :nq, :i0], D[..., :nq, i0:i1], s, lf),
        (v, b, D[..., i1:i2], D[..., i2:], s * s, lg),
    ]
    for out_w, hid, out_dev, hid_dev, n_out, n_hid in parts:
        m = hid_dev.shape[-2]
        pre0 = (hid @ xt)[..., None, :, 0]
        flat = np.ascontiguousarray(hid_dev).reshape(*batch, m * n_hid, la)
        pre_dev = scale * (flat @ xt).reshape(*batch, m, n_hid)
        half = np.empty((*batch, 2 * m + 1, n_hid))
        networks._centre_plus_minus(half, pre0, pre_dev)
        half *= 0.5
        phi = networks._sigmoid_inplace(half)
        out = phi @ out_w.swapaxes(-1, -2)
        yield out, out_dev.reshape(*batch, m, n_out, n_hid), phi, scale


def compare(numpy_form, kernel, make_args, trials):
    """Entries that differ, and both forms' us per trial (fastest of 5 x 20)."""
    want, got = numpy_form(*make_args()), kernel(*make_args())
    times = []
    for fn in (numpy_form, kernel):
        args = make_args()
        t = min(timeit.repeat(partial(fn, *args), number=20, repeat=5))
        times.append(t / 20 / trials * 1e6)
    return np.count_nonzero(got != want), want.size, times


def report(label, results):
    """One line: differing entries over all steps, median times."""
    bad = sum(r[0] for r in results)
    total = sum(r[1] for r in results)
    t_np = statistics.median(r[2][0] for r in results)
    t_nb = statistics.median(r[2][1] for r in results)
    print(
        f"{label}: {bad} of {total} entries differ; "
        f"numpy {t_np:.2f} us/trial, kernel {t_nb:.2f} us/trial"
    )


def covariance_args(P, KC, q):
    return lambda: (P, KC, q)


def covariance_kernel(P, KC, q):
    return covariance_update(P, KC, q, np.empty_like(P))


def layer_args(out, out_dev, phi, scale):
    return lambda: (out.copy(), out_dev, phi, scale)


def both_layers(layer):
    """:func:`compare` for the f~ and the G~ layer of one step, summed."""
    parts = [
        compare(numpy_deviation_outputs, deviation_outputs, layer_args(*a), 50)
        for a in layer_inputs(*layer)
    ]
    return (
        sum(p[0] for p in parts),
        sum(p[1] for p in parts),
        [sum(p[2][k] for p in parts) for k in range(2)],
    )


def main() -> None:
    with threadpool_limits(1):
        t0 = time.perf_counter()
        covariance_kernel(np.zeros((1, 2, 2)), np.zeros((1, 2, 1)), np.zeros(2))
        deviation_outputs(
            np.zeros((1, 3, 1)), np.zeros((1, 1, 1, 1)), np.zeros((1, 3, 1)), 1.0
        )
        compile_s = time.perf_counter() - t0
        print(f"first-call JIT compile of the two kernels: {compile_s:.2f} s")
        updates, layers = recorded_steps()
        report(
            "covariance update, paper preset",
            [
                compare(
                    numpy_covariance_update, covariance_kernel, covariance_args(*u), 50
                )
                for u in updates
            ],
        )
        report(
            "layer deviation outputs (f~ and G~ together, with a copy of out)",
            [both_layers(layer) for layer in layers],
        )
        rng = np.random.default_rng(5)
        print("other sizes, entries that differ from numpy:")
        for n_w, s in [(33, 1), (65, 2), (87, 3), (130, 6)]:
            P = rng.standard_normal((3, n_w, n_w))
            KC, q = rng.standard_normal((3, n_w, s)), rng.random(n_w)
            diff = np.count_nonzero(
                covariance_kernel(P, KC, q) != numpy_covariance_update(P, KC, q)
            )
            print(f"  covariance update N = {n_w}, s = {s}: {diff} of {P.size}")
        for n_out, L in [(1, 5), (2, 5), (4, 6), (4, 13), (4, 40), (9, 100)]:
            m = 17
            out = rng.standard_normal((3, 2 * m + 1, n_out))
            od = rng.standard_normal((3, m, n_out, L))
            phi = rng.random((3, 2 * m + 1, L))
            diff = np.count_nonzero(
                deviation_outputs(out.copy(), od, phi, 1.7)
                != numpy_deviation_outputs(out.copy(), od, phi, 1.7)
            )
            print(f"  deviation outputs n_out = {n_out}, L = {L}: {diff} of {out.size}")


if __name__ == "__main__":
    main()
