"""Studies on any plant: Problem + Scenario as data, run_study, dualadapt study."""

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.study import montecarlo

ENV = {**os.environ, "MPLBACKEND": "Agg"}


def tanh_plant(dt):
    return da.affine_plant(
        lambda x: 0.8 * np.tanh(x), lambda x: np.full((*x.shape, 1), 0.5), s=1, dt=dt
    )


def lag_ode(t, x, u, params):
    return -x + np.tanh(x) + u


def sampled_lag(dt):
    sys_ = ct.nlsys(lag_ode, None, inputs=["u[0]"], outputs=["y[0]"], states=1)
    return da.sampled_system(sys_, dt)


def steps(n_samples, dt):
    return np.sign(np.sin(2 * np.pi * 0.5 * dt * np.arange(n_samples)))[None, :]


TANH = da.Problem(
    name="tanh",
    plant=tanh_plant,
    reference=steps,
    s=1,
    n=1,
    p=0,
    dt=0.05,
    n_steps=40,
    noise_var=0.001,
    u_max=3.0,
    source="a test, 2026",
)
LAG = da.Problem(
    name="lag",
    plant=sampled_lag,
    reference=steps,
    s=1,
    n=1,
    p=0,
    dt=0.1,
    n_steps=30,
    noise_var=0.001,
    u_max=3.0,
    source="a test, 2026",
)


def unstable_plant(dt):
    """y_{k+1} = 1.2 y_k + u_k + e_{k+1}: with |u| <= 0.1 it holds |y| < 0.5 only."""
    return da.affine_plant(
        lambda x: 1.2 * x, lambda x: np.ones((*x.shape, 1)), s=1, dt=dt
    )


def zero_reference(n_samples, dt):
    return np.zeros((1, n_samples))


def uniform_start(rng):
    return rng.uniform(0.0, 1.0, 1)  # y_0 ~ U(0, 1): above 0.5 it runs away


RUNAWAY = da.Problem(
    name="runaway",
    plant=unstable_plant,
    reference=zero_reference,
    s=1,
    n=1,
    p=0,
    dt=1.0,
    n_steps=60,
    noise_var=1e-4,
    u_max=0.1,
    source="a test, 2026",
    x0_draw=uniform_start,
)


def test_the_default_output_bound_is_20_times_the_reference_range_plus_one():
    # the paper's reference rises for 50 samples, 1 - exp(-50 dt / 0.5), and
    # falls back: its largest |y_d| over k = 0..126 is 1 - e^-2
    assert da.PAPER.output_bound() == pytest.approx(20 * (2 - np.exp(-2)), rel=1e-12)
    tanh = da.Scenario.for_problem(TANH)
    assert tanh.output_bound() == pytest.approx(40.0)  # |y_d| = 1: 20 (1 + 1)
    assert da.Scenario.for_problem(RUNAWAY).output_bound() == 20.0  # y_d = 0
    # a problem's own bound, a scenario's override, and None for no bound
    own = dataclasses.replace(TANH, y_bound=5.0)
    assert da.Scenario.for_problem(own).output_bound() == 5.0
    assert da.Scenario(problem=own).output_bound() == 5.0
    assert da.Scenario.for_problem(own, y_bound=7).output_bound() == 7.0
    assert da.Scenario.for_problem(own, y_bound=None).output_bound() is None
    assert dataclasses.replace(TANH, y_bound=None).to_dict()["y_bound"] is None
    for bad in (0.0, -1.0, np.inf, "big"):
        with pytest.raises(
            (ValueError, TypeError),
            match="'y_bound' parameter of Problem 'tanh' must be 'auto', None or a "
            "real number > 0",
        ):
            dataclasses.replace(TANH, y_bound=bad)
    with pytest.raises(ValueError, match="'y_bound' parameter of Scenario must"):
        da.PAPER.with_(y_bound=-2.0)


