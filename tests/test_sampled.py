"""sampled_system: continuous python-control plants under a zero-order hold."""

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dualadapt as da

A = np.array([[-1.0, 0.5], [-0.3, -2.0]])
B = np.array([[1.0, 0.0], [0.5, 2.0]])
C = np.array([[1.0, 0.0], [0.0, 1.0]])


def linear_nlsys(batched=True, name="lin"):
    """The LTI system (A, B, C) written as a *nonlinear* ct.nlsys."""
    if batched:  # broadcasts over a leading batch axis
        upd = lambda t, x, u, p: x @ A.T + u @ B.T  # noqa: E731
        out = lambda t, x, u, p: x @ C.T  # noqa: E731
    else:  # written for one sample only
        upd = lambda t, x, u, p: A @ x + B @ u  # noqa: E731
        out = lambda t, x, u, p: C @ x  # noqa: E731
    return ct.nlsys(
        upd,
        out,
        inputs=["u[0]", "u[1]"],
        outputs=["y[0]", "y[1]"],
        states=2,
        name=name,
    )


def test_integration_path_matches_python_controls_zoh_over_200_steps():
    dt = 0.05
    sampled = da.sampled_system(linear_nlsys(), dt)
    exact = ct.sample_system(ct.ss(A, B, C, 0), dt, "zoh")
    U = np.random.default_rng(0).normal(size=(2, 200))
    T = dt * np.arange(200)
    a = ct.input_output_response(sampled, T, U, [0.3, -0.2])
    b = ct.input_output_response(exact, T, U, [0.3, -0.2])
    assert np.abs(a.outputs - b.outputs).max() < 1e-7
    assert sampled.isdtime(strict=True) and sampled.dt == dt
    assert sampled.input_labels == ["u[0]", "u[1]"] and sampled.state_labels == [
        "x[0]",
        "x[1]",
    ]


@pytest.mark.parametrize("sys", [ct.ss(A, B, C, 0), ct.tf([1.0], [1.0, 2.0, 1.0])])
def test_an_lti_system_gives_exactly_sample_system(sys):
    ours = da.sampled_system(sys, 0.1)
    ref = ct.sample_system(sys, 0.1, "zoh")
    assert type(ours) is type(ref)
    if isinstance(sys, ct.StateSpace):
        for attr in "ABCD":
            np.testing.assert_array_equal(getattr(ours, attr), getattr(ref, attr))
    else:
        np.testing.assert_array_equal(ours.num[0][0], ref.num[0][0])
        np.testing.assert_array_equal(ours.den[0][0], ref.den[0][0])


def test_params_pass_through():
    sys = ct.nlsys(
        lambda t, x, u, p: -p["a"] * x + u, None, inputs=1, states=1, params={"a": 1.0}
    )
    d = da.sampled_system(sys, 0.1)
    one = d.updfcn(0.0, [1.0], [0.0], {})
    two = d.updfcn(0.0, [1.0], [0.0], {"a": 2.0})
    assert one[0] == pytest.approx(np.exp(-0.1), rel=1e-7)
    assert two[0] == pytest.approx(np.exp(-0.2), rel=1e-7)
    d3 = da.sampled_system(sys, 0.1, params={"a": 3.0})
    assert d3.updfcn(0.0, [1.0], [0.0], {})[0] == pytest.approx(np.exp(-0.3), rel=1e-7)


@pytest.mark.parametrize(
    "kwargs,kind,message",
    [
        (
            {"dt": 0.0},
            ValueError,
            "'dt' parameter of sampled_system must be a real number > 0",
        ),
        ({"dt": -1.0}, ValueError, "Got -1.0 instead"),
        (
            {"method": "Euler"},
            ValueError,
            "'method' parameter of sampled_system must be one of",
        ),
        ({"rtol": 0}, ValueError, "'rtol' parameter"),
    ],
)
def test_bad_arguments_are_named(kwargs, kind, message):
    args = {"dt": 0.1, **kwargs}
    with pytest.raises(kind, match=message):
        da.sampled_system(linear_nlsys(), **args)


