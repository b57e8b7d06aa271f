"""Any discrete plant connects and simulates; a plant that does not broadcast
over trials is never run as if it did."""

import control as ct
import numpy as np
import pytest

import dualadapt as da


def scalar_plant(name="pl"):
    """y_{k+1} = 0.5 sin(y_k) + u_k as a user writes it: no noise input."""
    return ct.nlsys(
        lambda t, x, u, p: 0.5 * np.sin(x) + u,
        lambda t, x, u, p: x,
        inputs=["u[0]"],
        outputs=["y[0]"],
        states=1,
        dt=0.02,
        name=name,
    )


def test_closed_loop_takes_nlsys_and_ss_plants_without_noise_inputs():
    ctrl = da.DualIDCController(1, 1, 0, name="c")
    for plant in [
        scalar_plant(),
        ct.ss(
            [[0.5]],
            [[1.0]],
            [[1.0]],
            [[0.0]],
            dt=0.02,
            inputs=["u[0]"],
            outputs=["y[0]"],
        ),
    ]:
        loop = da.closed_loop(plant, ctrl)
        # the noise becomes output noise, held one sample (e[0] at k is e_{k+1})
        assert loop.input_labels == ["r[0]", "e[0]"]
        assert loop.output_labels == ["y[0]", "u[0]"]
        assert loop.nstates == plant.nstates + ctrl.nstates + 1
        assert loop.state_labels[-1].endswith("e_held[0]")


@pytest.mark.parametrize("name", ["van-der-pol", "quadruple-tank-min-phase"])
def test_the_python_control_loop_reproduces_the_native_noisy_trial(name):
    """A plant without e[i] inputs: the native run adds output noise, and so
    must the loop that closed_loop builds (van der Pol differed by 0.076)."""
    sc = da.Scenario.for_problem(da.problems.get_problem(name)).with_(n_steps=40)
    plant, ctrl = sc.plant(), sc.controller()
    assert "e[0]" not in plant.input_labels  # the case this test is about
    noise_seq, draw_seq = da.trial_streams(1)
    noise = da.trial_noise(noise_seq, sc.s, sc.n_steps, sc.noise_var)
    z0 = ctrl.initial_weights(draw_seq)
    x0 = sc.initial_plant_state()
    x0 = np.zeros(plant.nstates) if x0 is None else x0
    native = da.run_closed_loop(plant, ctrl, sc.reference(), noise, z0, x0=x0)
    loop = da.closed_loop(plant, ctrl)
    X0 = np.concatenate([x0, ctrl.initial_state(z0=z0), np.zeros(sc.s)])
    T = sc.dt * np.arange(sc.n_steps)
    U = np.vstack([sc.reference()[:, 1:], noise])
    resp = ct.input_output_response(loop, T, U, X0)
    assert np.abs(noise).max() > 1e-3  # the noise is there to reproduce
    np.testing.assert_allclose(resp.outputs[: sc.s], native.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[sc.s :], native.u, rtol=0, atol=1e-9)


def test_closed_loop_routes_the_valid_input():
    """valid = 1 everywhere gives the loop without a valid input, exactly."""
    sc = da.PAPER.with_(n_steps=20)
    plain = sc.controller()
    flagged = da.DualIDCController(2, 1, 0, u_max=sc.u_max, valid_input=True)
    noise_seq, draw_seq = da.trial_streams(2)
    noise = da.trial_noise(noise_seq, 2, sc.n_steps, sc.noise_var)
    T, y_d = sc.dt * np.arange(sc.n_steps), sc.reference()
    U = np.vstack([y_d[:, 1:], noise])
    x0 = np.concatenate([np.zeros(2), plain.initial_state(rng=draw_seq)])
    a = ct.input_output_response(da.closed_loop(sc.plant(), plain), T, U, x0)
    loop = da.closed_loop(sc.plant(), flagged)
    assert loop.input_labels[-1] == "valid"
    b = ct.input_output_response(loop, T, np.vstack([U, np.ones(sc.n_steps)]), x0)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    assert flagged.unpack(b.states[2:, -1]).counts[0] == 0  # nothing counted lost