def test_the_paper_bound_is_beyond_all_that_the_bounded_input_reaches():
    """|y_{k+1}| <= max |f| + max ||G||_inf u_max + |e|: 17 + |e| < 37.29."""
    grid = np.stack(
        np.meshgrid(*2 * [np.linspace(-np.pi, np.pi, 721)]), axis=-1
    ).reshape(-1, 2)  # f and G are 2 pi-periodic in each output
    reach = np.max(
        np.abs(da.model.plants.paper_f(grid))
        + np.abs(da.model.plants.paper_G(grid)).sum(axis=-1) * da.PAPER.u_max
    )
    assert reach == pytest.approx(17.0, abs=0.01)
    sigma = np.sqrt(da.PAPER.noise_var)
    assert da.PAPER.output_bound() > reach + 500 * sigma  # no Gaussian gets there


def test_a_runaway_is_counted_diverged_with_its_cost_kept(tmp_path):
    # the preset's weights (Q2 = 0.01 on a gain of 1), whose runaways the
    # test judges by hand below
    sc = da.Scenario.for_problem(RUNAWAY, fit=False)
    res = da.run_study(sc, ["Known-model"], trials=12, jobs=1, out=tmp_path)
    ctrl = da.build_controller("Known-model", sc)
    cost, diverged = res.costs["Known-model"], res.diverged["Known-model"]
    starts = []
    for t in range(12):  # each trial alone, its runaway judged by hand
        seed = montecarlo.trial_seed(0, t)
        noise_seq, _ = da.trial_streams(seed)
        noise = da.trial_noise(noise_seq, 1, sc.n_steps, sc.noise_var)
        x0 = uniform_start(np.random.default_rng(da.study.plant_stream(seed)))
        alone = da.run_closed_loop(sc.plant(), ctrl, sc.reference(), noise, x0=x0)
        assert cost[t] == pytest.approx(float(alone.cost), rel=1e-12)  # kept
        assert diverged[t] == (np.max(np.abs(alone.y)) > 20.0)
        starts.append(x0[0])
    starts = np.array(starts)
    # the input can hold y_0 < 0.5 (1.2 y - 0.1 < y) and nothing above
    assert not diverged[starts < 0.45].any() and diverged[starts > 0.55].all()
    assert 0 < diverged.sum() < 12 and np.isfinite(cost).all()
    held = cost[~diverged]
    row = res.summary[0]
    assert row["diverged"] == diverged.sum()
    assert row["median"] == pytest.approx(np.median(held))
    assert row["mean"] == pytest.approx(np.mean(held)) and row["mean"] < 10
    assert cost[diverged].min() > 400  # one sample beyond 20 already costs that
    # costs.csv keeps the real cost beside the flag
    lines = (tmp_path / "costs.csv").read_text().splitlines()[1:]
    for t, line in enumerate(lines):
        name, trial, _, c, flag = line.split(",")
        assert float(c) == cost[t] and flag == str(int(diverged[t]))
    files = da.report.study_files(res)
    summary = files["summary.csv"].splitlines()
    assert summary[1].split(",")[-1] == str(diverged.sum())
    md = files["results.md"]
    assert f"| Known-model | {da.report.short_number(row['median'])} " in md
    assert md.splitlines()[-1].endswith(f"| {diverged.sum()} |")
    assert "output bound 20" in md
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["scenario"]["y_bound"] == 20.0
    assert config["scenario"]["problem"]["y_bound"] == "auto"


def test_a_bound_of_none_counts_no_runaway(tmp_path):
    unbounded = da.Scenario.for_problem(RUNAWAY, y_bound=None)
    res = da.run_study(unbounded, ["Known-model"], trials=12, jobs=1, out=tmp_path)
    bounded = da.run_study(RUNAWAY, ["Known-model"], trials=12, jobs=1)
    np.testing.assert_array_equal(
        res.costs["Known-model"], bounded.costs["Known-model"]
    )
    assert not res.diverged["Known-model"].any() and res.summary[0]["diverged"] == 0
    assert res.summary[0]["mean"] == pytest.approx(np.mean(res.costs["Known-model"]))
    assert (
        json.loads((tmp_path / "config.json").read_text())["scenario"]["y_bound"]
        is None
    )
    assert "output bound none" in da.report.study_md(res)


