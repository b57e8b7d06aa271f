import numpy as np
import pytest

import dualadapt as da


def explicit_networks(layout, z, x):
    """f~ (2) and G~ (3) neuron by neuron, reading z in Definition 3 order."""
    s, lf, lg = layout.s, layout.hidden_f, layout.hidden_g
    xt = list(x) + [1.0]
    la = len(xt)
    pos = 0

    def take(m):
        nonlocal pos
        out = z[pos : pos + m]
        pos += m
        return out

    w = [take(lf) for _ in range(s)]
    a = [take(la) for _ in range(lf)]
    v = [[take(lg) for _ in range(s)] for _ in range(s)]
    b = [take(la) for _ in range(lg)]
    assert pos == len(z)
    phi_f = [
        1.0 / (1.0 + np.exp(-sum(a[j][m] * xt[m] for m in range(la))))
        for j in range(lf)
    ]
    phi_g = [
        1.0 / (1.0 + np.exp(-sum(b[j][m] * xt[m] for m in range(la))))
        for j in range(lg)
    ]
    f = np.array([sum(phi_f[j] * w[i][j] for j in range(lf)) for i in range(s)])
    G = np.array(
        [
            [sum(phi_g[j] * v[i][k][j] for j in range(lg)) for k in range(s)]
            for i in range(s)
        ]
    )
    return f, G


def test_paper_preset_has_65_weights():
    layout = da.NetworkLayout(2, 1, 0, 6, 5)
    assert layout.n_inputs == 3
    assert layout.n_weights == 65
    assert da.DualIDCController(2, 1, 0).layout.n_weights == 65