@pytest.mark.parametrize(
    "plant,kind,message",
    [
        (
            ct.nlsys(
                lambda t, x, u, p: u,
                None,
                inputs=["v[0]"],
                outputs=["y[0]"],
                states=1,
                dt=0.02,
                name="p",
            ),
            ValueError,
            r"couldn't find signal 'p.u\[0\]' among \['v\[0\]'\]",
        ),
        (
            ct.nlsys(
                lambda t, x, u, p: u[:1],
                None,
                inputs=["u[0]", "d"],
                outputs=["y[0]"],
                states=1,
                dt=0.02,
                name="p",
            ),
            ValueError,
            "input that nothing drives: 'p.d'",
        ),
        (
            ct.ss(
                0.5 * np.eye(2),
                np.eye(2),
                np.eye(2),
                0 * np.eye(2),
                dt=0.02,
                inputs=["u[0]", "u[1]"],
                outputs=["y[0]", "y[1]"],
            ),
            ct.ControlDimension,
            r"expected 1 signals u\[i\] .the controller's size. but found 2",
        ),
        (
            ct.ss(
                [[0.5]],
                [[1.0]],
                [[1.0]],
                [[1.0]],
                dt=0.02,
                inputs=["u[0]"],
                outputs=["y[0]"],
            ),
            ValueError,
            "no direct feedthrough: its output y_k depends on its input at step k",
        ),
        (
            ct.nlsys(
                lambda t, x, u, p: -x + u,
                None,
                inputs=["u[0]"],
                outputs=["y[0]"],
                states=1,
            ),
            ValueError,
            r"discrete-time system; sample a continuous one with dualadapt.sampled_system",
        ),
    ],
)
def test_plants_that_cannot_connect_say_why(plant, kind, message):
    ctrl = da.DualIDCController(1, 1, 0)
    with pytest.raises(kind, match=message):
        da.closed_loop(plant, ctrl)
    with pytest.raises(kind, match=message.replace("closed_loop", "run_closed_loop")):
        da.run_closed_loop(plant, ctrl, np.zeros((1, 6)), np.zeros((1, 5)))


def test_run_closed_loop_on_a_plain_nlsys_equals_python_control():
    plant, ctrl = scalar_plant(), da.DualIDCController(1, 1, 0, name="c", u_max=2.0)
    n = 30
    y_d = 0.5 * np.sign(np.sin(np.arange(n + 1) / 5.0))[None, :]
    noise = np.random.default_rng(0).normal(0, 0.03, (1, n))
    native = da.run_closed_loop(plant, ctrl, y_d, noise, rng=4)
    # without e inputs the noise is output noise: y_k = h(x_k) + e_k
    T = 0.02 * np.arange(n)
    x0 = np.concatenate([[0.0], ctrl.initial_state(rng=4)])
    noisy = ct.nlsys(
        lambda t, x, u, p: 0.5 * np.sin(x) + u[:1],
        lambda t, x, u, p: x + u[1:],
        inputs=["u[0]", "e_out"],
        outputs=["y[0]"],
        states=1,
        dt=0.02,
        name="pl",
    )
    loop = ct.interconnect(
        [noisy, ctrl],
        connections=[["c.y[0]", "pl.y[0]"], ["pl.u[0]", "c.u[0]"]],
        inplist=["c.r[0]", "pl.e_out"],
        outlist=["pl.y[0]", "c.u[0]"],
    )
    e_out = np.concatenate([[0.0], noise[0, :-1]])  # e_k enters y_k
    resp = ct.input_output_response(loop, T, np.vstack([y_d[:, 1:], e_out]), x0)
    np.testing.assert_allclose(native.y[0], resp.outputs[0], rtol=0, atol=1e-12)