def test_a_problem_is_validated_and_serialisable():
    with pytest.raises(ValueError, match="'noise_var' parameter of Problem 'x'"):
        da.Problem(
            name="x",
            plant=tanh_plant,
            reference=steps,
            s=1,
            n=1,
            p=0,
            dt=0.1,
            n_steps=3,
            noise_var=-1.0,
            u_max=None,
            source="-",
        )
    d = da.Scenario.for_problem(TANH).to_dict()
    json.dumps(d)  # config.json
    assert d["problem"]["plant"].endswith("tanh_plant") and d["n_steps"] == 40
    assert d["r"] == 0.001 and d["u_max"] == 3.0


def test_run_study_equals_single_runs_and_returns_a_table():
    res = da.run_study(
        TANH, controllers=["UKF-Dual", "RLS-CE", "Known-model"], trials=4, jobs=1
    )
    sc = da.Scenario.for_problem(TANH)
    for name in ["UKF-Dual", "RLS-CE"]:
        ctrl = da.build_controller(name, sc)
        for t in range(4):
            noise_seq, draw_seq = da.trial_streams(montecarlo.trial_seed(0, t))
            noise = da.trial_noise(noise_seq, 1, sc.n_steps, sc.noise_var)
            alone = da.run_closed_loop(
                sc.plant(), ctrl, sc.reference(), noise, rng=draw_seq
            )
            # the same trial: a batch of 4 and a single run may round apart
            # by BLAS kernel (the batched products; 2.2e-10 for UKF-Dual
            # under Sandybridge's, 0 under Haswell's); another trial's
            # noise or z_0 would differ by tens of percent
            rel = 1e-6 if name == "UKF-Dual" else 1e-10
            assert res.costs[name][t] == pytest.approx(float(alone.cost), rel=rel)
    table = res.table()
    assert list(table["controller"]) == ["UKF-Dual", "RLS-CE", "Known-model"]
    np.testing.assert_allclose(table["median"][1], np.median(res.costs["RLS-CE"]))
    md = da.report.study_md(res)
    assert "# Study 'tanh'" in md and "Source: a test, 2026." in md
    assert "| UKF-Dual | RLS-CE |" in md


def test_a_sampled_continuous_plant_runs_batched_and_refuses_known_model():
    res = da.run_study(LAG, controllers=["UKF-Dual", "EKF-HCE"], trials=3, jobs=1)
    assert np.all(np.isfinite(res.costs["UKF-Dual"]))
    assert montecarlo.default_controllers(da.Scenario.for_problem(LAG)) == [
        "EKF-HCE",
        "EKF-Cautious",
        "EKF-Dual",
        "UKF-HCE",
        "UKF-Cautious",
        "UKF-Dual",
        "RLS-CE",
    ]
    with pytest.raises(
        ValueError, match="Known-model needs a plant with a known input-affine form"
    ):
        da.run_study(LAG, controllers=["UKF-Dual", "Known-model"], trials=2, jobs=1)


def test_dualadapt_problems_lists_them_with_sources():
    res = subprocess.run(
        [sys.executable, "-m", "dualadapt", "problems"],
        capture_output=True,
        text=True,
        env=ENV,
    )
    assert res.returncode == 0
    rows = [r for r in res.stdout.splitlines() if r.startswith("| ") and "---" not in r]
    names = [r.split("|")[1].strip() for r in rows[1:]]
    assert names == list(da.problems.PROBLEMS)
    for name, row in zip(names, rows[1:], strict=True):
        assert da.problems.PROBLEMS[name].source in row


