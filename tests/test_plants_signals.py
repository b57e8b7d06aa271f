import control as ct
import numpy as np
import scipy.signal

import dualadapt as da


def test_paper_plant_is_discrete_io_system():
    plant = da.paper_plant()
    assert isinstance(plant, ct.NonlinearIOSystem)
    assert plant.isdtime() and plant.dt == 0.02
    assert plant.input_labels == ["u[0]", "u[1]", "e[0]", "e[1]"]
    assert plant.output_labels == ["y[0]", "y[1]"]


def test_paper_plant_step_matches_section_iv(rng):
    plant = da.paper_plant()
    x, u, e = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    x1, x2 = x
    f = np.array([np.sin(x1) * np.cos(x2), np.cos(x1 + x2)])
    G = np.array(
        [[2 + np.sin(x1), np.cos(x2)], [-np.cos(2 * x1 + x2), 1 + np.sin(x2) ** 2]]
    )
    y_next = f + G @ u + e
    np.testing.assert_allclose(plant.step(x, u, e), y_next, rtol=1e-14)
    # through python-control's own update function
    np.testing.assert_allclose(
        plant.updfcn(0.0, x, np.r_[u, e], {}), y_next, rtol=1e-14
    )


def test_reference_matches_zoh_discretised_lag():
    dt, T = 0.02, 300
    r = da.filtered_square_wave(T, dt=dt, freq=0.5)
    # 1 / (0.5 s + 1) in state-space form: dx = -2 x + 2 u, y = x
    sysd = scipy.signal.cont2discrete(
        tuple(np.array([[v]]) for v in (-2.0, 2.0, 1.0, 0.0)), dt, method="zoh"
    )
    t = dt * np.arange(T)
    sq = scipy.signal.square(2 * np.pi * 0.5 * t)
    _, r_ref, _ = scipy.signal.dlsim(sysd[:4] + (dt,), sq, t=t)
    np.testing.assert_allclose(r, r_ref[:, 0], atol=1e-12)
    yd = da.paper_reference(T)
    np.testing.assert_array_equal(yd[1], -yd[0])