def test_a_plant_function_that_does_not_broadcast_runs_trial_by_trial():
    """lambda x: np.array([0.5 sin x[0]]) would give every trial trial 0's state."""
    good = da.affine_plant(
        lambda x: 0.5 * np.sin(x), lambda x: np.ones((*x.shape, 1)), s=1
    )
    bad = da.affine_plant(
        lambda x: np.array([0.5 * np.sin(x[0])]), lambda x: np.ones((1, 1)), s=1
    )
    ctrl = da.DualIDCController(1, 1, 0, u_max=2.0)
    y_d = 0.5 * np.ones((1, 21))
    noise = np.random.default_rng(3).normal(0, 0.04, (3, 1, 20))
    z0 = np.stack([ctrl.initial_weights(rng=i) for i in range(3)])
    ref = da.run_closed_loop(good, ctrl, y_d, noise, z0)
    out = da.run_closed_loop(bad, ctrl, y_d, noise, z0)
    # atol: the controller's batched products may round differently from
    # one trial's, by BLAS kernel (1.2e-9 under Sandybridge's, 0 under
    # Haswell's); a plant that handed every trial trial 0's state would be
    # off by 0.1 and more
    atol = 1e-6
    assert np.abs(out.y[1:] - out.y[0]).max() > 0.1
    np.testing.assert_allclose(out.y, ref.y, rtol=0, atol=atol)
    for i in range(3):  # and each equals its own single-trial run
        alone = da.run_closed_loop(bad, ctrl, y_d, noise[i], z0[i])
        np.testing.assert_allclose(out.y[i], alone.y, rtol=0, atol=atol)


def test_a_two_state_ss_plant_with_identity_output_runs_a_batch():
    """A 2 x 2 discrete ct.ss with C = I: its output C @ x, given two samples
    of two states at once, is X itself, so a check on a pair of samples
    would call it row-wise and a batch of 50 would then fail. The check
    uses a batch size that no axis of a sample has."""
    from dualadapt.model.broadcast import broadcasts

    C, D = np.eye(2), np.zeros((2, 2))
    assert not broadcasts(lambda x, u: C @ x + D @ u, np.ones((4, 2)), np.ones((4, 2)))
    assert broadcasts(lambda x, u: x @ C.T + u @ D.T, np.ones((4, 2)), np.ones((4, 2)))
    plant = ct.ss([[0.8, 0.1], [0.05, 0.7]], [[0.4, 0.1], [0.1, 0.5]], C, D, 1.0)
    ctrl = da.DualIDCController(2, 1, 0, u_max=2.0, dt=1.0)
    y_d = 0.5 * np.ones((2, 11))
    noise = np.random.default_rng(4).normal(0, 0.01, (50, 2, 10))
    z0 = np.stack([ctrl.initial_weights(rng=i) for i in range(50)])
    out = da.run_closed_loop(plant, ctrl, y_d, noise, z0, x0=(0.1, 0.0))
    for i in (0, 49):  # each trial equals its own single-trial run
        alone = da.run_closed_loop(plant, ctrl, y_d, noise[i], z0[i], x0=(0.1, 0.0))
        np.testing.assert_allclose(out.y[i], alone.y, rtol=0, atol=1e-6)


def test_batched_and_per_trial_sampled_plants_give_the_same_trials():
    """A continuous plant: stacked integration where its ODE broadcasts."""

    def ode(batched):
        if batched:
            return lambda t, x, u, p: -x + np.tanh(x) + u
        return lambda t, x, u, p: np.array([-x[0] + np.tanh(x[0]) + u[0]])

    ctrl = da.DualIDCController(1, 1, 0, u_max=3.0, dt=0.1)
    y_d = np.ones((1, 31))
    noise = np.random.default_rng(5).normal(0, 0.02, (4, 1, 30))
    runs = []
    for batched in (True, False):
        sys = ct.nlsys(ode(batched), None, inputs=["u[0]"], outputs=["y[0]"], states=1)
        runs.append(
            da.run_closed_loop(
                da.sampled_system(sys, 0.1), ctrl, y_d, noise, rng=[1, 2, 3, 4]
            )
        )
    np.testing.assert_allclose(runs[0].y, runs[1].y, rtol=1e-6, atol=1e-8)
    assert np.median(runs[0].cost[..., None]) < np.sum(y_d[:, :30] ** 2)