def test_a_study_in_a_users_file_runs_from_the_cli(tmp_path):
    user = tmp_path / "my_study.py"
    user.write_text(
        textwrap.dedent("""
        import numpy as np
        import dualadapt as da

        def plant(dt):
            return da.affine_plant(lambda x: 0.5 * np.sin(x),
                                   lambda x: np.ones((*x.shape, 1)), s=1, dt=dt)

        def reference(n_samples, dt):
            return 0.5 * np.ones((1, n_samples))

        study = da.Problem(name="mine", plant=plant, reference=reference, s=1,
                           n=1, p=0, dt=0.02, n_steps=20, noise_var=0.001,
                           u_max=2.0, source="my file")
        controllers = ["UKF-Dual", "Known-model"]
    """)
    )
    out = tmp_path / "out"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "dualadapt",
            "study",
            str(user),
            "--trials",
            "4",
            "--jobs",
            "2",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    for name in ["results.md", "summary.csv", "costs.csv", "config.json", "costs.png"]:
        assert (out / name).stat().st_size > 0, name
    assert "| Known-model |" in (out / "results.md").read_text()
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["scenario"]["problem"]["name"] == "mine"


def test_a_users_runaway_is_shown_diverged_by_the_study_command(tmp_path):
    user = tmp_path / "runaway.py"
    user.write_text(
        textwrap.dedent("""
        import numpy as np
        import dualadapt as da

        def plant(dt):  # y_{k+1} = 1.2 y_k + u_k: |u| <= 0.1 cannot hold y_0 = 1
            return da.affine_plant(lambda x: 1.2 * x,
                                   lambda x: np.ones((*x.shape, 1)), s=1, dt=dt)

        def reference(n_samples, dt):
            return np.zeros((1, n_samples))

        study = da.Problem(name="runaway", plant=plant, reference=reference, s=1,
                           n=1, p=0, dt=1.0, n_steps=40, noise_var=1e-4,
                           u_max=0.1, source="my file", x0=(1.0,))
        controllers = ["Known-model"]
    """)
    )

    def study(out, *extra):
        res = subprocess.run(
            [sys.executable, "-m", "dualadapt", "study", str(user), "--trials", "4"]
            + ["--jobs", "1", "--out", str(out), "--quiet", *extra],
            capture_output=True,
            text=True,
            env=ENV,
            cwd=tmp_path,
        )
        assert res.returncode == 0, res.stderr
        return res.stdout

    out = study(tmp_path / "auto")
    assert "| Known-model | - | - | - | [-, -] | 4 |" in out  # all four ran away
    summary = (tmp_path / "auto" / "summary.csv").read_text().splitlines()
    assert summary[1].split(",")[-1] == "4"
    assert (
        json.loads((tmp_path / "auto" / "config.json").read_text())["scenario"][
            "y_bound"
        ]
        == 20.0
    )
    assert (tmp_path / "auto" / "costs.png").stat().st_size > 0
    out = study(tmp_path / "loose", "--y-bound", "1e12")
    assert out.count("| Known-model |") == 1 and "| 0 |" in out


@pytest.mark.parametrize(
    "args,message",
    [
        (["study", "nope"], "unknown problem 'nope'; choose from paper"),
        (["study", "missing.py"], "no such file 'missing.py'"),
    ],
)
def test_study_errors_exit_2_with_one_line(args, message, tmp_path, run_cli):
    res = run_cli(args, cwd=tmp_path)
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def pendulum_ode(t, x, u, params):
    return np.array([x[1], -np.sin(x[0]) - 0.5 * x[1] + u[0]])


def sampled_pendulum(dt, names=("tau", "theta")):
    """A continuous plant whose signals have the user's names."""
    pend = ct.nlsys(
        pendulum_ode,
        lambda t, x, u, p: x[:1],
        inputs=[names[0]],
        outputs=[names[1]],
        states=2,
        name="pend",
    )
    return da.sampled_system(pend, dt)


def default_pendulum(dt):
    return sampled_pendulum(dt, ("u[0]", "y[0]"))


