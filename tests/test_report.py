import io

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import dualadapt as da  # noqa: E402

SHORT = da.PAPER.with_(n_steps=30)


@pytest.fixture(scope="module")
def trials():
    return da.figure2_trials(seed=4, scenario=SHORT)


def png_bytes(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=40)
    return buf.getvalue()


def test_figure2_trials_share_noise_and_initial_weights(trials):
    assert list(trials) == ["hce", "cautious", "dual"]
    for mode, trial in trials.items():
        again = da.simulate(SHORT.with_(mode=mode), seed=4)
        np.testing.assert_array_equal(trial.y, again.y)
    # y_1 = f(y_0) + G(y_0) u_0 + e_1 with y_0 = 0: the same e_1 in every mode
    f0, G0 = np.array([0.0, 1.0]), np.array([[2.0, 1.0], [-1.0, 1.0]])
    e1 = {m: t.y[:, 1] - f0 - G0 @ t.u[:, 0] for m, t in trials.items()}
    np.testing.assert_allclose(e1["hce"], e1["cautious"], atol=1e-12)
    np.testing.assert_allclose(e1["hce"], e1["dual"], atol=1e-12)
    _, noise = da.draw_trial_inputs(4, 65, 2, SHORT.n_steps, SHORT.noise_var)
    np.testing.assert_allclose(e1["dual"], noise[:, 0], atol=1e-12)
    # ... and the same z_0: u_0 differs between modes only through Q3
    assert not np.allclose(trials["hce"].u[:, 0], trials["cautious"].u[:, 0])