@pytest.mark.parametrize(
    "s,n,p,lf,lg", [(2, 1, 0, 6, 5), (1, 1, 0, 3, 2), (2, 2, 1, 4, 3), (3, 2, 2, 2, 2)]
)
def test_networks_match_per_neuron_loop(rng, s, n, p, lf, lg):
    layout = da.NetworkLayout(s, n, p, lf, lg)
    assert layout.n_weights == lf * (s + layout.n_inputs) + lg * (
        s * s + layout.n_inputs
    )
    Z = rng.normal(size=(4, layout.n_weights))
    x = rng.normal(size=layout.regressor.dim)
    f, G = layout.evaluate(Z, x[None, :])
    assert f.shape == (4, s) and G.shape == (4, s, s)
    for i in range(4):
        f_ref, G_ref = explicit_networks(layout, Z[i], x)
        np.testing.assert_allclose(f[i], f_ref, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(G[i], G_ref, rtol=1e-12, atol=1e-14)


def test_batched_regressors_broadcast(rng):
    layout = da.NetworkLayout(2, 1, 0)
    Z = rng.normal(size=(3, 5, layout.n_weights))
    x = rng.normal(size=(3, 2))
    f, G = layout.evaluate(Z, x[:, None, :])
    for b in range(3):
        f1, G1 = layout.evaluate(Z[b], x[b][None, :])
        np.testing.assert_allclose(f[b], f1, rtol=1e-14)
        np.testing.assert_allclose(G[b], G1, rtol=1e-14)


def test_regressor_shift_keeps_oldest_first():
    reg = da.RegressorLayout(2, 2, 1)
    x = np.array([1.0, 2, 3, 4, 5, 6])  # y_{k-2}, y_{k-1}, u_{k-2}
    out = reg.shift(x, np.array([7.0, 8]), np.array([9.0, 10]))
    np.testing.assert_array_equal(out, [3, 4, 7, 8, 9, 10])
    np.testing.assert_array_equal(reg.latest_output(out), [7, 8])


def test_bad_sizes_raise():
    with pytest.raises(ValueError, match="'p' parameter"):
        da.NetworkLayout(2, 1, 2)
    with pytest.raises(TypeError, match="'hidden_f' parameter"):
        da.NetworkLayout(2, 1, 0, hidden_f=2.5)
    with pytest.raises(ValueError, match="'s' parameter"):
        da.NetworkLayout(0, 1, 0)


@pytest.mark.parametrize(
    "s,n,p,lf,lg", [(2, 1, 0, 6, 5), (1, 1, 0, 3, 2), (2, 2, 1, 4, 3)]
)
def test_jacobians_match_central_differences(rng, s, n, p, lf, lg):
    layout = da.NetworkLayout(s, n, p, lf, lg)
    N = layout.n_weights
    z, x = rng.normal(size=N), rng.normal(size=layout.regressor.dim)
    f, G, A, C = layout.jacobians(z, x)
    f0, G0 = layout.evaluate(z, x)
    np.testing.assert_array_equal(f, f0)
    np.testing.assert_array_equal(G, G0)
    h = 1e-6
    A_fd, C_fd = np.empty_like(A), np.empty_like(C)
    for i in range(N):
        dz = np.zeros(N)
        dz[i] = h
        fp, Gp = layout.evaluate(z + dz, x)
        fm, Gm = layout.evaluate(z - dz, x)
        A_fd[:, i], C_fd[:, :, i] = (fp - fm) / (2 * h), (Gp - Gm) / (2 * h)
    assert np.abs(A - A_fd).max() / np.abs(A).max() < 1e-6
    assert np.abs(C - C_fd).max() / np.abs(C).max() < 1e-6
    # block structure of Definition 3: f~ ignores r, G~ ignores q
    assert not A[:, layout.n_q :].any() and not C[..., : layout.n_q].any()


def test_jacobians_are_batched(rng):
    layout = da.NetworkLayout(2, 1, 0)
    Z, x = rng.normal(size=(3, layout.n_weights)), rng.normal(size=(3, 2))
    out = layout.jacobians(Z, x)
    for b in range(3):
        for batched, single in zip(out, layout.jacobians(Z[b], x[b]), strict=True):
            np.testing.assert_allclose(batched[b], single, rtol=1e-14)


def test_spread_evaluation_equals_explicit_sigma_points(rng):
    layout = da.NetworkLayout(2, 2, 1, 4, 3)
    N = layout.n_weights
    w = da.UTWeights.create(N)
    z = rng.uniform(-0.5, 0.5, (3, N))
    B = rng.normal(size=(3, N, N))
    P = B @ np.swapaxes(B, 1, 2) / N + 0.1 * np.eye(N)
    x = rng.normal(size=(3, layout.regressor.dim))
    Z, L = da.sigma_points(z, P, w)
    F, G = layout.evaluate(Z, x[:, None, :])
    F2, G2 = layout.evaluate_spread(z, np.swapaxes(L, 1, 2), x, scale=w.gamma)
    np.testing.assert_allclose(F2, F, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(G2, G, rtol=1e-12, atol=1e-13)


def test_spread_evaluation_of_upper_triangular_rows(rng):
    """upper=True skips f~ for rows without q entries and changes nothing."""
    layout = da.NetworkLayout(2, 1, 0)
    N = layout.n_weights
    z, x = rng.uniform(-0.5, 0.5, (4, N)), rng.normal(size=(4, 2))
    U = np.triu(rng.normal(size=(4, N, N)))
    F, G = layout.evaluate_spread(z, U, x, scale=0.01)
    F2, G2 = layout.evaluate_spread(z, U, x, scale=0.01, upper=True)
    # the same sums over fewer rows: equal bits under most BLAS kernels, one
    # ulp apart in ~1% of the elements under OpenBLAS's Nehalem kernels
    # (products of another shape block differently)
    eps = np.finfo(float).eps
    np.testing.assert_allclose(F2, F, rtol=0, atol=4 * eps * np.abs(F).max())
    np.testing.assert_allclose(G2, G, rtol=0, atol=4 * eps * np.abs(G).max())
    Zp = z[:, None, :] + 0.01 * U
    Fp, _ = layout.evaluate(Zp, x[:, None, :])
    np.testing.assert_allclose(F2[:, 1 : N + 1], Fp, rtol=1e-12, atol=1e-14)