def test_print_shows_groups_not_every_label():
    text = str(da.DualIDCController(2, 1, 0, name="ctrl", u_max=4.0))
    assert (
        "States (4299): z_hat[0..64], P[0..64,0..64], x[0..1], u_prev[0..1], k" in text
    )
    assert "estimator ukf, mode dual: Q1 = I, Q2 = 0.01 I, Q3 = -0.7 I" in text
    assert "u_max = 4" in text and "z_hat[12]" not in text and len(text) < 800
    assert len(repr(da.RLSCEController(2))) < 120


def pendulum(names, dt=None):
    """theta'' = -sin(theta) - 0.2 theta' + tau as a user names its signals."""
    u_name, y_name = names
    return ct.nlsys(
        lambda t, x, u, p: np.array([x[1], -np.sin(x[0]) - 0.2 * x[1] + u[0]]),
        lambda t, x, u, p: x[:1],
        inputs=[u_name],
        outputs=[y_name],
        states=2,
        name="pend",
    )


def discrete_pendulum(names):
    """The pendulum by explicit Euler steps of 0.05 s, as a discrete nlsys."""
    u_name, y_name = names
    return ct.nlsys(
        lambda t, x, u, p: (
            x + 0.05 * np.array([x[1], -np.sin(x[0]) - 0.2 * x[1] + u[0]])
        ),
        lambda t, x, u, p: x[:1],
        inputs=[u_name],
        outputs=[y_name],
        states=2,
        dt=0.05,
        name="pend",
    )


def loop_trial(plant, ctrl, y_d, noise, **names):
    """One trial through ct.input_output_response of closed_loop(**names)."""
    n = noise.shape[-1]
    x0 = np.concatenate([np.zeros(plant.nstates), ctrl.initial_state(rng=7)])
    loop = da.closed_loop(plant, ctrl, **names)
    U = np.vstack([y_d[:, 1:], noise])
    return ct.input_output_response(loop, 0.05 * np.arange(n), U, x0)


@pytest.mark.parametrize("sampled", [False, True])
def test_a_plant_with_its_own_signal_names_maps_them(sampled):
    """u='tau', y='theta': the loop and the native run are the trial of the
    same plant with the default names u[0], y[0] (renaming changes nothing)."""

    def make(names):
        if sampled:
            return da.sampled_system(pendulum(names), 0.05)
        return discrete_pendulum(names)

    own, default = make(("tau", "theta")), make(("u[0]", "y[0]"))
    ctrl = da.DualIDCController(1, 2, 0, dt=0.05, u_max=2.0, name="c")
    n = 30
    y_d = 0.5 * np.sign(np.sin(np.arange(n + 1) / 6.0))[None, :]
    noise = np.random.default_rng(1).normal(0, 0.02, (1, n))
    native = da.run_closed_loop(own, ctrl, y_d, noise, rng=7, u="tau", y="theta")
    reference = da.run_closed_loop(default, ctrl, y_d, noise, rng=7)
    np.testing.assert_array_equal(native.y, reference.y)
    np.testing.assert_array_equal(native.u, reference.u)
    resp = loop_trial(own, ctrl, y_d, noise, u="tau", y="theta")
    assert np.ptp(native.y) > 0.1  # the loop moves the pendulum
    atol = 1e-6 if sampled else 1e-9  # solve_ivp's steps differ by path
    np.testing.assert_allclose(resp.outputs[0], native.y[0], rtol=0, atol=atol)
    np.testing.assert_allclose(resp.outputs[1], native.u[0], rtol=0, atol=atol)