def test_a_problem_maps_its_plants_signal_names():
    """u='tau', y='theta' in the Problem: the same costs as the plant with the
    default names u[0], y[0], trial for trial (the same operations run)."""
    common = dict(reference=steps, s=1, n=2, p=0, dt=0.1, n_steps=25, noise_var=1e-3)
    common.update(u_max=3.0, source="a test, 2026")
    named = da.Problem(
        name="pend", plant=sampled_pendulum, u="tau", y="theta", **common
    )
    plain = da.Problem(name="pend", plant=default_pendulum, **common)
    rows = ["UKF-Dual", "RLS-CE"]
    ours = da.run_study(named, controllers=rows, trials=3, jobs=1)
    theirs = da.run_study(plain, controllers=rows, trials=3, jobs=1)
    for row in rows:
        np.testing.assert_array_equal(ours.costs[row], theirs.costs[row])
    assert np.ptp(ours.costs["UKF-Dual"]) > 0  # three different trials
    trial = da.simulate(da.Scenario.for_problem(named), seed=2)
    alone = da.run_closed_loop(
        default_pendulum(0.1),
        da.Scenario.for_problem(plain).controller(),
        da.Scenario.for_problem(plain).reference(),
        da.trial_noise(da.trial_streams(2)[0], 1, 25, 1e-3),
        rng=da.trial_streams(2)[1],
    )
    np.testing.assert_array_equal(trial.y, alone.y)
    assert named.to_dict()["u"] == "tau" and "u" not in plain.to_dict()
    listed = da.Problem(name="p", plant=sampled_pendulum, u=["tau"], **common)
    assert listed.u == ("tau",) and listed.to_dict()["u"] == ["tau"]
    with pytest.raises(TypeError, match="'y' parameter of Problem 'p' must be a"):
        da.Problem(name="p", plant=sampled_pendulum, y=3, **common)