def test_figure2_is_a_3x2_grid_of_outputs_and_references(trials):
    fig = da.plot_figure2(trials)
    assert isinstance(fig, Figure) and len(fig.axes) == 6
    for r, (mode, trial) in enumerate(trials.items()):
        for i in range(2):
            ax = fig.axes[2 * r + i]
            y_line, ref_line = ax.lines[0], ax.lines[1]
            np.testing.assert_array_equal(y_line.get_xdata(), trial.t)
            np.testing.assert_array_equal(y_line.get_ydata(), trial.y[i])
            np.testing.assert_array_equal(ref_line.get_ydata(), trial.y_d[i])
            assert ax.get_ylabel() == f"$y_{i + 1}$"
            assert da.study.FIGURE2_MODES[mode] in ax.get_title()
    assert [ax.get_xlabel() for ax in fig.axes[4:]] == ["time (s)"] * 2
    np.testing.assert_allclose(fig.axes[0].lines[0].get_xdata()[-1], 29 * 0.02)
    assert png_bytes(fig)[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure2_ylim_truncates_every_axis(trials):
    fig = da.plot_figure2(trials, ylim=(-2.0, 2.0))
    assert all(ax.get_ylim() == (-2.0, 2.0) for ax in fig.axes)


def test_controls_carry_the_applied_inputs(trials):
    fig = da.plot_controls(trials)
    assert len(fig.axes) == 6
    for r, trial in enumerate(trials.values()):
        for i in range(2):
            line = fig.axes[2 * r + i].lines[0]
            np.testing.assert_array_equal(line.get_ydata(), trial.u[i])
            assert fig.axes[2 * r + i].get_ylabel() == f"$u_{i + 1}$"
    assert fig.axes[-1].get_xlabel() == "time (s)"


def test_cost_distribution_is_log_scaled_and_drops_non_finite(rng):
    costs = {
        "A": np.concatenate([rng.lognormal(2.0, 0.5, 50), [np.inf, np.nan]]),
        "B": rng.lognormal(3.0, 1.0, 40),
    }
    fig = da.plot_cost_distribution(costs, reference={"A": 7.0})
    (ax,) = fig.axes
    assert ax.get_yscale() == "log"
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels == ["A\nn=50, 2 diverged", "B\nn=40"]
    # boxplot draws the median as a horizontal line at the data's median
    medians = [
        line.get_ydata()[0]
        for line in ax.lines
        if len(line.get_ydata()) == 2 and line.get_ydata()[0] == line.get_ydata()[1]
    ]
    finite_a = costs["A"][np.isfinite(costs["A"])]
    assert np.median(finite_a) in medians and np.median(costs["B"]) in medians
    assert any(np.array_equal(line.get_ydata(), [7.0]) for line in ax.lines)
    png_bytes(fig)


def test_cost_violin_and_all_diverged_controller():
    costs = {"ok": np.array([1.0, 10.0, 100.0]), "bad": np.array([np.inf, np.nan])}
    fig = da.plot_cost_distribution(costs, kind="violin")
    ax = fig.axes[0]
    assert ax.get_ylabel() == "log10 C"
    assert ax.get_xticklabels()[1].get_text() == "bad\nn=0, 2 diverged"
    png_bytes(fig)


def test_trials_flagged_diverged_are_left_out_and_marked_at_the_top(rng):
    """A runaway keeps its finite cost; its flag keeps it out of the box."""
    cost = np.concatenate([rng.lognormal(2.0, 0.5, 30), [3.3e5, 8e8, np.inf]])
    flags = np.r_[np.zeros(30, bool), True, True, True]
    costs = {"A": cost, "B": rng.lognormal(3.0, 1.0, 20)}
    fig = da.plot_cost_distribution(costs, diverged={"A": flags, "B": np.zeros(20)})
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels == ["A\nn=30, 3 diverged", "B\nn=20"]
    top = [line for line in ax.lines if line.get_marker() == "v"]
    assert len(top) == 1  # one marker, for A only, at the top edge of the axis
    assert list(top[0].get_xdata()) == [1] and list(top[0].get_ydata()) == [1.0]
    assert top[0].get_transform() == ax.get_xaxis_transform()
    assert [t.get_text() for t in ax.texts] == ["3 diverged"]
    # the box is drawn from the 30 trials that did not diverge: the whiskers
    # end at the last of them inside their 5th and 95th percentiles
    whiskers = sorted(
        line.get_ydata()[1]
        for line in ax.lines[:6]
        if len(line.get_ydata()) == 2 and line.get_ydata()[0] != line.get_ydata()[1]
    )
    held = cost[:30]
    low, high = np.percentile(held, [5, 95])
    assert whiskers == [held[held >= low].min(), held[held <= high].max()]
    assert ax.get_ylim()[1] < 1e3
    with pytest.raises(ValueError, match="'diverged\\['A'\\]' parameter"):
        da.plot_cost_distribution(costs, diverged={"A": flags[:5]})
    png_bytes(fig)


def test_uncertainty_plot_shows_trace_P_and_innovations(trials):
    fig = da.plot_uncertainty(trials, noise_var=0.0015)
    assert len(fig.axes) == 3 and fig.axes[0].get_yscale() == "log"
    for line, trial in zip(fig.axes[0].lines, trials.values(), strict=True):
        np.testing.assert_array_equal(line.get_ydata(), trial.trace_P)
    dual = trials["dual"]
    np.testing.assert_array_equal(fig.axes[2].lines[2].get_ydata(), dual.innovation[1])
    assert np.isnan(dual.innovation[:, 0]).all()  # no correction at k = 0
    assert fig.axes[-1].get_xlabel() == "time (s)"


def test_bad_arguments_name_the_parameter(trials):
    batched = da.run_closed_loop(
        SHORT.plant(),
        SHORT.controller(),
        SHORT.reference(),
        np.zeros((2, 2, SHORT.n_steps)),
        np.zeros((2, 65)),
    )
    with pytest.raises(ValueError, match="'trials' parameter of plot_figure2 must"):
        da.plot_figure2({"batch": batched})
    with pytest.raises(TypeError, match="'trials' parameter of plot_controls"):
        da.plot_controls({})
    with pytest.raises(ValueError, match="'kind' parameter of plot_cost_distribution"):
        da.plot_cost_distribution({"a": np.ones(3)}, kind="bar")


@pytest.mark.parametrize(
    "fn",
    [
        da.figure2_trials,
        da.plot_figure2,
        da.plot_controls,
        da.plot_cost_distribution,
        da.plot_uncertainty,
    ],
)
def test_every_argument_is_documented(fn):
    import inspect

    for name in inspect.signature(fn).parameters:
        assert f"\n    {name} :" in fn.__doc__, name