def test_two_controls_map_by_lists_in_the_controllers_order():
    """s = 2 by lists: the plant's inputs in another order than its names say."""

    def update(t, x, u, p):  # inputs in the plant's order: (tau_b, noise_b, tau_a)
        return 0.5 * np.sin(x) + np.array([u[2], u[0]]) + np.array([0.0, u[1]])

    plant = ct.nlsys(
        update,
        lambda t, x, u, p: x[::-1],  # outputs (theta_b, theta_a)
        inputs=["tau_b", "noise_b", "tau_a"],
        outputs=["theta_b", "theta_a"],
        states=2,
        dt=0.02,
        name="twin",
    )
    mapping = dict(u=["tau_a", "tau_b"], y=["theta_a", "theta_b"])
    ctrl = da.DualIDCController(2, 1, 0, u_max=2.0, name="c")
    with pytest.raises(ValueError, match="must have the noise inputs"):
        da.closed_loop(plant, ctrl, **mapping, e=["noise_a", "noise_b"])
    with pytest.raises(ValueError, match="input that nothing drives: 'twin.noise_b'"):
        da.closed_loop(plant, ctrl, **mapping)
    # the same plant written with the default names, in the default order
    plain = ct.nlsys(
        lambda t, x, u, p: 0.5 * np.sin(x) + u[:2] + np.array([0.0, u[3]]),
        lambda t, x, u, p: x,
        inputs=["u[0]", "u[1]", "e[0]", "e[1]"],
        outputs=["y[0]", "y[1]"],
        states=2,
        dt=0.02,
        name="plain",
    )
    # its e[0] has no counterpart in the twin: drive it with zeros
    n = 25
    y_d = np.vstack([0.4 * np.ones(n + 1), -0.3 * np.ones(n + 1)])
    noise = np.random.default_rng(2).normal(0, 0.03, (2, n))
    noise[0] = 0.0
    with_e = dict(mapping, e=["tau_b", "noise_b"])
    with pytest.raises(ValueError, match="'twin.tau_b' is named twice"):
        da.run_closed_loop(plant, ctrl, y_d, noise, rng=3, **with_e)
    twin3 = ct.nlsys(  # a third input for e[0], so that every input is driven
        lambda t, x, u, p: update(t, x, u[:3], p),
        lambda t, x, u, p: x[::-1],
        inputs=["tau_b", "noise_b", "tau_a", "noise_a"],
        outputs=["theta_b", "theta_a"],
        states=2,
        dt=0.02,
        name="twin",
    )
    names = dict(mapping, e=["noise_a", "noise_b"])
    ours = da.run_closed_loop(twin3, ctrl, y_d, noise, rng=3, **names)
    theirs = da.run_closed_loop(plain, ctrl, y_d, noise, rng=3)
    np.testing.assert_array_equal(ours.y, theirs.y)
    assert np.abs(ours.y[1, 1:] - ours.y[1, 0]).max() > 0.1
    loop = da.closed_loop(twin3, ctrl, **names)
    x0 = np.concatenate([np.zeros(2), ctrl.initial_state(rng=3)])
    U = np.vstack([y_d[:, 1:], noise])
    resp = ct.input_output_response(loop, 0.02 * np.arange(n), U, x0)
    np.testing.assert_allclose(resp.outputs[:2], ours.y, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "names,message",
    [
        (
            {},
            r"must have the control inputs u\[0\]; couldn't find signal "
            r"'pend\$sampled.u\[0\]' among \['tau'\]; pass u='tau' \(or u=\[...\]\) "
            "to closed_loop.",
        ),
        (
            {"u": "tau"},
            r"couldn't find signal 'pend\$sampled.y\[0\]' among \['theta'\]; "
            r"pass y='theta' \(or y=\[...\]\) to closed_loop.",
        ),
        (
            {"u": "torque", "y": "theta"},
            r"couldn't find signal 'pend\$sampled.torque' \(or torque\[0\]\) among "
            r"\['tau'\]; pass u='tau'",
        ),
        (
            {"u": ["tau", "tau"], "y": "theta"},
            r"'u' parameter of closed_loop; expected 1 name of control inputs",
        ),
        ({"u": 3}, "'u' parameter of closed_loop must be a signal name or a list"),
    ],
)
def test_an_unmapped_plant_names_the_missing_signal_and_how_to_map_it(names, message):
    plant = da.sampled_system(pendulum(("tau", "theta")), 0.05)
    ctrl = da.DualIDCController(1, 2, 0, dt=0.05)
    with pytest.raises((ValueError, TypeError), match=message):
        da.closed_loop(plant, ctrl, **names)
    native = message.replace("closed_loop", "run_closed_loop")
    with pytest.raises((ValueError, TypeError), match=native):
        da.run_closed_loop(plant, ctrl, np.zeros((1, 6)), np.zeros((1, 5)), **names)