def test_an_already_discrete_system_is_refused():
    disc = ct.nlsys(lambda t, x, u, p: x, None, inputs=1, states=1, dt=0.1)
    with pytest.raises(ValueError, match="must be a continuous-time system .dt = 0."):
        da.sampled_system(disc, 0.1)
    with pytest.raises(ValueError, match="continuous-time"):
        da.sampled_system(ct.ss(A, B, C, 0, dt=0.1), 0.1)
    with pytest.raises(TypeError, match="'sys' parameter"):
        da.sampled_system(lambda t, x: x, 0.1)


def test_a_failed_integration_says_where():
    """dx/dt = x^2 from x = 1 blows up at t = 1: in step k = 9 for dt = 0.11."""
    blow = ct.nlsys(lambda t, x, u, p: x**2, None, inputs=1, states=1)
    d = da.sampled_system(blow, 0.11)
    x = np.array([1.0])
    with pytest.raises(da.IntegrationError, match=r"step k = 9, t in \[0.99, 1.1\] s"):
        for k in range(20):
            x = d.updfcn(k * 0.11, x, [0.0], {})


def test_batched_and_per_trial_integration_agree():
    dt, n = 0.05, 40
    fast = da.sampled_system(linear_nlsys(batched=True), dt)
    slow = da.sampled_system(linear_nlsys(batched=False), dt)
    rng = np.random.default_rng(1)
    x = rng.normal(size=(5, 2))
    xa, xb = x.copy(), x.copy()
    for k in range(n):
        u = rng.normal(size=(5, 2))
        xa = fast.step_batch(k * dt, xa, u)
        xb = slow.step_batch(k * dt, xb, u)
    assert fast.batchable is True and slow.batchable is False
    np.testing.assert_allclose(xa, xb, rtol=1e-7, atol=1e-9)
    # and both equal one trial at a time through python-control's path
    one = x[3]
    rng = np.random.default_rng(1)
    rng.normal(size=(5, 2))
    for k in range(n):
        u = rng.normal(size=(5, 2))
        one = slow.updfcn(k * dt, one, u[3], {})
    np.testing.assert_array_equal(xb[3], one)


def oscillator_nlsys():
    """A hardening oscillator whose rate w = u[0] is each trial's own."""

    def upd(t, x, u, p):
        w = u[..., 0]
        return np.stack([w * x[..., 1], -w * (x[..., 0] + x[..., 0] ** 3)], axis=-1)

    return ct.nlsys(upd, None, inputs=1, states=2, name="osc"), upd


def test_one_fast_trial_among_200_is_as_accurate_as_alone():
    """The stacked error test does not dilute one hard trial (issue 20).

    scipy's RMS over all 200 x 2 components let the fast trial's error
    grow about sqrt(200) = 14 times past its error alone; each trial is
    now held to the tolerances it is held to alone, whatever its batch.
    """
    sys, upd = oscillator_nlsys()
    dt, steps, rtol, atol = 0.1, 20, 1e-6, 1e-8
    plant = da.sampled_system(sys, dt, rtol=rtol, atol=atol)
    rng = np.random.default_rng(0)
    x0 = rng.normal(scale=0.7, size=(200, 2))
    u = rng.uniform(0.8, 1.2, size=(200, 1))
    u[0] = 60.0  # trial 0 turns about 60 times faster than the others

    def run(size):
        x = x0[:size].copy()
        for k in range(steps):
            x = plant.step_batch(k * dt, x, u[:size])
        return x[0]

    alone, in_20, in_200 = run(1), run(20), run(200)
    assert plant.batchable is True
    exact = solve_ivp(
        lambda t, x: upd(t, x, u[0], {}),
        (0.0, steps * dt),
        x0[0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
    ).y[:, -1]
    err_alone = np.abs(alone - exact).max()
    assert 1e-7 < err_alone < 1e-5  # the error the tolerances give alone
    # in a batch of 200 as accurate as alone (it was 14 times worse) ...
    assert np.abs(in_200 - exact).max() < 1.5 * err_alone
    # ... so within the stated tolerance of its single integration, and
    # of the same trial in a batch of 20: the grouping does not matter.
    scale = atol + rtol * np.abs(alone).max()
    np.testing.assert_allclose(in_200, alone, rtol=0, atol=scale)
    np.testing.assert_allclose(in_200, in_20, rtol=0, atol=scale)