def test_an_unmapped_problem_is_refused_before_any_file(tmp_path):
    problem = da.Problem(
        name="pend",
        plant=sampled_pendulum,
        reference=steps,
        s=1,
        n=2,
        p=0,
        dt=0.1,
        n_steps=10,
        noise_var=1e-3,
        u_max=3.0,
        source="-",
    )
    with pytest.raises(
        ValueError,
        match=r"couldn't find signal 'pend\$sampled.u\[0\]' among \['tau'\]; "
        r"pass u='tau' \(or u=\[...\]\) to Problem 'pend'",
    ):
        da.run_study(problem, controllers=["RLS-CE"], trials=2, out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_a_reference_that_is_not_finite_is_refused_up_front():
    """Not blamed on the integrator of a sampled plant ("solve_ivp failed")."""
    ctrl = da.DualIDCController(1, 2, 0, dt=0.1, u_max=3.0)
    y_d = np.ones((1, 11))
    y_d[0, 4] = np.nan
    with pytest.raises(
        ValueError,
        match=r"The reference y_d of run_closed_loop is not finite at k = 4: "
        r"y_d\[:, 4\] = \[nan\]",
    ):
        da.run_closed_loop(default_pendulum(0.1), ctrl, y_d, np.zeros((1, 10)), rng=0)


STUDY_FILE = """
import numpy as np
import control as ct
import dualadapt as da


def plant(dt):
    return da.affine_plant(
        lambda x: 0.5 * np.sin(x), lambda x: np.ones((*x.shape, 1)), s=1, dt=dt
    )


def pend(dt):
    sys_ = ct.nlsys(lambda t, x, u, p: -x + np.tanh(x) + u, None,
                    inputs=["tau"], outputs=["theta"], states=1, name="pend")
    return da.sampled_system(sys_, dt)


def reference(n_samples, dt):
    return 0.5 * np.ones((S, n_samples))


def nan_reference(n_samples, dt):
    r = 0.5 * np.ones((1, n_samples))
    r[0, 3] = np.nan
    return r


def problem(**changes):
    kw = dict(name="mine", plant=plant, reference=reference, s=1, n=1, p=0,
              dt=0.02, n_steps=20, noise_var=0.001, u_max=2.0, source="my file")
    return da.Problem(**{**kw, **changes})


S = 1
"""


@pytest.mark.parametrize(
    "body,message",
    [
        (
            'study = problem()\ncontrollers = ["UKF-dual"]',
            "argument problem: my_file.py's `controllers`: unknown controller "
            "'UKF-dual'; choose from EKF-HCE,",
        ),
        (
            "S = 2\nstudy = problem(s=2)",
            "Incompatible dimensions of the 'plant' parameter of Problem 'mine'; "
            "expected 2 signals u[i] (the controller's size) but found 1",
        ),
        (
            "study = problem(plant=pend)",
            "couldn't find signal 'pend$sampled.u[0]' among ['tau']; pass "
            "u='tau' (or u=[...]) to Problem 'mine'.",
        ),
        (
            'study = problem(plant=pend, u="tau", y="angle")',
            "couldn't find signal 'pend$sampled.angle' (or angle[0]) among "
            "['theta']; pass y='theta'",
        ),
        (
            "study = problem(p=2)",
            "The 'p' parameter of Problem 'mine' must satisfy 0 <= p <= n = 1. "
            "Got 2 instead.",
        ),
        (
            'study = problem(plant=pend, reference=nan_reference, u="tau", y="theta")',
            "The reference y_d of Problem 'mine' is not finite at k = 3",
        ),
        ('study = problem()\ncontrollers = "UKF-Dual"', "must be a list of names"),
    ],
)
def test_a_bad_study_file_is_one_line_and_writes_nothing(
    body, message, tmp_path, run_cli
):
    (tmp_path / "my_file.py").write_text(STUDY_FILE + body + "\n")
    res = run_cli(["study", "my_file.py", "--trials", "2"], cwd=tmp_path)
    assert res.returncode == 2 and message in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "results").exists()  # no partial results/NAME/chunks


def test_a_study_file_writes_to_the_problems_name_and_titles_its_plot(
    tmp_path, monkeypatch
):
    """results/mine (the Problem's name), not results/my_file (the file's)."""
    from dualadapt import cli, report

    (tmp_path / "my_file.py").write_text(
        STUDY_FILE + 'study = problem()\ncontrollers = ["Known-model"]\n'
    )
    titles = []
    plot = report.plot_cost_distribution

    def spy(costs, **kwargs):
        titles.append(kwargs.get("title"))
        return plot(costs, **kwargs)

    monkeypatch.setattr(report, "plot_cost_distribution", spy)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    args = ["study", "my_file.py", "--trials", "2", "--jobs", "1", "--quiet"]
    assert cli.main(args) == 0
    assert (tmp_path / "results" / "mine" / "costs.png").stat().st_size > 0
    assert not (tmp_path / "results" / "my_file").exists()
    assert titles == ["Accumulated cost C per trial: problem 'mine'"]


def test_names_get_a_did_you_mean(run_cli):
    with pytest.raises(
        ValueError, match=r"Got 'ukf-dual' instead. Did you mean 'UKF-Dual'\?"
    ):
        da.build_controller("ukf-dual", da.PAPER)
    with pytest.raises(ValueError, match=r"Did you mean 'UKF-Dual'\?"):
        da.run_study(da.PAPER, controllers=["UKF-Dula"], trials=1)
    with pytest.raises(ValueError, match=r"Did you mean 'van-der-pol'\?"):
        da.problems.get_problem("Van-der-Pol")
    with pytest.raises(ValueError) as info:
        da.problems.get_problem("zzz")
    assert "Did you mean" not in str(info.value)  # nothing near: no guess
    res = run_cli(["study", "Paper", "--trials", "1"])
    assert res.returncode == 2 and "Did you mean 'paper'?" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
